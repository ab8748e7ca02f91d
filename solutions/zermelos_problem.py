"""Reference solutions for ``ch02/zermelos_problem.ipynb`` (Example 2.3.1).

A boat crosses a river from ``(0, 0)`` to ``(M, l)`` in a fixed time ``t_f``,
steering its heading ``u`` at constant speed ``v`` while the current ``flow(y)``
pushes it downstream. Minimising the control effort, discretised with forward
Euler on ``N`` steps of length ``h = t_f / N``, gives the nonlinear program

    minimise   sum_i h u_i^2
    subject to x_{i+1} = x_i + h (v cos u_i + flow(y_i)),
               y_{i+1} = y_i + h v sin u_i,
               (x_0, y_0) = (0, 0),  (x_N, y_N) = (M, l),
               0 <= x_i <= M,  0 <= y_i <= l,  |u_i| <= u_max,

solved here by direct collocation (states and controls are unknowns) and by
direct shooting (controls only; states by the Euler recursion), both with
SLSQP and analytic Jacobians.

The two graded functions use only the notebook's names (``np``, ``minimize``,
``Bounds``, ``M``, ``v``, ``l``, ``flow``). The other public functions
(``euler_rollout``, ``discrete_cost``, ``dynamics_residual``,
``feasibility_report``) are for the tests and the grader.
"""
import numpy as np
from scipy.optimize import Bounds, minimize

M = 10
v = 1
l = 5


def flow(y):
    """Speed of the river current, along x, at the cross-river position y.

    Parameters
    ----------
    y : float or numpy.ndarray
        Cross-river coordinate(s), between 0 and ``l``.

    Returns
    -------
    float or numpy.ndarray
        Current speed, same shape as ``y``: zero at the banks, 0.35 mid-river.
    """
    return 0.35 / (l**2 / 4) * y * (l - y)


