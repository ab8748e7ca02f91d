"""The reference's values for every hidden call, computed once in a process of their own.

The grader compares students' values with these. Computing them (JAX traces
and compiles Newton steps through odeint) takes far more memory than grading
does, so a separate process does it and leaves a JSON file behind; every
grading process then reads plain numbers. ``python -m autograder.grade.expected
STEM PATH`` is that process.

It also measures the reference's own time for each test's calls (CPU seconds,
compiling included: JAX's in-memory caches are cleared before each test, as a
fresh sandbox worker starts without them); the sandbox's time limits are sized
from it.

The same process leaves the JAX programs of jax's own operations it compiled
(``cos`` of a float64 scalar, ``linspace`` to 20 points...) in a compilation
cache that seeds each submission's: students' code compiles the same ones.
Programs that carry the reference's own code (a jitted function, a loop
body, odeint around the reference's dynamics) are not kept.
"""
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

from ..catalog import BY_STEM, NOTEBOOKS, REPO_ROOT
from ..sandbox import wire
from ..sandbox.session import COMPILATION_ENVIRONMENT
from ..testing.reference import MissingExpected
from ..testing.spec import Result
from .version import grader_version
from .report import write_atomic

CACHE = REPO_ROOT / "build" / "expected"
SEED = REPO_ROOT / "build" / "jax-seed"


def cache_path(notebook):
    """Where the values of one notebook are kept, for this version of the grader."""
    return CACHE / f"{notebook.stem}-{grader_version()}.json"


def seed_path():
    """The compiled jax operations of this version of the grader (a JAX compilation cache)."""
    return SEED / grader_version()


def ensure_expected():
    """Compute the values and the seed of this version of the grader when any is missing;
    forget those of other versions.

    Every notebook's process adds to the seed, so both are made again whole,
    each notebook in a fresh process, and the seed takes its place only once
    complete: a run stopped halfway, or one lost file, never leaves a partial seed.
    """
    version = grader_version()
    for stale in [*CACHE.glob("*.json"), *SEED.glob("*")]:
        if version not in stale.name:
            shutil.rmtree(stale) if stale.is_dir() else stale.unlink()
    seed = seed_path()
    if seed.is_dir() and all(cache_path(nb).exists() for nb in NOTEBOOKS):
        return
    building = seed.with_name(seed.name + "-partial")
    shutil.rmtree(building, ignore_errors=True)
    building.mkdir(parents=True)
    env = {**os.environ, **COMPILATION_ENVIRONMENT, "JAX_COMPILATION_CACHE_DIR": str(building)}
    for notebook in NOTEBOOKS:
        subprocess.run([sys.executable, "-m", __name__, notebook.stem, str(cache_path(notebook))],
                       check=True, cwd=REPO_ROOT, env=env)
    shutil.rmtree(seed, ignore_errors=True)
    building.rename(seed)


