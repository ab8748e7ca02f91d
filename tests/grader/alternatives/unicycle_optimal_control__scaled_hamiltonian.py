"""A residual whose last component is -4 H(T): it has the same roots, but the docstring asks for
H(T) itself (either sign); the isolated test says so."""
EXPECT_FAILED = {"boundary_residual::values": "-4.00 times H(T)"}


def boundary_residual(p0, T, x0, xT):
    ts, xs, us, ps = noc_trajectories(x0, p0, T)
    return jnp.append(xs[-1] - jnp.asarray(xT), -4 * hamiltonian(xs[-1], ps[-1], us[-1]))
