"""The compiled primitives that seed every submission's JAX cache hold no program of the reference's."""
import os
import subprocess
import sys

from autograder.catalog import REPO_ROOT
from autograder.grade.expected import ensure_expected, primitives_path
from autograder.sandbox.session import COMPILATION_ENVIRONMENT

PROBE = """
import jax, jax.numpy as jnp
from jax import lax
from autograder.grade.expected import keep_only_primitives
keep_only_primitives()
x = jnp.arange(3.0)
lax.sin(x)                                                   # one primitive: kept
jax.jit(lambda v: jnp.cos(v) * 2.0)(x)                       # a jitted function: not kept
lax.while_loop(lambda c: c < 3.0, lambda c: c + 1.5, 0.0)    # a loop body is code: not kept
lax.cond(True, lambda v: v + 1.0, lambda v: v - 1.0, 2.0)    # so are branches
"""


def _programs(folder):
    return sorted(name.rsplit("-", 2)[0] for name in os.listdir(folder))


def test_only_single_primitives_are_kept(tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, **COMPILATION_ENVIRONMENT, "JAX_COMPILATION_CACHE_DIR": str(cache)}
    subprocess.run([sys.executable, "-c", PROBE], check=True, cwd=REPO_ROOT, env=env)
    programs = _programs(cache)
    assert "jit_sin" in programs
    assert not [p for p in programs if any(word in p for word in ("lambda", "while", "cond", "cos"))], programs


def test_the_seed_of_this_grader_version_holds_primitives_only():
    ensure_expected()
    programs = _programs(primitives_path())
    assert len(programs) > 20  # the reference's eager operations: students' code compiles the same
    assert all(p.startswith("jit_") and p[4:].isidentifier() and not p[4:].startswith("_") for p in programs)
    assert not [p for p in programs if "odeint" in p or "while" in p], programs