def zermelo_direct_collocation(t_f, N, u_max=1.0, z0=None, verbose=True):
    """Solve the Euler-discretised Zermelo problem by direct collocation.

    The decision vector is ``z = (x_0, ..., x_N, y_0, ..., y_N, u_0, ...,
    u_{N-1})``. The cost ``sum_i h u_i^2`` (``h = t_f / N``) is minimised with
    SLSQP subject to the forward-Euler dynamics and the boundary conditions
    ``(x_0, y_0) = (0, 0)``, ``(x_N, y_N) = (M, l)`` as equality constraints,
    and the bounds ``0 <= x_i <= M``, ``0 <= y_i <= l``, ``|u_i| <= u_max``.

    Parameters
    ----------
    t_f : float
        Final time (fixed).
    N : int
        Number of Euler steps.
    u_max : float, optional
        Bound on the magnitude of the heading angle, in radians.
    z0 : numpy.ndarray, shape (3 * N + 2,), optional
        Initial guess for ``z`` (warm start). When None, the states start
        evenly spaced on the straight line from ``(0, 0)`` to ``(M, l)`` and
        every heading at ``arcsin(l / (v t_f))`` (the constant heading that
        crosses the river's width in time ``t_f``), clipped to
        ``[-u_max, u_max]``.
    verbose : bool, optional
        Print the solver's message and the final cost.

    Returns
    -------
    x : numpy.ndarray, shape (N + 1,)
        Along-river positions ``x_0, ..., x_N``.
    y : numpy.ndarray, shape (N + 1,)
        Cross-river positions ``y_0, ..., y_N``.
    u : numpy.ndarray, shape (N,)
        Headings ``u_0, ..., u_{N-1}``.
    """
    h = t_f / N
    # flow is treated as a black box: its derivative is a central difference.
    eps = 1e-6
    dflow = lambda y: (flow(y + eps) - flow(y - eps)) / (2 * eps)
    split = lambda z: (z[:N + 1], z[N + 1:2 * N + 2], z[2 * N + 2:])

    def cost(z):
        return h * np.sum(split(z)[2] ** 2)

    def cost_grad(z):
        grad = np.zeros_like(z)
        grad[2 * N + 2:] = 2 * h * split(z)[2]
        return grad

    def constraints(z):
        x, y, u = split(z)
        return np.concatenate([
            x[1:] - x[:-1] - h * (v * np.cos(u) + flow(y[:-1])),
            y[1:] - y[:-1] - h * v * np.sin(u),
            [x[0], y[0], x[N] - M, y[N] - l],
        ])

    # Forward difference operator: (D s)_i = s_{i+1} - s_i.
    D = np.eye(N, N + 1, 1) - np.eye(N, N + 1)
    first, last = np.eye(N + 1)[0], np.eye(N + 1)[N]
    zero_s = np.zeros((N, N + 1))

    def constraints_jac(z):
        x, y, u = split(z)
        dx_dyn_dy = -h * np.eye(N, N + 1) * dflow(y)
        return np.block([
            [D, dx_dyn_dy, np.diag(h * v * np.sin(u))],
            [zero_s, D, np.diag(-h * v * np.cos(u))],
            [np.vstack([first, 0 * first, last, 0 * last]),
             np.vstack([0 * first, first, 0 * last, last]),
             np.zeros((4, N))],
        ])

    if z0 is None:
        heading = np.clip(np.arcsin(min(1.0, l / (v * t_f))), -u_max, u_max)
        z0 = np.concatenate([np.linspace(0, M, N + 1), np.linspace(0, l, N + 1),
                             np.full(N, heading)])
    # Box bounds on the interior states only: bounding the endpoints as well
    # would duplicate the boundary conditions and make the constraints degenerate.
    inner = lambda b, end: np.concatenate([[end], b * np.ones(N - 1), [end]])
    bounds = Bounds(
        np.concatenate([inner(0, -np.inf), inner(0, -np.inf), -u_max * np.ones(N)]),
        np.concatenate([inner(M, np.inf), inner(l, np.inf), u_max * np.ones(N)]),
    )
    result = minimize(cost, z0, jac=cost_grad, method="SLSQP", bounds=bounds,
                      constraints={"type": "eq", "fun": constraints, "jac": constraints_jac},
                      options={"maxiter": 1000, "ftol": 1e-10})
    if verbose:
        print(f"direct collocation: {result.message} ({result.nit} iterations), "
              f"cost = {result.fun:.6f}")
    return split(result.x)


