"""Reference solution of Problem 5: single shooting for a unicycle, with JAX.

The unicycle x' = v cos(theta), y' = v sin(theta), theta' = omega drives from
x(0) = (0, 0, pi/2) to x(T) = (5, 5, pi/2) with free final time T, minimising
J = int_0^T (alpha + v^2 + omega^2) dt. With H = alpha + v^2 + omega^2 + p . f,
the necessary conditions are

    u* = (v*, omega*) = (-(p1 cos(theta) + p2 sin(theta)) / 2, -p3 / 2),
    p1' = p2' = 0,   p3' = v* (p1 sin(theta) - p2 cos(theta)),
    x(T) = xT,       H(T) = 0.

Along u*, p . f = -2 (v*^2 + omega*^2), so H = alpha - v*^2 - omega*^2: on an
extremal (H = 0 throughout, since H does not depend on t) the running cost is
the constant 2 alpha and J = 2 alpha T. The cheapest extremal is the fastest.

Importing this module switches JAX to 64-bit floats, as the notebook does:
Newton's method on the shooting map does not reach small residuals in float32.
"""
import numpy as np
import jax
import jax.numpy as jnp
from jax.experimental.ode import odeint
from scipy.integrate import simpson, solve_bvp, solve_ivp

jax.config.update("jax_enable_x64", True)

alpha = 0.25

#: Boundary states of Problem 5, (x, y, theta).
X0 = np.array([0.0, 0.0, np.pi / 2])
XT = np.array([5.0, 5.0, np.pi / 2])

#: Initial guess the starter notebook provides for (p(0), T). p2 < 0 and p3 > 0
#: make the unicycle start forwards while turning right, towards the goal, and
#: |p1| = |p3| puts the guess on the thin set of costates from which Newton's
#: method reaches the optimal (forward, S-shaped) extremal.
P0_GUESS = np.array([-1.0, -0.5, 1.0])
T_GUESS = 16.0


def unicycle_dynamics(x, u):
    """Kinematic unicycle model, dx/dt = f(x, u).

    Parameters
    ----------
    x : jax.Array, shape (3,)
        State (x, y, theta): position and heading.
    u : jax.Array, shape (2,)
        Control (v, omega): forward and angular velocity.

    Returns
    -------
    jax.Array, shape (3,)
        dx/dt = (v cos(theta), v sin(theta), omega).
    """
    return jnp.array([u[0] * jnp.cos(x[2]), u[0] * jnp.sin(x[2]), u[1]])


def hamiltonian(x, p, u):
    """Hamiltonian H = alpha + v^2 + omega^2 + p . f(x, u) of Problem 5.

    Parameters
    ----------
    x : jax.Array, shape (3,)
        State (x, y, theta).
    p : jax.Array, shape (3,)
        Costate (p1, p2, p3).
    u : jax.Array, shape (2,)
        Control (v, omega).

    Returns
    -------
    jax.Array, shape ()
        The value of the Hamiltonian.
    """
    u = jnp.asarray(u)
    return alpha + jnp.sum(u ** 2) + jnp.dot(jnp.asarray(p), unicycle_dynamics(x, u))


def optimal_control(x, p):
    """Control that minimises the Hamiltonian for given state and costate.

    Parameters
    ----------
    x : jax.Array, shape (3,)
        State (x, y, theta).
    p : jax.Array, shape (3,)
        Costate (p1, p2, p3).

    Returns
    -------
    jax.Array, shape (2,)
        u* = (v*, omega*), the minimiser of ``hamiltonian(x, p, u)`` over u.
    """
    # H is a convex quadratic in u: dH/du = 0 gives its global minimiser.
    return jnp.array([-(p[0] * jnp.cos(x[2]) + p[1] * jnp.sin(x[2])) / 2, -p[2] / 2])


def noc_ode(x_and_p, t):
    """Right-hand side of the necessary conditions, in the form odeint expects.

    Parameters
    ----------
    x_and_p : tuple of jax.Array
        The pair (x, p): state (x, y, theta), shape (3,), and costate
        (p1, p2, p3), shape (3,).
    t : float
        Time (unused: the system is autonomous).

    Returns
    -------
    tuple of jax.Array
        (dx/dt, dp/dt), each shape (3,), with the control u* = optimal_control(x, p)
        substituted: dx/dt = dH/dp and dp/dt = -dH/dx.
    """
    x, p = x_and_p
    u = optimal_control(x, p)
    dp = jnp.array([0.0, 0.0, u[0] * (p[0] * jnp.sin(x[2]) - p[1] * jnp.cos(x[2]))])
    return unicycle_dynamics(x, u), dp


