"""Checks of the two transcriptions of Zermelo's problem (Example 2.3.1).

Everything the assertions compare against is recomputed here, independently of
the reference module: the Euler recursion, the constraint Jacobian (by central
differences), the KKT multipliers (least squares), a second-order test along
feasible curves, and the time-reversal symmetry of the discrete problem.
"""
import numpy as np
import pytest

from solutions import zermelos_problem as zp

pytestmark = pytest.mark.solutions

T_F, N = 10.0, 20
U_MAXES = (1.0, 0.75)
FEAS_TOL = 1e-8
C_FLOW = 0.35 / (5**2 / 4)  # flow(y) = C_FLOW * y * (5 - y)


def euler(u, t_f=T_F):
    """States of x' = cos u + flow(y), y' = sin u from (0, 0), forward Euler, v = 1."""
    h = t_f / len(u)
    x, y = [0.0], [0.0]
    for ui in u:
        x.append(x[-1] + h * (np.cos(ui) + C_FLOW * y[-1] * (5 - y[-1])))
        y.append(y[-1] + h * np.sin(ui))
    return np.array(x), np.array(y)


def cost(u, t_f=T_F):
    return t_f / len(u) * float(np.sum(np.square(u)))


def central_jacobian(fun, u, step=1e-6):
    """Jacobian of fun at u by central differences, shape (len(fun(u)), len(u))."""
    cols = []
    for j in range(len(u)):
        e = np.zeros_like(u)
        e[j] = step
        cols.append((fun(u + e) - fun(u - e)) / (2 * step))
    return np.array(cols).T


class Face:
    """The constraints of the shooting NLP that hold with equality at u_star.

    The terminal condition, the bank constraints y_k = 0 or y_k = l that are
    active (k = 1..N-1), and the control bounds that are active. ``g`` stacks
    the first two kinds (as functions of u that vanish on the face); ``fixed``
    lists the controls at a bound, ``free`` the others.
    """

    def __init__(self, u_star, u_max, tol=1e-7):
        self.u_star = u_star
        _, y = euler(u_star)
        inner = np.arange(1, len(u_star))
        self.low = inner[y[inner] < tol]
        self.high = inner[y[inner] > 5 - tol]
        self.fixed = np.flatnonzero(np.abs(u_star) > u_max - tol)
        self.free = np.setdiff1d(np.arange(len(u_star)), self.fixed)

    def g(self, u):
        x, y = euler(u)
        return np.concatenate([[x[-1] - 10, y[-1] - 5], y[self.low], 5 - y[self.high]])


@pytest.fixture(scope="module")
def solutions():
    """For each u_max: collocation and shooting from their defaults, and each one warm-started
    from the other's solution."""
    out = {}
    for u_max in U_MAXES:
        x, y, u = zp.zermelo_direct_collocation(T_F, N, u_max, verbose=False)
        u_shoot = zp.zermelo_direct_shooting(T_F, N, u_max, verbose=False)
        xs, ys = euler(u_shoot)
        out[u_max] = {
            "collocation": (x, y, u),
            "shooting": u_shoot,
            "shooting_from_collocation": zp.zermelo_direct_shooting(T_F, N, u_max, u0=u, verbose=False),
            "collocation_from_shooting": zp.zermelo_direct_collocation(
                T_F, N, u_max, z0=np.concatenate([xs, ys, u_shoot]), verbose=False),
        }
    return out


def all_controls(sol):
    return {"collocation": sol["collocation"][2], "shooting": sol["shooting"],
            "shooting_from_collocation": sol["shooting_from_collocation"],
            "collocation_from_shooting": sol["collocation_from_shooting"][2]}


def test_constants_and_flow():
    assert (zp.M, zp.v, zp.l) == (10, 1, 5)
    # flow(y) = 0.056 y (5 - y): zero at the banks, 0.056 * 2.5^2 = 0.35 mid-river, 0.224 at y = 1, 4.
    assert zp.flow(0.0) == 0.0 and zp.flow(5.0) == 0.0
    assert zp.flow(2.5) == pytest.approx(0.35, rel=1e-14)
    assert zp.flow(np.array([1.0, 4.0])) == pytest.approx([0.224, 0.224], rel=1e-14)  # 0.056 * 4


