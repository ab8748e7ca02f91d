"""Checks of the analytic closed forms (Problems 1-3.2) against independent computations."""
import numpy as np
import pytest
from scipy.integrate import quad, solve_bvp
from scipy.optimize import brentq, minimize

from solutions.analytic_problems import (
    MIN_EFFORT_COST,
    extremal_curve,
    min_effort_control,
    min_effort_state,
    problem1_cost,
    problem1_euler_lagrange_residual,
    zermelo_min_time,
)

pytestmark = pytest.mark.solutions

T_INNER = np.linspace(0.05, 0.95, 19)


# ---- Problem 1 -------------------------------------------------------------

def test_extremal_boundary_values():
    assert extremal_curve(0.0) == pytest.approx(1.0, abs=1e-12)
    assert extremal_curve(1.0) == pytest.approx(3.0, abs=1e-12)


def test_extremal_is_vectorised():
    t = np.linspace(0, 1, 12).reshape(3, 4)
    x = extremal_curve(t)
    assert x.shape == (3, 4)
    assert x[1, 2] == pytest.approx(float(extremal_curve(t[1, 2])))


def test_extremal_satisfies_euler_lagrange():
    # Numerical derivatives of the curve and of L only: no closed form of the EL equation.
    residual = problem1_euler_lagrange_residual(extremal_curve, T_INNER)
    assert np.max(np.abs(residual)) < 1e-4


def test_euler_lagrange_residual_detects_a_non_extremal():
    # The straight line through the boundary values has xddot = 0 != 2 x + 5.
    residual = problem1_euler_lagrange_residual(lambda t: 1 + 2 * t, T_INNER)
    assert np.max(np.abs(residual)) > 1.0


def test_extremal_matches_discretised_minimiser():
    """J is convex (5 x xdot = d/dt(5 x^2 / 2) is a boundary term), so the extremal is
    its minimiser: minimise the finite-difference J over the interior nodes.

    J_h = sum_k h [((x_{k+1} - x_k)/h)^2 / 2 + 5 xbar_k (x_{k+1} - x_k)/h]
          + sum_k h (x_k^2 + 5 x_k) is quadratic; its stationarity is the linear
    system solved below (the 5 x xdot sum telescopes to a constant)."""
    n = 400
    h = 1.0 / n
    t = np.linspace(0.0, 1.0, n + 1)
    m = n - 1
    # Gradient of J_h w.r.t. interior x_k: (2 x_k - x_{k-1} - x_{k+1}) / h + h (2 x_k + 5) = 0.
    a = (np.diag(np.full(m, 2.0 / h + 2.0 * h))
         - np.diag(np.full(m - 1, 1.0 / h), 1) - np.diag(np.full(m - 1, 1.0 / h), -1))
    rhs = np.full(m, -5.0 * h)
    rhs[0] += 1.0 / h
    rhs[-1] += 3.0 / h
    x_interior = np.linalg.solve(a, rhs)
    assert np.max(np.abs(x_interior - extremal_curve(t[1:-1]))) < 1e-4


def test_extremal_cost_below_perturbed_curves():
    j_star = problem1_cost(extremal_curve)
    for eps in (-0.1, 0.05, 0.1):
        perturbed = problem1_cost(lambda t: extremal_curve(t) + eps * np.sin(np.pi * t))
        assert perturbed > j_star


# ---- Problem 2 -------------------------------------------------------------

def test_min_effort_boundary_values():
    assert min_effort_state(0.0) == pytest.approx(2.0, abs=1e-12)
    assert min_effort_state(1.0) == pytest.approx(0.0, abs=1e-12)


def test_min_effort_shapes():
    t = np.linspace(0, 1, 6).reshape(2, 3)
    assert min_effort_state(t).shape == (2, 3)
    assert min_effort_control(t).shape == (2, 3)


def test_min_effort_dynamics_hold():
    h = 1e-5
    xdot = (min_effort_state(T_INNER + h) - min_effort_state(T_INNER - h)) / (2 * h)
    residual = xdot - 2 * min_effort_state(T_INNER) - min_effort_control(T_INNER)
    assert np.max(np.abs(residual)) < 1e-6


def test_min_effort_cost_equals_gramian_minimum():
    """Minimum-energy control of xdot = a x + u from x0 to x1 on [0, 1]:
    J* = (x1 - e^a x0)^2 / W, W = int_0^1 e^{2 a (1 - s)} ds (controllability Gramian).
    With a = 2, x0 = 2, x1 = 0: J* = 4 e^4 / ((e^4 - 1) / 4) = 16 / (1 - e^-4)."""
    gramian, _ = quad(lambda s: np.exp(4.0 * (1.0 - s)), 0.0, 1.0)
    assert MIN_EFFORT_COST == pytest.approx((0.0 - np.exp(2.0) * 2.0) ** 2 / gramian, rel=1e-10)
    cost, _ = quad(lambda s: min_effort_control(s) ** 2, 0.0, 1.0)
    assert cost == pytest.approx(MIN_EFFORT_COST, rel=1e-10)


