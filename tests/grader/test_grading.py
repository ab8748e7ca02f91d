"""The grader grades: full marks for the reference, zero for the starters, mistakes cost only
their own function, and other correct implementations get full marks too."""
import ast
from pathlib import Path

import nbformat
import pytest

from autograder.assign.solved import fill_stubs, reference_source, solve_notebook
from autograder.assign.variants import mutated_notebook, rounds
from autograder.catalog import BY_STEM, NOTEBOOKS
from autograder.grade.hidden import hidden_tests, mutants
from autograder.grade.runner import NotebookReference, grade_notebook
from autograder.notebooks.source import node_source
from autograder.testing.run import qualified_name
from autograder.sandbox.batches import BatchResult, CallResult
from autograder.sandbox.session import Sandbox
from autograder.testing.reference import MissingExpected, NoReference
from autograder.testing.run import run_tests

ALTERNATIVES = Path(__file__).parent / "alternatives"


@pytest.fixture(scope="module")
def sandbox(expected_values):
    """A sandbox as grading sets it up: seeded with the compiled operations the expected values left."""
    with Sandbox(seed_cache=expected_values) as sb:
        yield sb


def grade(notebook, nb, sandbox, tmp_path):
    path = tmp_path / notebook.filename
    nbformat.write(nb, path)
    return grade_notebook(notebook, path, sandbox)


def by_function(result):
    totals = {}
    for test in result.tests:
        score, most = totals.get(test.function, (0.0, 0.0))
        totals[test.function] = (score + test.score, most + test.max_score)
    return totals


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[nb.stem for nb in NOTEBOOKS])
def test_reference_gets_full_marks(notebook, sandbox, tmp_path):
    result = grade(notebook, solve_notebook(notebook), sandbox, tmp_path)
    failed = [t.name + ": " + t.output for t in result.tests if not t.passed]
    assert not failed and result.score == result.max_score > 0


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[nb.stem for nb in NOTEBOOKS])
def test_untouched_starter_scores_zero(notebook, sandbox, tmp_path):
    result = grade(notebook, nbformat.read(notebook.source, as_version=4), sandbox, tmp_path)
    assert result.score == 0 and all("Failed" in t.output for t in result.tests)


MUTANT_ROUNDS = [(nb.stem, i, group) for nb in NOTEBOOKS for i, group in enumerate(rounds(mutants(nb)))]


def test_there_are_enough_mutants_over_every_graded_function():
    assert sum(len(mutants(nb)) for nb in NOTEBOOKS) >= 25
    for nb in NOTEBOOKS:
        assert {m.function for m in mutants(nb)} == set(nb.graded), nb.stem


@pytest.mark.parametrize("stem,index,group", MUTANT_ROUNDS,
                         ids=[f"{stem}-round{i}" for stem, i, _ in MUTANT_ROUNDS])
def test_each_mistake_costs_its_own_function_only(stem, index, group, sandbox, tmp_path):
    notebook = BY_STEM[stem]
    result = grade(notebook, mutated_notebook(notebook, group), sandbox, tmp_path)
    mutated = {m.function: m.what for m in group}
    totals = by_function(result)
    for function, what in mutated.items():
        score, most = totals[function]
        assert score < most, f"{function} ({what}) lost no points"
    leaked = [t.name for t in result.tests if t.function not in mutated and not t.passed
              and _is_isolated(notebook, t)]
    assert not leaked, f"mistakes in {sorted(mutated)} cost points in {leaked}"


def _is_isolated(notebook, test_result):
    return next(t for t in hidden_tests(notebook)
                if qualified_name(notebook, t) == test_result.name).isolated


def alternative_files(notebook):
    """A notebook's alternatives: ``<stem>.py``, then its ``<stem>__<case>.py`` (none is found otherwise)."""
    return sorted(ALTERNATIVES.glob(f"{notebook.stem}.py")) + sorted(ALTERNATIVES.glob(f"{notebook.stem}__*.py"))


