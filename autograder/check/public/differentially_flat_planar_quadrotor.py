"""Public checks of differentially_flat_planar_quadrotor.ipynb: a hover, shapes, and the
planned trajectory starting and ending where asked (recovered with the student's own code)."""
import numpy as np
from numpy.polynomial import Polynomial

from ...testing.checks import per_call
from ...testing.compare import as_array
from ...testing.properties import equals, has_shape
from ...testing.spec import Call, Result, Case

HOVER = np.array([1.0, 0.0, 2.0, 0.0, 0.0, 0.0])
GOAL = np.array([4.0, 0.0, 3.0, 0.0, 0.0, 0.0])


def _plan_reason(outcome, i):
    value = outcome.student[0].value
    if not (isinstance(value, (tuple, list)) and len(value) == 2
            and all(isinstance(p, Polynomial) for p in value)):
        return "plan_flat_trajectory should return two numpy.polynomial.Polynomial objects"
    states = as_array(outcome.student[i].value[0]) if isinstance(outcome.student[i].value, tuple) else None
    if states is None or states.shape != (2, 6):
        return "flat_outputs_to_states_controls should return states of shape (len(t), 6)"
    error = float(np.max(np.abs(states - np.array([HOVER, GOAL]))))
    return None if error < 1e-6 else f"the trajectory misses the boundary states by {error:.1e}"


def _uses_n_basis(outcome, i):
    value = outcome.student[i].value
    if isinstance(value, (tuple, list)) and all(
            isinstance(p, Polynomial) and 8 < len(np.trim_zeros(p.coef, "b")) <= 10 for p in value):
        return None
    return "should return two Polynomial objects using the n_basis = 10 coefficients"


CHECKS = (
    Case("get_flat_output_derivatives", "hover",
         "At a hover the flat outputs are the position and every derivative is 0.", 1,
         (Call("get_flat_output_derivatives", (HOVER,)),),
         per_call(equals((np.array([1.0, 0, 0, 0]), np.array([2.0, 0, 0, 0])), atol=1e-12))),
    Case("get_flat_output_derivatives", "gravity",
         "With g = 3.7 (Mars), a level state tilted by 0.3 rad has x'' = -3.7 tan(0.3): the argument g is used.", 1,
         (Call("get_flat_output_derivatives", (np.array([0.0, 0.0, 0.0, 0.0, 0.3, 0.0]),), {"g": 3.7}),),
         per_call(equals((np.array([0.0, 0.0, -3.7 * np.tan(0.3), 0.0]), np.zeros(4)), atol=1e-12))),
    Case("plan_flat_trajectory", "n_basis",
         "With n_basis = 10 each flat output uses more than 8 and at most 10 coefficients.", 1,
         (Call("plan_flat_trajectory", (HOVER, GOAL, 2.0), {"n_basis": 10}),), per_call(_uses_n_basis)),
    Case("flat_outputs_to_states_controls", "shapes", "States (len(t), 6) and controls (len(t), 2).", 1,
         (Call("flat_outputs_to_states_controls",
               (Polynomial([0.0, 1.0]), Polynomial([1.0, 0.0, 0.5]), np.linspace(0, 1, 4))),),
         per_call(has_shape((4, 6), (4, 2)))),
    Case("plan_flat_trajectory", "boundary_states",
         "Your plan, recovered by your flat_outputs_to_states_controls, starts and ends at the "
         "requested hovers.", 1,
         (Call("plan_flat_trajectory", (HOVER, GOAL, 2.0)),
          Call("flat_outputs_to_states_controls", (Result(0, (0,)), Result(0, (1,)), np.array([0.0, 2.0])))),
         per_call(_plan_reason, calls=(1,)), isolated=False),
)
