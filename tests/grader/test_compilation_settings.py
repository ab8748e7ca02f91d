"""The XLA settings that make the sandbox compile fast do not change the numbers it computes."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from autograder.catalog import REPO_ROOT
from autograder.sandbox.session import COMPILATION_ENVIRONMENT

pytestmark = pytest.mark.slow

# The unicycle is the one notebook compiled by XLA: a shooting residual and a Newton step through
# odeint's reverse-mode derivative exercise the integrator, its adjoint and a linear solve.
PROBE = """
import json
import jax.numpy as jnp
import solutions.unicycle_optimal_control as m
p0, T = jnp.asarray(m.P0_GUESS), m.T_GUESS
residual = m.boundary_residual(p0, T, m.X0, m.XT)
p1, T1 = m.newton_step(p0, T, m.X0, m.XT)
print(json.dumps([residual.tolist(), p1.tolist(), float(T1)]))
"""


def _shoot(xla_flags):
    env = {**os.environ, **COMPILATION_ENVIRONMENT, "XLA_FLAGS": xla_flags}
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    done = subprocess.run([sys.executable, "-c", PROBE], cwd=REPO_ROOT, env=env, check=True,
                          capture_output=True, text=True)
    residual, p1, T1 = json.loads(done.stdout.splitlines()[-1])
    return np.array(residual), np.append(p1, T1)


def test_sandbox_xla_flags_give_the_numbers_of_xla_defaults():
    assert COMPILATION_ENVIRONMENT["XLA_FLAGS"]
    fast_residual, fast_step = _shoot(COMPILATION_ENVIRONMENT["XLA_FLAGS"])
    default_residual, default_step = _shoot("")
    assert np.linalg.norm(default_residual) > 1.0  # the guess is far from a solution: a real step
    np.testing.assert_allclose(fast_residual, default_residual, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(fast_step, default_step, rtol=1e-10, atol=1e-12)