def zermelo_direct_shooting(t_f, N, u_max=1.0, u0=None, verbose=True):
    """Solve the Euler-discretised Zermelo problem by direct shooting.

    Only the headings ``u_0, ..., u_{N-1}`` are decision variables; the states
    follow from ``(x_0, y_0) = (0, 0)`` by the forward-Euler recursion. The
    cost ``sum_i h u_i^2`` (``h = t_f / N``) is minimised with SLSQP subject to
    the terminal condition ``(x_N, y_N) = (M, l)``, the state bounds
    ``0 <= x_i <= M``, ``0 <= y_i <= l`` and ``|u_i| <= u_max``.

    Parameters
    ----------
    t_f : float
        Final time (fixed).
    N : int
        Number of Euler steps.
    u_max : float, optional
        Bound on the magnitude of the heading angle, in radians.
    u0 : numpy.ndarray, shape (N,), optional
        Initial guess for the headings (warm start). When None, every heading
        at ``arcsin(l / (v t_f))`` (the constant heading that crosses the
        river's width in time ``t_f``), clipped to ``[-u_max, u_max]``.
    verbose : bool, optional
        Print the solver's message and the final cost.

    Returns
    -------
    u : numpy.ndarray, shape (N,)
        Headings ``u_0, ..., u_{N-1}``.
    """
    h = t_f / N
    eps = 1e-6
    dflow = lambda y: (flow(y + eps) - flow(y - eps)) / (2 * eps)
    # strictly_lower[k, j] = 1 when step j comes before state k (j < k).
    strictly_lower = np.tri(N + 1, N, -1)

    def rollout(u):
        """States (x, y), shape (N + 1,) each, and their Jacobians (N + 1, N)."""
        # y_i does not depend on x, so both recursions are cumulative sums.
        y = np.concatenate([[0.0], np.cumsum(h * v * np.sin(u))])
        x = np.concatenate([[0.0], np.cumsum(h * (v * np.cos(u) + flow(y[:-1])))])
        # S[k] = sum_{i<k} h flow'(y_i): how far y_i's sensitivity leaks into x_k.
        S = np.concatenate([[0.0], np.cumsum(h * dflow(y[:-1]))])
        dy = strictly_lower * (h * v * np.cos(u))
        dx = strictly_lower * (-h * v * np.sin(u)) + dy * (S[:, None] - S[None, 1:])
        return x, y, dx, dy

    def cost(u):
        return h * np.sum(u ** 2)

    def cost_grad(u):
        return 2 * h * u

    def terminal(u):
        x, y, _, _ = rollout(u)
        return np.array([x[N] - M, y[N] - l])

    def terminal_jac(u):
        _, _, dx, dy = rollout(u)
        return np.vstack([dx[N], dy[N]])

    # Bounds on the intermediate states; x_N, y_N are fixed by the equality.
    def state_bounds(u):
        x, y, _, _ = rollout(u)
        x, y = x[1:N], y[1:N]
        return np.concatenate([x, M - x, y, l - y])

    def state_bounds_jac(u):
        _, _, dx, dy = rollout(u)
        dx, dy = dx[1:N], dy[1:N]
        return np.vstack([dx, -dx, dy, -dy])

    if u0 is None:
        heading = np.clip(np.arcsin(min(1.0, l / (v * t_f))), -u_max, u_max)
        u0 = np.full(N, heading)
    result = minimize(cost, u0, jac=cost_grad, method="SLSQP",
                      bounds=Bounds(-u_max * np.ones(N), u_max * np.ones(N)),
                      constraints=[{"type": "eq", "fun": terminal, "jac": terminal_jac},
                                   {"type": "ineq", "fun": state_bounds, "jac": state_bounds_jac}],
                      options={"maxiter": 1000, "ftol": 1e-10})
    if verbose:
        print(f"direct shooting: {result.message} ({result.nit} iterations), "
              f"cost = {result.fun:.6f}")
    return result.x


def euler_rollout(u, t_f, x0=0.0, y0=0.0):
    """Forward-Euler states driven by the headings u.

    Parameters
    ----------
    u : array_like, shape (N,)
        Headings ``u_0, ..., u_{N-1}``.
    t_f : float
        Final time; the step is ``h = t_f / N``.
    x0, y0 : float, optional
        Initial position.

    Returns
    -------
    x : numpy.ndarray, shape (N + 1,)
        Along-river positions.
    y : numpy.ndarray, shape (N + 1,)
        Cross-river positions.
    """
    u = np.asarray(u, dtype=float)
    h = t_f / u.size
    # y does not depend on x: both recursions are cumulative sums, y's first.
    y = y0 + np.concatenate([[0.0], np.cumsum(h * v * np.sin(u))])
    x = x0 + np.concatenate([[0.0], np.cumsum(h * (v * np.cos(u) + flow(y[:-1])))])
    return x, y


def discrete_cost(u, t_f):
    """Discretised control effort ``sum_i h u_i^2`` with ``h = t_f / N``.

    Parameters
    ----------
    u : array_like, shape (N,)
        Headings.
    t_f : float
        Final time.

    Returns
    -------
    float
        The cost.
    """
    u = np.asarray(u, dtype=float)
    return float(t_f / u.size * np.sum(u ** 2))


