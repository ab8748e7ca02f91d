"""Helpers given to students: plotting and animation for the Chapter 2 notebooks.

Nothing here is graded; the notebooks import what they need from this module.
"""
import numpy as np
import matplotlib.pyplot as plt


# ---- Planar quadrotor (differentially_flat_planar_quadrotor.ipynb) ----

def _quadrotor_segments(states, arm):
    """Arm end points (rotor 1, rotor 2) of the quadrotor at each state, shape (n, 2, 2)."""
    x, y, phi = states[:, 0], states[:, 2], states[:, 4]
    along = arm * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    centre = np.stack([x, y], axis=1)
    return np.stack([centre - along, centre + along], axis=1)


def plot_planar_quadrotor(t, states, controls, t_sim=None, states_sim=None, n_bodies=6, arm=0.3):
    """Plot a planar-quadrotor trajectory: path, positions, attitude and thrusts.

    Parameters
    ----------
    t : numpy.ndarray, shape (n,)
        Times of the planned trajectory.
    states : numpy.ndarray, shape (n, 6)
        Planned states ``(x, v_x, y, v_y, phi, omega)``.
    controls : numpy.ndarray, shape (n, 2)
        Planned thrusts ``(T1, T2)``.
    t_sim, states_sim : numpy.ndarray, shapes (k,) and (k, 6), optional
        A simulated trajectory to overlay as markers.
    n_bodies : int, optional
        Number of snapshots of the vehicle drawn along the path.
    arm : float, optional
        Half-length of the drawn body (display only).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (call ``plt.show()`` to display it).
    """
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    ax = axes[0, 0]
    ax.plot(states[:, 0], states[:, 2], "C0", label="planned")
    idx = np.linspace(0, len(t) - 1, n_bodies).round().astype(int)
    for (p1, p2) in _quadrotor_segments(states[idx], arm):
        ax.plot([p1[0], p2[0]], [p1[1], p2[1]], "k-", lw=2)
        ax.plot([p1[0]], [p1[1]], "o", color="C3", ms=4)   # rotor 1
        ax.plot([p2[0]], [p2[1]], "o", color="C2", ms=4)   # rotor 2
    if states_sim is not None:
        ax.plot(states_sim[:, 0], states_sim[:, 2], "C1.", label="simulated")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="path (red: rotor 1, green: rotor 2)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend()
    panels = [(axes[0, 1], [(0, "x [m]"), (2, "y [m]")], "position"),
              (axes[1, 0], [(4, r"$\phi$ [rad]"), (5, r"$\omega$ [rad/s]")], "attitude")]
    for ax, columns, title in panels:
        for j, (col, name) in enumerate(columns):
            ax.plot(t, states[:, col], f"C{j}", label=name)
            if states_sim is not None:
                ax.plot(t_sim, states_sim[:, col], f"C{j}.")
        ax.set(xlabel="t [s]", title=title)
        ax.legend()
    ax = axes[1, 1]
    ax.plot(t, controls[:, 0], "C3", label="$T_1$")
    ax.plot(t, controls[:, 1], "C2", label="$T_2$")
    ax.set(xlabel="t [s]", ylabel="thrust [N]", title="controls")
    ax.legend()
    fig.tight_layout()
    return fig


def animate_planar_quadrotor(t, states, n_frames=20, arm=0.3):
    """Animate a planar-quadrotor trajectory.

    Display it in a notebook with
    ``IPython.display.HTML(animation.to_jshtml())``.

    Parameters
    ----------
    t : numpy.ndarray, shape (n,)
        Times of the trajectory.
    states : numpy.ndarray, shape (n, 6)
        States ``(x, v_x, y, v_y, phi, omega)``.
    n_frames : int, optional
        Number of frames, sampled evenly in time (few frames render fast).
    arm : float, optional
        Half-length of the drawn body (display only).

    Returns
    -------
    matplotlib.animation.FuncAnimation
        The animation; its figure is closed so that it is not also shown as a still.
    """
    from matplotlib.animation import FuncAnimation

    idx = np.linspace(0, len(t) - 1, n_frames).round().astype(int)
    segments = _quadrotor_segments(states, arm)
    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=72)
    ax.plot(states[:, 0], states[:, 2], "C0:", lw=1)
    trace, = ax.plot([], [], "C0", lw=1.5)
    body, = ax.plot([], [], "k-", lw=3)
    rotors, = ax.plot([], [], "o", color="C3", ms=6)
    label = ax.text(0.02, 0.95, "", transform=ax.transAxes, va="top")
    pad = 2 * arm
    ax.set(xlim=(states[:, 0].min() - pad, states[:, 0].max() + pad),
           ylim=(states[:, 2].min() - pad, states[:, 2].max() + pad),
           xlabel="x [m]", ylabel="y [m]")
    ax.set_aspect("equal", adjustable="box")

    def draw(frame):
        i = idx[frame]
        (x1, y1), (x2, y2) = segments[i]
        trace.set_data(states[:i + 1, 0], states[:i + 1, 2])
        body.set_data([x1, x2], [y1, y2])
        rotors.set_data([x1, x2], [y1, y2])
        label.set_text(f"t = {t[i]:.2f} s")
        return trace, body, rotors, label

    interval = max(1000 * (t[-1] - t[0]) / n_frames, 20)  # roughly real time [ms]
    animation = FuncAnimation(fig, draw, frames=n_frames, interval=interval, blit=True)
    plt.close(fig)
    return animation


