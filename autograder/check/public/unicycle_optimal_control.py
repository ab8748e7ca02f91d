"""Public checks of unicycle_optimal_control.ipynb: values you can work out by hand, shapes, and
the necessary conditions following from the Hamiltonian H = alpha + v^2 + omega^2 + p . f."""
import numpy as np

from ...testing.checks import failure, per_call
from ...testing.compare import as_array, mismatch
from ...testing.properties import equals, has_shape
from ...testing.spec import Call, Score, Case

ALPHA = 0.25
X = np.array([1.0, -2.0, 0.7])
P = np.array([0.3, -0.5, 0.8])


def _f(x, u):
    return np.array([u[0] * np.cos(x[2]), u[0] * np.sin(x[2]), u[1]])


def _hamiltonian(x, p, u):
    return ALPHA + u[0] ** 2 + u[1] ** 2 + p @ _f(x, u)


def _minimises(outcome, i):
    u = as_array(outcome.student[i].value)
    if u is None or u.shape != (2,):
        return "should return u* of shape (2,)"
    best = _hamiltonian(X, P, u)
    for d in (np.array([1e-3, 0]), np.array([0, 1e-3]), np.array([-1e-3, 1e-3])):
        if _hamiltonian(X, P, u + d) < best - 1e-12 or _hamiltonian(X, P, u - d) < best - 1e-12:
            return "u* is not the minimiser of H over u (a small change of u lowers H)"
    return None


def _costate_from_hamiltonian(outcome):
    """dx/dt = dH/dp and dp/dt = -dH/dx at u* (central differences of H)."""
    for result in outcome.student:
        why = failure(result)
        if why:
            return Score(0.0, why)
    u = as_array(outcome.student[0].value)
    try:
        dx, dp = (as_array(a) for a in outcome.student[1].value)
    except (TypeError, ValueError):
        return Score(0.0, "noc_ode should return (dx/dt, dp/dt)")
    e = 1e-6
    grad_x = np.array([(_hamiltonian(X + e * k, P, u) - _hamiltonian(X - e * k, P, u)) / (2 * e)
                       for k in np.eye(3)])
    reason = mismatch((dx, dp), (_f(X, u), -grad_x), 1e-5, 1e-7)
    return Score(1.0) if reason is None else Score(0.0, "noc_ode does not follow from H at u*: " + reason)


def _trajectory_shapes(outcome, i):
    reason = has_shape((20,), (20, 3), (20, 2), (20, 3))(outcome, i)
    if reason:
        return reason
    ts, xs = as_array(outcome.student[i].value[0]), as_array(outcome.student[i].value[1])
    if abs(ts[0]) > 1e-12 or abs(ts[-1] - 3.0) > 1e-9 or np.max(np.abs(xs[0] - X)) > 1e-9:
        return "ts should run from 0 to T and xs should start at x0"
    return None


CHECKS = (
    Case("unicycle_dynamics", "by_hand", "Driving east at v = 1 from heading 0 gives dx/dt = (1, 0, 0).", 1,
         (Call("unicycle_dynamics", (np.zeros(3), np.array([1.0, 0.0]))),),
         per_call(equals(np.array([1.0, 0.0, 0.0]), atol=1e-12))),
    Case("hamiltonian", "at_rest", "With u = 0 the Hamiltonian is alpha = 0.25 whatever x and p.", 1,
         (Call("hamiltonian", (X, P, np.zeros(2))),), per_call(equals(ALPHA, atol=1e-12))),
    Case("optimal_control", "minimises_H", "u* minimises H = alpha + v^2 + omega^2 + p . f over u.", 1,
         (Call("optimal_control", (X, P)),), per_call(_minimises)),
    Case("noc_ode", "from_hamiltonian",
         "(dx/dt, dp/dt) = (dH/dp, -dH/dx) at u* (your optimal_control; finite differences of H).", 1,
         (Call("optimal_control", (X, P)), Call("noc_ode", ((X, P), 0.0))), _costate_from_hamiltonian,
         isolated=False),
    Case("noc_trajectories", "shapes", "Shapes (N,), (N, 3), (N, 2), (N, 3); ts from 0 to T; xs from x0.", 1,
         (Call("noc_trajectories", (X, P, 3.0)),), per_call(_trajectory_shapes), timeout=120),
    Case("boundary_residual", "shape", "Four terminal conditions, shape (4,).", 1,
         (Call("boundary_residual", (P, 3.0, X, np.zeros(3))),), per_call(has_shape((4,))), timeout=120),
    Case("newton_step", "shapes", "One Newton step returns p0 of shape (3,) and a scalar T.", 1,
         (Call("newton_step", (P, 3.0, X, np.zeros(3))),), per_call(has_shape((3,), ())), timeout=120),
)
