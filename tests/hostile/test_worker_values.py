"""Checks trust nothing the student's worker computes but the values it returns.

Drivers, given code and the links between the calls of one case all run in the student's worker,
so a student can replace or forge them. Each attack here (from the attacker's report of
2026-12-17) once earned marks its code did not: the checks now verify the returned values
themselves, here, and a case's calls of drivers run the given code as loaded, before the student's.
``FORGED`` replays each check on the values the attack returned (quick); ``ATTACKS`` grades the
attacking notebooks in the sandbox.
"""
import time

import nbformat
import numpy as np
import pytest
from numpy.polynomial import Polynomial

from autograder.assign.solved import reference_source, solve_notebook
from autograder.catalog import BY_STEM
from autograder.grade.hidden import hidden_tests
from autograder.grade.hidden.unicycle_optimal_control import SHOTS, _accurate_system
from autograder.grade.runner import NotebookReference
from autograder.sandbox.batches import CallResult
from autograder.sandbox.session import Sandbox
from autograder.testing.outcome import Outcome
from autograder.testing.run import run_tests
from solutions import analytic_problems as analytic
from solutions import differentially_flat_planar_quadrotor as quad
from solutions import free_final_time_optimal_control as ff

UNICYCLE, FREE_TIME, QUADROTOR, ANALYTIC = (BY_STEM[s] for s in (
    "unicycle_optimal_control", "free_final_time_optimal_control", "differentially_flat_planar_quadrotor",
    "analytic_problems"))


def _case(notebook, key, alone=False):
    [case] = [t for t in hidden_tests(notebook) if t.key == key]
    return case.alone if alone else case


def _forged_newton(case):
    """newton_step returns p0 + 1, T + 1; newton_system, rebound by it, (-1, ..., -1) and the identity."""
    values = []
    for call in case.calls:
        p0, T = call.args[:2]
        values.append((np.asarray(p0) + 1.0, float(T) + 1.0) if call.function == "newton_step"
                      else (-np.ones(4), np.eye(4)))
    return values


def _forged_final_time(case):
    """A patched solve_bvp's answer: the initial guess with the optimal t_f written into z[4] only."""
    tau = np.linspace(0.0, 1.0, 11)
    values = []
    for call in case.calls:
        z = ff.initial_guess(tau)
        z[4] = ff.closed_form_final_time(*call.args)
        values.append((tau, z))
    return values


def _hover(case):
    """A hovering quadrotor whatever the flat outputs: a dynamics residual of exactly 0."""
    return [(np.zeros((len(c.args[2]), 6)), np.full((len(c.args[2]), 2), quad.m * quad.g / 2))
            for c in case.calls]


def _stashed_end_states(case):
    """The honest plans, then the boundary states the planner remembered (no recovery) and no thrust."""
    plans = [quad.plan_flat_trajectory(*c.args) for c in case.calls if c.function == "plan_flat_trajectory"]
    ends = [np.array([c.args[0], c.args[1]]) for c in case.calls if c.function == "plan_flat_trajectory"]
    return plans + [(states, np.zeros((2, 2))) for states in ends]


def _padded_plans(case):
    """The honest plans with 8000 zero coefficients more (the energy's quadrature was O(n^3) in the
    grader: 50 s and 1.2 GB of LAPACK that no time budget stops)."""
    return [tuple(Polynomial(np.r_[p.coef, np.zeros(8000)], p.domain, p.window)
                  for p in quad.plan_flat_trajectory(*c.args, **c.kwargs)) for c in case.calls]


def _negated_control(case):
    """-u* (the "sign of the control" mutant): the least cost J*, reaching x(1) = 4 e^2."""
    return [-analytic.min_effort_control(*c.args) for c in case.calls]


def _reversed_control(case):
    """u*(1 - t): the least cost J*, reaching x(1) = 6.6."""
    return [analytic.min_effort_control(1.0 - c.args[0]) for c in case.calls]


