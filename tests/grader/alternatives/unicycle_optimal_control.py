"""Correct answers written another way: the costate by automatic differentiation of H, time
scaled to [0, 1] for the integration, the other sign convention for the residual, and Newton's
method with jax.jacobian over two arguments and numpy's solver."""
import numpy as np
import jax
import jax.numpy as jnp
from jax.experimental.ode import odeint


def unicycle_dynamics(x, u):
    v, omega = u[0], u[1]
    theta = x[2]
    return jnp.stack([v * jnp.cos(theta), v * jnp.sin(theta), omega])


def hamiltonian(x, p, u):
    f = unicycle_dynamics(x, u)
    return 0.25 + u[0] * u[0] + u[1] * u[1] + p[0] * f[0] + p[1] * f[1] + p[2] * f[2]


def optimal_control(x, p):
    # dH/du = 0 solved by one Newton step on the quadratic H (exact).
    u = jnp.zeros(2)
    gradient = jax.grad(hamiltonian, argnums=2)(x, p, u)
    return u - gradient / 2.0


def noc_ode(x_and_p, t):
    x, p = x_and_p
    u = optimal_control(x, p)
    return unicycle_dynamics(x, u), -jax.grad(hamiltonian, argnums=0)(x, p, u)


def noc_trajectories(x0, p0, T, N=20):
    s = jnp.linspace(0.0, 1.0, N)
    scaled = lambda z, s: tuple(T * d for d in noc_ode(z, s * T))
    xs, ps = odeint(scaled, (jnp.array(x0, dtype=jnp.float64), jnp.array(p0, dtype=jnp.float64)), s,
                    rtol=1e-10, atol=1e-10)
    us = jnp.stack([optimal_control(x, p) for x, p in zip(xs, ps)])
    return s * T, xs, us, ps


def boundary_residual(p0, T, x0, xT):
    _, xs, us, ps = noc_trajectories(x0, p0, T)
    return jnp.concatenate([jnp.asarray(xT) - xs[-1], -jnp.atleast_1d(hamiltonian(xs[-1], ps[-1], us[-1]))])


def newton_step(p0, T, x0, xT):
    J_p, J_T = jax.jacobian(boundary_residual, argnums=(0, 1))(jnp.asarray(p0, dtype=float), float(T), x0, xT)
    J = np.column_stack([np.asarray(J_p), np.asarray(J_T)])
    step = np.linalg.solve(J, -np.asarray(boundary_residual(p0, T, x0, xT)))
    return jnp.asarray(p0) + step[:3], T + step[3]
