"""Run one notebook's tests: extract the student's definitions, call them in the sandbox, score here."""
from collections import defaultdict
from dataclasses import dataclass, field

from ..notebooks.extract import extract_definitions
from ..notebooks.read import NotebookError, code_cells, handed_in, read_notebook
from ..sandbox import wire
from ..sandbox.batches import notebook_deadline
from .budget import OverBudget, within
from .outcome import Outcome
from .pictures import draw_all
from .reference import MissingExpected, NoReference
from .spec import WHOLE_CHAIN, Result, Score
from .withheld import bound_numbers, load_notes, reason, withhold

#: How the sandbox's error report marks an error raised inside reference code that stood in
#: for the student's other functions (``student_frame`` in sandbox/calls.py writes it).
IN_REFERENCE = "inside the reference code"


@dataclass
class CaseResult:
    """One case's result, as it goes into results.json (as a test named :func:`qualified_name`)."""

    name: str
    function: str
    score: float
    max_score: float
    output: str

    @property
    def passed(self):
        return self.score >= self.max_score - 1e-9


@dataclass
class NotebookResult:
    """All tests of one notebook, and notes that concern the whole notebook."""

    stem: str
    tests: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    submitted: bool = True
    figures: list = field(default_factory=list)

    @property
    def score(self):
        return round(sum(t.score for t in self.tests), 4)

    @property
    def max_score(self):
        return round(sum(t.max_score for t in self.tests), 4)


def qualified_name(notebook, test):
    """``<notebook stem>::<function>::<test name>``: a case's name in results, as the contract requires."""
    return f"{notebook.stem}::{test.key}"


def _encode_arg(arg):
    if isinstance(arg, Result):
        return {"result_of": arg.call, "item": list(arg.item)}
    return wire.encode(arg)


def _case(test, reference):
    return {"timeout": test.time_limit(reference.seconds(test)),
            "calls": [{"function": c.function, "args": [_encode_arg(a) for a in c.args],
                       "kwargs": {k: _encode_arg(v) for k, v in c.kwargs.items()}}
                      for c in test.calls]}


def _result(notebook, test, fraction, message=""):
    verdict = f"Passed. {message}".strip() if fraction >= 1 else f"Failed: {message}"  # a pass may carry a note
    return CaseResult(qualified_name(notebook, test), test.function, round(test.points * fraction, 4),
                      test.points, f"{test.what}\n{verdict}")


def _zero(notebook, tests, reason):
    return [_result(notebook, t, 0.0, reason) for t in tests]


def _score(notebook, test, outcome, bounded=False):
    try:
        with within(test.budget):
            score = test.check(outcome)
    except MissingExpected:  # the grader's fault: not to be scored as the student's bad value
        raise
    except OverBudget:
        score = Score(0.0, f"checking your values took too long: the check stopped after {test.budget:g} s")
    except Exception as exc:  # the student's value broke a check: it earns nothing
        score = Score(0.0, f"the returned value could not be checked ({type(exc).__name__})")
    message = bound_numbers(score.message) if bounded else score.message
    return _result(notebook, test, min(max(float(score.fraction), 0.0), 1.0), message)


def _reference_time_note(results, test, reference):
    """What to say after a time-out: how long the reference takes for the same calls (the grader's
    words, added after the check's message so that bounding the numbers of that message keeps them)."""
    seconds = reference.seconds(test)
    if seconds is None or not any(result.status == "timeout" for result in results):
        return ""
    return (f"\n(A call timed out; the reference takes {seconds:.2g} s for this test's calls, compiling "
            f"included; the limit allows {test.limit_factor:g} times that plus {test.compile_allowance:g} s, "
            f"at most {test.timeout:g} s.)")


def _failed_in_reference(results):
    return any(r.status == "error" and IN_REFERENCE in r.message for r in results)


