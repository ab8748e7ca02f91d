"""Hidden tests of ch02/zermelos_problem.ipynb (Example 2.3.1, Algorithms 2.2 and 2.3).

Both transcriptions are graded on what any correct solver must deliver:
a feasible discrete trajectory (Euler dynamics, boundary conditions, bounds)
whose cost is the optimum. The reference's solution is used only for its cost.

Bounds may be violated by up to ``SLACK``: the course's own notebook loosens
every box by 1e-3 because SLSQP is "finicky" about them. Such a solution is told
so, and judged against the optimum of the box loosened by ``SLACK`` (a looser box
gives a slightly lower cost). Dynamics and boundary conditions stay strict.

Warm starts are graded on whether the solver starts where it is told: the
problem for (10, 20, 0.75) has two optima, mirror images (u_i -> u_{N-1-i}),
0.26 apart. Started near the one the default guess does not reach, a correct
solver ends there (measured: within 2e-6 for the reference's SLSQP and 1.4e-5 for
trust-constr at its defaults, in collocation and shooting; 8.8e-4 for the
alternative's SLSQP without gradients, 5.6e-3 with the course's 1e-3 loosening);
one that ignores its guess returns the other. A solver that stops early (trust-constr
with bounds on the end states, which always hold with equality) ends near neither
and is told to check it converged.

No argument of any call is an answer: the worker keeps whatever it likes between
cases and batches, so an optimum among the inputs (a warm start) would answer the
call it belongs to, or another test's, for a student who returns it (the warm
starts are near optima of (10, 20, 1) and (10, 20, 0.75), which the solve tests
ask too). The warm starts are optima moved (within the bounds, pseudo-randomly: see
``_near``) by up to ``NUDGE`` or, the one that need not stay, ``FAR``, the states
their Euler rollout, which misses the target by 0.15 to 0.57 (their mirror images
too): returned unchanged, or undone by any rule that does not know the hidden seed,
they are not feasible. Made feasible by Gauss-Newton steps on the terminal condition
alone (no optimiser), the one from ``FAR`` costs 1.6 % more than the optimum (at
least 1 % over 30 seeds), the one near the mirror image 0.13 % (above ``OPTIMAL``;
for other seeds as little as 0.006 %: ``NUDGE`` cannot grow, the alternatives stay
from it, not from 0.1).
"""
import numpy as np

from solutions import zermelos_problem as ref

from ...testing.checks import failure
from ...testing.compare import as_array
from ...testing.spec import Call, Case, Figure, Mutation, Score
from ..expected import derived

SETTINGS = [(10.0, 20, 1.0), (10.0, 20, 0.75), (10.0, 16, 1.0)]
FEASIBLE = 1e-5      # violation of the dynamics and boundary conditions allowed
SLACK = 1e-3         # violation of the state and control bounds allowed (the course's eps)
OPTIMAL = 1e-3       # relative excess cost allowed over the optimum
STAYS = 5e-2         # how far from the optimum by its warm start a solver may end (10 x the widest correct one)
NUDGE = 3e-2         # how far a warm start is from an optimum (the alternatives converge from 0.05, not from 0.1)
FAR = 0.15           # how far the warm start from near the solution for u_max = 1 is from it (it may end anywhere)
STOPPED = ("did the solver stop before the optimum? Read its message (trust-constr, an interior-point method, "
           "stalls on bounds that always hold with equality, such as on the fixed end states) or tighten its tolerances")


def _near(u, u_max, seed, size=NUDGE):
    """Controls within ``size`` of ``u``: a warm start, not an answer.

    Each entry moves by a pseudo-random amount (between a third of ``size`` and ``size``, from
    ``seed``) in a pseudo-random direction, turned inward where outward would come within a third of
    ``size`` of a bound: nothing clips, so no entry shows that the optimum sits on a bound there,
    and without the hidden module's seed the steps cannot be undone.
    """
    rng = np.random.default_rng(seed)
    step = rng.uniform(size / 3, size, len(u)) * rng.choice([-1.0, 1.0], len(u))
    return np.where(np.abs(u + step) > u_max - size / 3, u - step, u + step)


def _collocation_guess(u, t_f):
    """A collocation warm start ``z0`` from controls: their Euler rollout's states, then the controls."""
    return np.concatenate([*ref.euler_rollout(u, t_f), u])


def _straight_line_guess(N):
    """A warm start that is not the answer: states on the straight line, a constant heading."""
    s = np.linspace(0.0, 1.0, N + 1)
    return np.concatenate([ref.M * s, ref.l * s, np.full(N, 0.7)])


