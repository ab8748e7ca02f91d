"""The grader's version: a digest of the code that can change a score or the expected values."""
import hashlib
from functools import lru_cache

from ..catalog import REPO_ROOT

#: Files and folders (every ``*.py`` below) whose code can change a score, the reference's
#: expected values or its compiled seed: results of another version are stale, and the values
#: and seed are made again. The reference solutions and the catalog (what is graded, against
#: what); reading and extracting notebooks (what of a student's code runs); the sandbox (how it
#: runs, its limits, what comes back); the test vocabulary, checks and comparisons, and the
#: hidden tests; the reference code handed to the sandbox, the expected values and times; the
#: grading of a submission, a batch, a Gradescope upload, and the documents holding the scores.
SCORED = ("solutions", "autograder/catalog.py", "autograder/notebooks", "autograder/sandbox",
          "autograder/testing", "autograder/grade/hidden", "autograder/grade/references.py",
          "autograder/grade/expected.py", "autograder/grade/runner.py", "autograder/grade/batch.py",
          "autograder/grade/gradescope.py", "autograder/grade/report.py", "autograder/grade/version.py")
#: Inside those, what only words or pictures come from: the feedback's pictures and the model
#: answers of the written questions (marked by people). Everything else of the project (the
#: command line, feedback and written-answer pages, the self-check, the release and examples
#: builders, the docs) is outside ``SCORED``: editing it keeps the version, so the expected
#: values and the seed are not made again.
UNSCORED = ("autograder/testing/pictures.py", "solutions/written.py")


def scored_files(root=None):
    """The files the version digests, sorted.

    Parameters
    ----------
    root : pathlib.Path, optional
        The tree (default: this checkout).

    Returns
    -------
    list of pathlib.Path
    """
    root = root or REPO_ROOT
    files = set()
    for entry in SCORED:
        path = root / entry
        files |= set(path.rglob("*.py")) if path.is_dir() else {path}
    return sorted(files - {root / entry for entry in UNSCORED})


def digest(root=None):
    """Digest of the scored files' paths and contents under ``root`` (default: this checkout)."""
    root = root or REPO_ROOT
    hashed = hashlib.sha256()
    for path in scored_files(root):
        hashed.update(path.relative_to(root).as_posix().encode())
        hashed.update(path.read_bytes())
    return hashed.hexdigest()[:16]


@lru_cache(maxsize=None)
def grader_version():
    """This checkout's version (:func:`digest`, computed once): results, expected values and seeds
    of another version are stale."""
    return digest()
