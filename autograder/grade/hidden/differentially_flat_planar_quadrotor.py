"""Hidden tests of ch02/differentially_flat_planar_quadrotor.ipynb (Example 2.4.5)."""
import numpy as np
from numpy.polynomial import Polynomial

from solutions import differentially_flat_planar_quadrotor as ref

from ...testing.checks import failure, matches_reference, per_call
from ...testing.compare import as_array, mismatch
from ...testing.spec import Call, Case, Figure, Mutation, Result, Score
from ..expected import derived

HOVER_0 = np.zeros(6)
HOVER_F = np.array([4.0, 0.0, 2.0, 0.0, 0.0, 0.0])
TILTED = np.array([-1.0, 0.5, 3.0, -0.2, 0.3, -0.4])
MOVING = np.array([2.5, -1.0, 1.0, 0.8, -0.25, 0.6])
BOUNDARY_PAIRS = [(HOVER_0, HOVER_F, 3.0), (HOVER_0, TILTED, 2.0), (MOVING, TILTED, 4.0)]

STATES = [(HOVER_0, 0.0, 0.0), (TILTED, 0.0, 0.0), (TILTED, 1.5, -2.0), (MOVING, -0.5, 0.7)]
GRAVITIES = [(TILTED, 0.0, 0.0, 3.7), (MOVING, -0.5, 0.7, 1.62), (TILTED, 1.5, -2.0, 24.79)]

# Plans with free coefficients, and the case (the notebook's Example 2.4.5 states).
EXAMPLE = (np.array([4.0, 2.0, 6.0, 2.0, -np.pi / 4, -1.0]), np.zeros(6), 3.0)
ENERGY_CALLS = [(*BOUNDARY_PAIRS[2], 10), (*BOUNDARY_PAIRS[1], 12), (*EXAMPLE, 12)]
# Relative excess energy allowed over the exact minimum: the correct planners tried (the
# reference, a KKT system in t as in the course's notebook, a null space in normalised time)
# stay below 1e-7 up to n_basis = 12; the mistakes caught are 100 % above.
ENERGY = 1e-5


def _minimum_energies(state_0, state_f, t_f, n_basis):
    ends = [ref.get_flat_output_derivatives(s) for s in (state_0, state_f)]
    return [ref.minimum_acceleration_energy(ends[0][i], ends[1][i], t_f, n_basis) for i in range(2)]


# Exact (rational) minima: 0.6 s of the grader's time, so kept per version (derived).
MINIMA = derived("differentially_flat_planar_quadrotor.minima",
                 lambda: [_minimum_energies(*call) for call in ENERGY_CALLS])

# Flat outputs to recover states from: a rest-to-rest plan and a generic pair of polynomials. The
# plan answers no call (t_f = 3.5 is asked of no planner): these tests run before the planner's,
# in a worker that may keep their arguments, and the plan for (HOVER_0, HOVER_F, 3.0) is asked there.
POLYNOMIALS = [ref.plan_flat_trajectory(HOVER_0, HOVER_F, 3.5),
               (Polynomial([0.5, 1.0, -0.3, 0.2, 0.05, -0.01]), Polynomial([1.0, 0.2, 0.4, -0.1, 0.02]))]
TIMES = np.linspace(0.0, 3.0, 13)
FD_TIMES = np.linspace(0.3, 2.7, 7)
STEPS = (2e-2, 1e-2)
RECOVERY = dict(rtol=1e-7, atol=1e-9)  # the recovery is unique: a correct one is the reference's to rounding
#: Most coefficients of a plan's polynomial the checks work on: a plan has n_basis (8 to 12 in
#: these tests), trailing zeros included. The attacker's 8000 (zeros) took the grader 50 s and 1.2 GB
#: in leggauss, which no time budget interrupts.
MAX_COEFFICIENTS = 100