def noc_trajectories(x0, p0, T, N=20):
    """Integrate the necessary conditions forward from (x(0), p(0)) = (x0, p0).

    Parameters
    ----------
    x0 : jax.Array, shape (3,)
        Initial state.
    p0 : jax.Array, shape (3,)
        Initial costate.
    T : float
        Final time, T > 0.
    N : int, optional
        Number of equally spaced sample times in [0, T], both ends included.

    Notes
    -----
    Integrate accurately: odeint at its default tolerances (rtol = atol =
    1.4e-8), or at rtol = atol = 1e-6 at the loosest. The shooting map
    magnifies integration errors: an error in (x, p) made early grows up to
    1600-fold by t = T on the optimal extremal (of the order of e^(T/2), see
    "The initial guess" in the notebook), so odeint at 1e-6 already leaves a
    boundary residual of 4e-4 when recomputed accurately, and moves the
    solution (p(0), T) by 1.5e-4.
    The grader accepts a (p(0), T) within 5e-3 of a true extremal (fixed-step
    RK4 with one step per output interval lands 1.6e-3 away, odeint at 1e-4
    7e-3 away).

    Returns
    -------
    ts : jax.Array, shape (N,)
        Sample times, ``jnp.linspace(0, T, N)``.
    xs : jax.Array, shape (N, 3)
        States at the sample times.
    us : jax.Array, shape (N, 2)
        Optimal controls u* at the sample times.
    ps : jax.Array, shape (N, 3)
        Costates at the sample times.
    """
    ts = jnp.linspace(0.0, T, N)
    xs, ps = odeint(noc_ode, (jnp.asarray(x0, dtype=float), jnp.asarray(p0, dtype=float)), ts)
    us = jax.vmap(optimal_control)(xs, ps)
    return ts, xs, us, ps


def boundary_residual(p0, T, x0, xT):
    """Terminal boundary conditions violated by shooting with (p(0), T) = (p0, T).

    Parameters
    ----------
    p0 : jax.Array, shape (3,)
        Guess of the initial costate.
    T : float
        Guess of the final time, T > 0.
    x0 : jax.Array, shape (3,)
        Initial state.
    xT : jax.Array, shape (3,)
        Target final state.

    Returns
    -------
    jax.Array, shape (4,)
        (x(T) - xT, y(T) - yT, theta(T) - thetaT, H(T)): the three final-state
        errors, then the Hamiltonian at t = T with u = u*(T) (the free-final-time
        condition is H(T) = 0); all zero at a solution. Each component may
        have the opposite sign (xT - x(T), -H(T)...), and the heading error
        may differ by a multiple of 2 pi: Newton's method finds the same roots.
        Any other multiple of H(T) is not accepted.
    """
    ts, xs, us, ps = noc_trajectories(x0, p0, T)
    return jnp.append(xs[-1] - jnp.asarray(xT), hamiltonian(xs[-1], ps[-1], us[-1]))


def newton_step(p0, T, x0, xT):
    """One Newton-Raphson step on ``boundary_residual`` in the unknowns (p(0), T).

    Parameters
    ----------
    p0 : jax.Array, shape (3,)
        Current guess of the initial costate.
    T : float
        Current guess of the final time.
    x0 : jax.Array, shape (3,)
        Initial state.
    xT : jax.Array, shape (3,)
        Target final state.

    Returns
    -------
    p0 : jax.Array, shape (3,)
        Updated initial costate.
    T : jax.Array, shape ()
        Updated final time.
    """
    def residual(z):
        return boundary_residual(z[:3], z[3], x0, xT)

    z = jnp.append(jnp.asarray(p0, dtype=float), T)
    # odeint only defines reverse-mode derivatives: jax.jacrev works, jax.jacfwd does not.
    z = z - jnp.linalg.solve(jax.jacrev(residual)(z), residual(z))
    return z[:3], z[3]


