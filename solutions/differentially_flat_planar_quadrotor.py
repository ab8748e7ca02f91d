"""Reference solutions: the differentially flat planar quadrotor (Example 2.4.5).

State ``(x, v_x, y, v_y, phi, omega)``, control ``(T1, T2)``, flat outputs
``(x, y)``. The three graded functions map a state to flat-output derivatives,
plan polynomial flat outputs between two states (Equation 2.26), and map the
flat outputs back to states and controls. The other public functions (the
dynamics, residuals, an open-loop simulation, an energy) serve the notebook's
demonstrations, the tests and the grader.
"""
import numpy as np
from numpy.polynomial import Polynomial
from scipy.integrate import solve_ivp

m = 2.5       # mass [kg]
l = 1.0       # distance from the centre of mass to each rotor [m]
I_zz = 1.0    # moment of inertia about the body axis normal to the plane [kg m^2]
g = 9.807     # gravitational acceleration [m/s^2]


def quadrotor_dynamics(state, control):
    """Right-hand side of the planar quadrotor dynamics.

    Parameters
    ----------
    state : array_like, shape (6,) or (n, 6)
        State(s) ``(x, v_x, y, v_y, phi, omega)``.
    control : array_like, shape (2,) or (n, 2)
        Rotor thrusts ``(T1, T2)``, broadcast against ``state``.

    Returns
    -------
    numpy.ndarray, shape (6,) or (n, 6)
        Time derivative of the state.
    """
    state = np.asarray(state, dtype=float)
    control = np.asarray(control, dtype=float)
    _, v_x, _, v_y, phi, omega = np.moveaxis(state, -1, 0)
    T1, T2 = np.moveaxis(control, -1, 0)
    thrust = T1 + T2
    return np.stack(np.broadcast_arrays(
        v_x,
        -thrust / m * np.sin(phi),
        v_y,
        thrust / m * np.cos(phi) - g,
        omega,
        (T2 - T1) * l / I_zz,
    ), axis=-1)


def get_flat_output_derivatives(state, ydd=0, yddd=0, g=9.807):
    """Flat outputs (x, y) and their first three time derivatives at a state.

    The state fixes position, velocity, tilt and tilt rate, but not the
    vertical acceleration and jerk; those are supplied as ``ydd`` and ``yddd``.
    The tilt must satisfy ``|phi| < pi / 2`` (thrust pointing upwards).

    Parameters
    ----------
    state : array_like, shape (6,)
        State ``(x, v_x, y, v_y, phi, omega)``.
    ydd : float, optional
        Vertical acceleration y'' at this state.
    yddd : float, optional
        Vertical jerk y''' at this state.
    g : float, optional
        Gravitational acceleration.

    Returns
    -------
    x_derivatives : numpy.ndarray, shape (4,)
        ``(x, x', x'', x''')``.
    y_derivatives : numpy.ndarray, shape (4,)
        ``(y, y', y'', y''')``.
    """
    x, v_x, y, v_y, phi, omega = np.asarray(state, dtype=float)
    # Vertical dynamics: (T1 + T2) / m * cos(phi) = y'' + g, so the horizontal
    # acceleration is -(y'' + g) tan(phi); differentiate it once more for x'''.
    specific_force_y = ydd + g
    xdd = -specific_force_y * np.tan(phi)
    xddd = -yddd * np.tan(phi) - specific_force_y * omega / np.cos(phi) ** 2
    return np.array([x, v_x, xdd, xddd]), np.array([y, v_y, ydd, yddd], dtype=float)


