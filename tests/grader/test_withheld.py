"""What a worker that held reference code may say in the feedback: a built-in exception type,
a cell and line, a few numbers of 4 digits; never its free text (exfiltration through the feedback)."""
import re

import nbformat
import pytest

from autograder.assign.solved import solve_notebook
from autograder.catalog import BY_STEM
from autograder.grade.hidden import hidden_tests
from autograder.grade.runner import NotebookReference, grade_notebook
from autograder.sandbox.batches import BatchResult, CallResult
from autograder.sandbox.session import Sandbox
from autograder.testing.run import run_tests
from autograder.testing.withheld import (LOAD_NOTES_SHOWN, bound_numbers, exception_type, load_notes, place,
                                         withhold)

UNICYCLE = BY_STEM["unicycle_optimal_control"]
WHY = "this test ran with the reference's unicycle_dynamics; to see the message, run your function yourself"

#: (what the worker reported, what the feedback may show of it)
TYPES = [("ValueError", "ValueError"), ("ZeroDivisionError", "ZeroDivisionError"),
         ("L" + "x" * 99, "an exception whose type is not a Python built-in"),
         ("ConcretizationTypeError", "an exception whose type is not a Python built-in")]
PLACES = [("cell 3, line 12", " (cell 3, line 12)"),
          ("inside the reference code standing in for your other functions, called from cell 2, line 4",
           " (inside the reference code standing in for your other functions, called from cell 2, line 4)"),
          ("cell 3, line 12 and 300 characters of code", ""), ("anything", ""), (None, "")]
NUMBERS = [("largest error 1.234567e-03 relative", "largest error 0.001235 relative"),
           ("shape (3, 4) where (2,) is expected", "shape (3, 4) where (2,) is expected"),
           (" ".join(["123456789"] * 10), " ".join(["1.235e+08"] * 8 + ["…"] * 2)),
           ("x1 = 2 and f2(0.5)", "x1 = 2 and f2(0.5)"),
           ("the last component is -4.00 times H(T)", "the last component is -4.00 times H(T)"),
           ("9" * 400, "inf")]


@pytest.mark.parametrize("reported, shown", TYPES)
def test_only_builtin_exception_types_are_named(reported, shown):
    assert exception_type(reported) == shown


@pytest.mark.parametrize("reported, shown", PLACES)
def test_a_place_is_shown_only_in_the_form_the_grader_writes(reported, shown):
    assert place(reported) == shown


@pytest.mark.parametrize("text, shown", NUMBERS)
def test_check_messages_keep_a_few_short_numbers(text, shown):
    assert bound_numbers(text) == shown


def test_an_error_keeps_its_type_and_line_and_loses_its_message():
    error = CallResult("error", message="ValueError: secret (cell 1, line 2)", raised="ValueError",
                       where="cell 1, line 2")
    timeout = CallResult("timeout", message="this call timed out after 5 s of CPU time (its time limit)")
    assert withhold([error, timeout], WHY) == [
        CallResult("error", message=f"ValueError (cell 1, line 2); its message is not shown: {WHY}",
                   raised="ValueError", where="cell 1, line 2"), timeout]


def test_a_load_problem_names_only_a_statement_of_the_students_own():
    chunks = [["f"], ["g", "h"], []]
    problems = [{"names": ["f", "blob-of-code"], "type": "ValueError", "message": "more code"},  # not a statement's
                {"names": ["h", "g"], "type": "NameError", "message": ""},  # nor is this order
                {"names": ["g", "h"], "type": "Lcode", "message": "more code"},
                {"names": [], "type": "ValueError", "message": "x"}]
    assert load_notes(problems, chunks, WHY) == [
        f"Running the definition of g, h failed: an exception whose type is not a Python built-in; its message is "
        f"not shown: {WHY}",
        f"Running the definition of a statement failed: ValueError; its message is not shown: {WHY}"]


def test_load_problems_say_a_few_bytes_however_many_the_worker_reports():
    """The attacker's exfiltration: 256 one-byte names, a problem per byte of reference code, in the
    order of the bytes, repeats included (2 KB a notebook). Only which of the student's statements
    failed remains, in notebook order, once each, at most LOAD_NOTES_SHOWN."""
    chunks = [[f"b{k:02x}"] for k in range(256)]
    secret = bytes(range(255, 0, -3)) * 4
    problems = [{"names": [f"b{byte:02x}"], "type": "ValueError", "message": ""} for byte in secret]
    notes = load_notes(problems, chunks, WHY)
    shown = [note.split()[4] for note in notes[:-1]]
    assert len(notes) == LOAD_NOTES_SHOWN + 1 and notes[-1] == "More definitions failed to load; they are not listed."
    assert shown == sorted(f"b{byte:02x}" for byte in set(secret))[:LOAD_NOTES_SHOWN]


class RaisingSandbox:
    """Answers every call with the same exception."""

    def __init__(self):
        self.reference_sent = set()

    def run_batches(self, student, batches, until=None):
        error = CallResult("error", message="ValueError: secret", raised="ValueError", where="cell 1, line 2")
        return [BatchResult(cases=[[error] * len(c["calls"]) for c in b["cases"]]) for b in batches]