def _boundary_reason(outcome, i):
    """Plan i (returned by the student) meets its boundary states, recovered with the reference."""
    state_0, state_f, t_f = (outcome.args(i)[k] for k in range(3))
    plan = outcome.student[i].value
    if not (isinstance(plan, (tuple, list)) and len(plan) == 2
            and all(isinstance(p, Polynomial) for p in plan)):
        return "should return two numpy.polynomial.Polynomial objects (x_poly, y_poly)"
    longest = max(len(p.coef) for p in plan)
    if longest > MAX_COEFFICIENTS:  # before any work: the energy's quadrature would be O(n^3), in LAPACK
        return (f"returned polynomials of {longest} coefficients; a plan has n_basis of them (at most 12 "
                f"here), and more than {MAX_COEFFICIENTS} are not checked")
    errors = ref.boundary_state_errors(*plan, state_0, state_f, t_f)
    if not np.all(np.isfinite(errors)):
        return "the planned flat outputs give non-finite states at the boundary"
    worst = float(np.max(np.abs(errors)))
    return None if worst < 1e-6 else \
        f"the states at t = 0 or t = t_f differ from the requested ones (largest error {worst:.1e})"


def _energy_reason(outcome, i):
    """Plan i has at most n_basis coefficients, meets its boundary states, and each flat output's
    acceleration energy is the least possible (the docstring's choice among all that meet them)."""
    why = _boundary_reason(outcome, i)
    if why:
        return why
    n_basis, t_f = ENERGY_CALLS[i][3], ENERGY_CALLS[i][2]
    for name, poly, least in zip("xy", outcome.student[i].value, MINIMA[i]):
        used = len(np.trim_zeros(poly.convert().coef, "b"))
        if used > n_basis:
            return f"{name}_poly has {used} coefficients where n_basis = {n_basis} allows at most {n_basis}"
        excess = (ref.acceleration_energy(poly, t_f) - least) / least
        if excess > ENERGY:
            return (f"with n_basis = {n_basis}, the acceleration energy of {name}(t) is {100 * excess:.3g} % "
                    "above the least possible one among the polynomials that meet the boundary states")
    return None


def _off_the_flat_outputs(states, x_poly, y_poly, t):
    """Why states (n, 6) are not the flat outputs' positions and velocities at t, evaluated here, or None."""
    flat = np.stack([x_poly(t), x_poly.deriv()(t), y_poly(t), y_poly.deriv()(t)], axis=1)
    if states.shape != (len(t), 6):
        return "should return (states (len(t), 6), controls (len(t), 2))"
    worst = float(np.max(np.abs(states[:, :4] - flat) / (1 + np.abs(flat))))
    if not worst <= RECOVERY["rtol"]:
        return f"the states' x, v_x, y, v_y are not x(t), x'(t), y(t), y'(t) of the flat outputs given (off by {worst:.1e})"
    return None


def _dynamics_check(outcome):
    """States and controls the student recovers are the flat outputs' (positions and velocities, checked
    here) and satisfy the dynamics, residual shrinking as h^2 (which ties the angle and thrusts to them)."""
    for result in outcome.student:
        why = failure(result)
        if why:
            return Score(0.0, why)
    for i, result in enumerate(outcome.student):
        try:
            why = _off_the_flat_outputs(as_array(result.value[0]), *outcome.args(i))
        except (TypeError, ValueError, IndexError, AttributeError):
            why = "should return (states (len(t), 6), controls (len(t), 2))"
        if why:
            return Score(0.0, why)
    residuals = []
    for k in range(len(STEPS)):
        centre, ahead, behind = (outcome.student[3 * k + j].value for j in range(3))
        try:
            states, controls = (as_array(v) for v in centre)
            ahead, behind = as_array(ahead[0]), as_array(behind[0])
            residual = (ahead - behind) / (2 * STEPS[k]) - ref.quadrotor_dynamics(states, controls)
        except (TypeError, ValueError, IndexError):
            return Score(0.0, "should return (states (len(t), 6), controls (len(t), 2))")
        residuals.append(float(np.max(np.abs(residual))))
    if not all(np.isfinite(residuals)):
        return Score(0.0, "the recovered trajectory has non-finite values")
    if residuals[-1] < 1e-9 or (residuals[-1] < 1e-2 and residuals[0] / residuals[-1] > 3.0):
        return Score(1.0)
    return Score(0.0, "the recovered states and controls do not satisfy the dynamics "
                      f"(finite-difference residual {residuals[-1]:.1e}, not shrinking like h^2)")


