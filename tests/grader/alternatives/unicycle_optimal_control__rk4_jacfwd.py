"""Correct, without odeint: fixed-step RK4 with one step per output interval (jax.lax.scan), and
Newton's Jacobian by forward mode (jax.jacfwd), which odeint does not support. The isolated
newton_step test then runs this newton_step on the student's own boundary_residual."""


def noc_trajectories(x0, p0, T, N=20):
    ts = jnp.linspace(0.0, T, N)
    h = ts[1] - ts[0]

    def shifted(y, k, c):
        return tuple(a + c * b for a, b in zip(y, k))

    def step(y, t):
        k1 = noc_ode(y, t)
        k2 = noc_ode(shifted(y, k1, h / 2), t + h / 2)
        k3 = noc_ode(shifted(y, k2, h / 2), t + h / 2)
        k4 = noc_ode(shifted(y, k3, h), t + h)
        y = tuple(a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(y, k1, k2, k3, k4))
        return y, y

    start = (jnp.asarray(x0, dtype=float), jnp.asarray(p0, dtype=float))
    _, (xs, ps) = jax.lax.scan(step, start, ts[:-1])
    xs, ps = jnp.vstack([start[0], xs]), jnp.vstack([start[1], ps])
    us = jax.vmap(optimal_control)(xs, ps)
    return ts, xs, us, ps


def newton_step(p0, T, x0, xT):
    def residual(z):
        return boundary_residual(z[:3], z[3], x0, xT)

    z = jnp.append(jnp.asarray(p0, dtype=float), T)
    z = z - jnp.linalg.solve(jax.jacfwd(residual)(z), residual(z))
    return z[:3], z[3]
