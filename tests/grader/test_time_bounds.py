"""Time is bounded: the grader's own checks on a student's values run under budgets, the
sandbox's limits are sized from the reference's time, and far or diverging shooting chains
stop in seconds without holding up their classmates."""
import json
import threading
import time

import nbformat
import numpy as np
import pytest

from autograder.assign.solved import fill_stubs, reference_source, solve_notebook
from autograder.assign.variants import mutated_notebook
from autograder.catalog import BY_STEM
from autograder.grade import feedback
from autograder.grade.batch import grade_all
from autograder.grade.expected import ensure_expected, load_expected
from autograder.grade.hidden import hidden_tests, mutants
from autograder.grade.hidden import unicycle_optimal_control as hidden
from autograder.grade.runner import NotebookReference
from autograder.sandbox import batches
from autograder.sandbox.batches import BatchResult, CallResult, run_all
from autograder.testing import pictures
from autograder.testing.budget import OverBudget, within
from autograder.testing.compare import mismatch
from autograder.testing.outcome import Outcome
from autograder.testing.reference import NoReference
from autograder.testing.run import IN_REFERENCE, run_tests
from autograder.testing.spec import Call, Case, Figure, Score
from solutions import unicycle_optimal_control as ref

NOTEBOOK = BY_STEM["unicycle_optimal_control"]
CHAIN = next(t for t in hidden_tests(NOTEBOOK) if not t.isolated)


def spin(seconds):
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass


def test_a_budget_stops_the_work_and_restores_an_enclosing_one():
    started = time.process_time()
    with pytest.raises(OverBudget):
        with within(0.2):
            spin(5)
    assert time.process_time() - started < 1.0
    with pytest.raises(OverBudget):
        with within(0.5):
            with within(10):  # the enclosing budget still counts
                spin(0.1)
            spin(5)
    with within(0.5):  # a body that finishes in time is not disturbed
        spin(0.05)


def test_a_budget_outside_the_main_thread_is_refused():
    errors = []

    def run():
        try:
            with within(1):
                pass
        except RuntimeError as exc:
            errors.append(exc)

    thread = threading.Thread(target=run)
    thread.start()
    thread.join()
    assert errors


class FakeSandbox:
    """Answers every call of every batch with a fixed result; records the batches' time limits."""

    def __init__(self, result):
        self.result, self.timeouts = result, {}
        self.reference_sent = set()

    def run_batches(self, student, batches, until=None):
        out = []
        for batch in batches:
            for case in batch["cases"]:
                self.timeouts[tuple(c["function"] for c in case["calls"])] = case["timeout"]
            out.append(BatchResult(cases=[[self.result] * len(c["calls"]) for c in batch["cases"]]))
        return out


def test_a_check_past_its_budget_costs_its_own_test_only(tmp_path):
    slow = Case("unicycle_dynamics", "slow", "a check that never ends", 1, (Call("unicycle_dynamics"),),
                lambda outcome: spin(60), budget=0.3)
    quick = Case("hamiltonian", "quick", "a check that passes", 1, (Call("hamiltonian"),), lambda outcome: Score(1.0))
    path = tmp_path / NOTEBOOK.filename
    nbformat.write(solve_notebook(NOTEBOOK), path)
    started = time.monotonic()
    result = run_tests(NOTEBOOK, path, [slow, quick], FakeSandbox(CallResult("ok", 1.0)))
    assert time.monotonic() - started < 10
    assert [t.score for t in result.tests] == [0.0, 1.0]
    assert "stopped after 0.3 s" in result.tests[0].output


class FailingInReference:
    """Runs batches through the real ``run_all``; each worker run takes 1.5 s and every call fails
    "inside the reference code" (which asks for a rerun with the student's own functions)."""

    def __init__(self):
        self.reference_sent, self.runs = set(), 0

    def run_batches(self, student, batches, until=None):
        def run_from(position, results, until):
            self.runs += 1
            time.sleep(1.5)
            failed = CallResult("error", message=f"ValueError: {IN_REFERENCE}")
            for batch in range(position[0], len(batches)):
                results[batch].cases.extend([[failed] * len(c["calls"]) for c in batches[batch]["cases"]])
            return len(batches), 0
        return run_all(batches, run_from, until)


