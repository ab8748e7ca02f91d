"""Tests of the planar-quadrotor reference (Example 2.4.5).

Expected values come from hand derivations (stated where used), from the
dynamics integrated with scipy, from independent quadrature, and from
properties (boundary states, finite-difference residuals of the dynamics).
"""
import numpy as np
import pytest
from numpy.polynomial import Polynomial
from scipy.integrate import quad, solve_ivp

from solutions.differentially_flat_planar_quadrotor import (
    I_zz, acceleration_energy, boundary_state_errors, dynamics_residual,
    flat_outputs_to_states_controls, g, get_flat_output_derivatives, l, m,
    minimum_acceleration_energy, plan_flat_trajectory, quadrotor_dynamics, simulate_open_loop, thrust_energy)

pytestmark = pytest.mark.solutions

HOVER_0 = np.zeros(6)
HOVER_F = np.array([4.0, 0.0, 2.0, 0.0, 0.0, 0.0])
TILTED_F = np.array([3.0, 1.0, 1.5, -0.5, 0.3, -0.2])
ARBITRARY_0 = np.array([-1.0, 0.5, 1.0, -0.3, 0.2, -0.1])
ARBITRARY_F = np.array([3.0, -1.0, 4.0, 0.7, -0.3, 0.4])
CASES = [(HOVER_0, HOVER_F, 3.0), (HOVER_0, TILTED_F, 2.5), (ARBITRARY_0, ARBITRARY_F, 3.0)]


def test_constants_match_the_contract():
    assert (m, l, I_zz, g) == (2.5, 1.0, 1.0, 9.807)


def test_dynamics_by_hand():
    # Hover: each rotor carries m g / 2, so only x' = v_x is non-zero.
    np.testing.assert_allclose(
        quadrotor_dynamics([0, 1.0, 0, 0, 0, 0], [m * g / 2, m * g / 2]),
        [1.0, 0, 0, 0, 0, 0], atol=1e-14)
    # phi = pi/6, T1 = 4, T2 = 6: T/m = 4, torque (T2 - T1) l / I_zz = 2.
    out = quadrotor_dynamics([0, 0.3, 0, -0.2, np.pi / 6, 0.7], [4.0, 6.0])
    np.testing.assert_allclose(out, [0.3, -2.0, -0.2, 4 * np.cos(np.pi / 6) - g, 0.7, 2.0])
    batch = quadrotor_dynamics(np.tile([0, 0.3, 0, -0.2, np.pi / 6, 0.7], (3, 1)),
                               np.tile([4.0, 6.0], (3, 1)))
    assert batch.shape == (3, 6)
    np.testing.assert_allclose(batch, np.tile(out, (3, 1)))


@pytest.mark.parametrize("state", [[1.5, 0, -2.0, 0, 0, 0], [0.2, 0.7, 3.0, -0.4, 0, 0]])
def test_flat_derivatives_at_level_flight(state):
    # phi = omega = 0 and y'' = y''' = 0: no horizontal acceleration or jerk.
    xs, ys = get_flat_output_derivatives(state)
    assert xs.shape == (4,) and ys.shape == (4,)
    np.testing.assert_allclose(xs, [state[0], state[1], 0, 0], atol=1e-14)
    np.testing.assert_allclose(ys, [state[2], state[3], 0, 0], atol=1e-14)


def test_flat_derivatives_tilted_by_hand():
    # phi = pi/4 (tan = 1, sec^2 = 2), omega = 0.5, y'' + g = 10, y''' = 2:
    # x'' = -(y'' + g) tan(phi) = -10,
    # x''' = -y''' tan(phi) - (y'' + g) sec^2(phi) omega = -2 - 10 * 2 * 0.5 = -12.
    state = [0.1, 1.5, 0.2, -0.3, np.pi / 4, 0.5]
    xs, ys = get_flat_output_derivatives(state, ydd=10 - g, yddd=2.0)
    np.testing.assert_allclose(xs, [0.1, 1.5, -10, -12])
    np.testing.assert_allclose(ys, [0.2, -0.3, 10 - g, 2.0])
    # The g argument is honoured: g = 10 with y'' = 0 gives the same x''.
    xs, _ = get_flat_output_derivatives(state, yddd=2.0, g=10.0)
    np.testing.assert_allclose(xs[2:], [-10, -12])
    # phi = -pi/3 (tan = -sqrt 3, sec^2 = 4), omega = -1/4, defaults:
    # x'' = g sqrt(3), x''' = -g * 4 * (-1/4) = g.
    xs, _ = get_flat_output_derivatives([0, 0, 0, 0, -np.pi / 3, -0.25])
    np.testing.assert_allclose(xs[2:], [g * np.sqrt(3), g])