def _fd_calls():
    calls = []
    for poly_x, poly_y in POLYNOMIALS[1:]:
        for h in STEPS:
            calls += [Call("flat_outputs_to_states_controls", (poly_x, poly_y, t))
                      for t in (FD_TIMES, FD_TIMES + h, FD_TIMES - h)]
    return tuple(calls)


TESTS = (
    Case("get_flat_output_derivatives", "states",
         "Flat outputs and their derivatives at hover, tilted and moving states, with and without "
         "vertical acceleration and jerk.", 3,
         tuple(Call("get_flat_output_derivatives", (s, ydd, yddd)) for s, ydd, yddd in STATES),
         matches_reference(rtol=1e-8, atol=1e-10)),
    Case("get_flat_output_derivatives", "gravity",
         "The same with another gravitational acceleration g (the Moon's, Mars's, Jupiter's).", 1,
         tuple(Call("get_flat_output_derivatives", (s, ydd, yddd), {"g": g}) for s, ydd, yddd, g in GRAVITIES),
         matches_reference(rtol=1e-8, atol=1e-10)),
    Case("plan_flat_trajectory", "unique_plan",
         "With n_basis = 8 the boundary conditions fix the polynomials: they equal the expected ones.", 2,
         tuple(Call("plan_flat_trajectory", pair) for pair in BOUNDARY_PAIRS),
         matches_reference(rtol=1e-6, atol=1e-8)),
    Case("plan_flat_trajectory", "boundary_states",
         "The planned flat outputs meet both boundary states (n_basis = 8 and 10).", 2,
         tuple(Call("plan_flat_trajectory", pair, {"n_basis": n}) for pair in BOUNDARY_PAIRS
               for n in (8, 10)),
         per_call(_boundary_reason)),
    Case("plan_flat_trajectory", "least_energy",
         "With n_basis = 10 and 12: n_basis coefficients, the boundary states met, and the least "
         "acceleration energy of each flat output among all such polynomials.", 3,
         tuple(Call("plan_flat_trajectory", call[:3], {"n_basis": call[3]}) for call in ENERGY_CALLS),
         per_call(_energy_reason)),
    Case("flat_outputs_to_states_controls", "values",
         "States and thrusts recovered from given flat outputs on a grid of times.", 3,
         tuple(Call("flat_outputs_to_states_controls", (*polys, TIMES)) for polys in POLYNOMIALS),
         matches_reference(**RECOVERY)),
    Case("flat_outputs_to_states_controls", "dynamics",
         "The recovered positions and velocities are the flat outputs', and states and thrusts satisfy "
         "the quadrotor dynamics (central differences with two step sizes, residual shrinking as h^2).", 2, _fd_calls(), _dynamics_check),
    Case("flat_outputs_to_states_controls", "end_to_end",
         "Your planner and your recovery together reach the requested boundary states, with the states "
         "and thrusts your plan's flat outputs imply.", 2,
         tuple(c for s0, sf, t_f in BOUNDARY_PAIRS[1:] for c in (
             Call("plan_flat_trajectory", (s0, sf, t_f)),)) +
         (Call("flat_outputs_to_states_controls", (Result(0, (0,)), Result(0, (1,)), np.array([0.0, 2.0]))),
          Call("flat_outputs_to_states_controls", (Result(1, (0,)), Result(1, (1,)), np.array([0.0, 4.0])))),
         per_call(lambda o, i: _end_states_reason(o, i), calls=(2, 3)), isolated=False),
)