def test_min_effort_agrees_with_solve_bvp_on_the_nocs():
    # NOCs: H = u^2 + p (2x + u), u = -p/2, xdot = 2x - p/2, pdot = -2p.
    def odes(t, z):
        return np.vstack([2 * z[0] - z[1] / 2, -2 * z[1]])

    def bcs(za, zb):
        return np.array([za[0] - 2.0, zb[0]])

    t = np.linspace(0, 1, 11)
    sol = solve_bvp(odes, bcs, t, np.zeros((2, t.size)), tol=1e-8)
    assert sol.status == 0
    ts = np.linspace(0, 1, 41)
    x, p = sol.sol(ts)
    assert np.max(np.abs(x - min_effort_state(ts))) < 1e-6
    assert np.max(np.abs(-p / 2 - min_effort_control(ts))) < 1e-5


# ---- Problem 3.2 -----------------------------------------------------------

CASES = [  # (x0, y0, v, beta)
    (3.0, 4.0, 1.0, 0.0),
    (-2.0, 1.0, 2.0, 0.0),
    (3.0, 4.0, 1.0, 0.5),
    (-3.0, 2.0, 1.5, 1.0),
    (1.0, -2.0, 1.0, 0.9),
    (5.0, 0.0, 2.0, 1.0),
    (-5.0, 0.0, 2.0, 1.0),
    (0.0, 3.0, 1.0, 0.6),
]


def reachability_time(x0, y0, v, beta):
    """Earliest T at which the origin lies in the reachable set at time T.

    Whatever the heading history, the displacement due to the ship's own speed
    has length at most v T, and the current adds (beta T, 0); every point of that
    disk is reached with a constant heading. So T is the root of
    v T - |(x0 + beta T, y0)|, which is negative at 0 and increasing."""
    def margin(T):
        return v * T - np.hypot(x0 + beta * T, y0)

    upper = 1.0
    while margin(upper) < 0:
        upper *= 2
    return brentq(margin, 0.0, upper, xtol=1e-13)


def shooting_time(x0, y0, v, beta, k=3):
    """Minimum time found numerically over k piecewise-constant headings.

    For a fixed horizon T, BFGS minimises the squared distance to the origin at
    time T over the k headings (no straight-line assumption). The reachable sets
    grow with T (the current drifts them by beta dT < v dT), so that distance is
    non-increasing in T and the minimum time is found by bisection on T."""
    def miss(T):
        dt = T / k

        def squared_distance(theta):
            ex = x0 + dt * np.sum(v * np.cos(theta) + beta)
            ey = y0 + dt * np.sum(v * np.sin(theta))
            grad = 2 * dt * v * (-ex * np.sin(theta) + ey * np.cos(theta))
            return ex**2 + ey**2, grad

        guess = np.arctan2(-y0, -x0) + 0.3 * (-1.0) ** np.arange(k)
        res = minimize(squared_distance, guess, jac=True, method="BFGS", tol=1e-14)
        return np.sqrt(res.fun)

    low, high = 0.0, 1.0
    while miss(high) > 1e-7:
        low, high = high, 2 * high
    while high - low > 1e-8 * high:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if miss(mid) > 1e-7 else (low, mid)
    return high


@pytest.mark.parametrize("x0, y0, v, beta", CASES)
def test_zermelo_time_matches_reachability_root(x0, y0, v, beta):
    assert zermelo_min_time(x0, y0, v, beta) == pytest.approx(
        reachability_time(x0, y0, v, beta), rel=1e-9)


@pytest.mark.parametrize("x0, y0, v, beta", CASES)
def test_zermelo_time_matches_numerical_min_time(x0, y0, v, beta):
    assert zermelo_min_time(x0, y0, v, beta) == pytest.approx(
        shooting_time(x0, y0, v, beta), rel=1e-6)


def test_zermelo_time_special_cases():
    # Still water: distance over speed. Along the current: |x0| / (v -+ beta).
    assert zermelo_min_time(3.0, 4.0, 2.0, 0.0) == pytest.approx(2.5)
    assert zermelo_min_time(-6.0, 0.0, 2.0, 1.0) == pytest.approx(2.0)
    assert zermelo_min_time(6.0, 0.0, 2.0, 1.0) == pytest.approx(6.0)


def test_zermelo_time_broadcasts():
    x0 = np.array([[3.0], [-3.0]])
    beta = np.array([0.0, 0.5, 0.9])
    times = zermelo_min_time(x0, 2.0, 1.0, beta)
    assert times.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            assert times[i, j] == pytest.approx(float(zermelo_min_time(x0[i, 0], 2.0, 1.0, beta[j])))
