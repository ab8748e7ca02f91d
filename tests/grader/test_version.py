"""The grader's version changes with the code that can change a score or the expected values, and
only with it: editing feedback, the command line or the docs keeps the expected values and the seed."""
import shutil

import pytest

from autograder.catalog import REPO_ROOT
from autograder.grade.version import digest, grader_version, scored_files

#: Edits that cannot change a score: the version stays.
UNSCORED = ["autograder/cli.py", "autograder/__main__.py", "autograder/grade/feedback.py",
            "autograder/grade/written.py", "autograder/assign/release.py",
            "autograder/check/selfcheck.py", "autograder/testing/pictures.py", "solutions/written.py",
            "README.md", "CONTRIBUTING.md"]
#: Edits that can: the version changes.
SCORED = ["solutions/unicycle_optimal_control.py", "autograder/catalog.py", "autograder/notebooks/extract.py",
          "autograder/sandbox/session.py", "autograder/sandbox/wire.py", "autograder/testing/compare.py",
          "autograder/testing/checks.py", "autograder/grade/hidden/zermelos_problem.py",
          "autograder/grade/expected.py", "autograder/grade/references.py", "autograder/grade/runner.py",
          "autograder/grade/report.py"]


@pytest.fixture
def tree(tmp_path):
    """A copy of the checkout's code and docs: edited here, never in the checkout."""
    for folder in ("autograder", "solutions"):
        shutil.copytree(REPO_ROOT / folder, tmp_path / folder, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("README.md", "CONTRIBUTING.md"):
        shutil.copy2(REPO_ROOT / name, tmp_path / name)
    return tmp_path


def _edit(path):
    path.write_text(path.read_text() + "\n# edited\n")


def test_a_copy_of_the_tree_has_the_checkouts_version(tree):
    assert digest(tree) == grader_version()


@pytest.mark.parametrize("name", UNSCORED)
def test_editing_what_cannot_change_a_score_keeps_the_version(tree, name):
    _edit(tree / name)
    assert digest(tree) == grader_version()


@pytest.mark.parametrize("name", SCORED)
def test_editing_what_can_change_a_score_changes_the_version(tree, name):
    _edit(tree / name)
    assert digest(tree) != grader_version()


def test_a_new_module_of_a_scored_package_is_in_the_version(tree):
    (tree / "autograder" / "testing" / "tolerances.py").write_text("RTOL = 1e-6\n")
    assert digest(tree) != grader_version()


def test_the_scored_files_are_code_of_the_grader_and_the_reference():
    files = [p.relative_to(REPO_ROOT).as_posix() for p in scored_files()]
    assert set(SCORED) <= set(files) and not set(UNSCORED) & set(files)
    assert all(f.endswith(".py") and f.split("/")[0] in ("autograder", "solutions") for f in files)