def test_the_rerun_with_the_students_own_functions_shares_the_notebooks_deadline(tmp_path, monkeypatch,
                                                                                  expected_values):
    """A notebook's total time limit covers the rerun too: a submission that forces it (the
    marker is its own text) gets no second ``NOTEBOOK_WALL``."""
    monkeypatch.setattr(batches, "NOTEBOOK_WALL", 1.0)
    path = tmp_path / NOTEBOOK.filename
    nbformat.write(solve_notebook(NOTEBOOK), path)
    sandbox = FailingInReference()
    result = run_tests(NOTEBOOK, path, hidden_tests(NOTEBOOK), sandbox, NotebookReference(NOTEBOOK))
    rerun = [t for t in result.tests if "Graded with your own" in t.output]
    assert rerun and sandbox.runs == 1  # the rerun found its deadline passed and started no worker
    assert all("not run: the notebook's total time limit (1 s" in t.output and t.score == 0 for t in rerun)


@pytest.mark.slow
def test_time_limits_are_sized_from_the_reference_and_said_on_a_time_out(tmp_path):
    ensure_expected()
    _, seconds = load_expected(NOTEBOOK)
    assert set(seconds) == {t.key for t in hidden_tests(NOTEBOOK)} and all(s > 0 for s in seconds.values())
    path = tmp_path / NOTEBOOK.filename
    nbformat.write(solve_notebook(NOTEBOOK), path)
    sandbox = FakeSandbox(CallResult("timeout", message="this call timed out after 9 s"))
    result = run_tests(NOTEBOOK, path, hidden_tests(NOTEBOOK), sandbox, NotebookReference(NOTEBOOK))
    for test in hidden_tests(NOTEBOOK):
        limit = sandbox.timeouts[tuple(c.function for c in test.calls)]
        assert limit == pytest.approx(min(test.timeout, test.limit_factor * seconds[test.key] + test.compile_allowance),
                                      abs=0.05)
    chain = next(t for t in result.tests if t.function == "whole_chain")
    assert f"the reference takes {seconds[CHAIN.key]:.2g} s" in chain.output


def shooting_outcome(p0, T):
    return Outcome(CHAIN, [CallResult("ok", (np.asarray(p0, dtype=float), T)),
                           CallResult("timeout", message="this call timed out")])


@pytest.mark.parametrize("p0, T, words", [
    ((1e4, 1e4, 1e4), 1e5, "outside the region"),
    ((100.0, 100.0, 100.0), 100.0, "H(0) ="),  # 4.9 s of DOP853 before
    ((-1.0, -0.5, 1.0), 1000.0, "H(0) ="),
    ((-0.86, -0.52, 0.86), 9.0, "shorter than any extremal's"),
    ((np.nan, 0.0, 0.0), 16.0, "not finite"),
])
def test_far_shooting_results_are_answered_without_integrating(p0, T, words, monkeypatch):
    def refuse(*args):
        raise AssertionError("integrated")

    monkeypatch.setattr(ref, "shooting_residual", refuse)
    score = hidden._whole_chain(shooting_outcome(p0, T))
    assert score.fraction == 0 and "far from any extremal" in score.message and words in score.message


@pytest.mark.slow
def test_a_shooting_result_far_inside_the_region_stops_at_the_budget():
    # H(0) = 0 (p2^2 + p3^2 = 1) passes the cheap guards; |p1| = 60 makes the integration stiff.
    test = CHAIN
    started = time.process_time()
    with within(test.budget):
        score = hidden._whole_chain(shooting_outcome((60.0, -0.6, 0.8), 900.0))
    assert time.process_time() - started < test.budget + 1
    assert score.fraction == 0 and f"stopped after {test.budget:g} s" in score.message


