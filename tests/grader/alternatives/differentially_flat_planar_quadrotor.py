"""Correct answers written another way: thrust from the vertical balance, the boundary system
in t with the course's basis matrix and the least energy from its KKT system, and the tilt rate
by polynomial algebra."""
import numpy as np
from numpy.polynomial import Polynomial


def get_flat_output_derivatives(state, ydd=0, yddd=0, g=9.807):
    x, vx, y, vy, phi, omega = state
    specific_thrust = (ydd + g) / np.cos(phi)
    # d/dt of (T/m) = d/dt((ydd + g) / cos phi)
    specific_thrust_dot = yddd / np.cos(phi) + (ydd + g) * np.sin(phi) * omega / np.cos(phi) ** 2
    xdd = -specific_thrust * np.sin(phi)
    xddd = -specific_thrust_dot * np.sin(phi) - specific_thrust * np.cos(phi) * omega
    return np.array([x, vx, xdd, xddd]), np.array([y, vy, ydd, yddd])


def plan_flat_trajectory(state_0, state_f, t_f, n_basis=8):
    # The course's basis matrix in t; the least acceleration energy from the KKT system of
    # min c^T Q c subject to A c = b, Q_jk = integral_0^t_f psi_j'' psi_k'' dt.
    basis_functions = [Polynomial.basis(k) for k in range(n_basis)]
    basis_matrix = np.array([[psi.deriv(order)(time) for psi in basis_functions]
                             for time in (0.0, t_f) for order in range(4)])
    energy = np.array([[(p.deriv(2) * q.deriv(2)).integ()(t_f) for q in basis_functions]
                       for p in basis_functions])
    kkt = np.block([[2 * energy, basis_matrix.T], [basis_matrix, np.zeros((8, 8))]])
    (x0, y0), (xf, yf) = get_flat_output_derivatives(state_0), get_flat_output_derivatives(state_f)
    plans = []
    for start, end in ((x0, xf), (y0, yf)):
        solution = np.linalg.solve(kkt, np.concatenate([np.zeros(n_basis), start, end]))
        plans.append(Polynomial(solution[:n_basis]))
    return plans[0], plans[1]


def flat_outputs_to_states_controls(x_poly, y_poly, t):
    t = np.asarray(t, dtype=float)
    a = -x_poly.deriv(2)            # thrust direction: (T/m)(-sin phi, cos phi) = (x'', y'' + g)
    b = y_poly.deriv(2) + 9.807
    numerator = b * a.deriv() - a * b.deriv()
    denominator = a * a + b * b
    phi = np.arctan2(a(t), b(t))
    omega = numerator(t) / denominator(t)
    omega_dot = (numerator.deriv()(t) * denominator(t) - numerator(t) * denominator.deriv()(t)) \
        / denominator(t) ** 2
    total = 2.5 * np.hypot(a(t), b(t))
    difference = 1.0 * omega_dot / 1.0
    states = np.column_stack([x_poly(t), x_poly.deriv()(t), y_poly(t), y_poly.deriv()(t), phi, omega])
    controls = np.column_stack([(total - difference) / 2, (total + difference) / 2])
    return states, controls