def single_shooting(p0, T, x0, xT, max_iters=10, tol=1e-4):
    """Solve the boundary conditions by Newton's method from the guess (p0, T).

    Takes Newton steps until the norm of ``boundary_residual`` falls below
    `tol`, at most `max_iters` of them, and prints the progress of each.

    Parameters
    ----------
    p0 : jax.Array, shape (3,)
        Initial guess of the initial costate.
    T : float
        Initial guess of the final time.
    x0 : jax.Array, shape (3,)
        Initial state.
    xT : jax.Array, shape (3,)
        Target final state.
    max_iters : int, optional
        Largest number of Newton steps.
    tol : float, optional
        Tolerance on the 2-norm of the boundary residual.

    Returns
    -------
    p0 : jax.Array, shape (3,)
        Initial costate after the last step.
    T : jax.Array, shape ()
        Final time after the last step.
    """
    for k in range(max_iters):
        p0, T = newton_step(p0, T, x0, xT)
        error = float(jnp.linalg.norm(boundary_residual(p0, T, x0, xT)))
        print(f"Newton step {k + 1}: T = {float(T):.6f}, |residual| = {error:.2e}")
        if error < tol:
            return p0, T
        if not np.isfinite(error):
            break
    print("single_shooting did not converge: try another initial guess.")
    return p0, T


#: Where the grader looks for extremals: 0 < T <= T_LARGEST and |p(0)| <= P_LARGEST. Every
#: extremal of this problem found from guesses like the notebook's lies far inside (T from 15.7
#: to a few tens, |p(0)| about 1); outside, integrating costs more the farther out (minutes at
#: |p(0)| = 100, T = 1000) and tells nothing.
T_LARGEST = 1000.0
P_LARGEST = 100.0
#: Largest distance |(p0, T) - (p0*, T*)| (2-norm) of a student's shooting result from the true
#: extremal (p0*, T*) nearby: odeint at rtol = atol = 1e-6 lands 1.5e-4 away, fixed-step RK4 with
#: one step per output interval (N = 20) 1.6e-3, odeint at 1e-4 7e-3, at 1e-3 3.5e-2.
EXTREMAL_DISTANCE = 5e-3


def shooting_for_grading(p0, T, x0, xT, max_iters, tol, T_largest, p_largest):
    """The given ``single_shooting``'s Newton loop, silent, stopping as soon as an iterate is far
    from every extremal (before integrating there, which could take hours).

    Run by the grader in the student's namespace, on the student's ``newton_step``
    and ``boundary_residual``.

    Parameters
    ----------
    p0 : array_like, shape (3,)
        Initial guess of the initial costate.
    T : float
        Initial guess of the final time.
    x0, xT : array_like, shape (3,)
        Initial and target final states.
    max_iters : int
        Largest number of Newton steps.
    tol : float
        Tolerance on the 2-norm of the boundary residual.
    T_largest, p_largest : float
        An iterate must keep 0 < T <= T_largest and every |p_i(0)| <= p_largest
        (the grader passes ``T_LARGEST`` and ``P_LARGEST``).

    Returns
    -------
    p0 : array_like, shape (3,)
        Initial costate after the last step.
    T : float or array_like, shape ()
        Final time after the last step.

    Raises
    ------
    RuntimeError
        When a Newton step leaves that region (NaN included).
    """
    for k in range(max_iters):
        p0, T = newton_step(p0, T, x0, xT)
        costate, final_time = [float(c) for c in jnp.ravel(jnp.asarray(p0))], float(T)
        if not (0 < final_time <= T_largest and len(costate) == 3 and all(abs(c) <= p_largest for c in costate)):
            where = ", ".join(f"{c:.3g}" for c in costate)
            raise RuntimeError(f"Newton step {k + 1} went to T = {final_time:.3g}, p(0) = ({where}), outside "
                               f"the region where this problem's extremals are looked for (0 < T <= {T_largest:g}, "
                               f"|p_i(0)| <= {p_largest:g}); stopped there")
        error = float(jnp.linalg.norm(boundary_residual(p0, T, x0, xT)))
        if not error >= tol:  # converged, or NaN
            break
    return p0, T


def newton_system(p0, T, x0, xT):
    """The boundary residual at (p(0), T) and its Jacobian, of the ``boundary_residual`` in scope.

    Run by the grader in the student's namespace, to check the student's
    ``newton_step`` against their own residual when it cannot be checked
    against the reference's (a residual of their own integrator, differentiated
    in forward mode, which odeint does not have).

    Parameters
    ----------
    p0 : array_like, shape (3,)
    T : float
    x0, xT : array_like, shape (3,)

    Returns
    -------
    residual : jax.Array, shape (4,)
    jacobian : jax.Array, shape (4, 4)
        d residual / d (p(0), T), by reverse mode, or forward mode where reverse fails.
    """
    def residual(z):
        return boundary_residual(z[:3], z[3], x0, xT)

    z = jnp.append(jnp.asarray(p0, dtype=float), T)
    try:
        jacobian = jax.jacrev(residual)(z)
    except Exception:  # a residual that only forward mode differentiates
        jacobian = jax.jacfwd(residual)(z)
    return residual(z), jacobian