def plan_flat_trajectory(state_0, state_f, t_f, n_basis=8):
    """Polynomial flat outputs joining two states in time ``t_f`` (Equation 2.26).

    Each flat output is ``z(t) = sum_k c_k t^k``, ``k = 0 .. n_basis - 1``. Its
    value and first three derivatives are imposed at ``t = 0`` and ``t = t_f``
    (from ``get_flat_output_derivatives`` with zero vertical acceleration and
    jerk at both ends): eight linear equations in the coefficients. With
    ``n_basis = 8`` they have a unique solution. With ``n_basis > 8`` the
    solution returned is the one that minimises the acceleration energy
    ``integral_0^t_f z''(t)^2 dt`` of each flat output among all that meet the
    eight conditions (the collective-thrust part of the energy
    ``integral (T1^2 + T2^2) dt``).

    Parameters
    ----------
    state_0 : array_like, shape (6,)
        Initial state ``(x, v_x, y, v_y, phi, omega)``.
    state_f : array_like, shape (6,)
        Final state, same layout.
    t_f : float
        Duration of the manoeuvre, > 0.
    n_basis : int, optional
        Number of monomials ``1, t, ..., t^(n_basis - 1)`` per flat output, >= 8.

    Returns
    -------
    x_poly : numpy.polynomial.Polynomial
        x(t), ``n_basis`` coefficients in powers of t.
    y_poly : numpy.polynomial.Polynomial
        y(t), ``n_basis`` coefficients in powers of t.

    Raises
    ------
    ValueError
        If ``n_basis < 8`` (fewer unknowns than conditions).
    """
    if n_basis < 8:
        raise ValueError("n_basis must be at least 8 to meet 8 boundary conditions")
    # Work in normalised time s = t / t_f on [0, 1], where the monomials are
    # well scaled; d^j z / ds^j = t_f^j d^j z / dt^j.
    scale = float(t_f) ** np.arange(4)
    flat_0 = get_flat_output_derivatives(state_0, g=g)
    flat_f = get_flat_output_derivatives(state_f, g=g)
    # Rows: d^j s^k / ds^j at s = 0 (j = 0..3), then at s = 1.
    k = np.arange(8)
    A = np.zeros((8, 8))
    falling = np.ones(8)  # k (k - 1) ... (k - j + 1)
    for j in range(4):
        A[j, j] = falling[j]
        A[4 + j] = falling
        falling = falling * (k - j)
    # Every polynomial meeting the eight conditions is the unique degree-7 one
    # plus s^4 (1 - s)^4 q(s), which has zero value and first three derivatives
    # at both ends; q is chosen to minimise the acceleration energy, a linear
    # least-squares problem (Gauss-Legendre quadrature, exact at this degree).
    # q is expanded in Legendre polynomials on [0, 1] for a well-conditioned fit.
    bubble = Polynomial([0, 0, 0, 0, 1]) * Polynomial([1, -1]) ** 4
    free = [bubble * np.polynomial.Legendre.basis(i, domain=[0, 1]).convert(kind=Polynomial)
            for i in range(n_basis - 8)]
    nodes, weights = np.polynomial.legendre.leggauss(n_basis)
    s, root_w = (nodes + 1) / 2, np.sqrt(weights / 2)
    polys = []
    for i in range(2):
        rhs = np.concatenate([flat_0[i] * scale, flat_f[i] * scale])
        poly = Polynomial(np.linalg.solve(A, rhs))
        if free:
            basis_dd = np.column_stack([f.deriv(2)(s) for f in free]) * root_w[:, None]
            q, *_ = np.linalg.lstsq(basis_dd, -poly.deriv(2)(s) * root_w, rcond=None)
            poly = poly + sum(qi * f for qi, f in zip(q, free))
        coef = np.zeros(n_basis)
        coef[:len(poly.coef)] = poly.coef
        polys.append(Polynomial(coef / float(t_f) ** np.arange(n_basis)))
    return polys[0], polys[1]