def test_flat_derivatives_agree_with_the_dynamics():
    # With constant rotor thrusts, T = T1 + T2: y'' = T cos(phi) / m - g,
    # y''' = -T sin(phi) omega / m, and by the dynamics x'' = -T sin(phi) / m,
    # x''' = -T cos(phi) omega / m.
    T, phi, omega = 27.0, 0.35, -0.8
    state = [0, 0, 0, 0, phi, omega]
    xs, _ = get_flat_output_derivatives(state, ydd=T * np.cos(phi) / m - g,
                                        yddd=-T * np.sin(phi) * omega / m)
    np.testing.assert_allclose(xs[2:], [-T * np.sin(phi) / m, -T * np.cos(phi) * omega / m])


def test_rest_to_rest_is_the_septic_smoothstep():
    # Value and three derivatives given at both ends, derivatives zero: the unique
    # degree-7 solution is z0 + (zf - z0) (35 s^4 - 84 s^5 + 70 s^6 - 20 s^7),
    # s = t / t_f (its derivative 140 s^3 (1 - s)^3 vanishes to third order at both ends).
    t_f = 3.0
    x_poly, y_poly = plan_flat_trajectory(HOVER_0, HOVER_F, t_f)
    assert isinstance(x_poly, Polynomial) and isinstance(y_poly, Polynomial)
    assert len(x_poly.coef) == len(y_poly.coef) == 8
    s = np.linspace(0, 1, 41)
    smooth = 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7
    np.testing.assert_allclose(x_poly(s * t_f), 4.0 * smooth, atol=1e-12)
    np.testing.assert_allclose(y_poly(s * t_f), 2.0 * smooth, atol=1e-12)


@pytest.mark.parametrize("n_basis", [8, 9, 10, 12])
@pytest.mark.parametrize("state_0, state_f, t_f", CASES)
def test_boundary_states_are_met(state_0, state_f, t_f, n_basis):
    x_poly, y_poly = plan_flat_trajectory(state_0, state_f, t_f, n_basis=n_basis)
    assert len(x_poly.coef) == len(y_poly.coef) == n_basis
    errors = boundary_state_errors(x_poly, y_poly, state_0, state_f, t_f)
    assert np.max(np.abs(errors)) < 1e-9
    # Zero vertical acceleration and jerk at both ends (the default).
    for order in (2, 3):
        np.testing.assert_allclose(y_poly.deriv(order)([0.0, t_f]), 0, atol=1e-9)


def test_n_basis_below_eight_is_rejected():
    with pytest.raises(ValueError):
        plan_flat_trajectory(HOVER_0, HOVER_F, 3.0, n_basis=7)


@pytest.mark.parametrize("n_basis", [10, 12])
def test_extra_basis_minimises_acceleration_energy(n_basis):
    # The feasible set is z* + span{t^4 (t_f - t)^4 t^i}; the energy integral z''^2
    # is convex, so z* is the minimiser iff integral z*'' q_i'' dt = 0 for every i
    # (checked with adaptive quadrature, independent of the reference's own).
    state_0, state_f, t_f = ARBITRARY_0, ARBITRARY_F, 3.0
    polys = plan_flat_trajectory(state_0, state_f, t_f, n_basis=n_basis)
    bubble = Polynomial([0, 0, 0, 0, 1]) * Polynomial([t_f, -1]) ** 4
    for poly in polys:
        zdd = poly.deriv(2)
        norm = np.sqrt(quad(lambda t: zdd(t) ** 2, 0, t_f)[0])
        for i in range(n_basis - 8):
            qdd = (bubble * Polynomial.basis(i)).deriv(2)
            q_norm = np.sqrt(quad(lambda t: qdd(t) ** 2, 0, t_f)[0])
            inner = quad(lambda t: zdd(t) * qdd(t), 0, t_f, epsabs=1e-12 * norm * q_norm)[0]
            assert abs(inner) < 1e-8 * norm * q_norm
    energies = [sum(acceleration_energy(p, t_f) for p in
                    plan_flat_trajectory(state_0, state_f, t_f, n_basis=n)) for n in (8, n_basis)]
    assert energies[1] < energies[0]


