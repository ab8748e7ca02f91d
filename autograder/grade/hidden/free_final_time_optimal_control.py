"""Hidden tests of ch02/free_final_time_optimal_control.ipynb (Example 2.2.1, time-scaled).

The boundary-condition tests' arguments are the optimal boundary values, t_f among them: the
answer of the solve_bvp test. That test runs first (a whole chain's batch precedes the isolated
ones, and these tests ``reveal``), so a worker that keeps its arguments has seen none of them
when it answers it.
"""
import numpy as np

from solutions import free_final_time_optimal_control as ref

from ...testing.checks import failure, matches_reference, per_call
from ...testing.compare import as_array
from ...testing.spec import Call, Case, Mutation, Score

_rng = np.random.default_rng(221)
POINTS = _rng.normal(scale=3.0, size=(4, 5)) + np.array([0, 0, 0, 0, 5.0])
MESH = _rng.normal(scale=3.0, size=(5, 7)) + np.array([[0], [0], [0], [0], [5.0]])
WEIGHTS = [(1.0, 1.0), (0.5, 2.0), (3.0, 0.25)]  # (alpha, beta)
# solve_bvp's solution (tol 1e-6) meets the boundary conditions to its bc_tol, 1e-6, and the
# closed-form optimum along its mesh (error relative to 1 + |z|) far within these.
BCS = 1e-5
ALONG = 1e-3


def _at_solution(alpha, beta):
    z = ref.analytic_solution(np.array([0.0, 1.0]), alpha, beta)
    return z[:, 0], z[:, 1]


def _violations(alpha, beta):
    """Boundary values that break one condition each: both ends shifted, and the final time stretched."""
    z0, zf = _at_solution(alpha, beta)
    cases = []
    for end, k in [(0, 0), (0, 1), (1, 0), (1, 1)]:
        bad = [z0.copy(), zf.copy()]
        bad[end][k] += 0.5
        cases.append(tuple(bad))
    z0_t, zf_t = z0.copy(), zf.copy()
    z0_t[4] *= 1.2
    zf_t[4] *= 1.2
    cases.append((z0_t, zf_t))
    return cases


def _vanishes(outcome, i):
    residual = as_array(outcome.student[i].value)
    if residual is None or residual.shape != (5,):
        return "should return the 5 boundary residuals, shape (5,)"
    worst = float(np.max(np.abs(residual)))
    if worst < 1e-8:
        return None
    hint = (" (only the last one, the free-final-time condition: it is alpha t_f + H(1) = 0; the chapter's "
            "printed alpha r + r H(1) = 0 is wrong, see the warning in the notebook)"
            if np.max(np.abs(residual[:4])) < 1e-8 else "")
    return f"the residuals do not vanish at the optimal solution (largest {worst:.1e}){hint}"


def _detects(outcome, i):
    residual = as_array(outcome.student[i].value)
    if residual is None or residual.shape != (5,):
        return "should return the 5 boundary residuals, shape (5,)"
    return None if np.max(np.abs(residual)) > 1e-3 else \
        "a boundary value that breaks one of the five conditions gives residuals of zero"


def _detection_check(outcome):
    """Credit for detecting violations only when the residuals also vanish where they should."""
    first = failure(outcome.student[0]) or _vanishes(outcome, 0)
    if first:
        return Score(0.0, first)
    return per_call(_detects, calls=range(1, len(outcome.student)))(outcome)