def flat_outputs_to_states_controls(x_poly, y_poly, t):
    """States and rotor thrusts implied by the flat outputs (x(t), y(t)).

    Assumes positive collective thrust, so ``phi`` lies in ``(-pi / 2, pi / 2)``
    whenever ``y'' + g > 0``.

    Parameters
    ----------
    x_poly : numpy.polynomial.Polynomial
        Horizontal position x(t).
    y_poly : numpy.polynomial.Polynomial
        Vertical position y(t).
    t : array_like, shape (n,)
        Times at which to evaluate.

    Returns
    -------
    states : numpy.ndarray, shape (n, 6)
        ``(x, v_x, y, v_y, phi, omega)`` at each time.
    controls : numpy.ndarray, shape (n, 2)
        ``(T1, T2)`` at each time.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    x, xd, xdd, xddd, xdddd = (x_poly.deriv(j)(t) for j in range(5))
    y, yd, ydd, yddd, ydddd = (y_poly.deriv(j)(t) for j in range(5))
    # The thrust vector (T1 + T2) / m * (-sin phi, cos phi) equals (x'', y'' + g).
    b = ydd + g
    phi = np.arctan2(-xdd, b)
    norm_sq = xdd ** 2 + b ** 2
    num = xdd * yddd - b * xddd          # omega = d/dt atan2(-x'', y'' + g)
    omega = num / norm_sq
    num_dot = xdd * ydddd - b * xdddd
    norm_sq_dot = 2 * (xdd * xddd + b * yddd)
    omega_dot = (num_dot * norm_sq - num * norm_sq_dot) / norm_sq ** 2
    thrust_sum = m * np.sqrt(norm_sq)
    thrust_diff = I_zz * omega_dot / l
    states = np.stack([x, xd, y, yd, phi, omega], axis=1)
    controls = np.stack([(thrust_sum - thrust_diff) / 2,
                         (thrust_sum + thrust_diff) / 2], axis=1)
    return states, controls


def dynamics_residual(x_poly, y_poly, t, h):
    """Central-difference residual of the recovered trajectory in the dynamics.

    ``(s(t + h) - s(t - h)) / (2 h) - f(s(t), u(t))`` with ``(s, u)`` from
    ``flat_outputs_to_states_controls``; it is O(h^2) exactly when the
    recovered states and controls satisfy the dynamics.

    Parameters
    ----------
    x_poly, y_poly : numpy.polynomial.Polynomial
        Flat outputs x(t), y(t).
    t : array_like, shape (n,)
        Times at which to evaluate.
    h : float
        Finite-difference step.

    Returns
    -------
    numpy.ndarray, shape (n, 6)
        Residual of each state equation at each time.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    states, controls = flat_outputs_to_states_controls(x_poly, y_poly, t)
    ahead, _ = flat_outputs_to_states_controls(x_poly, y_poly, t + h)
    behind, _ = flat_outputs_to_states_controls(x_poly, y_poly, t - h)
    return (ahead - behind) / (2 * h) - quadrotor_dynamics(states, controls)


def boundary_state_errors(x_poly, y_poly, state_0, state_f, t_f):
    """Recovered boundary states minus the requested ones.

    Parameters
    ----------
    x_poly, y_poly : numpy.polynomial.Polynomial
        Flat outputs x(t), y(t).
    state_0, state_f : array_like, shape (6,)
        Requested states at ``t = 0`` and ``t = t_f``.
    t_f : float
        Final time.

    Returns
    -------
    numpy.ndarray, shape (2, 6)
        Row 0: error at ``t = 0``; row 1: error at ``t = t_f``.
    """
    states, _ = flat_outputs_to_states_controls(x_poly, y_poly, [0.0, t_f])
    return states - np.array([state_0, state_f], dtype=float)


def simulate_open_loop(x_poly, y_poly, state_0, t_eval, rtol=1e-10, atol=1e-10):
    """Integrate the dynamics from ``state_0`` under the recovered thrusts.

    Parameters
    ----------
    x_poly, y_poly : numpy.polynomial.Polynomial
        Flat outputs whose thrusts (``flat_outputs_to_states_controls``) are
        applied open loop.
    state_0 : array_like, shape (6,)
        Initial state.
    t_eval : array_like, shape (n,)
        Increasing output times; the first is the initial time.
    rtol, atol : float, optional
        Tolerances of ``scipy.integrate.solve_ivp`` (DOP853).

    Returns
    -------
    numpy.ndarray, shape (n, 6)
        Simulated states at ``t_eval``.
    """
    t_eval = np.asarray(t_eval, dtype=float)

    def rhs(t, state):
        _, control = flat_outputs_to_states_controls(x_poly, y_poly, [t])
        return quadrotor_dynamics(state, control[0])

    sol = solve_ivp(rhs, (t_eval[0], t_eval[-1]), np.asarray(state_0, dtype=float),
                    method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol)
    return sol.y.T