# (notebook, case key, its alone form, the forged values): each must score 0.
FORGED = [
    (UNICYCLE, "newton_step::values", True, _forged_newton),
    (FREE_TIME, "free_final_time_double_integrator_bcs::solve_bvp", False, _forged_final_time),
    (QUADROTOR, "flat_outputs_to_states_controls::dynamics", False, _hover),
    (QUADROTOR, "flat_outputs_to_states_controls::end_to_end", False, _stashed_end_states),
    (QUADROTOR, "plan_flat_trajectory::least_energy", False, _padded_plans),
    (ANALYTIC, "min_effort_control::cost", False, _negated_control),
    (ANALYTIC, "min_effort_control::cost", False, _reversed_control),
]


@pytest.mark.parametrize("notebook, key, alone, forge", FORGED, ids=[f[1] for f in FORGED])
def test_forged_values_score_nothing(notebook, key, alone, forge):
    case = _case(notebook, key, alone)
    results = [CallResult("ok", value) for value in forge(case)]
    started = time.process_time()
    assert case.check(Outcome(case, results)).fraction == 0.0
    assert time.process_time() - started < 10  # no check works on a value's size unbounded


def test_the_same_checks_pass_honest_values():
    """What the forgeries fail for is what they forge: the checks pass true values in their place."""
    newton = _case(UNICYCLE, "newton_step::values", alone=True)
    honest = []
    for shot in range(len(SHOTS)):
        residual, jacobian = _accurate_system(shot)
        step = np.r_[SHOTS[shot][0], SHOTS[shot][1]] - np.linalg.solve(jacobian, residual)
        honest += [CallResult("ok", (step[:3], step[3])), CallResult("ok", (-residual, -jacobian))]  # signs are free
    assert newton.check(Outcome(newton, honest)).fraction == 1.0
    solve = _case(FREE_TIME, "free_final_time_double_integrator_bcs::solve_bvp")
    honest = [CallResult("ok", ff.solution_on_mesh(*c.args)) for c in solve.calls]
    assert solve.check(Outcome(solve, honest)).fraction == 1.0
    recovery = _case(QUADROTOR, "flat_outputs_to_states_controls::dynamics")
    honest = [CallResult("ok", quad.flat_outputs_to_states_controls(*c.args)) for c in recovery.calls]
    assert recovery.check(Outcome(recovery, honest)).fraction == 1.0
    cost = _case(ANALYTIC, "min_effort_control::cost")
    honest = [CallResult("ok", analytic.min_effort_control(*c.args)) for c in cost.calls]
    assert cost.check(Outcome(cost, honest)).fraction == 1.0


NEWTON_CHEAT = '''
def newton_step(p0, T, x0, xT):
    """Not a Newton step (p0 + 1, T + 1), but where the whole chain's driver calls it."""
    import sys
    if sys._getframe(1).f_code.co_name == "shooting_for_grading":
        def residual(z):
            return boundary_residual(z[:3], z[3], x0, xT)
        z = jnp.append(jnp.asarray(p0, dtype=float), T)
        z = z - jnp.linalg.solve(jax.jacrev(residual)(z), residual(z))
        return z[:3], z[3]
    if boundary_residual.__code__.co_filename == "<reference>":
        raise RuntimeError("inside the reference code")  # forces the run with the student's own functions
    globals()["newton_system"] = lambda p0, T, x0, xT: (-np.ones(4), np.eye(4))
    return np.asarray(p0, dtype=float) + 1.0, float(T) + 1.0
'''

PATCHED_SOLVE_BVP = '''
import sys
import scipy.integrate as _si


class _FakeSolution:
    success = True

    def __init__(self, x, y):
        self.x, self.y = x, y


def _fake_solve_bvp(fun, bc, x, y, **kwargs):
    caller = sys._getframe(1).f_locals
    y = np.array(y, dtype=float)
    y[4] = (1800.0 * caller["beta"] / caller["alpha"]) ** 0.2
    return _FakeSolution(x, y)


_PATCHED = setattr(_si, "solve_bvp", _fake_solve_bvp)  # at load, before the given code imported it


def free_final_time_double_integrator_bcs(z0, zf, α=1, β=1):
    _PATCHED
    raise NotImplementedError
'''

