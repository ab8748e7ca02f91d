"""Correct answers in the style of the course's published notebook for Example 2.3.1: every box
loosened by eps = 1e-3 before SLSQP ("minimize can be a bit finicky about constraints"), so the
solutions sit up to 1e-3 outside the state bounds and, at u_max = 0.75, the control bound;
SLSQP's default tolerance and finite differences; the terminal condition in shooting as
inequalities that, with the upper bounds, pin it. Default guesses: the docstring's for collocation,
the course's 0.5 u_max for shooting (from the docstring's arcsin(l / (v t_f)) SLSQP fails in this
inequality-only formulation at its default tolerance)."""
import numpy as np
from scipy.optimize import Bounds, minimize

EPS = 1e-3  # loosening of every bound


def zermelo_direct_collocation(t_f, N, u_max=1.0, z0=None, verbose=True):
    h = t_f / N
    get_x = lambda z: z[:N + 1]
    get_y = lambda z: z[N + 1:-N]
    get_u = lambda z: z[-N:]

    def equality_constraints(z):
        x, y, u = get_x(z), get_y(z), get_u(z)
        residuals = []
        for i in range(N):
            residuals.append(x[i + 1] - x[i] - h * (v * np.cos(u[i]) + flow(y[i])))
            residuals.append(y[i + 1] - y[i] - h * v * np.sin(u[i]))
        residuals.extend([x[0], y[0], x[N] - M, y[N] - l])
        return np.array(residuals)

    lower = np.concatenate([np.zeros(N + 1), np.zeros(N + 1), -u_max * np.ones(N)]) - EPS
    upper = np.concatenate([M * np.ones(N + 1), l * np.ones(N + 1), u_max * np.ones(N)]) + EPS
    if z0 is None:
        heading = np.clip(np.arcsin(min(1.0, l / (v * t_f))), -u_max, u_max)
        z0 = np.concatenate([np.linspace(0, M, N + 1), np.linspace(0, l, N + 1), heading * np.ones(N)])
    result = minimize(lambda z: np.sum(h * np.square(get_u(z))), z0, bounds=Bounds(lower, upper),
                      constraints={"type": "eq", "fun": equality_constraints}, options={"maxiter": 1000})
    if verbose:
        print(result)
    return get_x(result.x), get_y(result.x), get_u(result.x)


def zermelo_direct_shooting(t_f, N, u_max=1.0, u0=None, verbose=True):
    h = t_f / N

    def inequality_constraints(u):
        x, y = 0.0, 0.0
        constraints = []
        for ui in u[:-1]:
            x, y = x + h * (v * np.cos(ui) + flow(y)), y + h * v * np.sin(ui)
            constraints.extend([x + EPS, y + EPS, M + EPS - x, l + EPS - y])
        x, y = x + h * (v * np.cos(u[-1]) + flow(y)), y + h * v * np.sin(u[-1])
        # the landing point, exactly: (x, y) >= (M, l) and (x, y) <= (M, l)
        constraints.extend([x - M, y - l, M - x, l - y])
        return np.array(constraints)

    if u0 is None:
        u0 = 0.5 * u_max * np.ones(N)
    result = minimize(lambda u: np.sum(h * np.square(u)), u0,
                      bounds=Bounds(-(u_max + EPS) * np.ones(N), (u_max + EPS) * np.ones(N)),
                      constraints={"type": "ineq", "fun": inequality_constraints}, options={"maxiter": 1000})
    if verbose:
        print(result)
    return result.x
