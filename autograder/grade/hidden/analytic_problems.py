"""Hidden tests of ch02/exercises/analytic_problems.ipynb (Problems 1, 2 and 3.2)."""
from dataclasses import replace

import numpy as np

from solutions import analytic_problems as ref

from ...testing.checks import Recorder, failure, matches_reference, per_call, replay
from ...testing.spec import Call, Case, Figure, Mutation, Score

GRID = np.linspace(0.0, 1.0, 41)
EL_TIMES = np.linspace(0.1, 0.9, 9)
REACHES = 1e-4  # |x(1)| allowed for the control of Problem 2 (its quadrature is off by 5e-6)


def _sampled(function, helper, *args):
    """Calls that give the student's function the inputs ``helper`` needs, and a check of the
    helper's result replayed on the student's values."""
    recorder = Recorder(getattr(ref, function))
    helper(recorder, *args)
    return tuple(Call(function, (t,)) for t in recorder.inputs)


def _helper_check(helper, args, accept, describe):
    def check(outcome):
        for result in outcome.student:
            why = failure(result)
            if why:
                return Score(0.0, why)
        try:
            value = helper(replay([np.asarray(r.value, dtype=float) for r in outcome.student]), *args)
        except (ValueError, TypeError):
            return Score(0.0, "the returned values do not have the shape of the input times")
        return Score(1.0) if accept(value) else Score(0.0, describe(value))
    return check


def _boundary(function, times, values, atol):
    def reason(outcome, i):
        got = np.asarray(outcome.student[i].value, dtype=float).reshape(-1)
        if got.shape != (len(values),):
            return f"returned shape {got.shape} for {len(values)} input times"
        wrong = [f"x({t:g})" for t, want, g in zip(times, values, got) if not abs(g - want) <= atol]
        return f"boundary condition not met at {', '.join(wrong)}" if wrong else None
    return Case(function, "boundary_conditions", f"{function} meets its boundary conditions.", 1,
                (Call(function, (np.array(times),)),), per_call(reason))


def _dynamics_check(outcome):
    """Problem 2: xdot = 2 x + u with the student's own x and u (central differences)."""
    for result in outcome.student:
        why = failure(result)
        if why:
            return Score(0.0, why)
    x_minus, x_plus, x, u = (np.asarray(r.value, dtype=float) for r in outcome.student)
    if not x.shape == u.shape == x_minus.shape == x_plus.shape == GRID[1:-1].shape:
        return Score(0.0, "the returned arrays do not have the shape of the input times")
    residual = (x_plus - x_minus) / 2e-5 - (2 * x + u)
    worst = float(np.max(np.abs(residual)))
    return Score(1.0) if worst < 1e-4 * (1 + np.max(np.abs(u))) else \
        Score(0.0, f"xdot = 2x + u does not hold along your x*(t), u*(t) (largest residual {worst:.1e})")


def _cost_check(outcome):
    """Problem 2: the student's u steers xdot = 2 x + u from x(0) = 2 to x(1) = 0, at the least cost.

    Both are needed: the cost alone does not tell u* from -u* or from u*(1 - t). x(1) is the
    dynamics integrated with the student's u by variation of constants,
    x(1) = e^2 x(0) + int_0^1 e^{2 (1 - t)} u(t) dt (exact for this linear system; the
    trapezoidal rule on the dense grid is off by 5e-6 for u*). A control that reaches x(1) = 0
    at the cost J* is u*: for such controls J(u) - J* = int (u - u*)^2 dt.
    """
    why = failure(outcome.student[0])
    if why:
        return Score(0.0, why)
    u = np.asarray(outcome.student[0].value, dtype=float)
    t = _DENSE
    if u.shape != t.shape:
        return Score(0.0, "returned an array of another shape than the input times")
    x_final = float(2.0 * np.exp(2.0) + np.trapezoid(np.exp(2.0 * (1.0 - t)) * u, t))
    if not abs(x_final) <= REACHES:
        return Score(0.0, f"your u*(t) does not steer xdot = 2x + u from x(0) = 2 to x(1) = 0 "
                          f"(it ends at x(1) = {x_final:.3g})")
    cost = float(np.trapezoid(u**2, t))
    return Score(1.0) if abs(cost - ref.MIN_EFFORT_COST) <= 1e-4 * ref.MIN_EFFORT_COST else \
        Score(0.0, "your u*(t) reaches x(1) = 0, but its cost J = int u^2 dt is not the minimum")


_ZERMELO_CASES = [(x0, y0, v, beta) for x0, y0 in [(3.0, 4.0), (-2.0, 1.5), (5.0, -1.0), (0.0, 2.0)]
                  for v, beta in [(1.0, 0.0), (2.0, 0.5), (1.5, 1.2)]]
