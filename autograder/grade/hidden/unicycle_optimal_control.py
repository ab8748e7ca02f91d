"""Hidden tests of ch02/exercises/unicycle_optimal_control.ipynb (Problem 5, single shooting).

Pointwise functions are compared with the reference at random inputs. The
boundary residual is compared up to the sign of each component and a multiple
of 2 pi in the heading (any such convention drives Newton's method to the same
roots), as its docstring says. The whole-chain test runs the student's chain
through the given single_shooting's Newton loop and accepts any extremal: the
reference's own Newton steps from the returned (p0, T) must reach a true
extremal within ``ref.EXTREMAL_DISTANCE``, and the student's own
noc_trajectories there must end at xT.
"""
import functools

import numpy as np

from solutions import unicycle_optimal_control as ref

from ...testing.budget import OverBudget
from ...testing.checks import failure, matches_reference, per_call
from ...testing.compare import as_array, mismatch
from ...testing.spec import WHOLE_CHAIN, Call, Case, Figure, Mutation, Result, Score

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
# Integrations at well-conditioned inputs: odeint at rtol = atol = 1e-6 and fixed-step RK4 with one
# step per output interval (tests/grader/alternatives) stay well inside these.
INTEGRATED = dict(rtol=1e-4, atol=1e-6)
# Where the whole chain's Newton loop stops: below the 1e-5 its noc_trajectories must end within
# (the residual's first components are that end's errors), and no tighter: Newton's method, which
# converges quadratically, stops one step earlier than at 1e-9. The reference stops at step 5,
# |residual| = 3.4e-6, 3.6e-6 from the true extremal and 2.4e-6 from x_T; at 1e-9 it took a sixth
# step, a sixth of the time of the course's longest test.
SHOOTING_TOL = 5e-6
# How far (relative) the residual and Jacobian that a student's newton_step is checked against
# (reported by the worker, so student-controlled) may be from the accurate ones: fixed-step RK4 with
# one step per output interval (tests/grader/alternatives) is 17 % off near the shooting guess.
OWN_SYSTEM = 0.5


def _up_to_sign(got, want, period=None):
    """got = +-want, or +-want plus a multiple of ``period``, within INTEGRATED's tolerances."""
    for candidate in (want, -want):
        if period is not None:
            candidate = candidate + period * np.round((got - candidate) / period)
        if abs(got - candidate) <= INTEGRATED["atol"] + INTEGRATED["rtol"] * abs(want):
            return True
    return False


def _residual_up_to_signs(outcome, i):
    """(x(T) - xT, H(T)), each component of either sign, the heading error up to a multiple of 2 pi."""
    got = as_array(outcome.student[i].value)
    if got is None or got.shape != (4,):
        return "should return the 4 terminal conditions, shape (4,)"
    if not np.all(np.isfinite(got)):
        return "returned NaN or infinite values"
    want = np.asarray(outcome.reference(i), dtype=float)
    names = ("x(T) - xT", "y(T) - yT", "theta(T) - thetaT (up to a multiple of 2 pi)")
    for k, name in enumerate(names):
        if not _up_to_sign(got[k], want[k], 2 * np.pi if k == 2 else None):
            return f"component {k} is not {name}, of either sign"
    if not _up_to_sign(got[3], want[3]):
        if abs(want[3]) > 1e-3 and np.sign(got[3]) * np.sign(want[3]) != 0:
            return (f"the last component is {got[3] / want[3]:.2f} times H(T): return H(T) itself "
                    "(either sign), as the docstring says")
        return "the last component is not H(T), of either sign"
    return None


@functools.cache
def _accurate_system(shot):
    """The accurate residual and its Jacobian at SHOTS[shot], computed here (under a second for all)."""
    p0, T = SHOTS[shot]
    return ref.shooting_residual(p0, T, X0, XT), ref.shooting_jacobian(p0, T, X0, XT)


def _system_mismatch(residual, jacobian, shot):
    """Why the (residual, Jacobian) the worker reported is not the boundary residual's at SHOTS[shot],
    in the student's conventions (each component's sign, the heading error's multiple of 2 pi), or None."""
    want_r, want_j = _accurate_system(shot)
    if residual.shape != (4,) or jacobian.shape != (4, 4):
        return "your boundary_residual and its Jacobian should have shapes (4,) and (4, 4)"
    signs = np.where(np.sum(jacobian * want_j, axis=1) < 0, -1.0, 1.0)
    residual, jacobian = signs * residual, signs[:, None] * jacobian
    want_r = want_r + np.r_[0.0, 0.0, 2 * np.pi * np.round((residual[2] - want_r[2]) / (2 * np.pi)), 0.0]
    off = max(np.linalg.norm(residual - want_r) / (np.linalg.norm(want_r) + 1e-6),
              np.linalg.norm(jacobian - want_j) / np.linalg.norm(want_j))
    if not off <= OWN_SYSTEM:
        return (f"your boundary_residual or its Jacobian at (p0, T) is {off:.1e} (relative) from the accurate one, "
                "so the step cannot be checked against it: check boundary_residual first")
    return None


