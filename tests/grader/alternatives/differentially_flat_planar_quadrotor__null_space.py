"""Correct answers written another way: the course notebook's formula for x''' (from
omega = d/dt phi with tan phi = -x'' / (y'' + g)), and the plan in normalised time s = t / t_f as
one particular solution of the eight conditions plus the null space of their matrix, the
null-space coordinates chosen for the least acceleration energy."""
import numpy as np
from numpy.polynomial import Polynomial


def get_flat_output_derivatives(state, ydd=0, yddd=0, g=9.807):
    x, xd, y, yd, phi, omega = state
    xdd = -(ydd + g) * np.tan(phi)
    xddd = -(omega * ((ydd + g) ** 2 + xdd ** 2) - yddd * xdd) / (ydd + g)
    return np.array([x, xd, xdd, xddd]), np.array([y, yd, ydd, yddd])


def plan_flat_trajectory(state_0, state_f, t_f, n_basis=8):
    from scipy.linalg import null_space  # the notebook does not import it

    powers = np.arange(n_basis)
    conditions = np.array([[Polynomial.basis(k).deriv(d)(s) for k in powers] for s in (0.0, 1.0) for d in range(4)])
    hessian = np.array([[(Polynomial.basis(j).deriv(2) * Polynomial.basis(k).deriv(2)).integ()(1.0)
                         for k in powers] for j in powers])
    free = null_space(conditions)
    scale = t_f ** np.arange(4)  # d^j/ds^j = t_f^j d^j/dt^j
    ends = [get_flat_output_derivatives(state_0), get_flat_output_derivatives(state_f)]
    plans = []
    for i in range(2):
        target = np.concatenate([ends[0][i] * scale, ends[1][i] * scale])
        particular = np.linalg.lstsq(conditions, target, rcond=None)[0]
        if free.size:
            particular = particular + free @ np.linalg.solve(free.T @ hessian @ free, -free.T @ hessian @ particular)
        plans.append(Polynomial(particular / t_f ** powers))
    return plans[0], plans[1]


def flat_outputs_to_states_controls(x_poly, y_poly, t):
    t = np.atleast_1d(np.asarray(t, dtype=float))
    m, l, I_zz, g = 2.5, 1.0, 1.0, 9.807
    x, xd, xdd, xddd, xdddd = (x_poly.deriv(k)(t) for k in range(5))
    y, yd, ydd, yddd, ydddd = (y_poly.deriv(k)(t) for k in range(5))
    phi = -np.arctan(xdd / (ydd + g))          # y'' + g > 0: thrust upwards
    # differentiate tan(phi) = -x'' / (y'' + g) twice
    tan_dot = -(xddd * (ydd + g) - xdd * yddd) / (ydd + g) ** 2
    tan_ddot = -((xdddd * (ydd + g) - xdd * ydddd) * (ydd + g)
                 - 2 * (xddd * (ydd + g) - xdd * yddd) * yddd) / (ydd + g) ** 3
    omega = tan_dot * np.cos(phi) ** 2
    omega_dot = tan_ddot * np.cos(phi) ** 2 - 2 * tan_dot * np.cos(phi) * np.sin(phi) * omega
    total = m * (ydd + g) / np.cos(phi)
    torque = I_zz * omega_dot / l
    states = np.column_stack([x, xd, y, yd, phi, omega])
    return states, np.column_stack([(total - torque) / 2, (total + torque) / 2])
