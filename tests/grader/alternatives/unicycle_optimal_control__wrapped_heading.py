"""Correct: the heading error wrapped to (-pi, pi], and -H(T) for the last component."""


def boundary_residual(p0, T, x0, xT):
    ts, xs, us, ps = noc_trajectories(x0, p0, T)
    error = xs[-1] - jnp.asarray(xT)
    heading = jnp.pi - jnp.mod(jnp.pi - error[2], 2 * jnp.pi)
    return jnp.array([error[0], error[1], heading, -hamiltonian(xs[-1], ps[-1], us[-1])])
