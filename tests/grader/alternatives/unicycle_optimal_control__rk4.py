"""Correct, without odeint: fixed-step RK4 with one step per output interval, a Python loop."""


def noc_trajectories(x0, p0, T, N=20):
    ts = jnp.linspace(0.0, T, N)
    x, p = jnp.asarray(x0, dtype=float), jnp.asarray(p0, dtype=float)
    xs, ps = [x], [p]
    for k in range(N - 1):
        h = ts[k + 1] - ts[k]
        k1 = noc_ode((x, p), ts[k])
        k2 = noc_ode((x + h / 2 * k1[0], p + h / 2 * k1[1]), ts[k] + h / 2)
        k3 = noc_ode((x + h / 2 * k2[0], p + h / 2 * k2[1]), ts[k] + h / 2)
        k4 = noc_ode((x + h * k3[0], p + h * k3[1]), ts[k + 1])
        x = x + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        p = p + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        xs.append(x)
        ps.append(p)
    xs, ps = jnp.stack(xs), jnp.stack(ps)
    return ts, xs, jax.vmap(optimal_control)(xs, ps), ps
