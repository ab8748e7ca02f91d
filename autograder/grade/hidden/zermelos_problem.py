"""Hidden tests of ch02/zermelos_problem.ipynb (Example 2.3.1, Algorithms 2.2 and 2.3).

Both transcriptions are graded on what any correct solver must deliver:
a feasible discrete trajectory (Euler dynamics, boundary conditions, bounds)
whose cost is the optimum. The reference's solution is used only for its cost.
"""
import numpy as np

from solutions import zermelos_problem as ref

from ...testing.checks import failure
from ...testing.compare import as_array
from ...testing.spec import Call, Figure, Score, Test

SETTINGS = [(10.0, 20, 1.0), (10.0, 20, 0.75), (10.0, 16, 1.0)]
FEASIBLE = 1e-5      # constraint violation allowed
OPTIMAL = 1e-3       # relative excess cost allowed over the reference optimum


def _straight_line_guess(N):
    """A warm start that is not the answer: states on the straight line, a constant heading."""
    s = np.linspace(0.0, 1.0, N + 1)
    return np.concatenate([ref.M * s, ref.l * s, np.full(N, 0.7)])


def _grade_trajectory(x, y, u, setting, optimum):
    t_f, N, u_max = setting
    if x.shape != (N + 1,) or y.shape != (N + 1,) or u.shape != (N,):
        return 0.0, f"expected x, y of shape ({N + 1},) and u of shape ({N},)"
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(np.isfinite(u))):
        return 0.0, "the solution has NaN or infinite values"
    report = ref.feasibility_report(x, y, u, t_f, u_max)
    broken = [name.replace("_", " ") for name in ("dynamics", "initial", "terminal", "state_bounds",
                                                   "control_bounds") if report[name] > FEASIBLE]
    if broken:
        return 0.0, f"the solution is not feasible ({', '.join(broken)} violated)"
    excess = (report["cost"] - optimum) / optimum
    if excess > OPTIMAL:
        return 0.5, f"feasible, but the cost is {100 * excess:.2g}% above the optimum"
    return 1.0, ""


def _check_all(trajectory):
    """A check scoring each call's trajectory: half for feasibility, half for optimality (the
    reference's solution of the same call gives the optimal cost)."""
    def check(outcome):
        fractions, messages = [], []
        for i, setting in enumerate(outcome.test_settings):
            why = failure(outcome.student[i])
            if why:
                fractions.append(0.0)
                messages.append(why)
                continue
            try:
                x, y, u = trajectory(outcome.student[i].value, setting)
            except (TypeError, ValueError, IndexError):
                fractions.append(0.0)
                messages.append("the returned value does not have the documented form")
                continue
            optimum = ref.discrete_cost(trajectory(outcome.reference(i), setting)[2], setting[0])
            fraction, message = _grade_trajectory(x, y, u, setting, optimum)
            fractions.append(fraction)
            if message:
                messages.append(f"(t_f, N, u_max) = {setting}: {message}")
        return Score(float(np.mean(fractions)), "; ".join(messages[:2]))
    return check


def _collocation(value, setting):
    x, y, u = (as_array(v) for v in value)
    return x, y, u


def _shooting(value, setting):
    u = as_array(value)
    x, y = ref.euler_rollout(u, setting[0])
    return x, y, u


def _solver_test(function, name, what, points, settings, trajectory, warm=None, isolated=True):
    calls = tuple(Call(function, setting, {"verbose": False, **({} if warm is None else warm(setting))})
                  for setting in settings)
    check = _check_all(trajectory)
    return Test(function, name, what, points, calls,
                lambda outcome: check(_with_settings(outcome, settings)), isolated=isolated, timeout=90)


def _with_settings(outcome, settings):
    outcome.test_settings = settings
    return outcome


TESTS = (
    _solver_test("zermelo_direct_collocation", "solve",
                 "Direct collocation for (t_f, N, u_max) = (10, 20, 1), (10, 20, 0.75) and (10, 16, 1): "
                 "feasible (Euler dynamics, boundary conditions, bounds) and optimal.", 6,
                 SETTINGS, _collocation),
    _solver_test("zermelo_direct_collocation", "warm_start",
                 "Direct collocation from a given initial guess z0 reaches a feasible optimum.", 3,
                 SETTINGS[1:2], _collocation, warm=lambda s: {"z0": _straight_line_guess(s[1])}),
    _solver_test("zermelo_direct_shooting", "solve",
                 "Direct shooting for (t_f, N, u_max) = (10, 20, 1), (10, 20, 0.75) and (10, 16, 1): "
                 "the Euler rollout of your controls is feasible and optimal.", 6,
                 SETTINGS, _shooting),
    _solver_test("zermelo_direct_shooting", "warm_start",
                 "Direct shooting from a given initial guess u0 reaches a feasible optimum.", 3,
                 SETTINGS[1:2], _shooting, warm=lambda s: {"u0": np.full(s[1], 0.5)}),
)


def _draw_paths(trajectory):
    def draw(outcome, subplots):
        figure, axes = subplots(figsize=(6, 3.2))
        for i, setting in enumerate(SETTINGS):
            x, y, _ = trajectory(outcome.reference(i), setting)
            line, = axes.plot(x, y, "-", lw=2, alpha=0.5, label=f"reference {setting}")
            if outcome.student[i].status == "ok":
                x, y, _ = trajectory(outcome.student[i].value, setting)
                axes.plot(x, y, "o--", ms=3, color=line.get_color(), label=f"yours {setting}")
        axes.set_xlabel("x (along the river)")
        axes.set_ylabel("y (across)")
        axes.legend(fontsize=6)
        return figure
    return draw


FIGURES = (
    Figure("Zermelo: your direct-collocation paths for (t_f, N, u_max)", "zermelo_direct_collocation::solve",
           _draw_paths(_collocation)),
    Figure("Zermelo: the Euler rollouts of your direct-shooting controls", "zermelo_direct_shooting::solve",
           _draw_paths(_shooting)),
)
