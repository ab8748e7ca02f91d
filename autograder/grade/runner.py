"""Grade one submission: every notebook's hidden tests, run in the sandbox, scored in here."""
import importlib
from collections import defaultdict
from dataclasses import dataclass, field

from ..catalog import NOTEBOOKS
from ..notebooks.extract import extract_definitions
from ..notebooks.read import NotebookError, code_cells, read_notebook
from ..sandbox import wire
from ..sandbox.session import Sandbox
from ..specs import tests_for
from .outcome import Outcome
from .references import chunk_dict, dependencies, given_chunks, reference_chunks
from .spec import Result, Score


@dataclass
class TestResult:
    """One test's result, as it goes into results.json."""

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

    @property
    def score(self):
        return round(sum(t.score for t in self.tests), 4)

    @property
    def max_score(self):
        return round(sum(t.max_score for t in self.tests), 4)


def test_name(notebook, test):
    """``<notebook stem>::<function>::<test name>``, as the contract requires."""
    return f"{notebook.stem}::{test.function}::{test.name}"


def _encode_arg(arg):
    if isinstance(arg, Result):
        return {"result_of": arg.call, "item": list(arg.item)}
    return wire.encode(arg)


def _case(test):
    return {"timeout": test.timeout,
            "calls": [{"function": c.function, "args": [_encode_arg(a) for a in c.args],
                       "kwargs": {k: _encode_arg(v) for k, v in c.kwargs.items()}}
                      for c in test.calls]}


def _output(test, score):
    verdict = "Passed." if score.fraction >= 1 else f"Failed: {score.message}"
    return f"{test.what}\n{verdict}"


def _zero(notebook, tests, reason):
    return [TestResult(test_name(notebook, t), t.function, 0.0, t.points, f"{t.what}\nFailed: {reason}")
            for t in tests]


def _score(notebook, test, results, module):
    try:
        score = test.check(Outcome(test, results, module))
    except Exception as exc:  # the student's value broke a check: it earns nothing
        score = Score(0.0, f"the returned value could not be checked ({type(exc).__name__})")
    fraction = min(max(float(score.fraction), 0.0), 1.0)
    return TestResult(test_name(notebook, test), test.function, round(test.points * fraction, 4),
                      test.points, _output(test, score))


def _load_notes(problems):
    return [f"Running the definition of {', '.join(p['names']) or 'a statement'} failed: "
            f"{p['type']}: {p['message']}" for p in problems]


def grade_notebook(notebook, path, sandbox):
    """Run one notebook's hidden tests against the file a student handed in.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook
    path : pathlib.Path
        The student's copy (it may be missing or broken).
    sandbox : autograder.sandbox.session.Sandbox

    Returns
    -------
    NotebookResult
    """
    tests = tests_for(notebook.stem)
    if not path.exists():
        reason = f"not submitted ({notebook.filename} is not in the submission)"
        return NotebookResult(notebook.stem, _zero(notebook, tests, reason), [reason], submitted=False)
    try:
        cells = code_cells(read_notebook(path))
    except NotebookError as exc:
        return NotebookResult(notebook.stem, _zero(notebook, tests, str(exc)), [str(exc)])
    extraction = extract_definitions(cells)
    student = [chunk_dict(c) for c in extraction.chunks]
    module = importlib.import_module(notebook.reference)

    groups = defaultdict(list)  # one sandbox batch per tested function, one for the whole chain
    for test in tests:
        groups[test.function if test.isolated else None].append(test)
    scored, load_notes = {}, None
    for function, group in groups.items():
        deps = sorted(dependencies(notebook, function)) if function else []
        batch = sandbox.run(student, [_case(t) for t in group],
                            reference=reference_chunks(notebook, deps), from_reference=deps,
                            given=given_chunks(notebook, [d for t in group for d in t.drivers]))
        if load_notes is None:  # every batch loads the same code: report its problems once
            load_notes = _load_notes(batch.load_problems)
        for test, results in zip(group, batch.cases):
            scored[id(test)] = _score(notebook, test, results, module)
    return NotebookResult(notebook.stem, [scored[id(t)] for t in tests],
                          extraction.problems + (load_notes or []))


def grade_submission(folder):
    """Grade every notebook of one student's folder.

    Parameters
    ----------
    folder : pathlib.Path

    Returns
    -------
    list of NotebookResult
        In the catalog's order.
    """
    with Sandbox() as sandbox:
        return [grade_notebook(nb, folder / nb.filename, sandbox) for nb in NOTEBOOKS]

