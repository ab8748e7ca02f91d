"""The self-check: every public check passes on the reference and fails on the starter."""
import ast
from pathlib import Path

import nbformat
import pytest

from autograder.assign.solved import solve_notebook
from autograder.catalog import NOTEBOOKS, REPO_ROOT
from autograder.check.public import public_checks
from autograder.check.selfcheck import report, self_check


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[nb.stem for nb in NOTEBOOKS])
def test_public_checks_pass_on_the_reference_and_fail_on_the_starter(notebook, tmp_path):
    solved = tmp_path / "solved" / notebook.filename
    solved.parent.mkdir()
    nbformat.write(solve_notebook(notebook), solved)
    result = self_check(solved)
    assert result.tests and all(t.passed for t in result.tests), report(result)
    assert {t.function for t in result.tests} == set(notebook.graded)
    starter = self_check(notebook.source)
    assert not any(t.passed for t in starter.tests)
    text = report(starter)
    assert "not implemented yet" in text and "hidden tests" in text


def test_public_checks_never_touch_the_reference():
    for path in (REPO_ROOT / "autograder" / "check").rglob("*.py"):
        tree = ast.parse(path.read_text())
        imported = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
                    for alias in node.names}
        imported |= {(node.module or "").split(".")[0] for node in ast.walk(tree)
                     if isinstance(node, ast.ImportFrom) and node.level == 0}
        assert "solutions" not in imported, f"{path} imports the reference"
        assert not any(isinstance(node, ast.ImportFrom) and node.level and
                       (node.module or "").startswith(("grade", "assign")) for node in ast.walk(tree)), path
    assert all(public_checks(nb.stem) for nb in NOTEBOOKS)
