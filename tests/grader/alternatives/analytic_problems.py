"""Correct answers written another way: exponentials with constants solved once, at the notebook's
top level, by the student's own helper (``EXTREMAL_A, EXTREMAL_B = integration_constants()``,
which the extractor must keep), and a rationalised root."""
import numpy as np


def integration_constants():
    """a, b of x = a e^{rt} + b e^{-rt} - 5/2 (r = sqrt 2) with x(0) = 1, x(1) = 3."""
    r = 2 ** 0.5
    return np.linalg.solve([[1.0, 1.0], [np.exp(r), np.exp(-r)]], [3.5, 5.5])


EXTREMAL_A, EXTREMAL_B = integration_constants()


def extremal_curve(t):
    r = 2 ** 0.5
    return EXTREMAL_A * np.exp(r * np.asarray(t)) + EXTREMAL_B * np.exp(-r * np.asarray(t)) - 2.5


def min_effort_state(t):
    t = np.asarray(t)
    c = -2.0 / np.sinh(2.0) * np.exp(2.0)  # u = 2 c e^{-2t}, from p = p0 e^{-2t}
    return 2 * np.exp(2 * t) + c * (np.exp(2 * t) - np.exp(-2 * t)) / 2


def min_effort_control(t):
    return 2 * (-2.0 / np.sinh(2.0) * np.exp(2.0)) * np.exp(-2 * np.asarray(t))


def zermelo_min_time(x0, y0, v, beta):
    distance_sq = np.square(x0) + np.square(y0)
    return distance_sq / (np.sqrt(v * v * distance_sq - beta * beta * y0 * y0) - beta * x0)
