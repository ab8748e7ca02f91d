"""Fixtures shared across the suite."""
import pytest

from autograder.catalog import REPO_ROOT
from autograder.grade.batch import grade_all
from autograder.grade.expected import ensure_expected, seed_path

EXAMPLES = REPO_ROOT / "examples" / "submissions"


@pytest.fixture(scope="session")
def expected_values():
    """This grader version's expected values, made as production makes them (in processes of
    their own, kept in build/expected; the grader computes none): the JAX seed's path."""
    ensure_expected()
    return seed_path()


@pytest.fixture(scope="session")
def graded_examples(tmp_path_factory):
    """The example class graded once: (output folder, {student: results document})."""
    out = tmp_path_factory.mktemp("grades")
    rows = grade_all(EXAMPLES, out, jobs=2)
    return out, dict(rows)