def test_huge_values_are_neither_drawn_nor_converted():
    huge = np.polynomial.Polynomial(np.ones(10**6))
    started = time.process_time()
    assert "degree 999999" in mismatch(huge, np.polynomial.Polynomial([1.0, 2.0]), 1e-6, 1e-9)
    assert time.process_time() - started < 1
    drawn = []
    figure = Figure("a picture", "f::t", lambda outcome, subplots: drawn.append(1))
    test = Case("f", "t", "", 1, (Call("f"),), None)
    reference = NoReference()
    pictures.draw_all([figure], {"f::t": test}, {"f::t": [CallResult("ok", np.zeros(10**6))]}, reference)
    assert not drawn
    slow = Figure("a slow picture", "f::t", lambda outcome, subplots: spin(60), budget=0.3)
    started = time.process_time()
    assert pictures.draw_all([slow], {"f::t": test}, {"f::t": [CallResult("ok", 1.0)]}, reference) == []
    assert time.process_time() - started < 2


def test_whole_chain_is_a_line_of_its_own(tmp_path, expected_values):
    path = tmp_path / NOTEBOOK.filename
    nbformat.write(solve_notebook(NOTEBOOK), path)
    result = run_tests(NOTEBOOK, path, hidden_tests(NOTEBOOK), FakeSandbox(CallResult("missing")),
                       NotebookReference(NOTEBOOK))
    chain = [t for t in result.tests if t.function == "whole_chain"]
    assert [t.name for t in chain] == ["unicycle_optimal_control::whole_chain::single_shooting"]
    assert "unicycle_dynamics also failed their own tests" in chain[0].output
    assert "whole chain (your functions together)" in feedback.student_page("s", [result])
    document = {"score": 0, "extra_data": {}, "tests": [{"name": t.name, "score": t.score, "max_score": t.max_score}
                                                        for t in result.tests]}
    row = "<td>unicycle_optimal_control</td><td>whole_chain</td><td>0/1</td>"
    assert row in feedback.class_page([("s", document)], {"s": "s"})


def honest_mistake(what):
    return next(m for m in mutants(NOTEBOOK) if m.what == what)


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """A class of four: a correct notebook, one whose newton_step jumps to (1e4, 1e4, 1e4), 1e5, and
    the two honest mistakes in unicycle_dynamics that made grading take 97 s and hours."""
    root = tmp_path_factory.mktemp("time")
    far = dict({n: reference_source(NOTEBOOK, n) for n in NOTEBOOK.graded},
               newton_step="def newton_step(p0, T, x0, xT):\n    return jnp.array([1e4, 1e4, 1e4]), 1e5\n")
    notebooks = {"correct": solve_notebook(NOTEBOOK), "far": fill_stubs(NOTEBOOK, far),
                 "omega_for_v": mutated_notebook(NOTEBOOK, [honest_mistake("omega for v in dx/dt")]),
                 "v_for_omega": mutated_notebook(NOTEBOOK, [honest_mistake("v for omega in dtheta/dt")])}
    for student, nb in notebooks.items():
        (root / "in" / student).mkdir(parents=True)
        nbformat.write(nb, root / "in" / student / NOTEBOOK.filename)
    ensure_expected()
    started = time.monotonic()
    grade_all(root / "in", root / "out", jobs=2)
    seconds = time.monotonic() - started
    return root / "out", seconds


def scores(out, student):
    document = json.loads((out / student / "results.json").read_text())
    return {t["name"].split("::", 1)[1]: (t["score"], t["max_score"], t["output"]) for t in document["tests"]
            if t["name"].startswith(NOTEBOOK.stem)}, document["execution_time"]


@pytest.mark.sandbox
def test_far_and_diverging_chains_stop_in_seconds_and_cost_only_their_tests(batch):
    out, seconds = batch
    assert seconds < 150  # before: the far chain and "omega for v" never finished
    correct, correct_time = scores(out, "correct")
    assert all(score == most for score, most, _ in correct.values())
    for student, lost in [("far", {"newton_step::values", "whole_chain::single_shooting"}),
                          ("omega_for_v", {"unicycle_dynamics::values", "whole_chain::single_shooting"}),
                          ("v_for_omega", {"unicycle_dynamics::values", "whole_chain::single_shooting"})]:
        tests, spent = scores(out, student)
        assert {key for key, (score, most, _) in tests.items() if score < most} == lost
        # the driver stops the Newton loop, saying where (the chain runs first: nothing is withheld yet)
        assert "outside the region where this problem's extremals are looked for" in \
            tests["whole_chain::single_shooting"][2]
        assert spent <= 2 * correct_time + 5, f"{student}: {spent} s against {correct_time} s"