# Example 2.4.5's states in the notebook: the issue measured the reference there at n_basis = 12.
EXAMPLE = (np.array([4.0, 2.0, 6.0, 2.0, -np.pi / 4, -1.0]), np.zeros(6), 3.0)


def test_minimum_energy_by_hand():
    # Rest to rest over a unit distance with n_basis = 8: the only plan is the septic smoothstep
    # (test above), so the minimum is its energy.
    t_f = 2.0
    smooth = Polynomial([0, 0, 0, 0, 35, -84, 70, -20])
    scaled = Polynomial(smooth.coef / t_f ** np.arange(8))
    want = acceleration_energy(scaled, t_f)
    got = minimum_acceleration_energy([0, 0, 0, 0], [1, 0, 0, 0], t_f, 8)
    assert got == pytest.approx(want, rel=1e-13)
    # more coefficients can only lower it, never below what n_basis = 30 reaches
    lower = [minimum_acceleration_energy([0, 0, 0, 0], [1, 0, 0, 0], t_f, n) for n in (8, 9, 10, 12, 30)]
    assert all(a >= b for a, b in zip(lower, lower[1:])) and lower[-1] > 0


@pytest.mark.parametrize("n_basis", [9, 10, 12, 14])
@pytest.mark.parametrize("state_0, state_f, t_f", CASES + [EXAMPLE])
def test_the_reference_reaches_the_exact_minimum_energy(state_0, state_f, t_f, n_basis):
    """In rational arithmetic the minimum for the issue's case at n_basis = 12 is 62.0230026322
    (x); the reference reaches 62.0230026305 (it meets the conditions to 3e-10)."""
    plans = plan_flat_trajectory(state_0, state_f, t_f, n_basis=n_basis)
    ends = [get_flat_output_derivatives(s) for s in (state_0, state_f)]
    for i, poly in enumerate(plans):
        least = minimum_acceleration_energy(ends[0][i], ends[1][i], t_f, n_basis)
        assert acceleration_energy(poly, t_f) == pytest.approx(least, rel=1e-8)


def test_acceleration_energy_by_hand():
    # z = t^3: z'' = 6 t, integral_0^2 36 t^2 dt = 96.
    assert acceleration_energy(Polynomial([0, 0, 0, 1]), 2.0) == pytest.approx(96.0)


def test_recovery_by_hand():
    # Constant flat outputs: hover, each rotor carrying m g / 2.
    states, controls = flat_outputs_to_states_controls(Polynomial([1.0]), Polynomial([2.0]),
                                                       [0.0, 0.5, 1.0])
    assert states.shape == (3, 6) and controls.shape == (3, 2)
    np.testing.assert_allclose(states, np.tile([1.0, 0, 2.0, 0, 0, 0], (3, 1)), atol=1e-14)
    np.testing.assert_allclose(controls, m * g / 2)
    # x = a t^2 / 2, y constant: steady tilt phi = atan2(-a, g), no rotation,
    # thrust m sqrt(a^2 + g^2) shared equally.
    a = 3.0
    states, controls = flat_outputs_to_states_controls(Polynomial([0, 0, a / 2]), Polynomial([0.0]),
                                                       np.array([0.0, 2.0]))
    np.testing.assert_allclose(states[:, 1], [0.0, 2 * a])
    np.testing.assert_allclose(states[:, 4], np.arctan2(-a, g))
    np.testing.assert_allclose(states[:, 5], 0, atol=1e-14)
    np.testing.assert_allclose(controls, m * np.hypot(a, g) / 2)
    # A scalar time gives one row.
    states, controls = flat_outputs_to_states_controls(Polynomial([1.0]), Polynomial([2.0]), 0.3)
    assert states.shape == (1, 6) and controls.shape == (1, 2)


