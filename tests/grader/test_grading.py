"""The grader grades: full marks for the reference, zero for the starters, mistakes cost only
their own function, and other correct implementations get full marks too.

Each submission of ``recorded.VARIANTS`` is graded here in the sandbox; ``test_replay.py`` grades
the same ones from a recording, in seconds.
"""
import nbformat
import pytest

from autograder.assign.mutants import MUTANTS
from autograder.assign.solved import solve_notebook
from autograder.catalog import NOTEBOOKS
from autograder.grade.hidden import hidden_tests
from autograder.grade.runner import Reference, grade_notebook
from autograder.sandbox.batches import BatchResult, CallResult
from autograder.sandbox.session import Sandbox
from recorded import ALTERNATIVE_FILES, VARIANTS, alternative, grade_variant, verdict


@pytest.fixture(scope="module")
def sandbox():
    with Sandbox() as sb:
        yield sb


@pytest.mark.sandbox
@pytest.mark.parametrize("variant", VARIANTS, ids=[v.id for v in VARIANTS])
def test_each_submission_scores_as_it_must(variant, sandbox):
    """Reference full marks, starter zero, a mutant loses points on its own functions only, an
    alternative full marks but for the tests it names (with the message it names)."""
    why = verdict(variant, grade_variant(variant, sandbox, Reference(variant.notebook)))
    assert why is None, why


def test_there_are_enough_mutants_over_every_graded_function():
    mutated = {(stem, m.function) for stem, ms in MUTANTS.items() for m in ms}
    assert sum(len(ms) for ms in MUTANTS.values()) >= 25
    assert mutated == {(nb.stem, f) for nb in NOTEBOOKS for f in nb.graded}


def test_every_notebook_has_an_alternative_implementation():
    full = {p.stem for p in ALTERNATIVE_FILES if "__" not in p.stem}
    assert full == {nb.stem for nb in NOTEBOOKS}
    for path in ALTERNATIVE_FILES:
        notebook, _, defined, _ = alternative(path)
        assert defined and ("__" in path.stem or defined == set(notebook.graded)), path.name


class CallOrderSandbox:
    """Stands in for the sandbox: records what each batch calls and which references it loads."""

    def __init__(self):
        self.batches = []

    def run_batches(self, student, batches):
        results = []
        for batch in batches:
            self.batches.append(({call["function"] for c in batch["cases"] for call in c["calls"]},
                                 set(batch["from_reference"])))
            results.append(BatchResult(cases=[[CallResult("missing")] * len(c["calls"]) for c in batch["cases"]]))
        return results


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[nb.stem for nb in NOTEBOOKS])
def test_no_reference_is_loaded_before_the_tests_of_its_function(notebook, tmp_path):
    """The submission's compilation cache then never holds a reference program a test could use."""
    recorder = CallOrderSandbox()
    path = tmp_path / notebook.filename
    nbformat.write(solve_notebook(notebook), path)
    grade_notebook(notebook, path, recorder)
    loaded = set()
    for called, references in recorder.batches:
        assert not called & loaded, f"{sorted(called & loaded)} tested after their reference was loaded"
        loaded |= references
    assert len(recorder.batches) == len({t.function if t.isolated else None for t in hidden_tests(notebook.stem)})