def load_expected(notebook):
    """The reference's values and times of one notebook, as this grader version computed them.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook

    Returns
    -------
    values : dict
        {test key: {call index: value}}.
    seconds : dict
        {test key: CPU seconds the reference took for the test's calls}.

    Raises
    ------
    MissingExpected
        When they were not computed (or the file is unreadable): :func:`ensure_expected` makes them.
    """
    path = cache_path(notebook)
    try:
        data = json.loads(path.read_text())
        values = {test: {int(i): wire.decode(v) for i, v in entry["calls"].items()} for test, entry in data.items()}
        return values, {test: float(entry["seconds"]) for test, entry in data.items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise MissingExpected(f"the expected values of {notebook.stem} for this grader version cannot be "
                              f"read from {path} ({type(exc).__name__}); ensure_expected() makes them") from exc


def reference_values(test, module):
    """The reference's value of each of a case's calls, in order: what the expected values hold.

    Parameters
    ----------
    test : autograder.testing.spec.Case
    module : module
        The notebook's ``solutions`` module.

    Returns
    -------
    list
    """
    values = []

    def resolve(arg):
        return arg.take(values[arg.call]) if isinstance(arg, Result) else arg

    for call in test.calls:
        values.append(getattr(module, call.function)(*map(resolve, call.args),
                                                     **{k: resolve(v) for k, v in call.kwargs.items()}))
    return values


def derived(name, compute):
    """A value the hidden tests derive from the reference at import (an optimum, a warm start),
    computed once per grader version and kept beside the expected values.

    setup.sh's image then holds it (its expected-values processes import the hidden
    tests), so no submission graded there pays for the reference's solves. The value
    is the same whether kept or just computed: it goes through :mod:`wire` either way.

    Parameters
    ----------
    name : str
        A name of its own among the kept values (``<stem>.<what>``).
    compute : callable
        Takes no argument and returns a value that :mod:`wire` encodes.

    Returns
    -------
    object
        The value as :func:`wire.decode` gives it back.
    """
    path = CACHE / f"{name}-{grader_version()}.json"
    try:
        return wire.decode(json.loads(path.read_text()))
    except (OSError, ValueError):
        pass
    encoded = json.dumps(wire.encode(compute()))
    try:
        write_atomic(path, encoded)
    except OSError:  # a grader that may not write there computes it again next time
        pass
    return wire.decode(json.loads(encoded))


def compute(notebook):
    """The reference's value of every call of a notebook's hidden tests, as plain data, and the
    CPU seconds each test's calls took.

    Parameters
    ----------
    notebook : autograder.catalog.Notebook

    Returns
    -------
    dict
        ``{test key: {"calls": {index: value}, "seconds": s}}``.
    """
    import importlib

    from .hidden import hidden_tests
    module = importlib.import_module(notebook.reference)
    jax = sys.modules.get("jax")
    entries = {}
    for test in hidden_tests(notebook):
        if jax is not None:
            jax.clear_caches()  # compiled as a fresh worker compiles: from nothing but the seed
        started = time.process_time()
        values = reference_values(test, module)
        seconds = time.process_time() - started
        entries[test.key] = {"calls": {str(i): wire.encode(v) for i, v in enumerate(values)}, "seconds": seconds}
    return entries


def keep_only_library_programs():
    """Let JAX's persistent cache keep only programs that hold nothing of the reference's code.

    Kept: programs of one first-order primitive (eager operations), and of jax's
    own jitted functions (``jnp.cos``, ``jnp.linspace``...) when everything in them
    was traced from jax's code: first-order primitives, no function of the
    reference traced into them, no loop body or branch. The rest (a jitted
    function of the reference, odeint's solver around the reference's dynamics)
    is compiled as usual but not kept.
    """
    import jax
    from jax._src import compilation_cache, core, dispatch, pjit, source_info_util

    library = os.path.dirname(jax.__file__) + os.sep

    def holds_code(value):
        if isinstance(value, (tuple, list)):
            return any(holds_code(v) for v in value)
        return isinstance(value, (core.Jaxpr, core.ClosedJaxpr)) or callable(value)

    def traced_inside(eqn, filename, line):
        """No frame of anyone but jax's between the equation and the jitted function."""
        codes, _ = eqn.source_info.traceback.raw_frames()
        for code in codes:  # innermost first
            if code.co_filename == filename and code.co_firstlineno == line:
                return True
            if source_info_util.is_user_filename(code.co_filename):
                return False
        return False

    def library_only(closed):
        filename, _, line = (closed.jaxpr.debug_info.func_src_info or "").partition(" at ")[2].rpartition(":")
        if not filename.startswith(library) or not line.isdigit():
            return False
        for eqn in closed.jaxpr.eqns:
            if eqn.primitive is pjit.jit_p:
                if not library_only(eqn.params["jaxpr"]):
                    return False
            elif holds_code(list(eqn.params.values())) or not traced_inside(eqn, filename, int(line)):
                return False
        return True

    state = threading.local()

    def marking(run, plain):
        def marked(*args, **kwargs):
            outer = getattr(state, "plain", False)  # a primitive's program is compiled through jit
            state.plain = outer or plain(*args, **kwargs)
            try:
                return run(*args, **kwargs)
            finally:
                state.plain = outer
        return marked

    primitive_callable, put = dispatch.xla_primitive_callable, compilation_cache.put_executable_and_time

    def callable_marking_plain(prim, **params):
        program = primitive_callable(prim, **params)
        return program if holds_code(list(params.values())) else marking(program, lambda *a: True)

    def put_plain(*args, **kwargs):
        if getattr(state, "plain", False):
            put(*args, **kwargs)

    dispatch.xla_primitive_callable = callable_marking_plain
    pjit._pjit_call_impl_python = marking(pjit._pjit_call_impl_python,
                                          lambda *args, jaxpr, **params: library_only(jaxpr))
    compilation_cache.put_executable_and_time = put_plain


if __name__ == "__main__":
    notebook, target = BY_STEM[sys.argv[1]], Path(sys.argv[2])
    __import__(notebook.reference)
    if "jax" in sys.modules:  # before anything is compiled
        keep_only_library_programs()
    write_atomic(target, json.dumps(compute(notebook)))