def dynamics_residual(x, y, u, t_f):
    """Defects of the forward-Euler dynamics along a trajectory.

    Parameters
    ----------
    x, y : array_like, shape (N + 1,)
        States.
    u : array_like, shape (N,)
        Headings.
    t_f : float
        Final time; the step is ``h = t_f / N``.

    Returns
    -------
    numpy.ndarray, shape (2, N)
        Row 0: ``x_{i+1} - x_i - h (v cos u_i + flow(y_i))``;
        row 1: ``y_{i+1} - y_i - h v sin u_i``.
    """
    x, y, u = (np.asarray(a, dtype=float) for a in (x, y, u))
    h = t_f / u.size
    return np.vstack([
        x[1:] - x[:-1] - h * (v * np.cos(u) + flow(y[:-1])),
        y[1:] - y[:-1] - h * v * np.sin(u),
    ])


def feasibility_report(x, y, u, t_f, u_max):
    """Worst violations of every constraint of the discretised problem.

    Parameters
    ----------
    x, y : array_like, shape (N + 1,)
        States.
    u : array_like, shape (N,)
        Headings.
    t_f : float
        Final time.
    u_max : float
        Bound on ``|u_i|``.

    Returns
    -------
    dict
        Non-negative floats (0 means satisfied): ``"dynamics"`` (largest Euler
        defect), ``"initial"`` and ``"terminal"`` (largest boundary-condition
        error), ``"state_bounds"`` (largest excursion outside ``[0, M] x [0,
        l]``), ``"control_bounds"`` (largest excess of ``|u_i|`` over
        ``u_max``); also ``"cost"`` and ``"active_controls"`` (how many
        ``|u_i|`` lie within 1e-6 of ``u_max``).
    """
    x, y, u = (np.asarray(a, dtype=float) for a in (x, y, u))
    outside = np.concatenate([-x, x - M, -y, y - l])
    return {
        "dynamics": float(np.max(np.abs(dynamics_residual(x, y, u, t_f)))),
        "initial": float(max(abs(x[0]), abs(y[0]))),
        "terminal": float(max(abs(x[-1] - M), abs(y[-1] - l))),
        "state_bounds": float(max(0.0, outside.max())),
        "control_bounds": float(max(0.0, np.max(np.abs(u)) - u_max)),
        "cost": discrete_cost(u, t_f),
        "active_controls": int(np.sum(np.abs(u) >= u_max - 1e-6)),
    }


def loosened_optimal_cost(t_f, N, u_max, slack):
    """Optimal cost of the discretised problem with every bound loosened by ``slack``.

    The states may leave ``[0, M] x [0, l]`` and the headings exceed
    ``u_max`` by up to ``slack``; dynamics and boundary conditions stay
    exact. A looser box can only lower the optimum: this is the optimum a
    solution that uses such a slack is judged against. Direct shooting on
    :func:`euler_rollout` (SLSQP, finite-difference derivatives), started
    from the reference's solution of the strict problem.

    Parameters
    ----------
    t_f : float
        Final time.
    N : int
        Number of Euler steps.
    u_max : float
        Bound on ``|u_i|`` before loosening.
    slack : float
        How far every bound is loosened, >= 0.

    Returns
    -------
    float
        The optimal cost ``sum_i h u_i^2``.
    """
    def terminal(u):
        x, y = euler_rollout(u, t_f)
        return np.array([x[N] - M, y[N] - l])

    def inside(u):
        x, y = euler_rollout(u, t_f)
        x, y = x[1:N], y[1:N]
        return np.concatenate([x, M - x, y, l - y]) + slack

    u_strict = zermelo_direct_shooting(t_f, N, u_max, verbose=False)
    result = minimize(lambda u: discrete_cost(u, t_f), u_strict, method="SLSQP",
                      bounds=Bounds(-(u_max + slack) * np.ones(N), (u_max + slack) * np.ones(N)),
                      constraints=[{"type": "eq", "fun": terminal}, {"type": "ineq", "fun": inside}],
                      options={"maxiter": 1000, "ftol": 1e-13})
    return discrete_cost(result.x, t_f)
