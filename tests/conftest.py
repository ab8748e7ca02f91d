"""Fixtures shared across the suite."""
import pytest

from autograder.catalog import REPO_ROOT
from autograder.grade.batch import grade_all

EXAMPLES = REPO_ROOT / "examples" / "submissions"


@pytest.fixture(scope="session")
def graded_examples(tmp_path_factory):
    """The example class graded once: (output folder, {student: results document})."""
    out = tmp_path_factory.mktemp("grades")
    rows = grade_all(EXAMPLES, out, jobs=2)
    return out, dict(rows)