# The reference's work, done once per grader version (kept in the image) rather than inside a
# check's time budget (0.15 s).
_LOOSENED_OPTIMUM = dict(zip(SETTINGS, derived(
    "zermelos_problem.loosened_optimum", lambda: [ref.loosened_optimal_cost(*setting, SLACK) for setting in SETTINGS])))


def _grade_trajectory(x, y, u, setting, optimum, start=None):
    """Fraction and message for one trajectory: feasible (half), then optimal (all) and, when
    started near an optimum, at that optimum ``start`` (controls)."""
    t_f, N, u_max = setting
    if x.shape != (N + 1,) or y.shape != (N + 1,) or u.shape != (N,):
        return 0.0, f"expected x, y of shape ({N + 1},) and u of shape ({N},)"
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(np.isfinite(u))):
        return 0.0, "the solution has NaN or infinite values"
    report = ref.feasibility_report(x, y, u, t_f, u_max)
    broken = [name for name in ("dynamics", "initial", "terminal") if report[name] > FEASIBLE]
    broken += [name.replace("_", " ") for name in ("state_bounds", "control_bounds") if report[name] > SLACK + FEASIBLE]
    if broken:
        return 0.0, f"the solution is not feasible ({', '.join(broken)} violated)"
    note = ""
    used = max(report["state_bounds"], report["control_bounds"])
    if used > FEASIBLE:
        optimum = _LOOSENED_OPTIMUM[setting]
        note = (f"note: bounds exceeded by up to {used:.1e}, within the {SLACK:g} allowed (the course's "
                f"loosening); the cost is compared with the optimum of the loosened problem")
    excess = (report["cost"] - optimum) / optimum
    if excess > OPTIMAL:
        return 0.5, "; ".join(filter(None, [f"feasible, but the cost is {100 * excess:.2g}% above the optimum: "
                                            f"{STOPPED}", note]))
    if start is not None:
        moved = float(np.max(np.abs(u - start)))
        if moved > STAYS:
            # The problem is symmetric: the mirror image of the optimum started near is the other one.
            where = ("at the other optimum: is the initial guess you were given used?"
                     if np.max(np.abs(u - start[::-1])) <= STAYS else f"at no optimum: {STOPPED}")
            return 0.0, f"started near an optimum, your solver ended {moved:.2g} away from it, {where}"
    return 1.0, note


def _check_all(trajectory):
    """A check scoring each call's trajectory: half for feasibility, half for optimality (the
    reference's solution of the same call gives the optimal cost); a call started near an optimum
    (``outcome.test_starts``) also has to end there."""
    def check(outcome):
        fractions, messages = [], []
        for i, (setting, start) in enumerate(zip(outcome.test_settings, outcome.test_starts)):
            why = failure(outcome.student[i])
            if why:
                fractions.append(0.0)
                messages.append((False, why))
                continue
            try:
                x, y, u = trajectory(outcome.student[i].value, setting)
            except (TypeError, ValueError, IndexError):
                fractions.append(0.0)
                messages.append((False, "the returned value does not have the documented form"))
                continue
            optimum = ref.discrete_cost(trajectory(outcome.reference(i), setting)[2], setting[0])
            fraction, message = _grade_trajectory(x, y, u, setting, optimum, start)
            fractions.append(fraction)
            if message:  # a failure's reason, or a note on a pass (listed after the failures)
                messages.append((fraction >= 1, f"(t_f, N, u_max) = {setting}: {message}"))
        return Score(float(np.mean(fractions)), "; ".join(m for _, m in sorted(messages, key=lambda m: m[0])[:2]))
    return check


def _collocation(value, setting):
    x, y, u = (as_array(v) for v in value)
    return x, y, u


def _shooting(value, setting):
    u = as_array(value)
    x, y = ref.euler_rollout(u, setting[0])
    return x, y, u


def _solver_test(function, name, what, points, settings, trajectory, warms=None):
    """A test solving each setting; ``warms`` gives per call the warm-start keyword and, when the
    guess is near an optimum the solver must end at, that optimum's controls (then the test
    ``reveals``: it runs after every solve, in either method, from scratch)."""
    reveals = warms is not None
    warms = warms or [({}, None)] * len(settings)
    calls = tuple(Call(function, setting, {"verbose": False, **kwargs})
                  for setting, (kwargs, _) in zip(settings, warms))
    check = _check_all(trajectory)
    starts = [start for _, start in warms]
    return Case(function, name, what, points, calls,
                lambda outcome: check(_with_settings(outcome, settings, starts)), timeout=90,
                reveals=reveals)


