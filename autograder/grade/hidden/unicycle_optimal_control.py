"""Hidden tests of ch02/exercises/unicycle_optimal_control.ipynb (Problem 5, single shooting).

Pointwise functions are compared with the reference at random inputs. The
boundary residual is compared up to the sign of each component (any sign
convention drives Newton's method the same way). The end-to-end test runs the
student's whole chain through the given single_shooting and accepts any
extremal: the returned (p0, T) must satisfy the boundary conditions.
"""
import numpy as np

from solutions import unicycle_optimal_control as ref

from ...testing.checks import failure, matches_reference, per_call
from ...testing.compare import as_array, mismatch
from ...testing.spec import Call, Figure, Result, Score, Test

X0 = np.array([0.0, 0.0, np.pi / 2])
XT = np.array([5.0, 5.0, np.pi / 2])
_rng = np.random.default_rng(5)
STATES = _rng.uniform(-3, 3, size=(6, 3))
COSTATES = _rng.uniform(-2, 2, size=(6, 3))
CONTROLS = _rng.uniform(-2, 2, size=(6, 2))
# Shooting unknowns near and farther from the extremal, and elsewhere (all integrable).
SHOTS = [(np.array(ref.P0_GUESS, dtype=float) + d, float(ref.T_GUESS) + dt)
         for d, dt in [(0.0, 0.0), (np.array([0.05, -0.03, 0.02]), 0.5), (np.array([-0.1, 0.1, 0.1]), -1.0)]]
# Well-conditioned integrations: near the shooting guess, trajectories are sensitive enough
# that integrators at their default tolerances differ by 1e-5.
TRAJECTORY_INPUTS = [(np.array([1.0, -2.0, 0.3]), np.array([0.5, 0.3, -0.4]), 4.0),
                     (np.array([1.0, -1.0, 0.3]), np.array([0.4, -0.2, 0.3]), 3.0)]
POINTWISE = dict(rtol=1e-6, atol=1e-9)
INTEGRATED = dict(rtol=1e-4, atol=1e-6)   # other integrators and tolerances are fine


def _residual_up_to_signs(outcome, i):
    got = as_array(outcome.student[i].value)
    if got is None or got.shape != (4,):
        return "should return the 4 terminal conditions, shape (4,)"
    return mismatch(np.abs(got), np.abs(np.asarray(outcome.reference(i), dtype=float)), **INTEGRATED)


def _end_to_end(outcome):
    """Half for a converged extremal (checked with the reference residual), half for reaching x(T) = xT
    with the student's own noc_trajectories at it."""
    fractions, messages = [], []
    why = failure(outcome.student[0])
    if why:
        return Score(0.0, why)
    try:
        p0, T = as_array(outcome.student[0].value[0]), float(outcome.student[0].value[1])
        residual = float(np.linalg.norm(ref.shooting_residual(p0, T, X0, XT)))
    except (TypeError, ValueError, IndexError):
        return Score(0.0, "single_shooting with your functions did not return (p0, T)")
    # 1e-4: the true residual of a converged shooting run is the integrator's error (about 3e-6 for
    # odeint at its default tolerances here); a non-converged one is far larger.
    converged = np.isfinite(residual) and residual < 1e-4 and T > 0
    fractions.append(1.0 if converged else 0.0)
    if not converged:
        messages.append("single shooting with your functions did not converge to an extremal "
                        f"(true boundary residual {residual:.1e})")
    why = failure(outcome.student[1])
    try:
        reached = why is None and float(np.max(np.abs(as_array(outcome.student[1].value[1])[-1] - XT))) < 1e-5
    except (TypeError, ValueError, IndexError):
        reached = False
    fractions.append(1.0 if reached else 0.0)
    if not reached:
        messages.append(why or "your noc_trajectories at your solution does not end at x(T) = (5, 5, pi/2)")
    return Score(float(np.mean(fractions)), "; ".join(messages))


def _draw_solution(outcome, subplots):
    ts, xs, us, _ = (np.asarray(a, dtype=float) for a in outcome.student[1].value)
    ref_ts, ref_xs, ref_us, _ = (np.asarray(a, dtype=float) for a in outcome.reference(1))
    figure, (path, controls) = subplots(1, 2, figsize=(9, 3.5))
    path.plot(ref_xs[:, 0], ref_xs[:, 1], "k-", lw=2, label="reference")
    path.plot(xs[:, 0], xs[:, 1], "o--", ms=3, label="yours")
    path.set_xlabel("x")
    path.set_ylabel("y")
    path.set_aspect("equal")
    path.legend()
    for k, name in enumerate(("v", "omega")):
        controls.plot(ref_ts, ref_us[:, k], "-", lw=2, label=f"{name} (reference)")
        controls.plot(ts, us[:, k], "o--", ms=3, label=f"{name} (yours)")
    controls.set_xlabel("t")
    controls.legend(fontsize=7)
    return figure


TESTS = (
    Test("unicycle_dynamics", "values", "dx/dt = (v cos theta, v sin theta, omega) at random states and controls.",
         2, tuple(Call("unicycle_dynamics", (x, u)) for x, u in zip(STATES, CONTROLS)),
         matches_reference(**POINTWISE)),
    Test("hamiltonian", "values", "H(x, p, u) at random states, costates and controls.", 2,
         tuple(Call("hamiltonian", (x, p, u)) for x, p, u in zip(STATES, COSTATES, CONTROLS)),
         matches_reference(**POINTWISE)),
    Test("optimal_control", "values", "u*(x, p), the minimiser of H, at random states and costates.", 3,
         tuple(Call("optimal_control", (x, p)) for x, p in zip(STATES, COSTATES)),
         matches_reference(**POINTWISE)),
    Test("noc_ode", "values", "(dx/dt, dp/dt) of the necessary conditions at random (x, p).", 4,
         tuple(Call("noc_ode", ((x, p), 0.5)) for x, p in zip(STATES, COSTATES)),
         matches_reference(**POINTWISE)),
    Test("noc_trajectories", "values",
         "ts, xs, us, ps from integrating the necessary conditions (default N and N = 50).", 4,
         tuple(Call("noc_trajectories", args) for args in TRAJECTORY_INPUTS)
         + (Call("noc_trajectories", TRAJECTORY_INPUTS[1], {"N": 50}),),
         matches_reference(**INTEGRATED), timeout=60),
    Test("boundary_residual", "values",
         "The four terminal conditions (x(T) - xT and H(T)) at several (p0, T); signs may differ.", 4,
         tuple(Call("boundary_residual", (p0, T, X0, XT)) for p0, T in SHOTS),
         per_call(_residual_up_to_signs), timeout=60),
    Test("newton_step", "values", "One Newton step on the boundary residual from several (p0, T).", 4,
         tuple(Call("newton_step", (p0, T, X0, XT)) for p0, T in SHOTS),
         matches_reference(**INTEGRATED), timeout=90),
    Test("newton_step", "end_to_end",
         "Your whole chain: single_shooting from the notebook's guess converges to an extremal, and your "
         "noc_trajectories there ends at x(T) = xT.", 7,
         (Call("single_shooting", (np.asarray(ref.P0_GUESS, float), float(ref.T_GUESS), X0, XT),
               {"max_iters": 10, "tol": 1e-9}),
          Call("noc_trajectories", (X0, Result(0, (0,)), Result(0, (1,))), {"N": 50})),
         _end_to_end, isolated=False, timeout=90),
)

FIGURES = (
    Figure("Problem 5: your unicycle path and controls (single shooting with your functions)",
           "newton_step::end_to_end", _draw_solution),
)
