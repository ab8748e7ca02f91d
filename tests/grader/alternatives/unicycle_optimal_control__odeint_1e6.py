"""Correct, with a coarser integrator: odeint at rtol = atol = 1e-6 (the tolerance the notebook asks for)."""


def noc_trajectories(x0, p0, T, N=20):
    ts = jnp.linspace(0.0, T, N)
    xs, ps = odeint(noc_ode, (jnp.asarray(x0, dtype=float), jnp.asarray(p0, dtype=float)), ts,
                    rtol=1e-6, atol=1e-6)
    us = jax.vmap(optimal_control)(xs, ps)
    return ts, xs, us, ps
