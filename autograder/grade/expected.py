"""The reference's values for every hidden call, computed once in a process of their own.

The grader compares students' values with these. Computing them (JAX traces
and compiles Newton steps through odeint) takes far more memory than grading
does, so a separate process does it and leaves a JSON file behind; every
grading process then reads plain numbers. ``python -m autograder.grade.expected
STEM PATH`` is that process.
"""
import json
import subprocess
import sys
from pathlib import Path

from ..catalog import NOTEBOOKS, REPO_ROOT
from ..sandbox import wire
from .version import grader_version
from .report import write_atomic

CACHE = REPO_ROOT / "build" / "expected"


def cache_path(notebook):
    """Where the values of one notebook are kept, for this version of the grader."""
    return CACHE / f"{notebook.stem}-{grader_version()}.json"


def ensure_expected():
    """Compute the missing caches, one notebook at a time, each in a fresh process."""
    for notebook in NOTEBOOKS:
        path = cache_path(notebook)
        if not path.exists():
            subprocess.run([sys.executable, "-m", __name__, notebook.stem, str(path)], check=True,
                           cwd=REPO_ROOT)


def load_expected(notebook):
    """{test key: {call index: value}} of one notebook, empty when not computed."""
    try:
        data = json.loads(cache_path(notebook).read_text())
    except (OSError, ValueError):
        return {}
    return {test: {int(i): wire.decode(v) for i, v in calls.items()} for test, calls in data.items()}


def compute(stem):
    """The reference's value of every call of a notebook's hidden tests, as plain data."""
    import importlib

    from ..testing.outcome import Outcome
    from .hidden import hidden_tests
    module = importlib.import_module(next(nb.reference for nb in NOTEBOOKS if nb.stem == stem))
    values = {}
    for test in hidden_tests(stem):
        outcome = Outcome(test, [], module)
        values[test.key] = {str(i): wire.encode(outcome.reference(i)) for i in range(len(test.calls))}
    return values


if __name__ == "__main__":
    stem, target = sys.argv[1], Path(sys.argv[2])
    write_atomic(target, json.dumps(compute(stem)))
