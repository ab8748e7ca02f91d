"""Correct answers written another way: component by component, residuals with other signs and scale."""
import numpy as np


def free_final_time_double_integrator(t, z, β=1):
    z = np.asarray(z, dtype=float)
    dz = np.zeros_like(z)
    t_f = z[4]
    dz[0] = t_f * z[1]
    dz[1] = -t_f * z[3] / β
    dz[3] = -t_f * z[2]
    return dz


def free_final_time_double_integrator_bcs(z0, zf, α=1, β=1):
    u = -zf[3] / β
    hamiltonian = β * u * u / 2 + zf[2] * zf[1] + zf[3] * u
    return np.array([10.0 - z0[0], -z0[1], -zf[0], 2 * zf[1], 3 * (α * zf[4] + hamiltonian)])
