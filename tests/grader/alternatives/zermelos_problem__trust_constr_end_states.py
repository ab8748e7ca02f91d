"""Shooting with trust-constr at its default tolerances, the state bounds imposed on every state,
the end states among them: x_0 = y_0 = 0 always sit on their lower bounds and x_N = M, y_N = l on
their upper ones. SLSQP takes such bounds in its stride; an interior-point method cannot stay
strictly inside them and stops on its step tolerance: for (10, 20, 0.75) 0.95 % above the optimum
(0.1 % allowed), and from near the mirror optimum 0.061 away (0.05 allowed). The feedback says the
solver stopped early and why."""
import numpy as np
from scipy.optimize import Bounds, minimize

EXPECT_FAILED = {"zermelo_direct_shooting::solve": "did the solver stop before the optimum?",
                 "zermelo_direct_shooting::warm_start": "at no optimum: did the solver stop"}


def zermelo_direct_shooting(t_f, N, u_max=1.0, u0=None, verbose=True):
    from scipy.optimize import NonlinearConstraint  # not among the notebook's imports

    h = t_f / N

    def rollout(u):
        x, y = [0.0], [0.0]
        for ui in u:
            x.append(x[-1] + h * (v * np.cos(ui) + flow(y[-1])))
            y.append(y[-1] + h * v * np.sin(ui))
        return np.array(x), np.array(y)

    def terminal(u):
        x, y = rollout(u)
        return np.array([x[-1] - M, y[-1] - l])

    def states(u):
        return np.concatenate(rollout(u))

    if u0 is None:
        u0 = np.full(N, 0.5 * u_max)
    result = minimize(lambda u: h * np.sum(u ** 2), u0, method="trust-constr",
                      bounds=Bounds(-u_max * np.ones(N), u_max * np.ones(N)),
                      constraints=[NonlinearConstraint(terminal, 0.0, 0.0),
                                   NonlinearConstraint(states, 0.0, np.r_[M * np.ones(N + 1), l * np.ones(N + 1)])])
    if verbose:
        print(result.message)
    return result.x