def test_module_helpers_agree_with_an_independent_recursion():
    u = np.random.default_rng(0).uniform(-1, 1, N)
    x, y = euler(u)
    xr, yr = zp.euler_rollout(u, T_F)
    assert np.allclose(xr, x, atol=1e-13) and np.allclose(yr, y, atol=1e-13)
    assert zp.discrete_cost(u, T_F) == pytest.approx(cost(u), rel=1e-14)
    assert np.max(np.abs(zp.dynamics_residual(x, y, u, T_F))) < 1e-13
    report = zp.feasibility_report(x, y, u, T_F, 0.9)
    assert report["control_bounds"] == pytest.approx(max(0.0, np.max(np.abs(u)) - 0.9))
    assert report["terminal"] == pytest.approx(max(abs(x[-1] - 10), abs(y[-1] - 5)))


@pytest.mark.parametrize("u_max", U_MAXES)
def test_shapes(solutions, u_max):
    x, y, u = solutions[u_max]["collocation"]
    assert x.shape == (N + 1,) and y.shape == (N + 1,) and u.shape == (N,)
    assert solutions[u_max]["shooting"].shape == (N,)


@pytest.mark.parametrize("which", ["collocation", "collocation_from_shooting"])
@pytest.mark.parametrize("u_max", U_MAXES)
def test_collocation_is_feasible(solutions, u_max, which):
    x, y, u = solutions[u_max][which]
    h = T_F / N
    dyn_x = x[1:] - x[:-1] - h * (np.cos(u) + C_FLOW * y[:-1] * (5 - y[:-1]))
    dyn_y = y[1:] - y[:-1] - h * np.sin(u)
    assert np.max(np.abs(dyn_x)) < FEAS_TOL and np.max(np.abs(dyn_y)) < FEAS_TOL
    assert abs(x[0]) < FEAS_TOL and abs(y[0]) < FEAS_TOL
    assert abs(x[-1] - 10) < FEAS_TOL and abs(y[-1] - 5) < FEAS_TOL
    assert np.all(x > -FEAS_TOL) and np.all(x < 10 + FEAS_TOL)
    assert np.all(y > -FEAS_TOL) and np.all(y < 5 + FEAS_TOL)
    assert np.max(np.abs(u)) <= u_max + 1e-10
    # The states are the Euler rollout of the controls.
    xe, ye = euler(u)
    assert np.max(np.abs(xe - x)) < 1e-6 and np.max(np.abs(ye - y)) < 1e-6


@pytest.mark.parametrize("which", ["shooting", "shooting_from_collocation"])
@pytest.mark.parametrize("u_max", U_MAXES)
def test_shooting_is_feasible(solutions, u_max, which):
    u = solutions[u_max][which]
    x, y = euler(u)
    assert abs(x[-1] - 10) < FEAS_TOL and abs(y[-1] - 5) < FEAS_TOL
    assert np.all(x > -FEAS_TOL) and np.all(x < 10 + FEAS_TOL)
    assert np.all(y > -FEAS_TOL) and np.all(y < 5 + FEAS_TOL)
    assert np.max(np.abs(u)) <= u_max + 1e-10


@pytest.mark.parametrize("u_max", U_MAXES)
def test_all_costs_agree(solutions, u_max):
    costs = {name: cost(u) for name, u in all_controls(solutions[u_max]).items()}
    best = min(costs.values())
    assert all(c == pytest.approx(best, rel=1e-3) for c in costs.values()), costs
    # The reference solves to much better than the required 1e-3.
    assert all(c == pytest.approx(best, rel=1e-7) for c in costs.values()), costs


@pytest.mark.parametrize("u_max", U_MAXES)
def test_warm_start_from_the_other_method_stays_put(solutions, u_max):
    sol = solutions[u_max]
    assert np.max(np.abs(sol["shooting_from_collocation"] - sol["collocation"][2])) < 1e-5
    assert np.max(np.abs(sol["collocation_from_shooting"][2] - sol["shooting"])) < 1e-5


