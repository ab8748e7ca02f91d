"""The hidden tests' checks, replayed on the sandbox results recorded for the reference, the starters,
the mutants and the alternatives (``build/recorded``, recorded first when missing or stale): every
submission scores as it must, in seconds, with no sandbox and no expected values computed.

A replay runs the current checks, scoring and messages on recorded values; so a check that no
longer catches a mistake fails here, which the last test proves for every mutated function.
"""
import dataclasses

import pytest

from autograder.assign.mutants import MUTANTS
from autograder.catalog import NOTEBOOKS
from autograder.grade.hidden import hidden_tests
from autograder.testing.spec import Score
from recorded import VARIANTS, Stale, ensure_recordings, load_recording, replay, verdict


@pytest.fixture(scope="module")
def recordings(pytestconfig):
    """Every notebook's recording, made first where it is missing or stale (which it says)."""
    with pytestconfig.pluginmanager.getplugin("capturemanager").global_and_fixture_disabled():
        ensure_recordings()
    return {nb.stem: load_recording(nb.stem) for nb in NOTEBOOKS}


def graded(variant, recordings, tests=None):
    try:
        return replay(variant, recordings[variant.stem], tests)
    except Stale as exc:
        pytest.fail(f"{variant.id}: the recording is stale ({exc}): run `python tests/recorded.py`")


@pytest.mark.parametrize("variant", VARIANTS, ids=[v.id for v in VARIANTS])
def test_each_recorded_submission_scores_as_it_must(variant, recordings):
    why = verdict(variant, graded(variant, recordings))
    assert why is None, why


def _always_passing(tests, function):
    return tuple(dataclasses.replace(t, check=lambda outcome: Score(1.0)) if t.function == function else t
                 for t in tests)


MUTATED = sorted({(stem, m.function) for stem, mutants in MUTANTS.items() for m in mutants})


@pytest.mark.parametrize("stem,function", MUTATED, ids=[f"{s}::{f}" for s, f in MUTATED])
def test_a_check_that_passes_everything_is_caught(stem, function, recordings):
    """With every check of one function made to pass anything, the replay of its mutants fails."""
    tests = _always_passing(hidden_tests(stem), function)
    rounds = [v for v in VARIANTS if v.stem == stem and any(m.function == function for m in v.mutants)]
    verdicts = [verdict(v, graded(v, recordings, tests), tests) for v in rounds]
    assert rounds and all(f"{function} (" in (why or "") and "lost no points" in why for why in verdicts), verdicts