# ---- Zermelo's problem (zermelos_problem.ipynb) ----

def zermelo_euler_states(u, t_f, v, flow):
    """States of the boat under the headings u, by forward Euler from (0, 0).

    Parameters
    ----------
    u : array_like, shape (N,)
        Headings ``u_0, ..., u_{N-1}`` [rad]; the step is ``h = t_f / N``.
    t_f : float
        Final time.
    v : float
        Boat speed.
    flow : callable
        Current speed along x as a function of y.

    Returns
    -------
    x, y : numpy.ndarray, shape (N + 1,) each
        Positions ``x_0, ..., x_N`` and ``y_0, ..., y_N``.
    """
    u = np.asarray(u, dtype=float)
    h = t_f / len(u)
    x, y = np.zeros(len(u) + 1), np.zeros(len(u) + 1)
    for i, ui in enumerate(u):
        x[i + 1] = x[i] + h * (v * np.cos(ui) + flow(y[i]))
        y[i + 1] = y[i] + h * v * np.sin(ui)
    return x, y


def plot_zermelo(t_f, trajectories, M, l, flow, u_max=None, title=None):
    """Plot boat paths over the river's current, and their headings over time.

    Parameters
    ----------
    t_f : float
        Final time (the controls are drawn piecewise constant on ``N`` steps).
    trajectories : dict
        ``label -> (x, y, u)`` with ``x``, ``y`` of shape (N + 1,) and ``u`` of
        shape (N,).
    M, l : float
        Target ``(M, l)``; the river spans ``0 <= y <= l``.
    flow : callable
        Current speed along x as a function of y (drawn as arrows).
    u_max : float, optional
        Control bound, drawn as dashed lines.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (call ``plt.show()`` to display it).
    """
    fig, (ax_path, ax_u) = plt.subplots(1, 2, figsize=(12, 4), gridspec_kw={"width_ratios": [1.6, 1]})
    gx, gy = np.meshgrid(np.linspace(0, M, 11), np.linspace(0.25, l - 0.25, 8))
    ax_path.quiver(gx, gy, flow(gy), 0 * gy, color="C0", alpha=0.35, scale=4, width=0.004)
    ax_path.axhspan(-1, 0, color="0.85")
    ax_path.axhspan(l, l + 1, color="0.85")
    ax_path.plot([0, M], [0, l], "k*", ms=12)
    for k, (label, (x, y, u)) in enumerate(trajectories.items()):
        ax_path.plot(x, y, f"C{k + 1}{'o-' if k == 0 else '.--'}", ms=4, label=label)
        t = np.linspace(0, t_f, len(u) + 1)
        ax_u.step(t, np.append(u, u[-1]), where="post", color=f"C{k + 1}",
                  ls="-" if k == 0 else "--", label=label)
    ax_path.set(xlim=(-0.5, M + 0.5), ylim=(-0.5, l + 0.5), xlabel="x (along the river)",
                ylabel="y (across)", title="paths over the current")
    ax_path.set_aspect("equal")
    ax_path.legend(loc="upper left")
    if u_max is not None:
        for s in (-1, 1):
            ax_u.axhline(s * u_max, color="k", ls=":", lw=1)
    ax_u.set(xlabel="t", ylabel="heading u [rad]", title="controls")
    ax_u.legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


# ---- Unicycle (exercises/unicycle_optimal_control.ipynb) ----

def plot_unicycle_solution(ts, xs, us, title=None, n_arrows=12):
    """Plot a unicycle trajectory: the path with headings, and the controls.

    Parameters
    ----------
    ts : array_like, shape (N,)
        Sample times.
    xs : array_like, shape (N, 3)
        States (x, y, theta) at the sample times.
    us : array_like, shape (N, 2)
        Controls (v, omega) at the sample times.
    title : str, optional
        Title of the figure.
    n_arrows : int, optional
        Number of heading arrows drawn along the path.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (call ``plt.show()`` to display it).
    """
    ts, xs, us = np.asarray(ts), np.asarray(xs), np.asarray(us)
    fig, (ax_path, ax_u) = plt.subplots(1, 2, figsize=(11, 4.5))
    ax_path.plot(xs[:, 0], xs[:, 1], "C0", label="path")
    idx = np.linspace(0, len(ts) - 1, n_arrows).round().astype(int)
    ax_path.quiver(xs[idx, 0], xs[idx, 1], 0.4 * np.cos(xs[idx, 2]), 0.4 * np.sin(xs[idx, 2]),
                   color="C1", angles="xy", scale_units="xy", scale=1, width=0.007,
                   zorder=3, label="heading")
    ax_path.plot(*xs[0, :2], "go", label="start")
    ax_path.plot(*xs[-1, :2], "rs", label="end")
    ax_path.set(xlabel="$x$", ylabel="$y$", aspect="equal", title="path")
    ax_path.grid(True)
    ax_path.legend(loc="lower right")
    ax_u.plot(ts, us[:, 0], label=r"$v$")
    ax_u.plot(ts, us[:, 1], label=r"$\omega$")
    ax_u.axhline(0.0, color="k", lw=0.5)
    ax_u.set(xlabel="$t$", title="controls")
    ax_u.grid(True)
    ax_u.legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
