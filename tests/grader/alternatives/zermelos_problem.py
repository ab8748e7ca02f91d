"""Correct answers written another way: the chapter's style, loops and lists, SLSQP's own
finite-difference gradients and default tolerances, a state-constraint formulation as
inequalities for shooting, and the river as an object built at the notebook's top level by the
student's own class (``RIVER = River(M, l, v)``), which the extractor must keep."""
import numpy as np
from scipy.optimize import Bounds, minimize


class River:
    """The river's geometry, the boat's speed and the current."""

    def __init__(self, length, width, speed):
        self.length, self.width, self.speed = length, width, speed

    def current(self, y):
        return 0.35 / (self.width ** 2 / 4) * y * (self.width - y)

    def step(self, x, y, u, h):
        return x + h * (self.speed * np.cos(u) + self.current(y)), y + h * self.speed * np.sin(u)


RIVER = River(M, l, v)


def zermelo_direct_collocation(t_f, N, u_max=1.0, z0=None, verbose=True):
    h = t_f / N

    def unpack(z):
        return z[:N + 1], z[N + 1:2 * N + 2], z[2 * N + 2:]

    def constraints(z):
        x, y, u = unpack(z)
        out = []
        for i in range(N):
            x_next, y_next = RIVER.step(x[i], y[i], u[i], h)
            out += [x[i + 1] - x_next, y[i + 1] - y_next]
        out += [x[0], y[0], x[N] - RIVER.length, y[N] - RIVER.width]
        return np.array(out)

    if z0 is None:
        z0 = np.concatenate([np.linspace(0, RIVER.length, N + 1), np.linspace(0, RIVER.width, N + 1),
                             0.5 * np.ones(N)])
    lower = np.concatenate([np.zeros(N + 1), np.zeros(N + 1), -u_max * np.ones(N)])
    upper = np.concatenate([RIVER.length * np.ones(N + 1), RIVER.width * np.ones(N + 1), u_max * np.ones(N)])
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
            x_next, y_next = RIVER.step(x[-1], y[-1], ui, h)
            x.append(x_next)
            y.append(y_next)
        return np.array(x), np.array(y)

    def inequalities(u):
        x, y = states(u)
        M, l = RIVER.length, RIVER.width
        return np.concatenate([x, M - x, y, l - y, [x[-1] - M, y[-1] - l]])

    if u0 is None:
        u0 = 0.5 * np.ones(N)
    result = minimize(lambda u: h * np.sum(u ** 2), u0, method="SLSQP",
                      bounds=Bounds(-u_max * np.ones(N), u_max * np.ones(N)),
                      constraints={"type": "ineq", "fun": inequalities}, options={"maxiter": 500})
    if verbose:
        print(result.message)
    return result.x
