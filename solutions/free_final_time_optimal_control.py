"""Reference solution of Example 2.2.1: the double integrator with free final time.

Minimise J = alpha t_f^2 / 2 + int_0^t_f beta u^2 / 2 dt for xddot = u from
x(0) = 10, xdot(0) = 0 to x(t_f) = 0, xdot(t_f) = 0. With tau = t / t_f the
problem has the fixed horizon [0, 1] and the unknowns z = (x1, x2, p1, p2, t_f),
where t_f is a state with zero dynamics.
"""
import numpy as np
from scipy.integrate import solve_bvp


def free_final_time_double_integrator(t, z, β=1):
    """Time-scaled necessary conditions of Example 2.2.1, dz/dtau.

    With tau = t / t_f in [0, 1] and u = -p2 / beta (minimiser of the
    Hamiltonian), the state x = (x1, x2), the costate p = (p1, p2) and the
    final time t_f evolve as dz/dtau = t_f * (x2, u, 0, -p1, 0) up to the zero
    dynamics of t_f itself.

    Parameters
    ----------
    t : float or numpy.ndarray
        Scaled time tau, shape () or (m,) (unused: the system is autonomous).
    z : numpy.ndarray
        z = (x1, x2, p1, p2, t_f), shape (5,) or (5, m).
    β : float
        Weight beta of the control effort.

    Returns
    -------
    numpy.ndarray
        dz/dtau, the same shape as `z`.
    """
    x1, x2, p1, p2, r = z
    u = -p2 / β
    return np.stack([r * x2, r * u, np.zeros_like(p1), -r * p1, np.zeros_like(r)])


def free_final_time_double_integrator_bcs(z0, zf, α=1, β=1):
    """Boundary conditions of the time-scaled Example 2.2.1, as residuals.

    x1(0) = 10, x2(0) = 0, x1(1) = 0, x2(1) = 0, and the free-final-time
    condition H(t_f) + alpha t_f = 0 with the (unscaled) Hamiltonian
    H = beta u^2 / 2 + p1 x2 + p2 u evaluated at tau = 1, u = -p2 / beta.

    Parameters
    ----------
    z0 : numpy.ndarray
        z(tau = 0) = (x1, x2, p1, p2, t_f), shape (5,).
    zf : numpy.ndarray
        z(tau = 1), shape (5,).
    α : float
        Weight alpha of the final time.
    β : float
        Weight beta of the control effort.

    Returns
    -------
    numpy.ndarray
        The five residuals, shape (5,); all zero at a solution.
    """
    x1f, x2f, p1f, p2f, rf = zf
    uf = -p2f / β
    hamiltonian_f = 0.5 * β * uf**2 + p1f * x2f + p2f * uf
    return np.array([z0[0] - 10, z0[1], x1f, x2f, hamiltonian_f + α * rf])


def closed_form_final_time(alpha=1, beta=1):
    """Optimal final time of Example 2.2.1, t_f = (1800 beta / alpha)^(1/5).

    For a fixed horizon T the minimum-effort transfer of the double integrator
    from (10, 0) to (0, 0) is the cubic x(t) = 10 - 30 t^2 / T^2 + 20 t^3 / T^3
    (u = x'' linear in t, four boundary conditions), whose effort is
    int_0^T u^2 dt = 1200 / T^3. So J(T) = alpha T^2 / 2 + 600 beta / T^3, and
    dJ/dT = alpha T - 1800 beta / T^4 = 0 gives T^5 = 1800 beta / alpha. (The
    same T solves H(T) + alpha T = 0, since H = -beta u(T)^2 / 2 = -1800 beta / T^4.)

    Parameters
    ----------
    alpha, beta : float or numpy.ndarray
        Positive weights of the final time and of the control effort.

    Returns
    -------
    float or numpy.ndarray
        t_f, the broadcast shape of the arguments.
    """
    return (1800.0 * np.asarray(beta, dtype=float) / alpha) ** 0.2


def analytic_solution(tau, alpha=1, beta=1):
    """Closed-form solution z(tau) of the time-scaled Example 2.2.1.

    With T = closed_form_final_time(alpha, beta) and t = tau T: x1 = 10 - 30 t^2 / T^2
    + 20 t^3 / T^3, x2 = x1', u = -60 / T^2 + 120 t / T^3, p2 = -beta u and p1 the
    constant -p2' = 120 beta / T^3.

    Parameters
    ----------
    tau : numpy.ndarray
        Scaled times in [0, 1], shape (m,).
    alpha, beta : float
        Positive weights of the final time and of the control effort.

    Returns
    -------
    numpy.ndarray
        z = (x1, x2, p1, p2, t_f) at `tau`, shape (5, m).
    """
    T = closed_form_final_time(alpha, beta)
    t = np.asarray(tau, dtype=float) * T
    x1 = 10 - 30 * t**2 / T**2 + 20 * t**3 / T**3
    x2 = -60 * t / T**2 + 60 * t**2 / T**3
    u = -60 / T**2 + 120 * t / T**3
    p1 = np.full_like(t, 120 * beta / T**3)
    return np.stack([x1, x2, p1, -beta * u, np.full_like(t, T)])


def initial_guess(tau, t_f=5.0):
    """Rough initial guess of z(tau) for solve_bvp: a straight line in x1, t_f = `t_f`.

    Parameters
    ----------
    tau : numpy.ndarray
        Mesh of scaled times in [0, 1], shape (m,).
    t_f : float
        Guess of the final time.

    Returns
    -------
    numpy.ndarray
        Guess of z = (x1, x2, p1, p2, t_f), shape (5, m).
    """
    z = np.zeros((5, tau.size))
    z[0] = 10 * (1 - tau)
    z[1] = -10 / t_f
    z[2] = 1.0
    z[4] = t_f
    return z


def solve(alpha=1, beta=1, n_mesh=11, t_f_guess=5.0, tol=1e-6):
    """Solve the time-scaled Example 2.2.1 with scipy.integrate.solve_bvp.

    Parameters
    ----------
    alpha, beta : float
        Positive weights of the final time and of the control effort.
    n_mesh : int
        Number of points of the initial mesh on [0, 1].
    t_f_guess : float
        Final time of the initial guess.
    tol : float
        Tolerance passed to solve_bvp.

    Returns
    -------
    scipy.optimize.OptimizeResult
        solve_bvp's result; ``sol.y[4, 0]`` is t_f and ``sol.sol(tau)`` the
        interpolated z(tau), shape (5, m).
    """
    tau = np.linspace(0.0, 1.0, n_mesh)
    return solve_bvp(
        lambda t, z: free_final_time_double_integrator(t, z, β=beta),
        lambda z0, zf: free_final_time_double_integrator_bcs(z0, zf, α=alpha, β=beta),
        tau, initial_guess(tau, t_f_guess), tol=tol)


def solution_on_mesh(alpha=1, beta=1):
    """The mesh and values of the solution that :func:`solve` finds; NaN when solve_bvp does not converge.

    The grader runs this in the student's namespace, so that it solves with
    the student's dynamics and boundary conditions, and checks the values it
    returns itself (boundary conditions, the closed-form solution).

    Parameters
    ----------
    alpha, beta : float
        Positive weights of the final time and of the control effort.

    Returns
    -------
    tau : numpy.ndarray, shape (m,)
        solve_bvp's final mesh on [0, 1].
    z : numpy.ndarray, shape (5, m)
        z = (x1, x2, p1, p2, t_f) there.
    """
    sol = solve(alpha, beta)
    if not sol.success:
        return np.full(1, np.nan), np.full((5, 1), np.nan)
    return sol.x, sol.y