def acceleration_energy(poly, t_f):
    """Exact ``integral_0^t_f z''(t)^2 dt`` of a polynomial flat output.

    Parameters
    ----------
    poly : numpy.polynomial.Polynomial
        Flat output z(t).
    t_f : float
        Upper limit of integration.

    Returns
    -------
    float
        The acceleration energy.
    """
    # Gauss-Legendre with as many nodes as coefficients is exact for z''^2.
    nodes, weights = np.polynomial.legendre.leggauss(max(len(poly.coef), 2))
    t = 0.5 * t_f * (nodes + 1)
    return float(0.5 * t_f * weights @ poly.deriv(2)(t) ** 2)


def thrust_energy(x_poly, y_poly, t_f, n_nodes=64):
    """``integral_0^t_f (T1^2 + T2^2) dt`` by Gauss-Legendre quadrature.

    Parameters
    ----------
    x_poly, y_poly : numpy.polynomial.Polynomial
        Flat outputs x(t), y(t).
    t_f : float
        Final time.
    n_nodes : int, optional
        Number of quadrature nodes.

    Returns
    -------
    float
        The energy cost of Example 2.4.5.
    """
    nodes, weights = np.polynomial.legendre.leggauss(n_nodes)
    t = 0.5 * t_f * (nodes + 1)
    _, controls = flat_outputs_to_states_controls(x_poly, y_poly, t)
    return float(0.5 * t_f * weights @ np.sum(controls ** 2, axis=1))


def minimum_acceleration_energy(derivatives_0, derivatives_f, t_f, n_basis):
    """The least ``integral_0^t_f z''(t)^2 dt`` over polynomials with ``n_basis`` coefficients
    whose value and first three derivatives are given at both ends, computed exactly.

    Independent of :func:`plan_flat_trajectory`: in normalised time s = t / t_f
    the energy is ``c^T Q c / t_f^3`` with ``Q_jk = j (j-1) k (k-1) / (j + k - 3)``
    for the monomial coefficients c, and the minimiser solves the KKT system
    of the eight linear conditions. Both are solved in rational arithmetic
    (the floats given are taken exactly), so the only rounding is the final
    conversion.

    Parameters
    ----------
    derivatives_0, derivatives_f : array_like, shape (4,)
        ``(z, z', z'', z''')`` at ``t = 0`` and at ``t = t_f``.
    t_f : float
        Duration, > 0.
    n_basis : int
        Number of coefficients, >= 8.

    Returns
    -------
    float
        The minimum acceleration energy.
    """
    from fractions import Fraction

    n, size = n_basis, n_basis + 8
    scale = [Fraction(float(t_f)) ** j for j in range(4)]
    rhs = [Fraction(float(d)) * s for d, s in zip(derivatives_0, scale)] + \
          [Fraction(float(d)) * s for d, s in zip(derivatives_f, scale)]

    def falling(k, j):
        out = 1
        for i in range(j):
            out *= k - i
        return out

    A = [[Fraction(falling(k, j) if k == j else 0) for k in range(n)] for j in range(4)] + \
        [[Fraction(falling(k, j)) for k in range(n)] for j in range(4)]
    Q = [[Fraction(j * (j - 1) * k * (k - 1), j + k - 3) if j > 1 and k > 1 else Fraction(0)
          for k in range(n)] for j in range(n)]
    # KKT: [2Q A^T; A 0] [c; lambda] = [0; rhs], by Gauss-Jordan elimination.
    K = [[2 * Q[i][k] for k in range(n)] + [A[r][i] for r in range(8)] + [Fraction(0)] for i in range(n)] + \
        [A[r] + [Fraction(0)] * 8 + [rhs[r]] for r in range(8)]
    for col in range(size):
        pivot = next(r for r in range(col, size) if K[r][col] != 0)
        K[col], K[pivot] = K[pivot], K[col]
        K[col] = [value / K[col][col] for value in K[col]]
        for r in range(size):
            if r != col and K[r][col] != 0:
                factor = K[r][col]
                K[r] = [a - factor * b for a, b in zip(K[r], K[col])]
    c = [K[i][size] for i in range(n)]
    energy = sum(c[j] * Q[j][k] * c[k] for j in range(n) for k in range(n))
    return float(energy / Fraction(float(t_f)) ** 3)
