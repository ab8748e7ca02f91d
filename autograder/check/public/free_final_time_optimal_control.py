"""Public checks of free_final_time_optimal_control.ipynb: shapes as solve_bvp needs them."""
import numpy as np

from ...testing.checks import per_call
from ...testing.properties import has_shape
from ...testing.spec import Call, Test

Z = np.array([10.0, 0.0, 1.0, 2.0, 4.0])


def _final_time_constant(outcome, i):
    return has_shape((5,))(outcome, i) or (
        None if abs(float(np.asarray(outcome.student[i].value)[4])) < 1e-12
        else "the last component (dt_f/dtau) should be 0")


CHECKS = (
    Test("free_final_time_double_integrator", "shapes",
         "dz/dtau has the shape of z: (5,) for one point, (5, m) on a mesh.", 1,
         (Call("free_final_time_double_integrator", (0.0, Z)),
          Call("free_final_time_double_integrator", (np.linspace(0, 1, 3), np.tile(Z[:, None], 3)))),
         per_call(lambda o, i: has_shape((5,) if i == 0 else (5, 3))(o, i))),
    Test("free_final_time_double_integrator", "final_time_constant",
         "t_f is a constant of the motion: the last component of dz/dtau is 0.", 1,
         (Call("free_final_time_double_integrator", (0.0, Z)),), per_call(_final_time_constant)),
    Test("free_final_time_double_integrator_bcs", "shape", "Five boundary residuals, shape (5,).", 1,
         (Call("free_final_time_double_integrator_bcs", (Z, Z)),), per_call(has_shape((5,)))),
)