def alternative(notebook, path):
    """What an alternative file grades: the source of every graded function, the graded functions
    it defines, and the tests it is expected to fail with words of their message (``EXPECT_FAILED``).

    ``<stem>.py`` defines every graded function of notebook ``<stem>``; ``<stem>__<case>.py`` those
    that differ from the reference (the reference's stand for the others). The top-level statements
    written since the previous graded function (helpers, constants built by them) go before each,
    as a student would put them in the stub's cell; the module docstring and the imports (the
    notebook's own) are left out.
    """
    source = path.read_text()
    sources = {name: reference_source(notebook, name) for name in notebook.graded}
    defined, pending, expect = set(), [], {}
    for node in ast.parse(source).body:
        if isinstance(node, (ast.Import, ast.ImportFrom)) or (
                isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)):
            continue
        if isinstance(node, ast.Assign) and [getattr(t, "id", None) for t in node.targets] == ["EXPECT_FAILED"]:
            expect = ast.literal_eval(node.value)
            continue
        pending.append(node_source(source, node))
        if isinstance(node, ast.FunctionDef) and node.name in notebook.graded:
            sources[node.name] = "\n".join(pending)
            defined.add(node.name)
            pending = []
    return sources, defined, expect


ALTERNATIVE_FILES = [(nb, path) for nb in NOTEBOOKS for path in alternative_files(nb)]


def test_every_notebook_has_an_alternative_implementation():
    """And every file there is one of a catalog notebook's."""
    assert sorted(path for _, path in ALTERNATIVE_FILES) == sorted(ALTERNATIVES.glob("*.py"))
    for notebook in NOTEBOOKS:
        assert alternative_files(notebook)[:1] == [ALTERNATIVES / f"{notebook.stem}.py"], notebook.stem
    for notebook, path in ALTERNATIVE_FILES:
        _, defined, _ = alternative(notebook, path)
        assert defined and ("__" in path.stem or defined == set(notebook.graded)), path.name


@pytest.mark.parametrize("notebook,path", ALTERNATIVE_FILES, ids=[p.stem for _, p in ALTERNATIVE_FILES])
def test_a_different_correct_implementation_gets_full_marks(notebook, path, sandbox, tmp_path):
    """Or, where the notebook states a requirement it breaks, loses exactly the tests it names, with
    the message it names."""
    sources, _, expect = alternative(notebook, path)
    result = grade(notebook, fill_stubs(notebook, sources), sandbox, tmp_path)
    failed = {t.name.split("::", 1)[1]: t.output for t in result.tests if not t.passed}
    assert set(failed) == set(expect), failed
    for key, words in expect.items():
        assert words in failed[key]


class RecordingSandbox:
    """Stands in for the sandbox: records what each batch calls and which references it loads, and
    answers every call with ``result``."""

    def __init__(self, result=CallResult("missing")):
        self.batches, self.result = [], result

    def run_batches(self, student, batches):
        results = []
        for batch in batches:
            self.batches.append(({call["function"] for c in batch["cases"] for call in c["calls"]},
                                 set(batch["from_reference"])))
            results.append(BatchResult(cases=[[self.result] * len(c["calls"]) for c in batch["cases"]]))
        return results


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[nb.stem for nb in NOTEBOOKS])
def test_no_reference_is_loaded_before_the_tests_of_its_function(notebook, tmp_path, expected_values):
    """The submission's compilation cache then never holds a reference program a test could use."""
    nb = solve_notebook(notebook)
    recorder = RecordingSandbox()
    grade(notebook, nb, recorder, tmp_path)
    loaded = set()
    for called, references in recorder.batches:
        assert not called & loaded, f"{sorted(called & loaded)} tested after their reference was loaded"
        loaded |= references
    assert len(recorder.batches) == len({t.function if t.isolated else None for t in hidden_tests(notebook)})


def test_a_missing_expected_value_is_the_graders_error_never_computed_here(tmp_path, monkeypatch):
    """Not scored as the student's bad value, and not computed in the grader's process: the run stops."""
    notebook = BY_STEM["analytic_problems"]
    path = tmp_path / notebook.filename
    nbformat.write(solve_notebook(notebook), path)
    monkeypatch.setattr("autograder.grade.expected.CACHE", tmp_path / "nothing")
    with pytest.raises(MissingExpected, match="ensure_expected"):
        NotebookReference(notebook)
    with pytest.raises(MissingExpected, match="no expected value for call 0 of extremal_curve::grid"):
        run_tests(notebook, path, hidden_tests(notebook), RecordingSandbox(CallResult("ok", 1.0)), NoReference())