def _solution(outcome, i):
    """The solution solve_bvp found with the student's functions (mesh and values, as returned),
    checked here: its final time, its boundary conditions and the closed-form optimum along the mesh."""
    alpha, beta = outcome.args(i)
    try:
        tau, z = (as_array(a) for a in outcome.student[i].value)
        if tau.ndim != 1 or z.shape != (5, tau.size) or tau.size < 2:
            raise ValueError
    except (TypeError, ValueError, AttributeError):
        return "the solve did not give a mesh and values z of shape (5, m)"
    if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(z))):
        return "solve_bvp with your functions did not converge"
    t_f = float(z[4, 0])
    want = float(ref.closed_form_final_time(alpha, beta))
    misprint = (1800.0 * beta / alpha) ** 0.25  # what the chapter's printed condition leads to
    if abs(t_f - want) > 1e-4 * want:
        if abs(t_f - misprint) <= 1e-4 * misprint:
            return (f"solve_bvp with your functions converges to t_f = {t_f:.4f}, the final time of the chapter's "
                    "misprinted condition alpha r + r H(1) = 0; the correct one is alpha r + H(1) = 0 (see the "
                    "warning in the notebook)")
        return "solve_bvp with your functions converges to another final time than the optimal one"
    ends = np.max(np.abs(ref.free_final_time_double_integrator_bcs(z[:, 0], z[:, -1], α=alpha, β=beta)))
    if abs(tau[0]) > 1e-12 or abs(tau[-1] - 1) > 1e-12 or np.any(np.diff(tau) <= 0) or not ends <= BCS:
        return ("the solution returned does not meet the boundary conditions on [0, 1] (checked with the "
                "correct ones)")
    optimum = ref.analytic_solution(tau, alpha, beta)
    if not np.max(np.abs(z - optimum) / (1 + np.abs(optimum))) <= ALONG:
        return "the solution returned is not the optimal trajectory along solve_bvp's mesh"
    return None


TESTS = (
    Case("free_final_time_double_integrator", "single_points",
         "dz/dtau at single points z of shape (5,), for several beta.", 3,
         tuple(Call("free_final_time_double_integrator", (0.3, z), {"β": b})
               for z, (_, b) in zip(POINTS, WEIGHTS + WEIGHTS[:1])),
         matches_reference(rtol=1e-9, atol=1e-12)),
    Case("free_final_time_double_integrator", "mesh",
         "dz/dtau on a mesh, z of shape (5, m) as solve_bvp passes it (default beta too).", 3,
         (Call("free_final_time_double_integrator", (np.linspace(0, 1, 7), MESH)),
          Call("free_final_time_double_integrator", (np.linspace(0, 1, 7), MESH), {"β": 0.25})),
         matches_reference(rtol=1e-9, atol=1e-12)),
    Case("free_final_time_double_integrator_bcs", "vanish_at_optimum",
         "The residuals vanish at the optimal boundary values, for several alpha and beta.", 2,
         tuple(Call("free_final_time_double_integrator_bcs", _at_solution(a, b), {"α": a, "β": b})
               for a, b in WEIGHTS),
         per_call(_vanishes), reveals=True),
    Case("free_final_time_double_integrator_bcs", "detect_violations",
         "Each of the five conditions is enforced: boundary values that break one give non-zero residuals.", 2,
         (Call("free_final_time_double_integrator_bcs", _at_solution(*WEIGHTS[1]),
               {"α": WEIGHTS[1][0], "β": WEIGHTS[1][1]}),)
         + tuple(Call("free_final_time_double_integrator_bcs", case, {"α": a, "β": b})
                 for a, b in WEIGHTS[:2] for case in _violations(a, b)),
         _detection_check, reveals=True),
    Case("free_final_time_double_integrator_bcs", "solve_bvp",
         "solve_bvp with your dynamics and boundary conditions finds the optimal final time and trajectory.",
         4,
         tuple(Call("solution_on_mesh", (a, b)) for a, b in WEIGHTS),
         per_call(_solution), isolated=False, drivers=("initial_guess", "solve", "solution_on_mesh")),
)

#: Realistic mistakes, each in one graded function: each must cost points there and nowhere else.
MUTANTS = (
    Mutation("free_final_time_double_integrator", "r * x2", "x2", "time scaling forgotten on x1"),
    Mutation("free_final_time_double_integrator", "-r * p1", "r * p1", "sign of the costate equation"),
    Mutation("free_final_time_double_integrator_bcs", "hamiltonian_f + α * rf", "rf * hamiltonian_f + α * rf",
             "Hamiltonian condition scaled by t_f as printed in the chapter"),
    Mutation("free_final_time_double_integrator_bcs", "z0[0] - 10", "z0[0] - 1", "wrong initial position"),
)
