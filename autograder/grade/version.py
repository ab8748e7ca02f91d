"""The grader's version: a digest of its code and the reference's."""
import hashlib
from functools import lru_cache

from ..catalog import REPO_ROOT


@lru_cache(maxsize=None)
def grader_version():
    """Digest of the grader's and the reference's code: results of another version are stale."""
    digest = hashlib.sha256()
    for package in ("autograder", "solutions"):
        for path in sorted((REPO_ROOT / package).rglob("*.py")):
            digest.update(path.relative_to(REPO_ROOT).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]
