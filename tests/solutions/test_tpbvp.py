"""Checks of the worked TPBVP example (Algorithm 2.1) against its closed form."""
import numpy as np
import pytest

from solutions.tpbvp import T_FINAL, analytic_solution, boundary_residual, dynamics, solve

pytestmark = pytest.mark.solutions


def test_closed_form_solves_the_tpbvp():
    # z1 = A sin t with A = -2 / sin 4: z1(0) = 0, z1(4) = -2, z1'' = -z1.
    t = np.linspace(0.1, 3.9, 20)
    h = 1e-4
    z = analytic_solution(t)
    dz_fd = (analytic_solution(t + h) - analytic_solution(t - h)) / (2 * h)
    np.testing.assert_allclose(dynamics(t, z), dz_fd, atol=1e-6)
    ends = analytic_solution(np.array([0.0, T_FINAL]))
    np.testing.assert_allclose(boundary_residual(ends[:, 0], ends[:, 1]), 0.0, atol=1e-12)
    assert ends[0, 1] == pytest.approx(-2.0)


def test_solve_bvp_matches_closed_form():
    sol = solve()
    assert sol.status == 0
    t = np.linspace(0.0, T_FINAL, 81)
    np.testing.assert_allclose(sol.sol(t), analytic_solution(t), atol=1e-6)
    # Amplitude of z1 = A sin t: A = -2 / sin(4) ~ 2.6427.
    assert np.max(sol.sol(t)[0]) == pytest.approx(-2.0 / np.sin(4.0), rel=1e-3)