def _newton_step_on_own_residual(outcome, i):
    """Call i is newton_step from SHOTS[i // 2], call i + 1 the student's own residual and its Jacobian
    there: those must be the boundary residual's (checked here, as the worker computed them), and the
    step z - J^-1 r."""
    p0, T = SHOTS[i // 2]
    try:
        residual, jacobian = (as_array(a) for a in outcome.student[i + 1].value)
        why = _system_mismatch(residual, jacobian, i // 2)
        step = np.r_[p0, T] - np.linalg.solve(jacobian, residual)
    except (TypeError, ValueError, AttributeError, np.linalg.LinAlgError):
        return failure(outcome.student[i + 1]) or "your boundary_residual's Jacobian could not be computed"
    got = outcome.student[i].value
    return why or mismatch(got, (step[:3], step[3]), **INTEGRATED)


def _whole_chain(outcome):
    """Half for a (p0, T) near a true extremal (the reference's Newton steps from it reach one within
    ref.EXTREMAL_DISTANCE), half for the student's own noc_trajectories ending at xT from there."""
    why = failure(outcome.student[0])
    if why:
        return Score(0.0, why)
    try:
        p0, T = as_array(outcome.student[0].value[0]), float(outcome.student[0].value[1])
        if p0 is None or p0.shape != (3,):
            raise ValueError
    except (TypeError, ValueError, IndexError):
        return Score(0.0, "single_shooting with your functions did not return (p0, T)")
    fractions, messages = [], []
    far = ref.far_from_extremals(p0, T, X0, XT)
    if far:
        fractions.append(0.0)
        messages.append(f"your (p0, T) is far from any extremal: {far}")
    else:
        try:
            extremal = ref.nearby_extremal(p0, T, X0, XT)
        except OverBudget as exc:
            extremal, far = None, f"the check stopped after {exc.seconds:g} s"
        distance = np.inf if extremal is None else float(np.linalg.norm(np.r_[p0, T] - extremal))
        fractions.append(1.0 if distance <= ref.EXTREMAL_DISTANCE else 0.0)
        if extremal is None:
            messages.append("your (p0, T) is far from any extremal: "
                            + (far or "Newton's method on an accurate residual does not converge from it"))
        elif distance > ref.EXTREMAL_DISTANCE:
            messages.append(f"your (p0, T) is {distance:.1e} from the true extremal nearby (T = {extremal[3]:.6f}); "
                            f"a correct chain integrating at rtol 1e-6 or finer lands within "
                            f"{ref.EXTREMAL_DISTANCE:g}")
    why = failure(outcome.student[1])
    try:
        reached = why is None and float(np.max(np.abs(as_array(outcome.student[1].value[1])[-1] - XT))) < 1e-5
    except (TypeError, ValueError, IndexError):
        reached = False
    fractions.append(1.0 if reached else 0.0)
    if not reached:
        messages.append(why or "your noc_trajectories (at its default N) from your (p0, T) does not end at "
                               "x(T) = (5, 5, pi/2) within 1e-5")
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
    Case("unicycle_dynamics", "values", "dx/dt = (v cos theta, v sin theta, omega) at random states and controls.",
         2, tuple(Call("unicycle_dynamics", (x, u)) for x, u in zip(STATES, CONTROLS)),
         matches_reference(**POINTWISE)),
    Case("hamiltonian", "values", "H(x, p, u) at random states, costates and controls.", 2,
         tuple(Call("hamiltonian", (x, p, u)) for x, p, u in zip(STATES, COSTATES, CONTROLS)),
         matches_reference(**POINTWISE)),
    Case("optimal_control", "values", "u*(x, p), the minimiser of H, at random states and costates.", 3,
         tuple(Call("optimal_control", (x, p)) for x, p in zip(STATES, COSTATES)),
         matches_reference(**POINTWISE)),
    Case("noc_ode", "values", "(dx/dt, dp/dt) of the necessary conditions at random (x, p).", 4,
         tuple(Call("noc_ode", ((x, p), 0.5)) for x, p in zip(STATES, COSTATES)),
         matches_reference(**POINTWISE)),
    Case("noc_trajectories", "values",
         "ts, xs, us, ps from integrating the necessary conditions (default N and N = 50).", 4,
         tuple(Call("noc_trajectories", args) for args in TRAJECTORY_INPUTS)
         + (Call("noc_trajectories", TRAJECTORY_INPUTS[1], {"N": 50}),),
         matches_reference(**INTEGRATED), timeout=60),
    Case("boundary_residual", "values",
         "The four terminal conditions (x(T) - xT and H(T)) at several (p0, T); signs may differ.", 4,
         tuple(Call("boundary_residual", (p0, T, X0, XT)) for p0, T in SHOTS),
         per_call(_residual_up_to_signs), timeout=60),
    Case("newton_step", "values", "One Newton step on the boundary residual from several (p0, T).", 4,
         tuple(Call("newton_step", (p0, T, X0, XT)) for p0, T in SHOTS),
         matches_reference(**INTEGRATED), timeout=90,
         # With the reference's boundary_residual (odeint: reverse mode only) jax.jacfwd fails: then
         # the step is checked against the student's own residual and its Jacobian.
         alone=Case("newton_step", "values", "One Newton step on your own boundary residual from several (p0, T).",
                    4, tuple(Call(f, (p0, T, X0, XT)) for p0, T in SHOTS for f in ("newton_step", "newton_system")),
                    per_call(_newton_step_on_own_residual, calls=range(0, 2 * len(SHOTS), 2)), timeout=90,
                    drivers=("newton_system",))),
    Case(WHOLE_CHAIN, "single_shooting",
         "Your whole chain: single_shooting's Newton loop from the notebook's guess reaches a (p0, T) within "
         f"{ref.EXTREMAL_DISTANCE:g} of a true extremal (the grader's accurate Newton steps from it converge "
         "there), and your noc_trajectories from it ends at x(T) = xT.", 7,
         (Call("shooting_for_grading", (np.asarray(ref.P0_GUESS, float), float(ref.T_GUESS), X0, XT),
               {"max_iters": 10, "tol": SHOOTING_TOL, "T_largest": ref.T_LARGEST, "p_largest": ref.P_LARGEST}),
          Call("noc_trajectories", (X0, Result(0, (0,)), Result(0, (1,))))),
         # A diverging chain stops at its first far step (the driver); correct chains written with
         # Python loops take 15-20 times the reference's time here: the limit leaves them room.
         _whole_chain, isolated=False, timeout=90, drivers=("shooting_for_grading",), limit_factor=30),
)

FIGURES = (
    Figure("Problem 5: your unicycle path and controls (single shooting with your functions)",
           f"{WHOLE_CHAIN}::single_shooting", _draw_solution),
)

#: Realistic mistakes, each in one graded function: each must cost points there and nowhere else.
MUTANTS = (
    Mutation("unicycle_dynamics", "u[0] * jnp.cos(x[2]), u[0] * jnp.sin(x[2])",
             "u[0] * jnp.sin(x[2]), u[0] * jnp.cos(x[2])", "sin and cos swapped"),
    # Both make the whole chain diverge at its first Newton step (T = -5e9, T = 1e13): the
    # driver then stops before integrating there.
    Mutation("unicycle_dynamics", "u[0] * jnp.cos(x[2]), u[0] * jnp.sin(x[2])",
             "u[1] * jnp.cos(x[2]), u[0] * jnp.sin(x[2])", "omega for v in dx/dt"),
    Mutation("unicycle_dynamics", "u[0] * jnp.sin(x[2]), u[1]])", "u[0] * jnp.sin(x[2]), u[0]])",
             "v for omega in dtheta/dt"),
    Mutation("hamiltonian", "alpha + jnp.sum(u ** 2)", "jnp.sum(u ** 2)", "running cost without alpha"),
    Mutation("optimal_control", "-p[2] / 2])", "-p[2]])", "factor 1/2 missing in omega*"),
    Mutation("optimal_control", "[-(p[0] * jnp.cos(x[2])", "[(p[0] * jnp.cos(x[2])", "sign of v*"),
    Mutation("noc_ode", "dp = jnp.array([0.0, 0.0, u[0] *", "dp = jnp.array([0.0, 0.0, -u[0] *",
             "costate equation with the wrong sign"),
    Mutation("noc_trajectories", "ts = jnp.linspace(0.0, T, N)", "ts = jnp.linspace(0.0, T, N + 1)",
             "one sample too many"),
    Mutation("noc_trajectories", "us = jax.vmap(optimal_control)(xs, ps)",
             "us = jax.vmap(optimal_control)(xs, jnp.broadcast_to(ps[0], ps.shape))",
             "controls from the initial costate only"),
    Mutation("boundary_residual", "hamiltonian(xs[-1], ps[-1], us[-1]))",
             "hamiltonian(xs[-1], ps[-1], us[-1]) - alpha)", "free-final-time condition H(T) = alpha"),
    Mutation("newton_step", "z = z - jnp.linalg.solve(", "z = z + jnp.linalg.solve(", "step in the wrong direction"),
    Mutation("newton_step", "jax.jacrev(residual)(z), residual(z)", "jax.jacrev(residual)(z).T, residual(z)",
             "transposed Jacobian"),
)
