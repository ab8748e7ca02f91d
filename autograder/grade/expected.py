"""The reference's values for every hidden call, computed once in a process of their own.

The grader compares students' values with these. Computing them (JAX traces
and compiles Newton steps through odeint) takes far more memory than grading
does, so a separate process does it and leaves a JSON file behind; every
grading process then reads plain numbers. ``python -m autograder.grade.expected
STEM PATH`` is that process.

The same process leaves the JAX programs of single primitives it compiled
(``cos`` of a float64 scalar, a (4, 6) matrix product...) in a compilation
cache that seeds each submission's: students' code compiles the same ones.
Programs that carry the reference's own code (a jitted function, a loop
body) are not kept.
"""
import json
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

from ..catalog import NOTEBOOKS, REPO_ROOT
from ..sandbox import wire
from ..sandbox.session import COMPILATION_ENVIRONMENT
from .version import grader_version
from .report import write_atomic

CACHE = REPO_ROOT / "build" / "expected"
PRIMITIVES = REPO_ROOT / "build" / "jax-primitives"


def cache_path(notebook):
    """Where the values of one notebook are kept, for this version of the grader."""
    return CACHE / f"{notebook.stem}-{grader_version()}.json"


def primitives_path():
    """The compiled primitives of this version of the grader (a JAX compilation cache)."""
    return PRIMITIVES / grader_version()


def ensure_expected():
    """Compute the missing caches, one notebook at a time, each in a fresh process; forget
    those of other versions."""
    version = grader_version()
    for stale in [*CACHE.glob("*.json"), *PRIMITIVES.glob("*")]:
        if version not in stale.name:
            shutil.rmtree(stale) if stale.is_dir() else stale.unlink()
    primitives = primitives_path()
    for notebook in NOTEBOOKS:
        path = cache_path(notebook)
        if not path.exists():
            shutil.rmtree(primitives, ignore_errors=True)  # made again beside the values
    for notebook in NOTEBOOKS:
        path = cache_path(notebook)
        if not path.exists():
            env = {**os.environ, **COMPILATION_ENVIRONMENT, "JAX_COMPILATION_CACHE_DIR": str(primitives)}
            subprocess.run([sys.executable, "-m", __name__, notebook.stem, str(path)], check=True,
                           cwd=REPO_ROOT, env=env)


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


def keep_only_primitives():
    """Let JAX's persistent cache keep only programs of one first-order primitive.

    Eager operations compile one program per primitive and argument types;
    those whose parameters hold code (a jaxpr, a function) are left out, and
    so is every jitted function.
    """
    from jax._src import compilation_cache, core, dispatch

    def holds_code(value):
        if isinstance(value, (tuple, list)):
            return any(holds_code(v) for v in value)
        return isinstance(value, (core.Jaxpr, core.ClosedJaxpr)) or callable(value)

    state = threading.local()
    primitive_callable, put = dispatch.xla_primitive_callable, compilation_cache.put_executable_and_time

    def callable_marking_plain(prim, **params):
        program = primitive_callable(prim, **params)
        if holds_code(list(params.values())):
            return program

        def run(*args):
            state.plain = True
            try:
                return program(*args)
            finally:
                state.plain = False
        return run

    def put_plain(*args, **kwargs):
        if getattr(state, "plain", False):
            put(*args, **kwargs)

    dispatch.xla_primitive_callable = callable_marking_plain
    compilation_cache.put_executable_and_time = put_plain


if __name__ == "__main__":
    stem, target = sys.argv[1], Path(sys.argv[2])
    __import__(next(nb.reference for nb in NOTEBOOKS if nb.stem == stem))
    if "jax" in sys.modules:  # before anything is compiled
        keep_only_primitives()
    write_atomic(target, json.dumps(compute(stem)))
