"""The grader grades: full marks for the reference, zero for the starters, mistakes cost only
their own function, and other correct implementations get full marks too.

Each submission of ``recorded.VARIANTS`` is graded here in the sandbox; ``test_replay.py`` grades
the same ones from a recording, in seconds. The live grading here records as it goes: a notebook
whose every variant it graded gets its recording written, so the replay after it records nothing.
"""
import dataclasses
import json

import nbformat
import pytest

from autograder.assign.solved import solve_notebook
from autograder.catalog import BY_STEM, NOTEBOOKS
from autograder.grade.hidden import hidden_tests, mutants
from autograder.grade.runner import NotebookReference, grade_notebook
from autograder.sandbox.batches import BatchResult, CallResult
from autograder.sandbox.session import Sandbox
from autograder.testing.reference import MissingExpected, NoReference
from autograder.testing.run import IN_REFERENCE, _case, run_tests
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


class FailingInsideSandbox:
    """Answers every call with the reference's value, except those of ``failing``, which fail
    "inside the reference code" whenever the batch carries reference code (as jax.jacfwd through
    the reference's odeint does, or a student faking it); records each run_batches call's tests."""

    def __init__(self, notebook, tests, failing):
        self.reference, self.failing, self.reference_sent, self.calls = NotebookReference(notebook), failing, set(), []
        self.by_calls = {json.dumps(_case(t, self.reference)["calls"], sort_keys=True): t
                         for test in tests for t in ((test, test.alone) if test.alone else (test,))}

    def run_batches(self, student, batches, until=None):
        results = []
        self.calls.append([])
        for batch in batches:
            cases = []
            for case in batch["cases"]:
                test = self.by_calls[json.dumps(case["calls"], sort_keys=True)]
                self.calls[-1].append(test.key)
                if test.function in self.failing and batch["reference"]:
                    cases.append([CallResult("error", message=f"ValueError: x ({IN_REFERENCE})", raised="ValueError",
                                             where=f"{IN_REFERENCE} standing in for your other functions, called "
                                                   "from cell 1, line 1")] * len(case["calls"]))
                elif test.alone is None and test.isolated:
                    expected = self.reference.expected(test)
                    cases.append([CallResult("ok", expected[i]) for i in range(len(case["calls"]))])
                else:  # the whole chain, newton_step: not needed here
                    cases.append([CallResult("error", message="ValueError: no", raised="ValueError")]
                                 * len(case["calls"]))
            results.append(BatchResult(cases=cases))
        return results


def _graded_failing_inside(tmp_path, tests, failing):
    notebook = BY_STEM["unicycle_optimal_control"]
    path = tmp_path / notebook.filename
    nbformat.write(solve_notebook(notebook), path)
    sandbox = FailingInsideSandbox(notebook, tests, failing)
    result = run_tests(notebook, path, tests, sandbox, sandbox.reference)
    return {t.name.split("::", 1)[1]: t for t in result.tests}, sandbox.calls


def test_a_callers_rerun_is_judged_after_its_callees_reruns(tmp_path, expected_values):
    """noc_trajectories and boundary_residual both fail inside the reference code: the first is
    rerun with the student's own functions and passes, so the second, which calls it, is rerun too."""
    failing = {"noc_trajectories", "boundary_residual"}
    tests = hidden_tests(BY_STEM["unicycle_optimal_control"])
    graded, calls = _graded_failing_inside(tmp_path, tests, failing)
    for function in failing:
        assert graded[f"{function}::values"].passed and "Graded with your own" in graded[f"{function}::values"].output
    assert calls[1:] == [["noc_trajectories::values"], ["boundary_residual::values"]]


def test_no_rerun_after_tests_whose_arguments_hold_answers(tmp_path, expected_values):
    """A rerun is a batch after every batch of the first run: in a notebook with tests that reveal
    answers, it would come after them."""
    tests = [dataclasses.replace(t, reveals=True) if t.key == "hamiltonian::values" else t
             for t in hidden_tests(BY_STEM["unicycle_optimal_control"])]
    graded, calls = _graded_failing_inside(tmp_path, tests, {"noc_trajectories"})
    assert len(calls) == 1 and graded["noc_trajectories::values"].score == 0
    assert "as tests whose arguments hold answers ran before it" in graded["noc_trajectories::values"].output
