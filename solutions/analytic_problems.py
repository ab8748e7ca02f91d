"""Reference closed forms of the analytic exercises (Problems 1-3 of Chapter 2).

The graded functions are the hand-derived answers typed in as vectorised numpy
functions. Derivations (also in the tests):

Problem 1. With L(x, xdot) = xdot^2 / 2 + 5 x xdot + x^2 + 5 x the Euler-Lagrange
equation dL/dx - d/dt dL/dxdot = 0 reads 5 xdot + 2 x + 5 - (xddot + 5 xdot) = 0,
i.e. xddot = 2 x + 5 (the 5 x xdot term is the total derivative of 5 x^2 / 2 and
drops out). With x(0) = 1 and x(1) = 3:

    x(t) = -5/2 + 7/2 cosh(sqrt(2) t) + B sinh(sqrt(2) t),
    B = (11/2 - 7/2 cosh(sqrt(2))) / sinh(sqrt(2)).

Problem 2. H = u^2 + p (2 x + u); dH/du = 0 gives u = -p / 2 and
pdot = -dH/dx = -2 p, so u = c exp(-2 t). Solving xdot = 2 x + u with x(0) = 2 and
x(1) = 0:

    x*(t) = 2 sinh(2 (1 - t)) / sinh(2),   u*(t) = -4 exp(2 (1 - t)) / sinh(2),
    J* = int_0^1 u*^2 dt = 16 / (1 - exp(-4)).

Problem 3.2. With a constant current the costates are constant, hence so is the
heading: the ship moves on the straight line to the origin. Reaching it at time
T requires |(x0 + beta T, y0)| = v T, whose positive root is

    T = (beta x0 + sqrt(v^2 (x0^2 + y0^2) - beta^2 y0^2)) / (v^2 - beta^2).
"""
import numpy as np


def extremal_curve(t):
    """Extremal curve of Problem 1.

    The extremal of J(x) = int_0^1 (xdot^2 / 2 + 5 x xdot + x^2 + 5 x) dt with
    x(0) = 1 and x(1) = 3.

    Parameters
    ----------
    t : float or numpy.ndarray
        Time(s) in [0, 1], any shape.

    Returns
    -------
    numpy.ndarray or float
        x(t), the same shape as `t`.
    """
    t = np.asarray(t, dtype=float)
    r = np.sqrt(2.0)
    b = (5.5 - 3.5 * np.cosh(r)) / np.sinh(r)
    return -2.5 + 3.5 * np.cosh(r * t) + b * np.sinh(r * t)


def min_effort_state(t):
    """Optimal state trajectory of Problem 2.

    The state x*(t) of xdot = 2 x + u minimising J = int_0^1 u^2 dt subject to
    x(0) = 2 and x(1) = 0.

    Parameters
    ----------
    t : float or numpy.ndarray
        Time(s) in [0, 1], any shape.

    Returns
    -------
    numpy.ndarray or float
        x*(t), the same shape as `t`.
    """
    t = np.asarray(t, dtype=float)
    return 2.0 * np.sinh(2.0 * (1.0 - t)) / np.sinh(2.0)


def min_effort_control(t):
    """Optimal control of Problem 2.

    The control u*(t) that steers xdot = 2 x + u from x(0) = 2 to x(1) = 0 while
    minimising J = int_0^1 u^2 dt.

    Parameters
    ----------
    t : float or numpy.ndarray
        Time(s) in [0, 1], any shape.

    Returns
    -------
    numpy.ndarray or float
        u*(t), the same shape as `t`.
    """
    t = np.asarray(t, dtype=float)
    return -4.0 * np.exp(2.0 * (1.0 - t)) / np.sinh(2.0)


def zermelo_min_time(x0, y0, v, beta):
    """Minimum transfer time of Zermelo's ship in a constant current (Problem 3.2).

    The ship moves by xdot = v cos(theta) + beta, ydot = v sin(theta) with
    0 <= beta < v and steers its heading theta to go from (x0, y0) to the origin
    in minimum time.

    Parameters
    ----------
    x0, y0 : float or numpy.ndarray
        Initial position of the ship.
    v : float or numpy.ndarray
        Speed of the ship relative to the water, v > 0.
    beta : float or numpy.ndarray
        Speed of the current along +x, 0 <= beta < v.

    Returns
    -------
    numpy.ndarray or float
        Optimal transfer time t1 - t0, the broadcast shape of the arguments.
    """
    x0, y0, v, beta = (np.asarray(a, dtype=float) for a in (x0, y0, v, beta))
    root = np.sqrt(v**2 * (x0**2 + y0**2) - beta**2 * y0**2)
    return (beta * x0 + root) / (v**2 - beta**2)


#: Closed-form minimum of J = int_0^1 u^2 dt in Problem 2: 16 / (1 - exp(-4)).
MIN_EFFORT_COST = 16.0 / (1.0 - np.exp(-4.0))


def problem1_lagrangian(x, xdot):
    """Integrand of Problem 1's functional.

    Parameters
    ----------
    x, xdot : numpy.ndarray
        Curve values and their time derivatives, same shape.

    Returns
    -------
    numpy.ndarray
        L(x, xdot) = xdot^2 / 2 + 5 x xdot + x^2 + 5 x, same shape.
    """
    return 0.5 * xdot**2 + 5.0 * x * xdot + x**2 + 5.0 * x


def problem1_cost(curve, n=2001):
    """Value of Problem 1's functional J along a curve, by quadrature.

    Parameters
    ----------
    curve : callable
        Vectorised x(t) on [0, 1].
    n : int
        Number of grid points of the trapezoidal rule.

    Returns
    -------
    float
        J(x) with xdot from central differences of `curve`.
    """
    t = np.linspace(0.0, 1.0, n)
    h = 1e-5
    x = curve(t)
    xdot = (curve(t + h) - curve(t - h)) / (2 * h)
    return float(np.trapezoid(problem1_lagrangian(x, xdot), t))


def problem1_euler_lagrange_residual(curve, t, h=1e-3):
    """Euler-Lagrange residual dL/dx - d/dt dL/dxdot of a curve, numerically.

    Every derivative (of the curve in time and of the Lagrangian in its
    arguments) is a central difference, so the check does not rely on the
    closed form of the Euler-Lagrange equation.

    Parameters
    ----------
    curve : callable
        Vectorised x(t); it must accept t - 2h and t + 2h.
    t : numpy.ndarray
        Times at which the residual is evaluated, shape (m,).
    h : float
        Finite-difference step in time.

    Returns
    -------
    numpy.ndarray
        The residual at `t`, shape (m,); close to 0 along an extremal.
    """
    t = np.asarray(t, dtype=float)
    e = 1e-4  # step in the Lagrangian's arguments (L is quadratic: exact up to rounding)

    def state(s):
        return curve(s), (curve(s + h) - curve(s - h)) / (2 * h)

    def dl_dx(s):
        x, xdot = state(s)
        return (problem1_lagrangian(x + e, xdot) - problem1_lagrangian(x - e, xdot)) / (2 * e)

    def dl_dxdot(s):
        x, xdot = state(s)
        return (problem1_lagrangian(x, xdot + e) - problem1_lagrangian(x, xdot - e)) / (2 * e)

    return dl_dx(t) - (dl_dxdot(t + h) - dl_dxdot(t - h)) / (2 * h)
