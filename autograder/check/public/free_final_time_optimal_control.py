"""Public checks of free_final_time_optimal_control.ipynb: shapes as solve_bvp needs them, and the
boundary residuals at the closed-form solution the notebook gives for alpha = beta = 1."""
import numpy as np

from ...testing.checks import per_call
from ...testing.properties import has_shape
from ...testing.spec import Call, Case

Z = np.array([10.0, 0.0, 1.0, 2.0, 4.0])


def _final_time_constant(outcome, i):
    return has_shape((5,))(outcome, i) or (
        None if abs(float(np.asarray(outcome.student[i].value)[4])) < 1e-12
        else "the last component (dt_f/dtau) should be 0")


# alpha = beta = 1: t_f = 1800^(1/5), u = -60 / T^2 + 120 t / T^3, p1 = 120 / T^3, p2 = -u.
T = 1800 ** 0.2
AT_OPTIMUM = (np.array([10.0, 0.0, 120 / T**3, 60 / T**2, T]), np.array([0.0, 0.0, 120 / T**3, -60 / T**2, T]))


def _vanish(outcome, i):
    why = has_shape((5,))(outcome, i)
    if why:
        return why
    residual = np.asarray(outcome.student[i].value, dtype=float)
    if np.max(np.abs(residual)) < 1e-8:
        return None
    if np.max(np.abs(residual[:4])) < 1e-8:
        return ("the free-final-time residual does not vanish at the optimum: it is alpha t_f + H(1) = 0 "
                "(the chapter's printed alpha r + r H(1) = 0 is wrong; see the warning in the notebook)")
    return "the residuals do not vanish at the optimal boundary values"


CHECKS = (
    Case("free_final_time_double_integrator", "shapes",
         "dz/dtau has the shape of z: (5,) for one point, (5, m) on a mesh.", 1,
         (Call("free_final_time_double_integrator", (0.0, Z)),
          Call("free_final_time_double_integrator", (np.linspace(0, 1, 3), np.tile(Z[:, None], 3)))),
         per_call(lambda o, i: has_shape((5,) if i == 0 else (5, 3))(o, i))),
    Case("free_final_time_double_integrator", "final_time_constant",
         "t_f is a constant of the motion: the last component of dz/dtau is 0.", 1,
         (Call("free_final_time_double_integrator", (0.0, Z)),), per_call(_final_time_constant)),
    Case("free_final_time_double_integrator_bcs", "shape", "Five boundary residuals, shape (5,).", 1,
         (Call("free_final_time_double_integrator_bcs", (Z, Z)),), per_call(has_shape((5,)))),
    Case("free_final_time_double_integrator_bcs", "vanish_at_optimum",
         "For alpha = beta = 1 the residuals vanish at the closed-form optimum (t_f = 1800^(1/5)).", 1,
         (Call("free_final_time_double_integrator_bcs", AT_OPTIMUM),), per_call(_vanish)),
)