def _chain_hint(scored):
    """Where the fault of a failed whole-chain test may lie, from the tests of each function alone."""
    failed = sorted({r.function for r in scored if r.function != WHOLE_CHAIN and not r.passed})
    if failed:
        return (f"Where to look: {', '.join(failed)} also failed {'its' if len(failed) == 1 else 'their'} "
                "own tests; start there.")
    return ("Where to look: every function passed its own tests, so the fault is in how they work "
            "together (the arguments one passes to the next, shapes, sign conventions, tolerances).")


def _load_notes(problems, chunks, why):
    if why:
        return load_notes(problems, chunks, why)
    return [f"Running the definition of {', '.join(p['names']) or 'a statement'} failed: "
            f"{p['type']}: {p['message']}" for p in problems]


def _reasons(batches, sent):
    """Per batch (the reference functions standing in for the student's, in the order the batches
    run), why its workers' free text is withheld (None where it is shown), adding to ``sent`` the
    reference functions each carries: what a worker received stays within reach of the batches
    after it (in that worker, or in the submission's compilation cache). Drivers do not count:
    they are the grader's set-ups around the student's functions, none a graded one's solution."""
    reasons = []
    for from_reference in batches:
        earlier = sorted(sent)
        sent |= set(from_reference)
        reasons.append(reason(sorted(from_reference), False) if from_reference
                       else reason(earlier, True) if earlier else None)
    return reasons


def _callees_not_passed(deps, scored):
    """Of the functions a test calls (``deps``), those that failed one of their own tests (all of
    them when none has a test). A test that failed inside the reference code is run again with
    the student's own functions by its ``alone`` form (whose check trusts only what it
    recomputes) or, compared with the reference's values, only when this is empty: else a
    student could fake the failure (its words are theirs) and have a compensating pair graded
    (a noc_ode with the wrong sign, undone in noc_trajectories)."""
    own = [r for r in scored if r.function in deps]
    return sorted({r.function for r in own if not r.passed}) if own else sorted(deps)