def _with_settings(outcome, settings, starts):
    outcome.test_settings, outcome.test_starts = settings, starts
    return outcome


# The optimum the default guess reaches for (10, 20, 0.75) and its mirror image, the other optimum
# (the check's, never sent); warm starts near the mirror image, and near the solution for
# u_max = 1 (across a changed problem, as in the course's notebook). The reference's solves are
# kept per grader version (derived), so a grading process does not pay for them.
_U_DEFAULT, _U_WIDE = derived("zermelos_problem.warm_starts", lambda: [
    ref.zermelo_direct_collocation(*SETTINGS[1], verbose=False)[2],
    ref.zermelo_direct_collocation(*SETTINGS[0], verbose=False)[2]])
_U_MIRROR = _U_DEFAULT[::-1].copy()
_NEAR_MIRROR = _near(_U_MIRROR, SETTINGS[1][2], seed=23)
_NEAR_WIDE = _collocation_guess(_near(_U_WIDE, 1.0, seed=31, size=FAR), SETTINGS[0][0])

TESTS = (
    _solver_test("zermelo_direct_collocation", "solve",
                 "Direct collocation for (t_f, N, u_max) = (10, 20, 1), (10, 20, 0.75) and (10, 16, 1): "
                 "feasible (Euler dynamics, boundary conditions, bounds) and optimal.", 6,
                 SETTINGS, _collocation),
    _solver_test("zermelo_direct_collocation", "warm_start",
                 "Direct collocation for (10, 20, 0.75) from given initial guesses z0: from near the solution "
                 "for u_max = 1 and from a straight line it reaches a feasible optimum; from near an optimum "
                 "(the mirror image of the one the default guess reaches) it ends there.", 3,
                 SETTINGS[1:2] * 3, _collocation,
                 [({"z0": _NEAR_WIDE}, None), ({"z0": _straight_line_guess(SETTINGS[1][1])}, None),
                  ({"z0": _collocation_guess(_NEAR_MIRROR, SETTINGS[1][0])}, _U_MIRROR)]),
    _solver_test("zermelo_direct_shooting", "solve",
                 "Direct shooting for (t_f, N, u_max) = (10, 20, 1), (10, 20, 0.75) and (10, 16, 1): "
                 "the Euler rollout of your controls is feasible and optimal.", 6,
                 SETTINGS, _shooting),
    _solver_test("zermelo_direct_shooting", "warm_start",
                 "Direct shooting for (10, 20, 0.75) from given initial guesses u0: from constant headings "
                 "it reaches a feasible optimum; from near an optimum (the mirror image of the one the "
                 "default guess reaches) it ends there.", 3,
                 SETTINGS[1:2] * 2, _shooting,
                 [({"u0": np.full(SETTINGS[1][1], 0.5)}, None), ({"u0": _NEAR_MIRROR}, _U_MIRROR)]),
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

#: Realistic mistakes, each in one graded function: each must cost points there and nowhere else.
MUTANTS = (
    Mutation("zermelo_direct_collocation", "y[1:] - y[:-1] - h * v * np.sin(u),",
             "y[1:] - y[:-1] - h * v * np.cos(u),", "cos for sin in the y dynamics"),
    Mutation("zermelo_direct_collocation", "[x[0], y[0], x[N] - M, y[N] - l]",
             "[x[0], y[0], x[N] - l, y[N] - M]", "target coordinates swapped"),
    Mutation("zermelo_direct_collocation", "h * (v * np.cos(u) + flow(y[:-1])),",
             "h * (v * np.cos(u) - flow(y[:-1])),", "current with the wrong sign"),
    Mutation("zermelo_direct_shooting", "return np.array([x[N] - M, y[N] - l])",
             "return np.array([x[N] - M, y[N] - l / 2])", "terminal condition on half the river"),
    Mutation("zermelo_direct_shooting", "bounds=Bounds(-u_max * np.ones(N), u_max * np.ones(N))",
             "bounds=Bounds(-np.pi * np.ones(N), np.pi * np.ones(N))", "control bound ignored"),
    Mutation("zermelo_direct_shooting", "h = t_f / N\n", "h = t_f / (N + 1)\n", "off-by-one step length"),
    Mutation("zermelo_direct_collocation", "    if z0 is None:\n", "    if True:\n", "initial guess z0 ignored"),
    Mutation("zermelo_direct_shooting", "    if u0 is None:\n", "    if True:\n", "initial guess u0 ignored"),
)
