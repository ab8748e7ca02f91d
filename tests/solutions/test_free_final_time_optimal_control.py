"""Checks of Example 2.2.1 (free-final-time double integrator) against its closed form."""
import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import minimize_scalar

from solutions.free_final_time_optimal_control import (
    analytic_solution,
    closed_form_final_time,
    free_final_time_double_integrator,
    free_final_time_double_integrator_bcs,
    solve,
)

pytestmark = pytest.mark.solutions

WEIGHTS = [(1.0, 1.0), (0.1, 1.0), (1.0, 0.1), (2.0, 5.0), (10.0, 1.0)]


def test_closed_form_value():
    # (1800)^(1/5): 4.4777^5 = 1800.
    assert closed_form_final_time(1, 1) == pytest.approx(4.477694926940431, rel=1e-12)


def min_effort_cost(T):
    """int_0^T u^2 dt of the minimum-energy transfer (10, 0) -> (0, 0) of xddot = u, from
    the controllability Gramian W(T) = int_0^T e^{As} B B^T e^{A^T s} ds: the cost is
    d^T W^{-1} d with d = -e^{AT} x0 (no closed-form polynomial used). W comes from one
    matrix exponential (Van Loan): expm([[-A, B B^T], [0, A^T]] T) = [[., F12], [0, F22]]
    and W = F22^T F12."""
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    bbt = np.array([[0.0, 0.0], [0.0, 1.0]])
    block = expm(np.block([[-a, bbt], [np.zeros((2, 2)), a.T]]) * T)
    gramian = block[2:, 2:].T @ block[:2, 2:]
    d = -expm(a * T) @ np.array([10.0, 0.0])
    return d @ np.linalg.solve(gramian, d)


@pytest.mark.parametrize("alpha, beta", [(1.0, 1.0), (2.0, 5.0)])
def test_closed_form_minimises_total_cost(alpha, beta):
    res = minimize_scalar(lambda T: 0.5 * alpha * T**2 + 0.5 * beta * min_effort_cost(T),
                          bounds=(1.0, 20.0), method="bounded", options={"xatol": 1e-8})
    assert res.x == pytest.approx(closed_form_final_time(alpha, beta), rel=1e-5)


@pytest.mark.parametrize("alpha, beta", WEIGHTS)
def test_solve_bvp_final_time_matches_closed_form(alpha, beta):
    sol = solve(alpha, beta)
    assert sol.status == 0
    assert sol.y[4, 0] == pytest.approx(closed_form_final_time(alpha, beta), rel=1e-6)
    # t_f has zero dynamics: constant along the solution.
    assert np.ptp(sol.y[4]) < 1e-9


@pytest.mark.parametrize("alpha, beta", [(1.0, 1.0), (2.0, 5.0)])
def test_solve_bvp_trajectory_matches_closed_form(alpha, beta):
    tau = np.linspace(0, 1, 21)
    z = solve(alpha, beta).sol(tau)
    assert np.max(np.abs(z - analytic_solution(tau, alpha, beta))) < 1e-4


@pytest.mark.parametrize("alpha, beta", WEIGHTS)
def test_bcs_vanish_on_analytic_solution(alpha, beta):
    z = analytic_solution(np.array([0.0, 1.0]), alpha, beta)
    residual = free_final_time_double_integrator_bcs(z[:, 0], z[:, 1], α=alpha, β=beta)
    assert residual.shape == (5,)
    np.testing.assert_allclose(residual, 0.0, atol=1e-10)


def test_bcs_detect_wrong_final_time():
    # Stretch the optimal trajectory to a longer horizon: only the Hamiltonian condition fails.
    z0 = np.array([10.0, 0.0, 0.0, 0.0, 6.0])
    T = 6.0
    zf = np.array([0.0, 0.0, 120 / T**3, -60 / T**2, T])
    residual = free_final_time_double_integrator_bcs(z0, zf)
    np.testing.assert_allclose(residual[:4], 0.0, atol=1e-12)
    # H(T) + alpha T = -1800 / T^4 + T.
    assert residual[4] == pytest.approx(-1800 / T**4 + T)


@pytest.mark.parametrize("alpha, beta", [(1.0, 1.0), (0.1, 1.0), (2.0, 5.0)])
def test_ode_matches_finite_differences_of_analytic_solution(alpha, beta):
    tau = np.linspace(0.05, 0.95, 10)
    h = 1e-6
    dz_fd = (analytic_solution(tau + h, alpha, beta) - analytic_solution(tau - h, alpha, beta)) / (2 * h)
    dz = free_final_time_double_integrator(tau, analytic_solution(tau, alpha, beta), β=beta)
    assert dz.shape == (5, tau.size)
    np.testing.assert_allclose(dz, dz_fd, atol=1e-6)


def test_ode_accepts_a_single_state():
    z = np.array([10.0, -1.0, 2.0, 3.0, 4.0])
    dz = free_final_time_double_integrator(0.5, z, β=2.0)
    assert dz.shape == (5,)
    # dz/dtau = t_f (x2, -p2 / beta, 0, -p1, 0).
    np.testing.assert_allclose(dz, [-4.0, -6.0, 0.0, -8.0, 0.0])


def test_the_chapters_printed_condition_converges_silently_to_another_final_time():
    """Example 2.2.1 prints alpha r + r H(1) = 0, i.e. H(1) = -alpha; with H(1) = -1800 beta / T^4 that
    gives T = (1800 beta / alpha)^(1/4), 6.51 for alpha = beta = 1, not the optimal 4.48. The
    notebook warns about it; solve_bvp reports success with either."""
    from scipy.integrate import solve_bvp
    from solutions.free_final_time_optimal_control import initial_guess

    def printed(z0, zf):
        x1f, x2f, p1f, p2f, r = zf
        u = -p2f
        return np.array([z0[0] - 10, z0[1], x1f, x2f, r + 0.5 * r * u**2 + r * p1f * x2f + r * p2f * u])

    tau = np.linspace(0.0, 1.0, 11)
    sol = solve_bvp(free_final_time_double_integrator, printed, tau, initial_guess(tau), tol=1e-6)
    assert sol.success
    assert sol.y[4, 0] == pytest.approx(1800 ** 0.25, rel=1e-6)
    assert 1800 ** 0.25 == pytest.approx(6.5135556, rel=1e-7)
    assert solve(1, 1).y[4, 0] == pytest.approx(closed_form_final_time(1, 1), rel=1e-6)
