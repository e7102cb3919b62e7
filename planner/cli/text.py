"""Text output of the commands: numbers, vectors and the summary of one search result."""

from __future__ import annotations

import math

import numpy as np


def fmt_vec(v, unit: str = "", digits: int = 4) -> str:
    """``[a, b, ...] unit`` with ``digits`` significant digits; "n/a" for None."""
    if v is None:
        return "n/a"
    body = ", ".join(f"{x:.{digits}g}" for x in np.atleast_1d(v))
    return f"[{body}]" + (f" {unit}" if unit else "")


def fmt(x, spec: str = ".6g") -> str:
    """``x`` formatted by ``spec``; "n/a" for None (a measure a result does not have)."""
    return "n/a" if x is None else format(x, spec)


def summary(res) -> str:
    """Human-readable multi-line summary of a :class:`SolveResult`."""
    deg = ", ".join(f"{math.degrees(q):.1f}" for q in res.joint_angles)
    g = "none" if not any(res.gravity) else fmt_vec(res.gravity, "m/s²")
    pose = (f"angle {math.degrees(res.object_angle):.2f}°   " if res.object_angle is not None
            else f"rpy {fmt_vec(np.degrees(res.object_rpy), 'deg')}   ")
    lines = [
        f"hand {res.hand}   object at {fmt_vec(res.object_position, 'm')}   {pose}gravity {g}",
        f"joint angles       [{deg}] deg",
        f"method {res.method:<10s} status {res.status}   friction check {res.friction_check}",
        f"f_I_max            {fmt(res.f_I_max)} N   along d = {fmt_vec(res.direction)}",
        f"f̂_I                {fmt(res.f_hat, '.6f')}",
        f"f_I (torques)      {fmt_vec(res.f_I, 'N', 6)}   total "
        f"{fmt_vec(res.f_I_total, 'N', 6)}",
        f"w_G                {fmt(res.w_G)}",
        f"eta                {fmt(res.eta)}"
        + ("" if res.omnidirectional is None else
           f"   ({'omnidirectional' if res.omnidirectional else 'not omnidirectional'})"),
        f"w̄_G                {fmt(res.w_bar)}",
        f"friction margin    {fmt_vec(res.friction_margin, 'N', 4)}   "
        f"({_friction_word(res)})",
        f"time               {res.time_s * 1e3:.3f} ms",
    ]
    if res.method == "full":
        kkt = "n/a" if res.kkt_residual is None else f"{res.kkt_residual:.1e}"
        lines.append(f"solver             {res.solver}, {res.iterations} iterations, "
                     f"{res.n_starts} local solves, verified {res.verified}, KKT residual {kkt}")
    if res.reachable_dim is not None:
        lines.insert(8, f"reachable          {res.reachable_dim} acceleration directions; "
                        f"w_G on them {fmt(res.w_G_reachable)}")
    if res.internal_dim is not None:
        lines.insert(5, f"internal forces    the torques produce {res.internal_dim} "
                        "directions (f_I in that basis)")
    lines += _gradient_lines(getattr(res, "gradient", None))
    if any(c != "point" for c in res.contacts):
        lines.append(f"contacts           {', '.join(res.contacts)}  (γ in m)")
    if res.message:
        lines.append(res.message)
    return "\n".join(lines)


def _friction_word(res) -> str:
    if res.feasible or (res.reachable_dim is not None and res.certificate.verified):
        return "feasible"
    return "INFEASIBLE"


def joint_line(hand, theta) -> str | None:
    """Every joint of a hand with couplings or locked joints [deg] (the coordinates θ of
    the summary are its independent joints); None for the paper's hands."""
    if hand.coordinates.identity and not hand.locked:
        return None
    angles = hand.joint_angles(theta)
    shown = [j for j in hand.q_joints if j in hand.coordinates.dependent]
    parts = ", ".join(f"{j} {math.degrees(angles[j]):.2f}" for j in shown)
    locked = f"; {len(hand.locked)} locked" if hand.locked else ""
    return f"coupled joints     {parts or 'none'} deg{locked}"


def _gradient_lines(grad) -> list[str]:
    if grad is None:
        return []
    parts = ", ".join(f"∂/∂{n} {v:+.6g} per {u}" for n, v, u in
                      zip(grad.names, grad.values, grad.units, strict=True))
    return [f"gradient of {grad.of:<6s} {parts}",
            f"                   active: {', '.join(grad.active) or 'none'}"
            + (f"; {grad.caveat}" if grad.caveat else "")]