_DENSE = np.linspace(0.0, 1.0, 2001)

TESTS = (
    Case("extremal_curve", "grid", "x(t) on a grid of times in [0, 1] equals the extremal.", 3,
         (Call("extremal_curve", (GRID,)),), matches_reference(rtol=1e-6, atol=1e-8)),
    _boundary("extremal_curve", (0.0, 1.0), (1.0, 3.0), 1e-6),
    Case("extremal_curve", "euler_lagrange",
         "Your x(t) satisfies the Euler-Lagrange equation (checked by finite differences).", 2,
         _sampled("extremal_curve", ref.problem1_euler_lagrange_residual, EL_TIMES),
         _helper_check(ref.problem1_euler_lagrange_residual, (EL_TIMES,),
                       lambda r: np.max(np.abs(r)) < 1e-3,
                       lambda r: f"the Euler-Lagrange residual reaches {np.max(np.abs(r)):.1e}")),
    Case("min_effort_state", "grid", "x*(t) on a grid of times in [0, 1] equals the optimal state.", 3,
         (Call("min_effort_state", (GRID,)),), matches_reference(rtol=1e-6, atol=1e-8)),
    _boundary("min_effort_state", (0.0, 1.0), (2.0, 0.0), 1e-6),
    Case("min_effort_control", "grid", "u*(t) on a grid of times in [0, 1] equals the optimal control.", 3,
         (Call("min_effort_control", (GRID,)),), matches_reference(rtol=1e-6, atol=1e-8)),
    Case("min_effort_control", "dynamics",
         "Your x*(t) and u*(t) satisfy xdot = 2x + u (finite differences on a grid).", 1,
         (Call("min_effort_state", (GRID[1:-1] - 1e-5,)), Call("min_effort_state", (GRID[1:-1] + 1e-5,)),
          Call("min_effort_state", (GRID[1:-1],)), Call("min_effort_control", (GRID[1:-1],))),
         _dynamics_check, isolated=False),
    Case("min_effort_control", "cost",
         "Your u*(t) steers xdot = 2x + u from x(0) = 2 to x(1) = 0 (integrated) at the minimum cost J*.", 1,
         (Call("min_effort_control", (_DENSE,)),), _cost_check),
    Case("zermelo_min_time", "cases",
         "The transfer time for several starting points, speeds and currents (beta = 0 included).", 4,
         tuple(Call("zermelo_min_time", case) for case in _ZERMELO_CASES),
         matches_reference(rtol=1e-6, atol=1e-9)),
    Case("zermelo_min_time", "vectorised", "zermelo_min_time broadcasts over array arguments.", 1,
         (Call("zermelo_min_time", tuple(np.array(c) for c in zip(*_ZERMELO_CASES))),),
         matches_reference(rtol=1e-6, atol=1e-9)),
)

# Closed forms evaluate in microseconds: a few seconds is plenty for any honest version.
TESTS = tuple(replace(test, timeout=5.0) for test in TESTS)


def _curves(label):
    def draw(outcome, subplots):
        figure, axes = subplots(figsize=(5, 3))
        axes.plot(GRID, outcome.reference(0), "k-", lw=2, label="true " + label)
        axes.plot(GRID, outcome.student[0].value, "o--", ms=3, label="yours")
        axes.set_xlabel("t")
        axes.legend()
        return figure
    return draw


FIGURES = (
    Figure("Problem 1: your extremal x(t)", "extremal_curve::grid", _curves("x(t)")),
    Figure("Problem 2: your optimal state x*(t)", "min_effort_state::grid", _curves("x*(t)")),
    Figure("Problem 2: your optimal control u*(t)", "min_effort_control::grid",
           _curves("u*(t)")),
)

#: Realistic mistakes, each in one graded function: each must cost points there and nowhere else.
MUTANTS = (
    Mutation("extremal_curve", "return -2.5 +", "return 2.5 +", "sign of the particular solution"),
    Mutation("extremal_curve", "r = np.sqrt(2.0)", "r = 2.0", "characteristic root sqrt(2) taken as 2"),
    Mutation("min_effort_state", "np.sinh(2.0 * (1.0 - t))", "np.sinh(2.0 * (1.0 + t))", "wrong sign inside sinh"),
    Mutation("min_effort_control", "return -4.0 *", "return 4.0 *", "sign of the control"),
    Mutation("min_effort_control", "np.exp(2.0 * (1.0 - t))", "np.exp(-2.0 * t)", "costate integrated the wrong way"),
    Mutation("zermelo_min_time", "(beta * x0 + root)", "(-beta * x0 + root)", "current pushing the wrong way"),
    Mutation("zermelo_min_time", " - beta**2 * y0**2", "", "missing term under the root"),
)
