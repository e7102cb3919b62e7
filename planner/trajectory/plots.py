"""Figures of a trajectory: torques, torque rates, margins, and w̄_G* along the path.

Each function draws one figure and returns it (matplotlib, optional dependency).
"""

from __future__ import annotations

import numpy as np

from planner.maps.plots import ALL_ZERO_NOTE, COLORS, _plt, measure_range
from planner.trajectory.plan import Evaluation, Trajectory


def _joint_lines(ax, t, Y, names, limits=None, unit=""):
    for j in range(Y.shape[1]):
        col = COLORS[j % len(COLORS)]
        ax.plot(t, Y[:, j], color=col, lw=1.2, label=names[j])
        if limits is not None:
            ax.axhline(limits[j], color=col, lw=0.6, ls=":")
            ax.axhline(-limits[j], color=col, lw=0.6, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(unit)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=2 if Y.shape[1] > 6 else 1, loc="best")


def torques_figure(traj: Trajectory, ev: Evaluation):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    _joint_lines(ax, ev.t, ev.forces.tau, traj.joint_names, traj.hand.w_tau, "τ [N·m]")
    ax.set_title(f"{traj.hand.name}: joint torques (dotted: limits)")
    fig.tight_layout()
    return fig


def rates_figure(traj: Trajectory, ev: Evaluation):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    _joint_lines(ax, ev.t, ev.forces.tau_dot, traj.joint_names, traj.torque_rate_limits,
                 "dτ/dt [N·m/s]")
    ax.set_title(f"{traj.hand.name}: torque rates (recursive Newton–Euler)")
    fig.tight_layout()
    return fig


def margins_figure(traj: Trajectory, ev: Evaluation):
    """Torque and torque-rate margins (left axis, 1 − max_j |τ_j|/τ_max,j, likewise for the
    rates) and every contact's friction margin [N] (right axis, dashed); the legend below
    the axes, where it covers no curve."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.6), constrained_layout=True)
    ax.plot(ev.t, ev.torque_margin, color=COLORS[0], label="torque margin")
    if ev.rate_margin is not None:
        ax.plot(ev.t, ev.rate_margin, color=COLORS[2], label="torque-rate margin")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"margin $1 - \max_j |\tau_j| / \tau_{\max,j}$ [-]")
    ax2 = ax.twinx()
    for i, name in enumerate(traj.finger_names):
        ax2.plot(ev.t, ev.forces.friction_margin[:, i], color=COLORS[(i + 3) % len(COLORS)],
                 ls="--", lw=1.0, label=f"friction margin, {name}")
    ax2.set_ylabel("friction margin [N] (dashed)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    fig.legend(h1 + h2, l1 + l2, fontsize=7, loc="outside lower center", ncol=3,
               frameon=False)
    ax.set_title(f"{traj.hand.name}: margins along the trajectory")
    ax.grid(alpha=0.3)
    return fig


def wbar_figure(traj: Trajectory, ev: Evaluation, w_bar_along: np.ndarray, value: float):
    """w̄_G* of each instant's cell (left axis, from 0: a measure ≥ 0; 0 … 1 and "all zero"
    when it is 0 all along) with the global index, and the margins (right axis); the
    legend below the axes."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.6), constrained_layout=True)
    ax.step(ev.t, w_bar_along, where="mid", color=COLORS[0], label=r"$\bar w_G^*$ (cell)")
    ax.axhline(value, color=COLORS[0], ls=":", label=f"global index {value:.4g}")
    ax.set_xlabel("t [s]")
    _, top, zero = measure_range(np.append(np.asarray(w_bar_along, dtype=float), value))
    ax.set_ylim(-0.03 * top, 1.05 * top)
    ax.set_ylabel(r"$\bar w_G^*$" + (f" ({ALL_ZERO_NOTE})" if zero else ""))
    ax2 = ax.twinx()
    ax2.plot(ev.t, ev.torque_margin, color=COLORS[2], lw=1.0, label="torque margin")
    weight = float(traj.hand.spec.object.mass) * 9.81
    ax2.plot(ev.t, ev.friction_margin / weight, color=COLORS[3], lw=1.0, ls="--",
             label="friction margin / weight")
    ax2.set_ylabel("margin [-]")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    fig.legend(h1 + h2, l1 + l2, fontsize=7, loc="outside lower center", ncol=4,
               frameon=False)
    ax.set_title(f"{traj.hand.name}: " + r"$\bar w_G^*$ along the path, with the margins")
    ax.grid(alpha=0.3)
    return fig
