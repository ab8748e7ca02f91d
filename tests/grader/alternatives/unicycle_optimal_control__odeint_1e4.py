"""Integrated more coarsely than the notebook allows (odeint at rtol = atol = 1e-4): Newton's method
converges in the student's own notebook, but 7e-3 from the true extremal, past the 5e-3 that
integrators at rtol 1e-6 or finer keep, and the trajectories differ from accurate ones by more than
1e-4 (the notebook states the requirement); the messages say so."""
EXPECT_FAILED = {"whole_chain::single_shooting": "from the true extremal nearby",
                 "noc_trajectories::values": "values differ from the expected ones"}


def noc_trajectories(x0, p0, T, N=20):
    ts = jnp.linspace(0.0, T, N)
    xs, ps = odeint(noc_ode, (jnp.asarray(x0, dtype=float), jnp.asarray(p0, dtype=float)), ts,
                    rtol=1e-4, atol=1e-4)
    us = jax.vmap(optimal_control)(xs, ps)
    return ts, xs, us, ps
