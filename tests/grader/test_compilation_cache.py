"""The compiled programs that seed every submission's JAX cache hold nothing of the reference's code."""
import importlib
import os
import shutil
import subprocess
import sys

import pytest

from autograder.catalog import NOTEBOOKS, REPO_ROOT
from autograder.grade import expected
from autograder.grade.expected import cache_path, ensure_expected, seed_path
from autograder.sandbox.session import COMPILATION_ENVIRONMENT, Sandbox

pytestmark = pytest.mark.slow

PROBE = """
import jax, jax.numpy as jnp
from jax import lax
from jax.experimental.ode import odeint
from autograder.grade.expected import keep_only_library_programs
keep_only_library_programs()
x = jnp.arange(3.0)
lax.sin(x)                                                   # one primitive: kept
jnp.cos(x)                                                   # jax's own jitted function: kept
jax.jit(lambda v: jnp.tan(v) * 2.0)(x)                       # someone else's jitted function: not kept
lax.while_loop(lambda c: c < 3.0, lambda c: c + 1.5, 0.0)    # a loop body is code: not kept
lax.cond(True, lambda v: v + 1.0, lambda v: v - 1.0, 2.0)    # so are branches
jnp.frompyfunc(lambda v: jnp.exp(v) * 3.0, 1, 1)(x)          # jax's jit around someone's function: not kept
odeint(lambda y, t: -y, jnp.ones(2), jnp.linspace(0.0, 1.0, 5))  # a solver around the dynamics: not kept
"""


def _programs(folder):
    return sorted(name.rsplit("-", 2)[0] for name in os.listdir(folder))


def test_only_programs_of_jax_alone_are_kept(tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, **COMPILATION_ENVIRONMENT, "JAX_COMPILATION_CACHE_DIR": str(cache)}
    subprocess.run([sys.executable, "-c", PROBE], check=True, cwd=REPO_ROOT, env=env)
    programs = _programs(cache)
    assert {"jit_sin", "jit_cos", "jit__linspace"} <= set(programs)
    assert not [p for p in programs if any(word in p for word in ("lambda", "tan", "while", "cond", "exp",
                                                                 "call", "odeint"))], programs


@pytest.mark.sandbox
def test_a_program_compiled_for_the_seed_is_loaded_not_compiled_again_in_a_worker(tmp_path):
    """The cache's key must not depend on where the cache is (JAX puts that folder in the compile
    options unless told not to)."""
    seed = tmp_path / "seed"
    env = {**os.environ, **COMPILATION_ENVIRONMENT, "JAX_COMPILATION_CACHE_DIR": str(seed)}
    subprocess.run([sys.executable, "-c", "import jax.numpy as jnp; jnp.cos(jnp.arange(3.0))"],
                   check=True, env=env)
    probe = [{"cell": 0, "line": 1, "names": ["cosine"], "source":
              "def cosine():\n    import os, jax, jax.numpy as jnp\n    jnp.cos(jnp.arange(3.0))\n"
              "    return sorted(os.listdir(jax.config.jax_compilation_cache_dir))\n"}]
    with Sandbox(seed_cache=seed) as sandbox:
        after = sandbox.run(probe, [{"calls": [{"function": "cosine", "args": []}], "timeout": 60}]).cases[0][0]
    assert [p for p in after.value if p.startswith("jit_cos")] == [p for p in os.listdir(seed) if p.startswith("jit_cos")]


def test_the_seed_of_this_grader_version_holds_jax_operations_only():
    ensure_expected()
    programs = _programs(seed_path())
    assert len(programs) > 20  # the reference's eager operations: students' code compiles the same
    reference_names = {name for nb in NOTEBOOKS for name in vars(importlib.import_module(nb.reference))}
    assert not [p for p in programs if p[4:].strip("_") in reference_names or "odeint" in p or "while" in p]


def test_losing_the_values_of_a_notebook_without_jax_leaves_the_seed_whole(tmp_path, monkeypatch):
    """Only the unicycle's process compiles with JAX: the seed must not shrink to what the others add.
    (On a copy of this version's values and seed: the checkout's own stay as they are.)"""
    ensure_expected()
    whole = _programs(seed_path())
    values, seed = [cache_path(nb) for nb in NOTEBOOKS], seed_path()
    monkeypatch.setattr(expected, "CACHE", tmp_path / "expected")
    monkeypatch.setattr(expected, "SEED", tmp_path / "jax-seed")
    expected.CACHE.mkdir()
    for path in values:
        shutil.copy2(path, expected.CACHE / path.name)
    shutil.copytree(seed, seed_path())
    zermelo = next(nb for nb in NOTEBOOKS if nb.stem == "zermelos_problem")
    cache_path(zermelo).unlink()
    ensure_expected()
    assert cache_path(zermelo).exists()
    assert _programs(seed_path()) == whole
    assert all(path.exists() for path in values)