@pytest.mark.parametrize("u_max", U_MAXES)
def test_time_reversal_symmetry_and_warm_start(solutions, u_max):
    """With w = u reversed: w_i = u_{N-1-i} gives y~_k = l - y_{N-k} (the y recursion only sums
    sin u_i), so flow(y~_i) = flow(y_{N-i}) because flow(l - y) = flow(y); hence x~_N = x_N +
    h (flow(y_N) - flow(y_0)) = x_N, the bounds still hold and the cost is unchanged. The
    mirrored optimum is an optimum: for u_max = 1 it is the same one (u is symmetric); for
    u_max = 0.75 it is another one (two steps along the bank at the start, one at the end, or
    the reverse), and a warm start there must stay there."""
    u = solutions[u_max]["shooting"]
    mirror = u[::-1].copy()
    x, y = euler(mirror)
    assert abs(x[-1] - 10) < FEAS_TOL and abs(y[-1] - 5) < FEAS_TOL
    assert y.min() > -FEAS_TOL and y.max() < 5 + FEAS_TOL
    if u_max == 1.0:
        assert np.max(np.abs(u - mirror)) < 1e-5
        return
    assert np.max(np.abs(u - mirror)) > 0.2
    assert np.max(np.abs(zp.zermelo_direct_shooting(T_F, N, u_max, u0=mirror, verbose=False)
                          - mirror)) < 1e-5
    _, _, u_coll = zp.zermelo_direct_collocation(T_F, N, u_max, z0=np.concatenate([x, y, mirror]),
                                                 verbose=False)
    assert np.max(np.abs(u_coll - mirror)) < 1e-5


@pytest.mark.parametrize("which", ["shooting", "collocation"])
@pytest.mark.parametrize("u_max", U_MAXES)
def test_kkt_first_order(solutions, u_max, which):
    """grad f = sum_j lam_j grad g_j over the active constraints (g = 0 on the face,
    u_i <= u_max or u_i >= -u_max for the fixed controls), with the right signs for the
    inequality multipliers: pushing into the feasible side must not pay."""
    u = solutions[u_max][which] if which == "shooting" else solutions[u_max][which][2]
    face = Face(u, u_max)
    grad_f = 2 * T_F / N * u
    J = central_jacobian(face.g, u)
    bound_rows = np.zeros((len(face.fixed), N))
    bound_rows[np.arange(len(face.fixed)), face.fixed] = -np.sign(u[face.fixed])  # u_max - |u_i| >= 0
    A = np.vstack([J, bound_rows]).T
    lam, *_ = np.linalg.lstsq(A, grad_f, rcond=None)
    assert np.linalg.norm(A @ lam - grad_f) < 1e-5 * np.linalg.norm(grad_f)
    # Inequalities written as c >= 0: y_k >= 0, l - y_k >= 0, u_max - |u_i| >= 0; their
    # multipliers are positive, and clearly so (strict complementarity: with the second-order
    # test below, a certificate of a strict local minimum).
    assert np.all(lam[2:] > 1e-3), lam


@pytest.mark.parametrize("u_max", U_MAXES)
def test_second_order_along_feasible_curves(solutions, u_max):
    """Move the free controls along random directions tangent to the face, return to the face
    by Gauss-Newton, and check the cost does not drop (second-order necessary condition)."""
    u_star = solutions[u_max]["shooting"]
    face = Face(u_star, u_max)
    J = central_jacobian(face.g, u_star)[:, face.free]
    null = np.linalg.svd(J)[2][np.linalg.matrix_rank(J):].T
    assert null.shape[1] > 0
    rng = np.random.default_rng(1)
    for _ in range(10):
        u = u_star.copy()
        u[face.free] += 0.02 * null @ rng.standard_normal(null.shape[1])
        for _ in range(8):
            u[face.free] -= np.linalg.pinv(central_jacobian(face.g, u)[:, face.free]) @ face.g(u)
        x, y = euler(u)
        assert np.max(np.abs(face.g(u))) < 1e-10
        assert np.max(np.abs(u)) <= u_max + 1e-12 and y.min() > -1e-10 and y.max() < 5 + 1e-10
        assert cost(u) >= cost(u_star) - 1e-10