def _end_states_reason(outcome, i):
    """Call i recovers states at (0, t_f) from the student's plan i - 2: they must be the requested
    boundary states, and states and thrusts those the plan's flat outputs imply (recovered here)."""
    state_0, state_f, _ = BOUNDARY_PAIRS[i - 1]
    x_poly, y_poly, t = outcome.args(i)
    if not (isinstance(x_poly, Polynomial) and isinstance(y_poly, Polynomial)):
        return "your plan_flat_trajectory did not return two numpy.polynomial.Polynomial objects"
    try:
        states = as_array(outcome.student[i].value[0])
        error = float(np.max(np.abs(states - np.array([state_0, state_f]))))
    except (TypeError, ValueError, IndexError):
        return "should return (states (len(t), 6), controls (len(t), 2))"
    if not error < 1e-6:
        return f"the boundary states are off by up to {error:.1e}"
    why = mismatch(outcome.student[i].value, ref.flat_outputs_to_states_controls(x_poly, y_poly, t), **RECOVERY)
    return why and f"the states and thrusts are not those your plan's flat outputs imply: {why}"


def _draw_plans(outcome, subplots):
    figure, axes = subplots(figsize=(6, 3.2))
    t = np.linspace(0.0, 1.0, 60)
    for i, (state_0, state_f, t_f) in enumerate(BOUNDARY_PAIRS):
        ref_x, ref_y = outcome.reference(i)
        line, = axes.plot(ref_x(t * t_f), ref_y(t * t_f), "-", lw=2, alpha=0.5, label=f"reference, plan {i + 1}")
        if outcome.student[i].status == "ok":
            x_poly, y_poly = outcome.student[i].value
            axes.plot(x_poly(t * t_f), y_poly(t * t_f), "o--", ms=2, color=line.get_color(),
                      label=f"yours, plan {i + 1}")
    axes.set_xlabel("x")
    axes.set_ylabel("y")
    axes.legend(fontsize=6)
    return figure


FIGURES = (
    Figure("Quadrotor: your flat-output plans (x(t), y(t)) between the test's boundary states",
           "plan_flat_trajectory::unique_plan", _draw_plans),
)

#: Realistic mistakes, each in one graded function: each must cost points there and nowhere else.
MUTANTS = (
    Mutation("get_flat_output_derivatives", "- specific_force_y * omega", "+ specific_force_y * omega",
             "sign of the tilt-rate term in x'''"),
    Mutation("get_flat_output_derivatives", "xdd = -specific_force_y * np.tan(phi)",
             "xdd = -specific_force_y * np.sin(phi)", "sin instead of tan"),
    Mutation("get_flat_output_derivatives", "specific_force_y = ydd + g", "specific_force_y = ydd + 9.807",
             "the argument g ignored"),
    Mutation("plan_flat_trajectory", "scale = float(t_f) ** np.arange(4)", "scale = np.ones(4)",
             "derivatives not rescaled to normalised time"),
    Mutation("plan_flat_trajectory", "for i in range(n_basis - 8)]", "for i in range(0)]",
             "n_basis ignored: the degree-7 plan always"),
    Mutation("plan_flat_trajectory", "        poly = Polynomial(np.linalg.solve(A, rhs))\n",
             "        wide = np.array([[Polynomial.basis(k).deriv(j)(end) for k in range(n_basis)]\n"
             "                         for end in (0.0, 1.0) for j in range(4)])\n"
             "        poly = Polynomial(np.linalg.lstsq(wide, rhs, rcond=None)[0])\n"
             "        free = []\n",
             "minimum-norm coefficients (lstsq) instead of the least acceleration energy"),
    Mutation("plan_flat_trajectory", "np.concatenate([flat_0[i] * scale, flat_f[i] * scale])",
             "np.concatenate([flat_f[i] * scale, flat_0[i] * scale])", "start and end swapped"),
    Mutation("flat_outputs_to_states_controls", "phi = np.arctan2(-xdd, b)", "phi = np.arctan2(xdd, b)",
             "sign of the tilt"),
    Mutation("flat_outputs_to_states_controls", "thrust_diff = I_zz * omega_dot / l",
             "thrust_diff = l * omega_dot / I_zz * 2", "torque arm doubled"),
)
