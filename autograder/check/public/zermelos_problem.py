"""Public checks of zermelos_problem.ipynb: shapes, and the feasibility of your solutions
(Euler dynamics, boundary conditions, bounds), which the problem statement defines."""
import numpy as np

from ...testing.checks import per_call
from ...testing.compare import as_array
from ...testing.spec import Call, Case

M, v, l = 10, 1, 5
T_F, N, U_MAX = 10.0, 20, 1.0


def flow(y):
    return 0.35 / (l**2 / 4) * y * (l - y)


SLACK = 1e-3  # bounds may be exceeded this much (the course's loosening); dynamics and ends are strict


def _violation(x, y, u):
    """Why the solution breaks the discretised problem's constraints (the notebook's NLP), or None."""
    h = T_F / N
    x_euler = x[:-1] + h * (v * np.cos(u) + flow(y[:-1]))
    y_euler = y[:-1] + h * v * np.sin(u)
    defects = np.concatenate([x[1:] - x_euler, y[1:] - y_euler, [x[0], y[0], x[-1] - M, y[-1] - l]])
    outside = max(np.concatenate([-x, x - M, -y, y - l, np.abs(u) - U_MAX]).max(), 0.0)
    if not np.max(np.abs(defects)) < 1e-5:
        return f"the Euler dynamics or the boundary conditions are violated by {np.max(np.abs(defects)):.1e}"
    if not outside <= SLACK:
        return f"a bound is violated by {outside:.1e} (up to {SLACK:g} is accepted)"
    return None


def _collocation(outcome, i):
    try:
        x, y, u = (as_array(a) for a in outcome.student[i].value)
        assert x.shape == y.shape == (N + 1,) and u.shape == (N,)
    except (TypeError, ValueError, AssertionError, AttributeError):
        return f"should return x, y of shape ({N + 1},) and u of shape ({N},)"
    return _violation(x, y, u)


def _shooting(outcome, i):
    u = as_array(outcome.student[i].value)
    if u is None or u.shape != (N,):
        return f"should return u of shape ({N},)"
    h = T_F / N
    x, y = [0.0], [0.0]
    for ui in u:
        x.append(x[-1] + h * (v * np.cos(ui) + flow(y[-1])))
        y.append(y[-1] + h * v * np.sin(ui))
    why = _violation(np.array(x), np.array(y), u)
    return why and f"the states your controls produce: {why}"


CHECKS = (
    Case("zermelo_direct_collocation", "feasible",
         "For (t_f, N, u_max) = (10, 20, 1): shapes, Euler dynamics, boundary conditions and bounds hold.", 1,
         (Call("zermelo_direct_collocation", (T_F, N, U_MAX), {"verbose": False}),), per_call(_collocation),
         timeout=120),
    Case("zermelo_direct_shooting", "feasible",
         "For (t_f, N, u_max) = (10, 20, 1): the Euler rollout of your controls reaches (M, l) within bounds.", 1,
         (Call("zermelo_direct_shooting", (T_F, N, U_MAX), {"verbose": False}),), per_call(_shooting),
         timeout=120),
)
