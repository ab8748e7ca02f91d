"""The worked TPBVP example of Algorithm 2.1 (the code of ``ch02/tpbvp.ipynb``).

z1' = z2, z2' = -z1 on [0, 4] with z1(0) = 0 and z1(4) = -2, solved with
scipy.integrate.solve_bvp and compared with its closed form.
"""
import numpy as np
from scipy.integrate import solve_bvp

#: Final time of the example.
T_FINAL = 4.0


def dynamics(t, z):
    """Right-hand side g(z, t) of the standard form z' = g(z, t).

    Parameters
    ----------
    t : numpy.ndarray
        Times of the mesh, shape (m,) (unused: the system is autonomous).
    z : numpy.ndarray
        z = (z1, z2) at those times, shape (2, m).

    Returns
    -------
    numpy.ndarray
        z' = (z2, -z1), shape (2, m).
    """
    return np.vstack([z[1], -z[0]])


def boundary_residual(z0, zf):
    """Boundary conditions l(z(0), z(t_f)) = 0 of the standard form.

    Parameters
    ----------
    z0 : numpy.ndarray
        z(0), shape (2,).
    zf : numpy.ndarray
        z(t_f), shape (2,).

    Returns
    -------
    numpy.ndarray
        (z1(0), z1(t_f) + 2), shape (2,); zero when both conditions hold.
    """
    return np.array([z0[0], zf[0] + 2.0])


def solve(n_mesh=9, tol=1e-6):
    """Solve the example with solve_bvp from the zero initial guess.

    Parameters
    ----------
    n_mesh : int
        Number of points of the initial mesh on [0, T_FINAL].
    tol : float
        Tolerance on the collocation residuals, passed to solve_bvp.

    Returns
    -------
    scipy.optimize.OptimizeResult
        solve_bvp's result; ``sol.sol(t)`` evaluates z(t), shape (2, m).
    """
    t_mesh = np.linspace(0.0, T_FINAL, n_mesh)
    z_guess = np.zeros((2, n_mesh))
    return solve_bvp(dynamics, boundary_residual, t_mesh, z_guess, tol=tol)


def analytic_solution(t):
    """Closed form z(t) = (A sin t, A cos t) with A = -2 / sin(4).

    z1'' = -z1 and z1(0) = 0 leave z1 = A sin t; z1(4) = -2 fixes A.

    Parameters
    ----------
    t : numpy.ndarray
        Times, shape (m,).

    Returns
    -------
    numpy.ndarray
        z(t), shape (2, m).
    """
    a = -2.0 / np.sin(T_FINAL)
    return np.vstack([a * np.sin(t), a * np.cos(t)])
