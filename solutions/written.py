"""Model answers and marking rubrics of the hand-written questions (for the instructor only).

Keyed like the catalog's questions, ``<notebook stem>/<key>``. The answers are
written in the notebooks' own notation, as LaTeX that reads as plain text.
Each rubric item is ``(points, what earns them)``; a question's items add up to
the points the catalog suggests for it.
"""
from dataclasses import dataclass


@dataclass(frozen=True)
class ModelAnswer:
    """What a complete answer says, and how to mark one.

    Parameters
    ----------
    answer : str
        A model answer (markdown with LaTeX).
    rubric : tuple of (float, str)
        Points and the step that earns them.
    """

    answer: str
    rubric: tuple


MODEL_ANSWERS = {
    "unicycle_optimal_control/part1": ModelAnswer(
        answer=r"""
**(a)** $H = \alpha + v^2 + \omega^2 + p_1 v\cos\theta + p_2 v\sin\theta + p_3\,\omega$.
State equations: $\dot x = v\cos\theta$, $\dot y = v\sin\theta$, $\dot\theta = \omega$.
Costate equations: $\dot p_1 = -\partial H/\partial x = 0$, $\dot p_2 = -\partial H/\partial y = 0$,
$\dot p_3 = -\partial H/\partial\theta = v\,(p_1\sin\theta - p_2\cos\theta)$. So $p_1$ and $p_2$ are constant.

**(b)** $\partial H/\partial v = 2v + p_1\cos\theta + p_2\sin\theta = 0$ and $\partial H/\partial\omega = 2\omega + p_3 = 0$ give
$v^* = -\tfrac12(p_1\cos\theta + p_2\sin\theta)$, $\omega^* = -\tfrac12 p_3$. The Hessian of $H$ in $\mathbf{u}$ is
$2I$, positive definite: $H$ is strictly convex in $\mathbf{u}$ and the stationary point is its unique minimum.

**(c)** Both end states are fixed, so the costate is free at both ends; the other four conditions are
$\mathbf{x}(T) = (5, 5, \pi/2)$ (three) and, since $T$ is free and there is no terminal cost,
$H(\mathbf{x}(T), \mathbf{p}(T), \mathbf{u}^*(T)) = 0$.

**(d)** Along a solution, $\tfrac{dH}{dt} = H_{\mathbf{x}}\dot{\mathbf{x}} + H_{\mathbf{p}}\dot{\mathbf{p}} + H_{\mathbf{u}}\dot{\mathbf{u}} + H_t
= H_{\mathbf{x}} H_{\mathbf{p}} - H_{\mathbf{p}} H_{\mathbf{x}} + 0 + 0 = 0$, because $H_{\mathbf{u}} = 0$ at $\mathbf{u}^*$ and
$H$ has no explicit $t$. So $H$ is constant, and the condition of (c) makes it zero at all times: $H \equiv 0$ on $[0, T]$.
""",
        rubric=((3, "(a) H, the six equations, p1 and p2 constant"),
                (3, "(b) v* and omega*, and the second-order check (Hessian 2I, or convexity)"),
                (2, "(c) x(T) = xT and H(T) = 0; no condition on the costate"),
                (2, "(d) dH/dt = 0 along solutions, hence H = 0 throughout"))),

    "analytic_problems/problem1": ModelAnswer(
        answer=r"""
$L = \tfrac12\dot x^2 + 5x\dot x + x^2 + 5x$, so $L_x = 5\dot x + 2x + 5$ and $\tfrac{d}{dt}L_{\dot x} = \ddot x + 5\dot x$.
Euler-Lagrange: $5\dot x + 2x + 5 - \ddot x - 5\dot x = 0$, i.e. $\ddot x = 2x + 5$ (the $x\dot x$ term drops out: it is
an exact derivative). General solution $x(t) = -\tfrac52 + A\cosh(\sqrt2\,t) + B\sinh(\sqrt2\,t)$.
$x(0) = 1$ gives $A = \tfrac72$; $x(1) = 3$ gives $B = \big(\tfrac{11}{2} - \tfrac72\cosh\sqrt2\big)/\sinh\sqrt2$.
""",
        rubric=((1, "the Euler-Lagrange equation x'' = 2x + 5"),
                (2, "the general solution (particular -5/2 plus cosh/sinh or exponentials in sqrt(2) t)"),
                (1, "constants from x(0) = 1 and x(1) = 3"))),

    "analytic_problems/problem2": ModelAnswer(
        answer=r"""
$H = u^2 + p(2x + u)$. Costate: $\dot p = -H_x = -2p$, so $p(t) = p_0 e^{-2t}$. $H_u = 2u + p = 0$ gives
$u^* = -p/2 = c\,e^{-2t}$ ($H_{uu} = 2 > 0$: a minimum). Then $\dot x = 2x + c e^{-2t}$ gives
$x(t) = K e^{2t} - \tfrac{c}{4} e^{-2t}$. From $x(1) = 0$: $K = \tfrac c4 e^{-4}$; from $x(0) = 2$: $c = -8/(1 - e^{-4})$.
Hence $x^*(t) = 2\sinh(2(1-t))/\sinh 2$ and $u^*(t) = -4e^{2(1-t)}/\sinh 2$, and
$J^* = \int_0^1 u^{*2}\,dt = 16/(1 - e^{-4}) \approx 16.30$.
""",
        rubric=((1, "H, the costate equation and u* = -p/2"),
                (2, "the state solved with both boundary conditions: x*(t) and u*(t)"),
                (1, "J* = 16 / (1 - exp(-4))"))),

    "analytic_problems/problem3_1": ModelAnswer(
        answer=r"""
$H = 1 + p_x\big(v\cos\theta + \tfrac vh y\big) + p_y v\sin\theta$. Costates: $\dot p_x = -H_x = 0$, so $p_x$ is constant;
$\dot p_y = -H_y = -p_x v/h$, so $p_y(t) = p_y(t_0) - p_x \tfrac vh (t - t_0)$.
Stationarity in $\theta$: $H_\theta = v(-p_x\sin\theta + p_y\cos\theta) = 0$, i.e. $p_x\sin\theta = p_y\cos\theta$.
$p_x \ne 0$: otherwise $p_y$ is constant and nonzero (both zero would give $H = 1$, while the free final time requires
$H = 0$), and $p_y\cos\theta = 0$ forces $\cos\theta = 0$, the degenerate limit of the law. Dividing by $p_x\cos\theta$:
$\tan\theta(t) = p_y(t)/p_x = \alpha - \tfrac vh t$ with the constant $\alpha = p_y(t_0)/p_x + \tfrac vh t_0$.
""",
        rubric=((1, "the Hamiltonian"),
                (2, "p_x constant and p_y linear in t (slope -p_x v / h)"),
                (2, "stationarity in theta: tan(theta) = p_y / p_x"),
                (1, "the law tan(theta) = alpha - (v/h) t, with p_x != 0 argued or assumed explicitly"))),

    "analytic_problems/problem3_2": ModelAnswer(
        answer=r"""
With $w \equiv \beta$, $H = 1 + p_x(v\cos\theta + \beta) + p_y v\sin\theta$ depends on neither $x$ nor $y$: both costates
are constant, and $H_\theta = 0$ gives $\tan\theta = p_y/p_x$, a constant heading. A constant heading reaches the origin
after a time $T$ exactly when $x_0 + (v\cos\theta + \beta)T = 0$ and $y_0 + v\sin\theta\,T = 0$. Eliminating $\theta$
($\cos^2 + \sin^2 = 1$): $(x_0 + \beta T)^2 + y_0^2 = v^2T^2$, i.e. $(v^2 - \beta^2)T^2 - 2\beta x_0 T - (x_0^2 + y_0^2) = 0$.
The product of the roots is negative, so exactly one is positive:
$T = \dfrac{\beta x_0 + \sqrt{v^2(x_0^2 + y_0^2) - \beta^2 y_0^2}}{v^2 - \beta^2}$ (for $\beta = 0$: $\sqrt{x_0^2+y_0^2}/v$).
""",
        rubric=((1, "constant costates, hence a constant heading"),
                (2, "the quadratic in T from reaching the origin with a constant heading"),
                (1, "the positive root chosen, with a reason"))),

    "analytic_problems/problem4": ModelAnswer(
        answer=r"""
**1.** $H = 1 + p_x v\cos\theta + p_y v\sin\theta + p_\theta u$. Costates: $p_x$, $p_y$ constant;
$\dot p_\theta = -H_\theta = v(p_x\sin\theta - p_y\cos\theta)$. Minimising $H$ over $u \in [-\bar\omega, \bar\omega]$:
$u^* = -\bar\omega\,\mathrm{sign}(p_\theta)$, i.e. $u^* = \bar\omega$ when $p_\theta < 0$, $-\bar\omega$ when $p_\theta > 0$; nothing is
decided when $p_\theta = \bar p_\theta = 0$. On a singular arc $p_\theta \equiv 0$, so $\dot p_\theta = 0$:
$p_x\sin\theta = p_y\cos\theta$. Differentiating, $(p_x\cos\theta + p_y\sin\theta)\,\dot\theta = 0$; there $H = 0$ (free final time,
autonomous problem) gives $1 + v(p_x\cos\theta + p_y\sin\theta) = 0$, so the bracket is $-1/v \ne 0$ and $u^* = \dot\theta = 0$:
a straight segment.

**2.** The final heading is free, so $p_\theta(t_f) = 0 = \bar p_\theta$: the costate ends at the singular value, which is
where a singular arc lives. The target $(0, c)$ lies to the car's left (it starts heading along $+x$), so it must turn
left first: $u^*(0) = \bar\omega$ ($p_\theta(0) < 0$; a right turn only takes it away, a longer path). The optimal path
turns left at the maximum rate along the circle of radius $v/\bar\omega$ centred at $(0, v/\bar\omega)$ until the heading
points straight at $(0, c)$, then drives straight there with $u^* = 0$ (the singular arc) and constant heading; this
needs the target outside the turning circle, $c > 2v/\bar\omega$.
""",
        rubric=((2, "H, constant p_x and p_y, the costate equation of p_theta"),
                (2, "bang-bang u* = -omega_bar sign(p_theta), singular when p_theta = 0"),
                (2, "u* = 0 on the singular arc (from dp_theta/dt = 0 and H = 0)"),
                (1, "p_theta(t_f) = 0 from the free final heading"),
                (1, "u*(0) = omega_bar, then a left arc at maximum rate followed by a straight segment"))),

    "differentially_flat_planar_quadrotor/questions": ModelAnswer(
        answer=r"""
**Q1.** From $m\ddot x = -(T_1+T_2)\sin\phi$ and $m(\ddot y + g) = (T_1+T_2)\cos\phi$ with $T_1 + T_2 > 0$:
$T_1 + T_2 = m\sqrt{\ddot x^2 + (\ddot y + g)^2}$ and $\phi = \operatorname{atan2}(-\ddot x, \ddot y + g)$. `arctan2` keeps the quadrant
(the signs of both components) and never divides by $\ddot y + g$, which may vanish; `arctan(-x''/(y''+g))` loses both.

**Q2.** With $a = -\ddot x$, $b = \ddot y + g$: $\omega = \dot\phi = \dfrac{\ddot x\,\dddot y - (\ddot y + g)\,\dddot x}{\ddot x^2 + (\ddot y + g)^2}$.

**Q3.** Writing $\omega = N/D$, $\dot N = \ddot x\,y^{(4)} - (\ddot y + g)\,x^{(4)}$ (the $\dddot x\dddot y$ terms cancel) and
$\dot D = 2(\ddot x\dddot x + (\ddot y + g)\dddot y)$, so $\dot\omega = (\dot N D - N\dot D)/D^2$ and
$T_2 - T_1 = I_{zz}\dot\omega/l$; with Q1, $T_{1,2} = \tfrac12\big((T_1+T_2) \mp (T_2-T_1)\big)$. The controls need derivatives up to
order four of $x$ and $y$ (the state up to order three), so planned curves must be at least four times differentiable, and
matching a state at an end means matching $z, \dot z, \ddot z, \dddot z$ of each flat output: 4 conditions per output per end.

**Q4.** The state gives $x, \dot x = v_x, y, \dot y = v_y, \phi, \omega$. $\ddot y = (T_1+T_2)\cos\phi/m - g$ depends on the
collective thrust, which is not part of the state, so $\ddot y$ (and likewise $\dddot y$, through its rate) is free. From Q1,
$\ddot x = -(\ddot y + g)\tan\phi$, and differentiating, $\dddot x = -\dddot y\tan\phi - (\ddot y + g)\,\omega/\cos^2\phi$.
At $\ddot y = \dddot y = 0$: $\ddot x = -g\tan\phi$ and $\dddot x = -g\,\omega/\cos^2\phi$.
""",
        rubric=((2, "Q1: total thrust and phi = atan2(-x'', y'' + g); why arctan2"),
                (2, "Q2: omega in terms of x'', x''', y'', y'''"),
                (2, "Q3: omega dot and T2 - T1; fourth derivatives; four conditions per output per end"),
                (2, "Q4: y'' and y''' free; x'' and x''' from the state; their hover values"))),
}