def test_control_bound_binds_only_for_the_tighter_limit(solutions):
    loose, tight = solutions[1.0]["shooting"], solutions[0.75]["shooting"]
    # u_max = 1: the bound is inactive (the optimum peaks near 0.80 rad) ...
    assert 0.75 < np.max(np.abs(loose)) < 1.0 - 1e-3
    # ... so at u_max = 0.75 it must bind, here on 9 of the 20 steps, and the cost goes up.
    for u in all_controls(solutions[0.75]).values():
        assert np.sum(np.abs(u) > 0.75 - 1e-7) == 9
    assert cost(tight) > cost(loose) + 1e-3


@pytest.mark.parametrize("u_max", U_MAXES)
def test_the_boat_hugs_the_banks(solutions, u_max):
    """Flow is negative outside [0, l], so without the state bounds the boat would dip below
    y = 0 to shed its surplus downstream speed; the bound y >= 0 is active on the first step
    (u_0 = 0, y_1 = 0), and by symmetry y_{N-1} = l."""
    u = solutions[u_max]["shooting"]
    _, y = euler(u)
    assert abs(u[0]) < 1e-6 and abs(y[1]) < 1e-8 and abs(y[-2] - 5) < 1e-8


def test_verbose_prints_outcome_and_cost(capsys):
    u = zp.zermelo_direct_shooting(T_F, 10, 1.0)
    x, y, u2 = zp.zermelo_direct_collocation(T_F, 10, 1.0, z0=np.concatenate([*euler(u), u]))
    lines = capsys.readouterr().out.lower().splitlines()
    assert len(lines) == 2 and all("cost" in line for line in lines)
    for line, controls in zip(lines, (u, u2)):
        printed = float(line.rsplit("cost", 1)[1].strip(" =:"))
        assert printed == pytest.approx(cost(controls), abs=1e-5)
    zp.zermelo_direct_shooting(T_F, 10, 1.0, verbose=False)
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize("u_max", U_MAXES)
def test_loosened_optimum_is_the_strict_one_at_zero_slack_and_below_it_with_slack(solutions, u_max):
    """Loosening the box by eps lowers the optimum by about the bound multipliers times eps: at
    most the first-order gain of the two bank constraints and of the control bounds."""
    strict = cost(solutions[u_max]["collocation"][2])
    assert zp.loosened_optimal_cost(T_F, N, u_max, 0.0) == pytest.approx(strict, rel=1e-9)
    loose = zp.loosened_optimal_cost(T_F, N, u_max, 1e-3)
    assert strict * (1 - 5e-4) < loose < strict * (1 - 1e-5)
    # a feasible point of the loosened problem, found independently, is no cheaper than its optimum
    _, y = euler(solutions[u_max]["shooting"])
    assert loose <= strict and np.all(y >= -1e-3 - 1e-12)


def test_a_loosened_collocation_in_the_courses_style_costs_no_less_than_the_loosened_optimum():
    """The course's published notebook loosens every bound by 1e-3 and calls SLSQP."""
    from scipy.optimize import Bounds, minimize
    u_max, eps, h = 0.75, 1e-3, T_F / N
    split = lambda z: (z[:N + 1], z[N + 1:2 * N + 2], z[2 * N + 2:])

    def defects(z):
        x, y, u = split(z)
        return np.concatenate([x[1:] - x[:-1] - h * (np.cos(u) + C_FLOW * y[:-1] * (5 - y[:-1])),
                               y[1:] - y[:-1] - h * np.sin(u), [x[0], y[0], x[N] - 10, y[N] - 5]])
    lower = np.concatenate([np.zeros(2 * N + 2), -u_max * np.ones(N)]) - eps
    upper = np.concatenate([10 * np.ones(N + 1), 5 * np.ones(N + 1), u_max * np.ones(N)]) + eps
    z0 = np.concatenate([np.linspace(0, 10, N + 1), np.linspace(0, 5, N + 1), 0.5 * np.ones(N)])
    result = minimize(lambda z: h * np.sum(split(z)[2] ** 2), z0, method="SLSQP",
                      bounds=Bounds(lower, upper), constraints={"type": "eq", "fun": defects},
                      options={"maxiter": 1000})
    assert np.max(np.abs(defects(result.x))) < 1e-6
    loose = zp.loosened_optimal_cost(T_F, N, u_max, eps)
    assert loose * (1 - 1e-6) <= cost(split(result.x)[2]) <= loose * (1 + 1e-3)
