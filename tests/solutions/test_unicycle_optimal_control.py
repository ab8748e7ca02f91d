"""Checks of Problem 5 (single shooting for a unicycle) against hand derivations and scipy.

Derivation used throughout (alpha = 0.25): H = alpha + v^2 + omega^2 + p1 v cos(th)
+ p2 v sin(th) + p3 omega. dH/du = 0 gives v* = -(p1 cos(th) + p2 sin(th)) / 2 and
omega* = -p3 / 2; H is a quadratic in u with Hessian 2 I, hence
H(u* + d) - H(u*) = |d|^2. The costate obeys p1' = p2' = 0 and
p3' = -dH/dth = v (p1 sin(th) - p2 cos(th)). Substituting u* gives p . f = -2 |u*|^2,
so H(u*) = alpha - v*^2 - omega*^2, and on an extremal (H = 0 throughout) the running
cost is 2 alpha: J = 2 alpha T.
"""
import contextlib
import inspect
import io
import json

import numpy as np
import jax
import jax.numpy as jnp
import pytest
from jax.experimental.ode import odeint
from scipy.integrate import solve_ivp
from scipy.optimize import minimize

import solutions.unicycle_optimal_control as ref
from autograder.catalog import BY_STEM

pytestmark = pytest.mark.solutions

ALPHA = 0.25


def hand_control(z):
    """u* from the hand derivation, z = (x, y, th, p1, p2, p3) of shape (6,) or (6, m)."""
    return np.array([-(z[3] * np.cos(z[2]) + z[4] * np.sin(z[2])) / 2, -z[5] / 2])


def hand_rhs(t, z):
    """State and costate equations from the hand derivation."""
    v, omega = hand_control(z)
    th, p1, p2 = z[2], z[3], z[4]
    return [v * np.cos(th), v * np.sin(th), omega, 0.0, 0.0, v * (p1 * np.sin(th) - p2 * np.cos(th))]


def hand_trajectory(x0, p0, ts):
    """Tightly integrated solution of the hand-derived equations at the times ts, shape (6, n)."""
    sol = solve_ivp(hand_rhs, (0.0, ts[-1]), np.r_[x0, p0], t_eval=ts, method="DOP853",
                    rtol=1e-12, atol=1e-12)
    return sol.y


def hand_residual(z, x0, xT):
    """(x(T) - xT, H(T)) with H(T) = alpha - v*^2 - omega*^2, for z = (p0, T)."""
    end = hand_trajectory(x0, z[:3], np.array([0.0, z[3]]))[:, -1]
    return np.r_[end[:3] - xT, ALPHA - np.sum(hand_control(end) ** 2)]


def fd_newton(z, x0, xT, h=1e-6):
    """Newton step on hand_residual with a central-difference Jacobian."""
    jac = np.stack([(hand_residual(z + h * e, x0, xT) - hand_residual(z - h * e, x0, xT)) / (2 * h)
                    for e in np.eye(4)], axis=1)
    return z - np.linalg.solve(jac, hand_residual(z, x0, xT))