def run_tests(notebook, path, tests, sandbox, reference=None, figures=()):
    """Run tests against the notebook file a student wrote.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    path : pathlib.Path or list of autograder.notebooks.read.CodeCell
        The student's copy (it may be missing or broken), or the code cells themselves (what a
        notebook's kernel ran, for the self-check inside a notebook).
    tests : sequence of autograder.testing.spec.Case
    sandbox : autograder.sandbox.session.Sandbox or autograder.check.local.LocalRunner
        What runs the student's functions (``run_batches``, within one deadline for the notebook):
        confined, or plain child processes;
        its ``reference_sent`` (a set) gathers the reference functions its workers received.
    reference : autograder.testing.reference.Reference, optional
        The reference's values and code; default :class:`~autograder.testing.reference.NoReference`,
        and every case runs the student's own chain.
    figures : sequence of autograder.testing.spec.Figure
        Pictures to draw from the student's results.

    Returns
    -------
    NotebookResult
    """
    reference = reference or NoReference()
    if isinstance(path, list):
        cells = path
    elif not handed_in(path):
        reason = f"not submitted ({notebook.filename} is not in the submission)"
        return NotebookResult(notebook.stem, _zero(notebook, tests, reason), [reason], submitted=False)
    else:
        try:
            cells = code_cells(read_notebook(path))
        except NotebookError as exc:
            return NotebookResult(notebook.stem, _zero(notebook, tests, str(exc)), [str(exc)])
    extraction = extract_definitions(cells)
    student = [c.as_dict() for c in extraction.chunks]

    # One sandbox batch per tested function (two where some of its tests' arguments reveal answers),
    # one for the whole chain; keyed (function or None, reveals).
    groups = defaultdict(list)
    for test in tests:
        groups[(test.function if test.isolated else None, test.reveals)].append(test)
    # What a worker was given it may keep, so tests whose arguments lie near answers (warm starts
    # near optima) run after every test that asks for one, and the whole chain first (free final
    # time's optimal boundary values hold its t_f). Then batches carrying no reference code (their
    # errors are shown in full, withheld.py), then callees before callers: the reference of a
    # function reaches the worker (and the submission's compilation cache) only after that
    # function's own tests.
    deps = {f: sorted(reference.dependencies(f)) if f else [] for f, _ in groups}
    order = sorted(groups, key=lambda g: (g[1], g[0] is not None, bool(deps[g[0]]), len(deps[g[0]])))

    def batch(tests, from_reference):
        return {"cases": [_case(t, reference) for t in tests], "reference": reference.chunks(from_reference),
                "from_reference": from_reference,
                "given": reference.given([d for t in tests for d in t.drivers])}

    def shown(results, why):
        return withhold(results, why) if why else results

    batches = [batch(groups[g], deps[g[0]]) for g in order]
    why = dict(zip(order, _reasons([deps[g[0]] for g in order], sandbox.reference_sent)))
    until = notebook_deadline()  # one for both runs: the rerun below gets no time of its own
    ran = sandbox.run_batches(student, batches, until)
    raw = {test.key: shown(results, why[f]) for f, done in zip(order, ran)
           for test, results in zip(groups[f], done.cases)}
    withheld = {test.key for f in order if why[f] for test in groups[f]}

    def score(test, results, graded=None):
        graded = graded or test
        expected = {} if graded is not test else reference.expected(test)
        result = _score(notebook, graded, Outcome(graded, results, expected), test.key in withheld)
        result.output += _reference_time_note(results, test, reference)
        return result

    scored = {test.key: score(test, raw[test.key]) for test in tests}
    # A call that failed inside the reference code standing in for the student's other functions
    # (jax.jacfwd through the reference's odeint...) says nothing about the student: that test
    # is run again with the student's own functions (its ``alone`` form, when it has one), where
    # _callees_not_passed allows it (the marker is in text the student's code controls): callees
    # first, so that a caller is judged on its callees' scores after their own reruns. Never once
    # tests whose arguments hold answers have run (a rerun would come after them).
    failed_inside = [t for t in tests if t.isolated and deps[t.function] and _failed_in_reference(raw[t.key])]
    revealed = any(reveals for _, reveals in order)
    for level in sorted({len(deps[t.function]) for t in failed_inside}):
        candidates = [t for t in failed_inside if len(deps[t.function]) == level]
        unpassed = {t.key: _callees_not_passed(deps[t.function], scored.values()) for t in candidates}
        again = [t for t in candidates if not revealed and (t.alone is not None or not unpassed[t.key])]
        for test in candidates:
            if test in again:
                continue
            failing = unpassed[test.key]
            why_not = ("tests whose arguments hold answers ran before it" if revealed else
                       f"{', '.join(failing)} did not pass {'its' if len(failing) == 1 else 'their'} own tests")
            scored[test.key].output += (f"\n(It failed inside the reference's functions standing in for your "
                                        f"{', '.join(deps[test.function])}; it is not graded with your own, as "
                                        f"{why_not}.)")
        if again:
            [rerun_why] = _reasons([[]], sandbox.reference_sent)
            [rerun] = sandbox.run_batches(student, [batch([t.alone or t for t in again], [])], until)
            withheld |= {t.key for t in again} if rerun_why else set()
            for test, results in zip(again, rerun.cases):
                raw[test.key] = results = shown(results, rerun_why)
                scored[test.key] = score(test, results, test.alone or test)
                scored[test.key].output += (f"\n(Graded with your own {', '.join(deps[test.function])}: with the "
                                            "reference's in their place, your function failed inside them, which is "
                                            "no fault of yours.)")
    for result in scored.values():
        if result.function == WHOLE_CHAIN and not result.passed:
            result.output += "\n" + _chain_hint(scored.values())
        result.output = reference.scrub(result.output)
    # every batch loads the same code: report its problems once
    notes = _load_notes(ran[0].load_problems, [c["names"] for c in student], why[order[0]]) if ran else []
    by_name = {t.key: t for t in tests}
    pictures = draw_all(figures, by_name, raw, reference) if figures else []
    return NotebookResult(notebook.stem, [scored[t.key] for t in tests],
                          [reference.scrub(n) for n in extraction.problems + notes],
                          figures=pictures)
