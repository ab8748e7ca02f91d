"""Realistic mistakes, one per mutant: each must cost points on its own function and nowhere else.

The grader's tests grade every mutant; the example class borrows a few for its student with mistakes.
"""
from .variants import Mutation as M

MUTANTS = {
    "analytic_problems": [
        M("extremal_curve", "return -2.5 +", "return 2.5 +", "sign of the particular solution"),
        M("extremal_curve", "r = np.sqrt(2.0)", "r = 2.0", "characteristic root sqrt(2) taken as 2"),
        M("min_effort_state", "np.sinh(2.0 * (1.0 - t))", "np.sinh(2.0 * (1.0 + t))", "wrong sign inside sinh"),
        M("min_effort_control", "return -4.0 *", "return 4.0 *", "sign of the control"),
        M("min_effort_control", "np.exp(2.0 * (1.0 - t))", "np.exp(-2.0 * t)", "costate integrated the wrong way"),
        M("zermelo_min_time", "(beta * x0 + root)", "(-beta * x0 + root)", "current pushing the wrong way"),
        M("zermelo_min_time", " - beta**2 * y0**2", "", "missing term under the root"),
    ],
    "free_final_time_optimal_control": [
        M("free_final_time_double_integrator", "r * x2", "x2", "time scaling forgotten on x1"),
        M("free_final_time_double_integrator", "-r * p1", "r * p1", "sign of the costate equation"),
        M("free_final_time_double_integrator_bcs", "hamiltonian_f + α * rf", "rf * hamiltonian_f + α * rf",
          "Hamiltonian condition scaled by t_f as printed in the chapter"),
        M("free_final_time_double_integrator_bcs", "z0[0] - 10", "z0[0] - 1", "wrong initial position"),
    ],
    "differentially_flat_planar_quadrotor": [
        M("get_flat_output_derivatives", "- specific_force_y * omega", "+ specific_force_y * omega",
          "sign of the tilt-rate term in x'''"),
        M("get_flat_output_derivatives", "xdd = -specific_force_y * np.tan(phi)",
          "xdd = -specific_force_y * np.sin(phi)", "sin instead of tan"),
        M("get_flat_output_derivatives", "specific_force_y = ydd + g", "specific_force_y = ydd + 9.807",
          "the argument g ignored"),
        M("plan_flat_trajectory", "scale = float(t_f) ** np.arange(4)", "scale = np.ones(4)",
          "derivatives not rescaled to normalised time"),
        M("plan_flat_trajectory", "for i in range(n_basis - 8)]", "for i in range(0)]",
          "n_basis ignored: the degree-7 plan always"),
        M("plan_flat_trajectory", "        poly = Polynomial(np.linalg.solve(A, rhs))\n",
          "        wide = np.array([[Polynomial.basis(k).deriv(j)(end) for k in range(n_basis)]\n"
          "                         for end in (0.0, 1.0) for j in range(4)])\n"
          "        poly = Polynomial(np.linalg.lstsq(wide, rhs, rcond=None)[0])\n"
          "        free = []\n",
          "minimum-norm coefficients (lstsq) instead of the least acceleration energy"),
        M("plan_flat_trajectory", "np.concatenate([flat_0[i] * scale, flat_f[i] * scale])",
          "np.concatenate([flat_f[i] * scale, flat_0[i] * scale])", "start and end swapped"),
        M("flat_outputs_to_states_controls", "phi = np.arctan2(-xdd, b)", "phi = np.arctan2(xdd, b)",
          "sign of the tilt"),
        M("flat_outputs_to_states_controls", "thrust_diff = I_zz * omega_dot / l",
          "thrust_diff = l * omega_dot / I_zz * 2", "torque arm doubled"),
    ],
    "zermelos_problem": [
        M("zermelo_direct_collocation", "y[1:] - y[:-1] - h * v * np.sin(u),",
          "y[1:] - y[:-1] - h * v * np.cos(u),", "cos for sin in the y dynamics"),
        M("zermelo_direct_collocation", "[x[0], y[0], x[N] - M, y[N] - l]",
          "[x[0], y[0], x[N] - l, y[N] - M]", "target coordinates swapped"),
        M("zermelo_direct_collocation", "h * (v * np.cos(u) + flow(y[:-1])),",
          "h * (v * np.cos(u) - flow(y[:-1])),", "current with the wrong sign"),
        M("zermelo_direct_shooting", "return np.array([x[N] - M, y[N] - l])",
          "return np.array([x[N] - M, y[N] - l / 2])", "terminal condition on half the river"),
        M("zermelo_direct_shooting", "bounds=Bounds(-u_max * np.ones(N), u_max * np.ones(N))",
          "bounds=Bounds(-np.pi * np.ones(N), np.pi * np.ones(N))", "control bound ignored"),
        M("zermelo_direct_shooting", "h = t_f / N\n", "h = t_f / (N + 1)\n", "off-by-one step length"),
        M("zermelo_direct_collocation", "    if z0 is None:\n", "    if True:\n", "initial guess z0 ignored"),
        M("zermelo_direct_shooting", "    if u0 is None:\n", "    if True:\n", "initial guess u0 ignored"),
    ],
    "unicycle_optimal_control": [
        M("unicycle_dynamics", "u[0] * jnp.cos(x[2]), u[0] * jnp.sin(x[2])",
          "u[0] * jnp.sin(x[2]), u[0] * jnp.cos(x[2])", "sin and cos swapped"),
        # Both make the whole chain diverge at its first Newton step (T = -5e9, T = 1e13): the
        # driver then stops before integrating there.
        M("unicycle_dynamics", "u[0] * jnp.cos(x[2]), u[0] * jnp.sin(x[2])",
          "u[1] * jnp.cos(x[2]), u[0] * jnp.sin(x[2])", "omega for v in dx/dt"),
        M("unicycle_dynamics", "u[0] * jnp.sin(x[2]), u[1]])", "u[0] * jnp.sin(x[2]), u[0]])",
          "v for omega in dtheta/dt"),
        M("hamiltonian", "alpha + jnp.sum(u ** 2)", "jnp.sum(u ** 2)", "running cost without alpha"),
        M("optimal_control", "-p[2] / 2])", "-p[2]])", "factor 1/2 missing in omega*"),
        M("optimal_control", "[-(p[0] * jnp.cos(x[2])", "[(p[0] * jnp.cos(x[2])", "sign of v*"),
        M("noc_ode", "dp = jnp.array([0.0, 0.0, u[0] *", "dp = jnp.array([0.0, 0.0, -u[0] *",
          "costate equation with the wrong sign"),
        M("noc_trajectories", "ts = jnp.linspace(0.0, T, N)", "ts = jnp.linspace(0.0, T, N + 1)",
          "one sample too many"),
        M("noc_trajectories", "us = jax.vmap(optimal_control)(xs, ps)",
          "us = jax.vmap(optimal_control)(xs, jnp.broadcast_to(ps[0], ps.shape))",
          "controls from the initial costate only"),
        M("boundary_residual", "hamiltonian(xs[-1], ps[-1], us[-1]))",
          "hamiltonian(xs[-1], ps[-1], us[-1]) - alpha)", "free-final-time condition H(T) = alpha"),
        M("newton_step", "z = z - jnp.linalg.solve(", "z = z + jnp.linalg.solve(", "step in the wrong direction"),
        M("newton_step", "jax.jacrev(residual)(z), residual(z)", "jax.jacrev(residual)(z).T, residual(z)",
          "transposed Jacobian"),
    ],
}


def rounds(mutants):
    """Mutants of one notebook in rounds holding at most one mutant per function."""
    out = []
    for mutant in mutants:
        for group in out:
            if all(m.function != mutant.function for m in group):
                group.append(mutant)
                break
        else:
            out.append([mutant])
    return out