def quiet(fn, *args, **kwargs):
    """Call fn, returning (result, printed text)."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        result = fn(*args, **kwargs)
    return result, out.getvalue()


# A generic, well-conditioned shooting instance (other boundary states, short horizon):
# (p1, p2) = -0.8 (cos th0, sin th0) + 0.3 (-sin th0, cos th0) and p3 = -0.6 give
# u*(0) = (0.4, 0.3), hence H(0) = alpha - 0.25 = 0; x(4) from there is about
# (1.57, -1.67, 2.03), next to the target XT_B.
X0_B = np.array([1.0, -2.0, 0.3])
P0_B = np.r_[-0.8 * np.array([np.cos(0.3), np.sin(0.3)]) + 0.3 * np.array([-np.sin(0.3), np.cos(0.3)]),
             -0.6]
T_B = 4.0
XT_B = np.array([1.6, -1.7, 2.0])
# A costate with H(0) != 0, for trajectory checks.
P0_ANY = np.array([0.3, -0.8, 0.5])

RNG = np.random.default_rng(5)
POINTS = [(RNG.normal(size=3), RNG.normal(size=3)) for _ in range(4)]


@pytest.fixture(scope="module")
def shooting():
    """Single shooting from the provided guess: (p0*, T*, number of Newton steps)."""
    (p0, T), printed = quiet(ref.single_shooting, ref.P0_GUESS, ref.T_GUESS, ref.X0, ref.XT,
                             max_iters=10, tol=1e-8)
    return np.asarray(p0), float(T), printed.count("Newton step")


@pytest.fixture(scope="module")
def bvp():
    """The independent solve_bvp solution from the same guess, N = 20 samples."""
    return ref.solve_with_bvp(ref.X0, ref.XT, ref.P0_GUESS, ref.T_GUESS, N=20)


def test_x64_enabled():
    assert jnp.zeros(1).dtype == jnp.float64


@pytest.mark.parametrize("x, u, expected", [
    ((1.0, 2.0, np.pi / 3), (2.0, 0.5), (1.0, np.sqrt(3.0), 0.5)),
    ((0.0, 0.0, np.pi), (1.5, -1.0), (-1.5, 0.0, -1.0)),
    ((3.0, -1.0, -np.pi / 2), (-2.0, 0.0), (0.0, 2.0, 0.0)),
])
def test_dynamics_hand_values(x, u, expected):
    out = ref.unicycle_dynamics(jnp.array(x), jnp.array(u))
    assert out.shape == (3,)
    np.testing.assert_allclose(out, expected, atol=1e-14)


@pytest.mark.parametrize("x, p, u, expected", [
    # f = (1, 0, -1), p . f = 1 - 3: 0.25 + 2 - 2.
    ((1.0, 2.0, 0.0), (1.0, 2.0, 3.0), (1.0, -1.0), 0.25),
    # f = (0, 2, 0.5), p . f = -2 + 1: 0.25 + 4.25 - 1.
    ((0.0, 0.0, np.pi / 2), (0.3, -1.0, 2.0), (2.0, 0.5), 3.5),
])
def test_hamiltonian_hand_values(x, p, u, expected):
    out = ref.hamiltonian(jnp.array(x), jnp.array(p), jnp.array(u))
    assert jnp.shape(out) == ()
    assert float(out) == pytest.approx(expected, abs=1e-14)


@pytest.mark.parametrize("x, p", POINTS)
def test_optimal_control_is_stationary_minimum(x, p):
    x, p = jnp.array(x), jnp.array(p)
    u = ref.optimal_control(x, p)
    assert u.shape == (2,)
    np.testing.assert_allclose(u, hand_control(np.r_[x, p]), atol=1e-14)
    h = 1e-6
    grad = [(ref.hamiltonian(x, p, u + h * e) - ref.hamiltonian(x, p, u - h * e)) / (2 * h)
            for e in jnp.eye(2)]
    np.testing.assert_allclose(grad, 0.0, atol=1e-8)
    # Convex quadratic with Hessian 2 I: H(u* + d) - H(u*) = |d|^2 > 0.
    for d in RNG.normal(size=(5, 2)):
        gap = ref.hamiltonian(x, p, u + d) - ref.hamiltonian(x, p, u)
        assert float(gap) == pytest.approx(float(d @ d), rel=1e-10)


@pytest.mark.parametrize("x, p", POINTS)
def test_noc_ode_is_canonical_system(x, p):
    """dx/dt = dH/dp and dp/dt = -dH/dx at u = u*, by central differences of hamiltonian."""
    x, p = jnp.array(x), jnp.array(p)
    u = ref.optimal_control(x, p)
    dx, dp = ref.noc_ode((x, p), 0.0)
    assert dx.shape == dp.shape == (3,)
    h = 1e-6
    dH_dx = np.array([(ref.hamiltonian(x + h * e, p, u) - ref.hamiltonian(x - h * e, p, u)) / (2 * h)
                      for e in jnp.eye(3)])
    dH_dp = np.array([(ref.hamiltonian(x, p + h * e, u) - ref.hamiltonian(x, p - h * e, u)) / (2 * h)
                      for e in jnp.eye(3)])
    np.testing.assert_allclose(dp, -dH_dx, atol=1e-8)
    np.testing.assert_allclose(dx, dH_dp, atol=1e-8)
    np.testing.assert_allclose(np.r_[dx, dp], hand_rhs(0.0, np.r_[x, p]), atol=1e-14)


def test_noc_trajectories_against_solve_ivp():
    ts, xs, us, ps = ref.noc_trajectories(jnp.array(X0_B), jnp.array(P0_ANY), T_B, N=7)
    assert (ts.shape, xs.shape, us.shape, ps.shape) == ((7,), (7, 3), (7, 2), (7, 3))
    np.testing.assert_allclose(ts, np.linspace(0.0, T_B, 7), atol=1e-15)
    z = hand_trajectory(X0_B, P0_ANY, np.linspace(0.0, T_B, 7))
    np.testing.assert_allclose(xs, z[:3].T, atol=1e-7)
    np.testing.assert_allclose(ps, z[3:].T, atol=1e-7)
    np.testing.assert_allclose(us, hand_control(z).T, atol=1e-7)


def test_noc_trajectories_default_samples():
    ts, xs, us, ps = ref.noc_trajectories(ref.X0, ref.P0_GUESS, ref.T_GUESS)
    assert (ts.shape, xs.shape, us.shape, ps.shape) == ((20,), (20, 3), (20, 2), (20, 3))


def test_hamiltonian_constant_along_trajectory():
    ts, xs, us, ps = ref.noc_trajectories(jnp.array(X0_B), jnp.array(P0_ANY), 3 * T_B, N=50)
    H = np.asarray(jax.vmap(ref.hamiltonian)(xs, ps, us))
    # H(0) = alpha - |u*(0)|^2 for this costate, not zero: conservation is not trivial.
    assert H[0] == pytest.approx(ALPHA - np.sum(hand_control(np.r_[X0_B, P0_ANY]) ** 2), abs=1e-12)
    assert abs(H[0]) > 0.1
    assert np.ptp(H) < 1e-7


def test_boundary_residual_zero_costate():
    """p0 = 0 gives u* = 0: the robot stays at x0 and H = alpha, so r = (x0 - xT, alpha)."""
    r = ref.boundary_residual(jnp.zeros(3), 3.0, jnp.array(X0_B), jnp.array(XT_B))
    assert r.shape == (4,)
    np.testing.assert_allclose(r, np.r_[X0_B - XT_B, ALPHA], atol=1e-14)
    np.testing.assert_allclose(ref.shooting_residual(np.zeros(3), 3.0, X0_B, XT_B), np.r_[X0_B - XT_B, ALPHA],
                               atol=1e-14)


@pytest.mark.parametrize("x0, xT, p0, T, atol", [
    (X0_B, XT_B, P0_ANY, T_B, 1e-7),
    # odeint's default tolerances (1.4e-8), magnified by the unstable costate dynamics.
    (ref.X0, ref.XT, ref.P0_GUESS, ref.T_GUESS, 3e-5),
])
def test_boundary_residual_against_solve_ivp(x0, xT, p0, T, atol):
    r = ref.boundary_residual(jnp.array(p0), T, jnp.array(x0), jnp.array(xT))
    np.testing.assert_allclose(r, hand_residual(np.r_[p0, T], x0, xT), atol=atol)
    np.testing.assert_allclose(ref.shooting_residual(p0, T, x0, xT), hand_residual(np.r_[p0, T], x0, xT),
                               atol=1e-9)


def test_boundary_residual_invariances():
    """Translating both ends leaves r unchanged; rotating positions and (p1, p2) by beta
    and adding beta to both headings rotates the position errors and keeps the rest."""
    r = np.asarray(ref.boundary_residual(jnp.array(P0_ANY), T_B, jnp.array(X0_B), jnp.array(XT_B)))
    shift = np.array([3.0, -7.0, 0.0])
    r_shift = ref.boundary_residual(jnp.array(P0_ANY), T_B, jnp.array(X0_B + shift),
                                    jnp.array(XT_B + shift))
    # Equal up to odeint's tolerances (the step sizes see the shifted coordinates).
    np.testing.assert_allclose(r_shift, r, atol=1e-6)
    beta = 0.9
    rot = np.array([[np.cos(beta), -np.sin(beta)], [np.sin(beta), np.cos(beta)]])

    def turn(s):
        return np.r_[rot @ s[:2], s[2] + beta]

    p_rot = np.r_[rot @ P0_ANY[:2], P0_ANY[2]]
    r_rot = ref.boundary_residual(jnp.array(p_rot), T_B, jnp.array(turn(X0_B)), jnp.array(turn(XT_B)))
    np.testing.assert_allclose(r_rot, np.r_[rot @ r[:2], r[2:]], atol=1e-6)


def test_newton_step_matches_finite_difference_newton():
    p0, T = ref.newton_step(jnp.array(P0_B), T_B, jnp.array(X0_B), jnp.array(XT_B))
    assert p0.shape == (3,) and jnp.shape(T) == ()
    np.testing.assert_allclose(np.r_[p0, T], fd_newton(np.r_[P0_B, T_B], X0_B, XT_B), atol=1e-6)
    # A genuine step: it moves (p0, T) by much more than the tolerance.
    assert np.linalg.norm(np.r_[p0, T] - np.r_[P0_B, T_B]) > 0.05


def test_newton_step_at_provided_guess():
    # The shooting map is badly conditioned here (cond ~ 1e5) and strongly curved, so
    # the finite-difference step is only accurate to ~3e-5.
    p0, T = ref.newton_step(ref.P0_GUESS, ref.T_GUESS, ref.X0, ref.XT)
    expected = fd_newton(np.r_[ref.P0_GUESS, ref.T_GUESS], ref.X0, ref.XT)
    np.testing.assert_allclose(np.r_[p0, T], expected, atol=1e-4)


def test_single_shooting_converges_from_provided_guess(shooting):
    p0, T, steps = shooting
    assert steps <= 10
    assert np.linalg.norm(ref.boundary_residual(p0, T, ref.X0, ref.XT)) < 1e-8
    # Independently: the hand-derived equations from (p0*, T*) hit the target too.
    np.testing.assert_allclose(hand_residual(np.r_[p0, T], ref.X0, ref.XT), 0.0, atol=1e-4)


def test_bvp_solution_satisfies_hand_conditions(bvp):
    ts, xs, us, ps = bvp
    np.testing.assert_allclose(xs[0], ref.X0, atol=1e-12)
    np.testing.assert_allclose(xs[-1], ref.XT, atol=1e-8)
    np.testing.assert_allclose(hand_residual(np.r_[ps[0], ts[-1]], ref.X0, ref.XT), 0.0, atol=1e-8)


def test_shooting_agrees_with_solve_bvp(shooting, bvp):
    p0, T, _ = shooting
    for got, expected in zip(ref.noc_trajectories(ref.X0, p0, T), bvp):
        np.testing.assert_allclose(got, expected, atol=1e-5)


def test_trajectory_cost_hand_values():
    ts = np.linspace(0.0, 3.0, 11)
    # v = t, omega = 0: int_0^3 (alpha + t^2) dt = 0.75 + 9 (Simpson is exact for it).
    us = np.stack([ts, np.zeros_like(ts)], axis=1)
    assert ref.trajectory_cost(ts, us) == pytest.approx(9.75, rel=1e-12)


def test_cost_is_two_alpha_T(shooting):
    p0, T, _ = shooting
    ts, xs, us, ps = ref.noc_trajectories(ref.X0, p0, T, N=401)
    assert ref.trajectory_cost(ts, us) == pytest.approx(2 * ALPHA * T, rel=1e-6)


# Guesses from which solve_bvp converges to other extremals (T ~ 22.02 twice, 21.20, 23.06).
OTHER_EXTREMALS = [
    ([-0.73, -0.73, 0.68], 22.0),
    ([-0.73, -0.73, -0.68], 22.0),
    ([-0.58, -0.81, -0.58], 21.2),
    ([-0.92, -0.60, 0.80], 23.0),
]


def test_found_solution_is_cheapest_extremal(shooting):
    p0, T, _ = shooting
    ts, xs, us, ps = ref.noc_trajectories(ref.X0, p0, T, N=401)
    J_star = ref.trajectory_cost(ts, us)
    assert np.all(us[:, 0] > 0)  # drives forwards throughout
    costs = []
    for p_guess, T_guess in OTHER_EXTREMALS:
        ts_o, xs_o, us_o, ps_o = ref.solve_with_bvp(ref.X0, ref.XT, np.array(p_guess), T_guess, N=401)
        np.testing.assert_allclose(hand_residual(np.r_[ps_o[0], ts_o[-1]], ref.X0, ref.XT), 0.0, atol=1e-6)
        assert abs(ts_o[-1] - T) > 1.0  # a different extremal
        costs.append(ref.trajectory_cost(ts_o, us_o))
    assert min(costs) > J_star + 2.0
    assert len({round(c, 6) for c in costs}) >= 3
    # Any admissible trajectory: int |v| >= 5 sqrt(2) and (Cauchy-Schwarz) int v^2 >= 50 / T,
    # so J >= alpha T + 50 / T >= 2 sqrt(50 alpha).
    assert 2 * np.sqrt(50 * ALPHA) <= J_star < 1.11 * 2 * np.sqrt(50 * ALPHA)


def test_direct_transcription_finds_same_cost(shooting):
    """Brute force: minimise the cost over 40 piecewise-constant controls (RK4) and T."""
    _, T, _ = shooting
    n = 40

    def f(x, u):
        return np.array([u[0] * np.cos(x[2]), u[0] * np.sin(x[2]), u[1]])

    def final_state(z):
        h, x = z[-1] / n, ref.X0.copy()
        for u in z[:-1].reshape(n, 2):
            k1 = f(x, u)
            k2 = f(x + h / 2 * k1, u)
            k3 = f(x + h / 2 * k2, u)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + f(x + h * k3, u))
        return x

    def cost(z):
        return ALPHA * z[-1] + z[-1] / n * np.sum(z[:-1] ** 2)

    res = minimize(cost, np.r_[np.tile([0.45, 0.0], n), 16.0], method="SLSQP",
                   constraints={"type": "eq", "fun": lambda z: final_state(z) - ref.XT},
                   options={"maxiter": 300, "ftol": 1e-12})
    assert res.success
    assert res.fun == pytest.approx(2 * ALPHA * T, rel=1e-3)
    assert res.x[-1] == pytest.approx(T, rel=1e-3)


def test_variant_student_implementation_converges_from_guess(bvp):
    """A different correct implementation (costate by jax.grad, Jacobian by jacrev with
    argnums, explicit inverse) run through the given single_shooting also converges."""

    def hamiltonian(x, p, u):
        return ALPHA + u[0] ** 2 + u[1] ** 2 + p[0] * u[0] * jnp.cos(x[2]) \
            + p[1] * u[0] * jnp.sin(x[2]) + p[2] * u[1]

    def optimal_control(x, p):
        return -0.5 * jnp.array([jnp.dot(p[:2], jnp.array([jnp.cos(x[2]), jnp.sin(x[2])])), p[2]])

    def noc_ode(x_and_p, t):
        x, p = x_and_p
        u = optimal_control(x, p)
        return jax.grad(hamiltonian, argnums=1)(x, p, u), -jax.grad(hamiltonian, argnums=0)(x, p, u)

    def boundary_residual(p0, T, x0, xT):
        xs, ps = odeint(noc_ode, (x0, p0), jnp.linspace(0.0, T, 20))
        return jnp.concatenate([xs[-1] - xT, hamiltonian(xs[-1], ps[-1], optimal_control(xs[-1], ps[-1]))[None]])

    def newton_step(p0, T, x0, xT):
        jp, jT = jax.jacrev(boundary_residual, argnums=(0, 1))(p0, T, x0, xT)
        step = jnp.linalg.inv(jnp.column_stack([jp, jT])) @ boundary_residual(p0, T, x0, xT)
        return p0 - step[:3], T - step[3]

    namespace = {"np": np, "jnp": jnp, "boundary_residual": boundary_residual,
                 "newton_step": newton_step}
    exec(inspect.getsource(ref.single_shooting), namespace)
    (p0, T), _ = quiet(namespace["single_shooting"], jnp.array(ref.P0_GUESS), jnp.asarray(ref.T_GUESS),
                       jnp.array(ref.X0), jnp.array(ref.XT), tol=1e-8)
    assert float(T) == pytest.approx(bvp[0][-1], abs=1e-5)
    assert np.linalg.norm(boundary_residual(p0, T, jnp.array(ref.X0), jnp.array(ref.XT))) < 1e-8


def code_cells():
    nb = json.loads(BY_STEM["unicycle_optimal_control"].source.read_text())
    return ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]


def test_notebook_guess_is_the_reference_guess():
    cell = next(src for src in code_cells() if "p0_guess =" in src)
    namespace = {"jnp": jnp}
    exec(cell, namespace)
    np.testing.assert_array_equal(namespace["p0_guess"], ref.P0_GUESS)
    assert namespace["T_guess"] == ref.T_GUESS
    np.testing.assert_allclose(namespace["x0"], ref.X0, atol=1e-15)
    np.testing.assert_allclose(namespace["xT"], ref.XT, atol=1e-15)


def test_notebook_enables_x64_and_sets_alpha():
    imports = code_cells()[0]
    assert 'jax.config.update("jax_enable_x64", True)' in imports
    assert "\nalpha = 0.25" in imports and ref.alpha == ALPHA


# (p0, T) that single shooting converges to with odeint at rtol = atol = 1e-6, and with fixed-step
# RK4 at one step per output interval (N = 20): correct chains, 1.5e-4 and 1.6e-3 from the root.
COARSE_SOLUTIONS = [(np.array([-0.85814598, -0.51535852, 0.85696261]), 15.66001838, 1.5e-4),
                    (np.array([-0.85822017, -0.51544494, 0.85695345]), 15.65825653, 1.6e-3)]


@pytest.mark.parametrize("p0, T, distance", COARSE_SOLUTIONS)
def test_nearby_extremal_is_the_true_root_near_a_coarse_solution(p0, T, distance, bvp):
    extremal = ref.nearby_extremal(p0, T, ref.X0, ref.XT)
    assert extremal is not None
    np.testing.assert_allclose(hand_residual(extremal, ref.X0, ref.XT), 0.0, atol=1e-8)
    assert extremal[3] == pytest.approx(bvp[0][-1], abs=1e-7)  # solve_bvp's T*
    assert np.linalg.norm(extremal - np.r_[p0, T]) == pytest.approx(distance, rel=0.1)
    assert distance < ref.EXTREMAL_DISTANCE


def test_nearby_extremal_is_none_far_from_every_extremal():
    assert ref.nearby_extremal(np.array([-1.0, -0.5, 1.0]), 16.0, ref.X0, ref.XT, steps=2) is None


def test_far_from_extremals_holds_for_no_extremal(shooting):
    p0, T, _ = shooting
    assert ref.far_from_extremals(p0, T, ref.X0, ref.XT) is None
    for p_guess, T_guess in OTHER_EXTREMALS:
        ts, xs, us, ps = ref.solve_with_bvp(ref.X0, ref.XT, np.array(p_guess), T_guess, N=5)
        assert ref.far_from_extremals(ps[0], ts[-1], ref.X0, ref.XT) is None
    # T >= |xT - x0| / sqrt(alpha): 5 sqrt(2) / 0.5
    assert "T >= 14.14" in ref.far_from_extremals(p0, 13.0, ref.X0, ref.XT)
    assert "H(0) =" in ref.far_from_extremals(p0 * 1.5, T, ref.X0, ref.XT)


def test_shooting_for_grading_converges_and_stops_far_steps():
    namespace = {"np": np, "jnp": jnp, "jax": jax, "boundary_residual": ref.boundary_residual,
                 "newton_step": ref.newton_step}
    exec(inspect.getsource(ref.shooting_for_grading), namespace)
    drive = namespace["shooting_for_grading"]
    p0, T = drive(ref.P0_GUESS, ref.T_GUESS, ref.X0, ref.XT, 10, 1e-9, ref.T_LARGEST, ref.P_LARGEST)
    assert np.linalg.norm(ref.boundary_residual(p0, T, ref.X0, ref.XT)) < 1e-9
    calls = []
    namespace["newton_step"] = lambda p0, T, x0, xT: (jnp.array([1e4, 1e4, 1e4]), 1e5)
    namespace["boundary_residual"] = lambda *args: calls.append(args)
    with pytest.raises(RuntimeError, match="Newton step 1 went to T = 1e"):
        drive(ref.P0_GUESS, ref.T_GUESS, ref.X0, ref.XT, 10, 1e-9, ref.T_LARGEST, ref.P_LARGEST)
    assert not calls  # stopped before integrating there


def test_newton_system_is_the_residual_and_its_jacobian():
    namespace = {"jnp": jnp, "jax": jax, "boundary_residual": ref.boundary_residual}
    exec(inspect.getsource(ref.newton_system), namespace)
    residual, jacobian = namespace["newton_system"](ref.P0_GUESS, ref.T_GUESS, ref.X0, ref.XT)
    np.testing.assert_allclose(residual, ref.boundary_residual(ref.P0_GUESS, ref.T_GUESS, ref.X0, ref.XT))
    step = np.r_[ref.P0_GUESS, ref.T_GUESS] - np.linalg.solve(jacobian, residual)
    p0, T = ref.newton_step(ref.P0_GUESS, ref.T_GUESS, ref.X0, ref.XT)
    np.testing.assert_allclose(step, np.r_[p0, T], rtol=1e-10)


@pytest.mark.parametrize("T_guess, steps", [(12.0, 8), (16.0, 5), (35.0, 6), (100.0, 6)])
def test_the_notebook_numbers(T_guess, steps):
    """From the provided p(0), guesses of T from 12 to 100 converge (11.5 does not); from T = 16, in 5 steps."""
    (p0, T), printed = quiet(ref.single_shooting, ref.P0_GUESS, T_guess, ref.X0, ref.XT)
    assert "did not converge" not in printed and printed.count("Newton step") == steps
    assert float(T) == pytest.approx(15.659870, abs=1e-4)
    (_, T), printed = quiet(ref.single_shooting, ref.P0_GUESS, 11.5, ref.X0, ref.XT)
    assert "did not converge" in printed