def far_from_extremals(p0, T, x0, xT):
    """Why (p(0), T) cannot be near any extremal, found without integrating; None when it may be.

    On an extremal H = alpha - v*^2 - omega*^2 vanishes at all times, so
    |v*| <= sqrt(alpha): reaching xT takes T >= |xT - x0| / sqrt(alpha)
    (positions only), and H(0), known from p(0) and x0 alone, is 0.

    Parameters
    ----------
    p0 : numpy.ndarray, shape (3,)
    T : float
    x0, xT : array_like, shape (3,)

    Returns
    -------
    str or None
    """
    p0, x0, xT = (np.asarray(a, dtype=float) for a in (p0, x0, xT))
    if not (np.all(np.isfinite(p0)) and np.isfinite(T)):
        return "it is not finite"
    shortest = np.hypot(*(xT[:2] - x0[:2])) / np.sqrt(alpha)
    if T < 0.99 * shortest:
        return (f"T = {T:.4g} is shorter than any extremal's: H = 0 along an extremal gives "
                f"v^2 + omega^2 = alpha, so |v| <= {np.sqrt(alpha):g} and T >= {shortest:.4g}")
    if T > T_LARGEST or np.max(np.abs(p0)) > P_LARGEST:
        return (f"it is outside the region where this problem's extremals are looked for "
                f"(T <= {T_LARGEST:g}, |p_i(0)| <= {P_LARGEST:g})")
    v, omega = -(p0[0] * np.cos(x0[2]) + p0[1] * np.sin(x0[2])) / 2, -p0[2] / 2
    if abs(alpha - v**2 - omega**2) > 0.05:
        return f"H(0) = {alpha - v**2 - omega**2:.3g} there, but H = 0 at all times along an extremal"
    return None


def nearby_extremal(p0, T, x0, xT, steps=4, tol=1e-9):
    """The extremal that Newton's method on ``shooting_residual`` reaches from (p(0), T), if it does.

    :func:`shooting_jacobian` gives the Jacobian; the residual is accurate to
    about 1e-9, so the steps converge (linearly, fast) to a true extremal.

    Parameters
    ----------
    p0 : array_like, shape (3,)
    T : float
    x0, xT : array_like, shape (3,)
    steps : int, optional
        Most Newton steps taken.
    tol : float, optional
        Residual 2-norm below which the extremal is reached.

    Returns
    -------
    numpy.ndarray, shape (4,) or None
        (p0*, T*), or None when the steps do not reach a residual below ``tol``.
    """
    z = np.r_[np.asarray(p0, dtype=float), float(T)]

    def residual(z):
        return shooting_residual(z[:3], z[3], x0, xT)

    for _ in range(steps):
        r = residual(z)
        if np.linalg.norm(r) < tol:
            return z
        jacobian = shooting_jacobian(z[:3], z[3], x0, xT)
        try:
            z = z - np.linalg.solve(jacobian, r)
        except np.linalg.LinAlgError:
            return None
        if not (np.all(np.isfinite(z)) and z[3] > 0):
            return None
    return z if np.linalg.norm(residual(z)) < tol else None


def trajectory_cost(ts, us):
    """Cost J = int (alpha + v^2 + omega^2) dt of sampled controls (Simpson's rule).

    Parameters
    ----------
    ts : array_like, shape (N,)
        Sample times, increasing (use many, e.g. N = 401, for accuracy).
    us : array_like, shape (N, 2)
        Controls (v, omega) at the sample times.

    Returns
    -------
    float
        The cost J.
    """
    us = np.asarray(us)
    return float(simpson(alpha + np.sum(us**2, axis=1), x=np.asarray(ts)))


def _noc_rhs(z):
    """Necessary conditions in numpy, z = (x, y, theta, p1, p2, p3) of shape (6,) or (6, m)."""
    theta, p1, p2, p3 = z[2], z[3], z[4], z[5]
    v, omega = -(p1 * np.cos(theta) + p2 * np.sin(theta)) / 2, -p3 / 2
    zero = np.zeros_like(theta)
    return np.stack([v * np.cos(theta), v * np.sin(theta), omega,
                     zero, zero, v * (p1 * np.sin(theta) - p2 * np.cos(theta))])