def test_free_text_is_withheld_from_the_first_batch_with_reference_code_on(tmp_path, expected_values):
    """Batches without reference code go first and show it; the rest, and every later notebook of
    the same sandbox (its workers and cache could have kept the code), do not."""
    path = tmp_path / UNICYCLE.filename
    nbformat.write(solve_notebook(UNICYCLE), path)
    sandbox = RaisingSandbox()
    first, again = (run_tests(UNICYCLE, path, hidden_tests(UNICYCLE), sandbox, NotebookReference(UNICYCLE))
                    for _ in range(2))
    shown = {t.name.split("::", 1)[1] for t in first.tests if "ValueError: secret" in t.output}
    # the whole chain first (its drivers are no graded function's solution), then those without reference code
    assert shown == {"whole_chain::single_shooting", "unicycle_dynamics::values", "optimal_control::values"}, shown
    assert all("ValueError (cell 1, line 2); its message is not shown: " in t.output and "secret" not in t.output
               for t in again.tests), [t.output for t in again.tests]
    earlier = {t.name.split("::", 1)[1] for t in again.tests if "an earlier test of this submission ran" in t.output}
    assert earlier == shown, earlier


class ForgedLoadSandbox(RaisingSandbox):
    """Reports, at every batch, a forged load problem per byte of a secret, naming the student's
    own definitions in the secret's order."""

    def __init__(self, names):
        super().__init__()
        self.problems = [{"names": [names[b % len(names)]], "type": "ValueError", "message": "x"}
                         for b in b"reference code, marshalled"]

    def run_batches(self, student, batches, until=None):
        results = super().run_batches(student, batches, until)
        for result in results:
            result.load_problems = self.problems
        return results


def test_a_later_notebooks_load_problems_are_bounded_too(tmp_path, expected_values):
    """The attacker's channel: load problems of a worker that could hold reference code (an earlier
    notebook's) name the student's definitions in an order that spells the code."""
    path = tmp_path / UNICYCLE.filename
    nbformat.write(solve_notebook(UNICYCLE), path)
    names = sorted(UNICYCLE.graded)
    sandbox = ForgedLoadSandbox(names)
    sandbox.reference_sent.add("unicycle_dynamics")  # an earlier notebook's batch sent it
    notes = run_tests(UNICYCLE, path, hidden_tests(UNICYCLE), sandbox, NotebookReference(UNICYCLE)).notes
    named = [n.split()[4].rstrip(":") for n in notes if n.startswith("Running the definition of")]
    assert len(named) == LOAD_NOTES_SHOWN and notes[-1] == "More definitions failed to load; they are not listed."
    order = [n for n in UNICYCLE.graded]  # the notebook's order of definitions
    assert named == sorted(named, key=order.index), named


# -- live: the attacker's leak, an honest error, and a test without reference code ---------------

#: The attacker's: an isolated test of hamiltonian hands it the reference's unicycle_dynamics, whose
#: compiled code it raises, ~400 characters of base85 in the exception's type name and message.
LEAK = '''
def hamiltonian(x, p, u):
    f = unicycle_dynamics
    if f.__code__.co_filename == '<reference>':
        import base64, zlib, marshal
        c = f.__code__
        c = c.replace(co_consts=tuple(None if isinstance(k, str) else k for k in c.co_consts))
        blob = base64.b85encode(zlib.compress(marshal.dumps(c), 9)).decode()
        raise type("L" + blob[:99], (Exception,), {})(blob[99:])
    return alpha + jnp.sum(u ** 2) + jnp.dot(p, unicycle_dynamics(x, u))
'''
HONEST = '''
def hamiltonian(x, p, u):
    raise ValueError("honest mistake 123456789")
'''
OWN = '''
def unicycle_dynamics(x, u):
    raise ValueError("my own message")
'''


def _graded(tmp_path, replacements, expected_values):
    """Grade the reference notebook with some of its functions replaced, in a sandbox of its own."""
    nb = solve_notebook(UNICYCLE)
    for name, source in replacements.items():
        cell = next(c for c in nb.cells if c.cell_type == "code" and f"def {name}(" in c.source)
        cell.source = source
    path = tmp_path / UNICYCLE.filename
    nbformat.write(nb, path)
    with Sandbox(seed_cache=expected_values) as sandbox:
        result = grade_notebook(UNICYCLE, path, sandbox, pictures=False)
    return {t.name.split("::", 1)[1]: t.output for t in result.tests}


@pytest.mark.sandbox
def test_the_reference_code_does_not_leave_through_the_feedback(tmp_path, expected_values):
    outputs = _graded(tmp_path, {"hamiltonian": LEAK}, expected_values)
    text = outputs["hamiltonian::values"]
    assert "an exception whose type is not a Python built-in" in text, text
    assert "its message is not shown: this test ran with the reference's unicycle_dynamics" in text, text
    # base85 of compressed code: a long run without spaces; nothing of the kind in any test's output
    assert not [o for o in outputs.values() if re.search(r"[^\s/]{40,}", o)], outputs


@pytest.mark.sandbox
def test_an_honest_error_still_shows_its_type_and_line(tmp_path, expected_values):
    outputs = _graded(tmp_path, {"hamiltonian": HONEST, "unicycle_dynamics": OWN}, expected_values)
    assert re.search(r"ValueError \(cell \d+, line 3\); its message is not shown: this test ran with the "
                     r"reference's unicycle_dynamics", outputs["hamiltonian::values"]), outputs["hamiltonian::values"]
    assert "123456789" not in outputs["hamiltonian::values"]
    # a test without reference code, run before any that has some, keeps the whole message
    assert "ValueError: my own message" in outputs["unicycle_dynamics::values"], outputs["unicycle_dynamics::values"]
