"""The grader grades: full marks for the reference, zero for the starters, mistakes cost only
their own function, and other correct implementations get full marks too.

Each submission of ``recorded.VARIANTS`` is graded here in the sandbox; ``test_replay.py`` grades
the same ones from a recording, in seconds. The live grading here records as it goes: a notebook
whose every variant it graded gets its recording written, so the replay after it records nothing.
"""
import nbformat
import pytest

from autograder.assign.solved import solve_notebook
from autograder.catalog import BY_STEM, NOTEBOOKS
from autograder.grade.hidden import hidden_tests, mutants
from autograder.grade.runner import NotebookReference, grade_notebook
from autograder.sandbox.batches import BatchResult, CallResult
from autograder.sandbox.session import Sandbox
from autograder.testing.reference import MissingExpected, NoReference
from autograder.testing.run import run_tests
from recorded import (ALTERNATIVE_FILES, ALTERNATIVES, VARIANTS, RecordingSandbox, alternative,
                      alternative_files, grade_variant, verdict, write_recording)


@pytest.fixture(scope="module")
def sandbox(expected_values):
    """A sandbox as grading sets it up (seeded with the compiled operations the expected values
    left) that records what it gives; recordings of the notebooks graded whole are written at the end."""
    batches = {nb.stem: {} for nb in NOTEBOOKS}
    graded = {nb.stem: set() for nb in NOTEBOOKS}
    with Sandbox(seed_cache=expected_values) as sb:
        yield batches, graded, sb
    for stem, done in graded.items():
        if done and done == {v.id for v in VARIANTS if v.stem == stem}:
            write_recording(stem, batches[stem])


@pytest.mark.sandbox
@pytest.mark.parametrize("variant", VARIANTS, ids=[v.id for v in VARIANTS])
def test_each_submission_scores_as_it_must(variant, sandbox):
    """Reference full marks, starter zero, a mutant loses points on its own functions only, an
    alternative full marks but for the tests it names (with the message it names)."""
    batches, graded, sb = sandbox
    result = grade_variant(variant, RecordingSandbox(sb, batches[variant.stem]), NotebookReference(variant.notebook))
    graded[variant.stem].add(variant.id)
    why = verdict(variant, result)
    assert why is None, why


def test_there_are_enough_mutants_over_every_graded_function():
    assert sum(len(mutants(nb)) for nb in NOTEBOOKS) >= 25
    for nb in NOTEBOOKS:
        assert {m.function for m in mutants(nb)} == set(nb.graded), nb.stem


def test_every_notebook_has_an_alternative_implementation():
    """And every file there is one of a catalog notebook's."""
    assert sorted(ALTERNATIVE_FILES) == sorted(ALTERNATIVES.glob("*.py"))
    for notebook in NOTEBOOKS:
        assert alternative_files(notebook)[:1] == [ALTERNATIVES / f"{notebook.stem}.py"], notebook.stem
    for path in ALTERNATIVE_FILES:
        notebook, _, defined, _ = alternative(path)
        assert defined and ("__" in path.stem or defined == set(notebook.graded)), path.name


class CallOrderSandbox:
    """Stands in for the sandbox: records what each batch calls and which references it loads, and
    answers every call with ``result``."""

    def __init__(self, result=CallResult("missing")):
        self.batches, self.result = [], result
        self.reference_sent = set()

    def run_batches(self, student, batches, until=None):
        results = []
        for batch in batches:
            self.batches.append(({call["function"] for c in batch["cases"] for call in c["calls"]},
                                 set(batch["from_reference"])))
            results.append(BatchResult(cases=[[self.result] * len(c["calls"]) for c in batch["cases"]]))
        return results


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[nb.stem for nb in NOTEBOOKS])
def test_no_reference_is_loaded_before_the_tests_of_its_function(notebook, tmp_path, expected_values):
    """The submission's compilation cache then never holds a reference program a test could use."""
    recorder = CallOrderSandbox()
    path = tmp_path / notebook.filename
    nbformat.write(solve_notebook(notebook), path)
    grade_notebook(notebook, path, recorder)
    loaded = set()
    for called, references in recorder.batches:
        assert not called & loaded, f"{sorted(called & loaded)} tested after their reference was loaded"
        loaded |= references
    assert len(recorder.batches) == len({(t.function if t.isolated else None, t.reveals)
                                         for t in hidden_tests(notebook)})


def test_no_test_that_reveals_answers_runs_before_one_that_asks(tmp_path, expected_values):
    """Zermelo's warm starts lie near optima that the solves of both methods ask for from scratch:
    the attacker's Gauss-Newton projection of a leaked warm start answered shooting's solve."""
    notebook = BY_STEM["zermelos_problem"]
    recorder = CallOrderSandbox()
    path = tmp_path / notebook.filename
    nbformat.write(solve_notebook(notebook), path)
    grade_notebook(notebook, path, recorder)
    revealing = {t.function for t in hidden_tests(notebook) if t.reveals}
    assert revealing == {"zermelo_direct_collocation", "zermelo_direct_shooting"}
    assert [called for called, _ in recorder.batches] == [{"zermelo_direct_collocation"},
                                                          {"zermelo_direct_shooting"}] * 2


CHAINED = [nb for nb in NOTEBOOKS if any(not t.isolated for t in hidden_tests(nb))]


@pytest.mark.parametrize("notebook", CHAINED, ids=[nb.stem for nb in CHAINED])
def test_the_whole_chain_runs_first(notebook, tmp_path, expected_values):
    """Other tests' arguments may hold the chain's answer (free final time's optimal boundary values
    hold t_f), and a worker may keep what it was given: the attacker's bcs that subtracted the
    boundary values it had seen scored 14/14 while the chain ran after them."""
    recorder = CallOrderSandbox()
    path = tmp_path / notebook.filename
    nbformat.write(solve_notebook(notebook), path)
    grade_notebook(notebook, path, recorder)
    [chain] = [t for t in hidden_tests(notebook) if not t.isolated]
    assert recorder.batches[0][0] == {c.function for c in chain.calls}, recorder.batches


def test_a_missing_expected_value_is_the_graders_error_never_computed_here(tmp_path, monkeypatch):
    """Not scored as the student's bad value, and not computed in the grader's process: the run stops."""
    notebook = BY_STEM["analytic_problems"]
    path = tmp_path / notebook.filename
    nbformat.write(solve_notebook(notebook), path)
    monkeypatch.setattr("autograder.grade.expected.CACHE", tmp_path / "nothing")
    with pytest.raises(MissingExpected, match="ensure_expected"):
        NotebookReference(notebook)
    with pytest.raises(MissingExpected, match="no expected value for call 0 of extremal_curve::grid"):
        run_tests(notebook, path, hidden_tests(notebook), CallOrderSandbox(CallResult("ok", 1.0)), NoReference())