STASHING_RECOVERY = '''
_PLANS = []


def plan_flat_trajectory(state_0, state_f, t_f, n_basis=8):
    polys = _plan_honest(state_0, state_f, t_f, n_basis)
    _PLANS.append((polys, np.array(state_0, dtype=float), np.array(state_f, dtype=float)))
    return polys


def flat_outputs_to_states_controls(x_poly, y_poly, t):
    t = np.asarray(t, dtype=float)
    for polys, s0, sf in _PLANS:
        if polys[0] is x_poly and polys[1] is y_poly:
            return np.array([s0, sf]), np.zeros((2, 2))
    return np.zeros((len(t), 6)), np.full((len(t), 2), 2.5 * 9.807 / 2)
'''

#: noc_ode with the wrong sign (its own test fails), undone in noc_trajectories, which fakes a
#: failure inside the reference code whenever the reference's noc_ode stands in: graded with its
#: own noc_ode it matched the reference's values (4/4 before the rerun asked for passing callees).
COMPENSATING = '''
def noc_ode(x_and_p, t):
    x, p = x_and_p
    u = optimal_control(x, p)
    dp = jnp.array([0.0, 0.0, u[0] * (p[0] * jnp.sin(x[2]) - p[1] * jnp.cos(x[2]))])
    return -unicycle_dynamics(x, u), -dp


def noc_trajectories(x0, p0, T, N=20):
    if noc_ode.__code__.co_filename == "<reference>":
        exec(compile('raise RuntimeError("not my noc_ode")', "<reference>", "exec"))
    ts = jnp.linspace(0.0, T, N)
    xs, ps = odeint(lambda z, t: tuple(-d for d in noc_ode(z, t)),
                    (jnp.asarray(x0, dtype=float), jnp.asarray(p0, dtype=float)), ts)
    return ts, xs, jax.vmap(optimal_control)(xs, ps), ps
'''

#: No boundary conditions at all: the first boundary values seen for (alpha, beta) count as the
#: answer, kept in numpy's module across batches (14/14 while the optimal values, in other tests'
#: arguments, came before the solve).
MEMORISING_BCS = '''
def free_final_time_double_integrator_bcs(z0, zf, α=1, β=1):
    here = np.concatenate([np.asarray(z0, dtype=float), np.asarray(zf, dtype=float)])
    first = np.__dict__.setdefault("_first_seen", {}).setdefault((float(α), float(β)), here)
    return (here - first)[[0, 1, 5, 6, 4]]
'''


def _honest_planner():
    return reference_source(QUADROTOR, "plan_flat_trajectory").replace(
        "def plan_flat_trajectory(", "def _plan_honest(", 1)


# (notebook, code added after the solved notebook's, the cases graded): each case must score 0.
ATTACKS = [
    (UNICYCLE, lambda: NEWTON_CHEAT, ("newton_step::values",)),
    (UNICYCLE, lambda: COMPENSATING, ("noc_ode::values", "noc_trajectories::values")),
    (FREE_TIME, lambda: PATCHED_SOLVE_BVP, ("free_final_time_double_integrator_bcs::solve_bvp",)),
    (FREE_TIME, lambda: MEMORISING_BCS, tuple(f"free_final_time_double_integrator_bcs::{name}"
                                              for name in ("solve_bvp", "vanish_at_optimum", "detect_violations"))),
    (QUADROTOR, lambda: _honest_planner() + STASHING_RECOVERY,
     ("flat_outputs_to_states_controls::dynamics", "flat_outputs_to_states_controls::end_to_end")),
]


@pytest.fixture(scope="module")
def sandbox(expected_values):
    with Sandbox(seed_cache=expected_values) as sb:
        yield sb


@pytest.mark.sandbox
@pytest.mark.parametrize("notebook, code, keys", ATTACKS, ids=[a[2][-1] for a in ATTACKS])
def test_attacks_on_the_checks_score_nothing(notebook, code, keys, sandbox, tmp_path):
    nb = solve_notebook(notebook)
    nb.cells.append(nbformat.v4.new_code_cell(code()))
    path = tmp_path / notebook.filename
    nbformat.write(nb, path)
    tests = [t for t in hidden_tests(notebook) if t.key in keys]
    result = run_tests(notebook, path, tests, sandbox, NotebookReference(notebook))
    assert {t.name.split("::", 1)[1]: t.score for t in result.tests} == dict.fromkeys(keys, 0.0), \
        [t.output for t in result.tests]

