"""Correct answers written another way: the chapter's style, loops and lists, SLSQP's own
finite-difference gradients and default tolerances, a state-constraint formulation as
inequalities for shooting."""
import numpy as np
from scipy.optimize import Bounds, minimize


def zermelo_direct_collocation(t_f, N, u_max=1.0, z0=None, verbose=True):
    h = t_f / N

    def unpack(z):
        return z[:N + 1], z[N + 1:2 * N + 2], z[2 * N + 2:]

    def constraints(z):
        x, y, u = unpack(z)
        out = []
        for i in range(N):
            out.append(x[i + 1] - x[i] - h * (v * np.cos(u[i]) + flow(y[i])))
            out.append(y[i + 1] - y[i] - h * v * np.sin(u[i]))
        out += [x[0], y[0], x[N] - M, y[N] - l]
        return np.array(out)

    if z0 is None:
        z0 = np.concatenate([np.linspace(0, M, N + 1), np.linspace(0, l, N + 1), 0.5 * np.ones(N)])
    lower = np.concatenate([np.zeros(N + 1), np.zeros(N + 1), -u_max * np.ones(N)])
    upper = np.concatenate([M * np.ones(N + 1), l * np.ones(N + 1), u_max * np.ones(N)])
    result = minimize(lambda z: h * np.sum(unpack(z)[2] ** 2), z0, method="SLSQP",
                      bounds=Bounds(lower, upper), constraints={"type": "eq", "fun": constraints},
                      options={"maxiter": 500})
    if verbose:
        print(result.message)
    return unpack(result.x)


def zermelo_direct_shooting(t_f, N, u_max=1.0, u0=None, verbose=True):
    h = t_f / N

    def states(u):
        x, y = [0.0], [0.0]
        for ui in u:
            x.append(x[-1] + h * (v * np.cos(ui) + flow(y[-1])))
            y.append(y[-1] + h * v * np.sin(ui))
        return np.array(x), np.array(y)

    def inequalities(u):
        x, y = states(u)
        return np.concatenate([x, M - x, y, l - y, [x[-1] - M, y[-1] - l]])

    if u0 is None:
        u0 = 0.5 * np.ones(N)
    result = minimize(lambda u: h * np.sum(u ** 2), u0, method="SLSQP",
                      bounds=Bounds(-u_max * np.ones(N), u_max * np.ones(N)),
                      constraints={"type": "ineq", "fun": inequalities}, options={"maxiter": 500})
    if verbose:
        print(result.message)
    return result.x
