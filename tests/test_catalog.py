"""What belongs to one notebook is found through its catalog entry: every graded notebook names
its reference, hidden tests (with their mutants) and public checks, and no such module exists
that no notebook names."""
import importlib
import pkgutil

import pytest

from autograder.catalog import NOTEBOOKS, REPO_ROOT, WORKED_EXAMPLES
from autograder.check import public
from autograder.check.public import public_checks
from autograder.grade import hidden
from autograder.grade.hidden import hidden_figures, hidden_tests, mutants
from autograder.testing.spec import WHOLE_CHAIN, Case, Figure, Mutation

import solutions


def _modules(package):
    return {f"{package.__name__}.{m.name}" for m in pkgutil.iter_modules(package.__path__)}


def test_every_module_of_a_notebook_is_named_by_the_catalog():
    assert _modules(hidden) == {nb.hidden for nb in NOTEBOOKS}
    assert _modules(public) == {nb.checks for nb in NOTEBOOKS}
    assert _modules(solutions) - {"solutions.written"} == {nb.reference for nb in NOTEBOOKS + WORKED_EXAMPLES}
    assert all(nb.hidden is None and nb.checks is None for nb in WORKED_EXAMPLES)


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[nb.stem for nb in NOTEBOOKS])
def test_a_notebooks_tests_checks_and_mutants_are_about_its_graded_functions(notebook):
    functions = set(notebook.graded)
    tests, checks = hidden_tests(notebook), public_checks(notebook)
    assert tests and all(isinstance(t, Case) and t.function in functions | {WHOLE_CHAIN} for t in tests)
    assert len({t.key for t in tests}) == len(tests)
    assert checks and all(isinstance(c, Case) and c.function in functions for c in checks)
    assert all(isinstance(m, Mutation) and m.function in functions for m in mutants(notebook))
    assert all(isinstance(f, Figure) and f.test in {t.key for t in tests} for f in hidden_figures(notebook))
    importlib.import_module(notebook.reference)
    assert (REPO_ROOT / "tests" / "solutions" / f"test_{notebook.stem}.py").is_file()
