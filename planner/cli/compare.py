"""``dmgrasp compare``: the basis search and the full search side by side at one pose."""

from __future__ import annotations

from planner.cli.grasp import analysis, full
from planner.cli.output import emit
from planner.cli.text import fmt, fmt_vec

NAME = "compare"
HELP = "basis search and full search side by side"
PARENTS = ("hand", "pose", "direction", "objective", "solver", "safety", "margin", "json")


def add_arguments(s) -> None:
    """No flags beyond the shared ones."""


def gain(full_value, basis_value) -> float | None:
    """Relative gain of the full over the basis search; None where the basis value is 0
    or missing (infeasible)."""
    if full_value is None or basis_value is None or basis_value <= 0:
        return None
    return full_value / basis_value - 1.0


def run(args) -> int:
    from planner.search.basis import basis_search

    ga = analysis(args)
    basis = basis_search(ga, args.direction, friction_safety=args.friction_safety)
    best = full(ga, args)
    gains = {"w_bar": gain(best.w_bar, basis.w_bar), "w_G": gain(best.w_G, basis.w_G)}
    if args.json:
        emit({"basis": basis.to_dict(), "full": best.to_dict(), "gain": gains}, "compare")
        return 0
    print(f"hand {basis.hand}   object at {fmt_vec(basis.object_position, 'm')}   "
          f"objective {args.objective}   solver {best.solver}")
    if any(c != "point" for c in best.contacts):
        print(f"contacts {', '.join(best.contacts)}  (γ in m)")
    _table(basis, best)
    for key, label in (("w_bar", "w̄_G"), ("w_G", "w_G")):
        g = gains[key]
        print(f"gain in {label:5s}          " + ("n/a (basis value 0 or infeasible)"
                                                 if g is None else f"{100 * g:+.3f} %"))
    return 0


def _table(basis, best) -> None:
    rows = [("status", basis.status, best.status),
            ("f̂_I", fmt(basis.f_hat, ".6f"), fmt(best.f_hat, ".6f")),
            ("f_I [N]", fmt_vec(basis.f_I, digits=6), fmt_vec(best.f_I, digits=6)),
            ("w_G", fmt(basis.w_G), fmt(best.w_G)),
            ("eta", fmt(basis.eta), fmt(best.eta)),
            ("w̄_G", fmt(basis.w_bar), fmt(best.w_bar)),
            ("friction margin [N]", fmt_vec(basis.friction_margin),
             fmt_vec(best.friction_margin)),
            ("feasible", str(basis.feasible), str(best.feasible)),
            ("time [ms]", f"{basis.time_s * 1e3:.3f}", f"{best.time_s * 1e3:.3f}")]
    wa = max(16, 2 + max(len(a) for _, a, _ in rows))  # each column as wide as its text
    wb = max(16, 2 + max(len(b) for _, _, b in rows))
    print(f"{'':22s}{'basis (paper)':>{wa}s}{'full (dmgrasp)':>{wb}s}")
    for name, a, b in rows:
        print(f"{name:22s}{a:>{wa}s}{b:>{wb}s}")