@pytest.mark.parametrize("state_0, state_f, t_f", CASES)
def test_recovered_trajectory_satisfies_the_dynamics(state_0, state_f, t_f):
    x_poly, y_poly = plan_flat_trajectory(state_0, state_f, t_f)
    t = np.linspace(0, t_f, 37)
    states, controls = flat_outputs_to_states_controls(x_poly, y_poly, t)
    # Translational equations, against the polynomials' exact derivatives.
    f = quadrotor_dynamics(states, controls)
    np.testing.assert_allclose(states[:, 1], x_poly.deriv()(t), atol=1e-10)
    np.testing.assert_allclose(states[:, 3], y_poly.deriv()(t), atol=1e-10)
    np.testing.assert_allclose(f[:, 1], x_poly.deriv(2)(t), atol=1e-9)
    np.testing.assert_allclose(f[:, 3], y_poly.deriv(2)(t), atol=1e-9)
    # All six equations: the central-difference residual is O(h^2), so halving h
    # divides it by about 4.
    steps = 1e-2 / 2.0 ** np.arange(4)
    residuals = np.array([np.max(np.abs(dynamics_residual(x_poly, y_poly, t, h))) for h in steps])
    ratios = residuals[:-1] / residuals[1:]
    assert np.all((ratios > 3.8) & (ratios < 4.2)), ratios
    assert residuals[-1] < 1e-3


@pytest.mark.parametrize("state_0, state_f, t_f", CASES[1:])
def test_open_loop_simulation_tracks_the_plan(state_0, state_f, t_f):
    x_poly, y_poly = plan_flat_trajectory(state_0, state_f, t_f, n_basis=10)
    t = np.linspace(0, t_f, 11)
    planned, _ = flat_outputs_to_states_controls(x_poly, y_poly, t)

    def rhs(time, state):
        _, control = flat_outputs_to_states_controls(x_poly, y_poly, time)
        return quadrotor_dynamics(state, control[0])

    # LSODA here, DOP853 inside simulate_open_loop: two independent integrators.
    sol = solve_ivp(rhs, (0, t_f), state_0, method="LSODA", t_eval=t, rtol=1e-10, atol=1e-10)
    assert sol.success
    np.testing.assert_allclose(sol.y.T, planned, atol=1e-6)
    np.testing.assert_allclose(simulate_open_loop(x_poly, y_poly, state_0, t), planned, atol=1e-6)
    np.testing.assert_allclose(sol.y.T[-1], state_f, atol=1e-6)


def test_thrust_energy():
    # Hover for t_f: T1 = T2 = m g / 2, so the energy is m^2 g^2 t_f / 2.
    assert thrust_energy(Polynomial([0.0]), Polynomial([1.0]), 2.0) == pytest.approx(m**2 * g**2)
    # Collective part: (T1 + T2)^2 = m^2 (x''^2 + (y'' + g)^2), whose y'' g cross
    # term integrates to 2 g (y'(t_f) - y'(0)) = 0 from rest to rest; and
    # T1^2 + T2^2 = ((T1 + T2)^2 + (T2 - T1)^2) / 2.
    t_f = 3.0
    x_poly, y_poly = plan_flat_trajectory(HOVER_0, HOVER_F, t_f)

    def controls(t):
        return flat_outputs_to_states_controls(x_poly, y_poly, t)[1][0]

    collective = quad(lambda t: controls(t).sum() ** 2, 0, t_f)[0]
    accel = acceleration_energy(x_poly, t_f) + acceleration_energy(y_poly, t_f)
    assert collective == pytest.approx(m**2 * (accel + g**2 * t_f), rel=1e-10)
    differential = quad(lambda t: np.diff(controls(t))[0] ** 2, 0, t_f)[0]
    assert thrust_energy(x_poly, y_poly, t_f) == pytest.approx((collective + differential) / 2,
                                                               rel=1e-10)
