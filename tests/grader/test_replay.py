"""The hidden tests' checks, replayed on the sandbox results recorded for the reference, the starters,
the mutants and the alternatives (``build/recorded``, recorded first when missing or stale): every
submission scores as it must, in seconds, with no sandbox and no expected values computed.

A replay runs the current checks, scoring and messages on recorded values; so a check that no
longer catches a mistake fails here, which the last test proves for every mutated function.
"""
import dataclasses

import pytest

from autograder.catalog import BY_STEM, NOTEBOOKS
from autograder.grade.hidden import hidden_tests, mutants
from autograder.testing.spec import Score
from recorded import VARIANTS, Stale, load_recording, record_saying_why, replay, verdict


class Recordings:
    """The notebooks' recordings, each made (saying so) when it is missing, or stale for what a
    replay asks; made at most once a session, so a recording that is stale again is an error."""

    def __init__(self, capture):
        self.capture, self.loaded, self.made = capture, {}, set()

    def _make(self, stem, why):
        if stem in self.made:
            pytest.fail(f"{stem}: the recording just made is stale again ({why})")
        self.made.add(stem)
        with self.capture.global_and_fixture_disabled():
            record_saying_why(stem, why)
        self.loaded[stem] = load_recording(stem)

    def replay(self, variant, tests=None):
        if self.loaded.get(variant.stem) is None:
            self.loaded[variant.stem] = load_recording(variant.stem)
            if self.loaded[variant.stem] is None:
                self._make(variant.stem, "missing")
        try:
            return replay(variant, self.loaded[variant.stem], tests)
        except Stale as exc:
            self._make(variant.stem, f"stale: {exc}")
            return replay(variant, self.loaded[variant.stem], tests)


@pytest.fixture(scope="module")
def recordings(pytestconfig):
    return Recordings(pytestconfig.pluginmanager.getplugin("capturemanager"))


@pytest.mark.parametrize("variant", VARIANTS, ids=[v.id for v in VARIANTS])
def test_each_recorded_submission_scores_as_it_must(variant, recordings):
    why = verdict(variant, recordings.replay(variant))
    assert why is None, why


def _always_passing(tests, function):
    return tuple(dataclasses.replace(t, check=lambda outcome: Score(1.0)) if t.function == function else t
                 for t in tests)


MUTATED = sorted({(nb.stem, m.function) for nb in NOTEBOOKS for m in mutants(nb)})


@pytest.mark.parametrize("stem,function", MUTATED, ids=[f"{s}::{f}" for s, f in MUTATED])
def test_a_check_that_passes_everything_is_caught(stem, function, recordings):
    """With every check of one function made to pass anything, the replay of its mutants fails."""
    tests = _always_passing(hidden_tests(BY_STEM[stem]), function)
    rounds = [v for v in VARIANTS if v.stem == stem and any(m.function == function for m in v.mutants)]
    verdicts = [verdict(v, recordings.replay(v, tests), tests) for v in rounds]
    assert rounds and all(f"{function} (" in (why or "") and "lost no points" in why for why in verdicts), verdicts


def test_a_recording_is_stale_when_what_the_sandbox_is_asked_changes_not_when_a_check_does(recordings):
    variant = next(v for v in VARIANTS if v.id == "analytic_problems-reference")
    recordings.replay(variant)
    recording, tests = recordings.loaded[variant.stem], hidden_tests(variant.notebook)
    first = tests[0]
    failing = (dataclasses.replace(first, check=lambda outcome: Score(0.0)), *tests[1:])
    assert replay(variant, recording, failing).tests[0].score == 0
    moved = tuple(dataclasses.replace(call, args=tuple(a * 2 for a in call.args)) for call in first.calls)
    with pytest.raises(Stale, match="never recorded"):
        replay(variant, recording, (dataclasses.replace(first, calls=moved), *tests[1:]))
    with pytest.raises(Stale, match="never recorded"):
        replay(variant, {**recording, "batches": {}})