def shooting_residual(p0, T, x0, xT):
    """The boundary residual of ``boundary_residual``, integrated accurately with scipy.

    Independent of the JAX code: DOP853 at rtol = atol = 1e-12 on the numpy
    form of the necessary conditions, to check a (p(0), T) found with any
    integrator. At the solution found with odeint's default tolerances its norm
    is about 4e-6, not zero: that is odeint's own error. The grader checks
    students' shooting results with it: it needs neither JAX nor their code.

    Parameters
    ----------
    p0 : array_like, shape (3,)
        Initial costate.
    T : float
        Final time, T > 0.
    x0, xT : array_like, shape (3,)
        Initial and target final states.

    Returns
    -------
    numpy.ndarray, shape (4,)
        (x(T) - xT, H(T)) with H(T) = alpha - v*(T)^2 - omega*(T)^2.
    """
    z = solve_ivp(lambda t, z: _noc_rhs(z), (0.0, float(T)), np.r_[x0, p0], method="DOP853",
                  rtol=1e-12, atol=1e-12).y[:, -1]
    v, omega = -(z[3] * np.cos(z[2]) + z[4] * np.sin(z[2])) / 2, -z[5] / 2
    return np.r_[z[:3] - np.asarray(xT, dtype=float), alpha - v**2 - omega**2]


def solve_with_bvp(x0, xT, p0, T, N=20, tol=1e-9):
    """Solve the same necessary conditions with scipy's collocation solver.

    Independent of the shooting code: the time is scaled to tau = t / T in [0, 1]
    with T an unknown parameter, dz/dtau = T g(z) for z = (x, p), and the seven
    conditions x(0) = x0, x(1) = xT, H(1) = alpha - v*^2 - omega*^2 = 0 fix the
    six boundary values and T. The initial mesh is the trajectory obtained by
    integrating from (x0, p0) over [0, T] (what single shooting's first
    iterate sees).

    Parameters
    ----------
    x0, xT : array_like, shape (3,)
        Initial and target final states.
    p0 : array_like, shape (3,)
        Guess of the initial costate.
    T : float
        Guess of the final time.
    N : int, optional
        Number of equally spaced output times in [0, T*].
    tol : float, optional
        Residual tolerance passed to ``scipy.integrate.solve_bvp``.

    Returns
    -------
    ts : numpy.ndarray, shape (N,)
        Output times, ``linspace(0, T*, N)`` with T* the solved final time.
    xs : numpy.ndarray, shape (N, 3)
        States.
    us : numpy.ndarray, shape (N, 2)
        Optimal controls.
    ps : numpy.ndarray, shape (N, 3)
        Costates.

    Raises
    ------
    RuntimeError
        If ``solve_bvp`` does not converge.
    """
    x0, xT = np.asarray(x0, dtype=float), np.asarray(xT, dtype=float)

    def bcs(za, zb, params):
        vb = -(zb[3] * np.cos(zb[2]) + zb[4] * np.sin(zb[2])) / 2
        return np.r_[za[:3] - x0, zb[:3] - xT, alpha - vb**2 - zb[5]**2 / 4]

    tau = np.linspace(0.0, 1.0, 101)
    z_guess = solve_ivp(lambda t, z: _noc_rhs(z), (0.0, T), np.r_[x0, p0], t_eval=T * tau,
                        rtol=1e-10, atol=1e-10).y
    sol = solve_bvp(lambda tau, z, params: params[0] * _noc_rhs(z), bcs, tau, z_guess,
                    p=[T], tol=tol, max_nodes=100000)
    if not sol.success:
        raise RuntimeError(f"solve_bvp did not converge: {sol.message}")
    T_star = sol.p[0]
    z = sol.sol(np.linspace(0.0, 1.0, N))
    us = np.stack([-(z[3] * np.cos(z[2]) + z[4] * np.sin(z[2])) / 2, -z[5] / 2], axis=1)
    return np.linspace(0.0, T_star, N), z[:3].T, us, z[3:].T


def shooting_jacobian(p0, T, x0, xT, h=1e-6):
    """The Jacobian of :func:`shooting_residual` with respect to (p(0), T), by central differences.

    The residual is accurate to about 1e-9, so with the step 1e-6 each entry is
    accurate to about 1e-3.

    Parameters
    ----------
    p0 : array_like, shape (3,)
    T : float
    x0, xT : array_like, shape (3,)
    h : float, optional
        Difference step.

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        d residual / d (p(0), T), one column per unknown.
    """
    z = np.r_[np.asarray(p0, dtype=float), float(T)]

    def residual(z):
        return shooting_residual(z[:3], z[3], x0, xT)

    return np.stack([(residual(z + h * e) - residual(z - h * e)) / (2 * h) for e in np.eye(4)], axis=1)
