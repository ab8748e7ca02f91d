"""Fixtures shared across the suite, and a run that tested nothing fails."""
import pytest

from autograder.catalog import REPO_ROOT
from autograder.grade.batch import grade_all
from autograder.grade.expected import ensure_expected, seed_path

EXAMPLES = REPO_ROOT / "examples" / "submissions"
_PASSED = []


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


def pytest_runtest_logreport(report):
    if report.when == "call" and report.passed:
        _PASSED.append(report.nodeid)


def pytest_sessionfinish(session, exitstatus):
    """Every selected test skipped (no root, no debootstrap...) is a run that proved nothing: it fails
    as pytest fails a run that selected no test (exit status 5), so no make target passes empty."""
    if exitstatus == pytest.ExitCode.OK and session.testscollected and not _PASSED:
        session.exitstatus = pytest.ExitCode.NO_TESTS_COLLECTED
        writer = session.config.get_terminal_writer()
        writer.line("")
        writer.line("no test ran: every selected test was skipped", red=True)
