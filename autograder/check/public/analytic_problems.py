"""Public checks of analytic_problems.ipynb: boundary values and shapes, which the problem statements give."""
import numpy as np

from ...testing.checks import per_call
from ...testing.properties import equals, has_shape
from ...testing.spec import Call, Case

ENDS = np.array([0.0, 1.0])
GRID = np.linspace(0.0, 1.0, 5)

CHECKS = (
    Case("extremal_curve", "boundary", "x(0) = 1 and x(1) = 3.", 1,
         (Call("extremal_curve", (ENDS,)),), per_call(equals(np.array([1.0, 3.0])))),
    Case("extremal_curve", "shape", "x(t) has the shape of t.", 1,
         (Call("extremal_curve", (GRID,)),), per_call(has_shape((5,)))),
    Case("min_effort_state", "boundary", "x*(0) = 2 and x*(1) = 0.", 1,
         (Call("min_effort_state", (ENDS,)),), per_call(equals(np.array([2.0, 0.0])))),
    Case("min_effort_control", "shape", "u*(t) has the shape of t.", 1,
         (Call("min_effort_control", (GRID,)),), per_call(has_shape((5,)))),
    Case("zermelo_min_time", "still_water",
         "With no current (beta = 0) the time is distance / speed: 5 / 2 from (3, 4) at v = 2.", 1,
         (Call("zermelo_min_time", (3.0, 4.0, 2.0, 0.0)),), per_call(equals(2.5))),
)
