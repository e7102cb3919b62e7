"""Summary of a study table: report.md, summary.csv and the w̄_G-vs-μ figure.

One row per (hand, object, μ, gravity, objective, friction safety): the share of feasible
and of omnidirectional points with each method, the mean w̄_G (infeasible and unreachable
points count as 0 — their measures are null in the table, never numbers) and the gain of
the full search over the basis search point by point, stated by the rule of
:mod:`planner.gains`: relative where the basis w̄_G is at least 5 % of the hand's largest
w̄_G in the study, absolute below.

A study with the capability columns (:mod:`planner.studies.capability`) gets one more
table and ``capability_summary.csv``: per group and method, the rows whose capability set
was computed (the feasible ones), the mean guaranteed linear [m/s²] and angular [rad/s²]
accelerations and inscribed radius over them (infeasible rows have no internal force, so
no set: they are left out, not counted as 0), the feasible rows without a value (the
reason is in their ``error``), and Spearman's rank correlation between w̄_G and the
guaranteed linear acceleration (scipy; does the paper's measure rank the grasps like the
capability set at the same internal force does?).

A study with the metrics columns (:mod:`planner.studies.metrics`) gets a table and
``metrics_summary.csv``: per group and method, the rows whose pose has metrics (the
analysed ones), the share in force closure, the mean and the range of ε_L1, the mean
ε_L∞, and Spearman's ρ of w̄_G (infeasible rows as 0, as above) against ε_L1 and against
force closure over those rows — values within 10⁻⁹ of each other tie
(:func:`planner.maps.grid.snap_ties`), so a column that is constant up to rounding (the
metrics of contacts fixed on the object are the same at every pose) has no ρ (n/a).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.errors import PlannerError
from planner.gains import RELATIVE_FLOOR, absolute, percent, summarize_gains
from planner.maps.grid import snap_ties
from planner.metrics.correlation import spearman
from planner.studies.capability import CAPABILITY_COLUMNS

KEYS = ("hand", "object", "mu", "gravity", "objective", "friction_safety")
CAPABILITY_SUMMARY = ("rows", "with_capability", "feasible_without", "mean_guaranteed_linear",
                      "mean_guaranteed_angular", "mean_capability_radius", "rho_wbar_linear")


def _floats(values) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in values], dtype=float)


def summarize(table) -> list[dict]:
    """One summary per group of :data:`KEYS` (sorted), from a study table."""
    col = {c: table.column(c).to_pylist() for c in
           (*KEYS, "method", "feasible", "w_bar", "eta")}
    feasible = np.array([bool(v) for v in col["feasible"]])
    w_bar, eta = _floats(col["w_bar"]), _floats(col["eta"])
    groups: dict[tuple, dict[str, list[int]]] = {}
    for i in range(table.num_rows):
        k = tuple(col[c][i] for c in KEYS)
        groups.setdefault(k, {"basis": [], "full": []})[col["method"][i]].append(i)

    def stats(idx: np.ndarray):
        if len(idx) == 0:
            return 0, float("nan"), float("nan"), float("nan"), np.zeros(0)
        feas = feasible[idx]
        omni = feas & np.where(np.isnan(eta[idx]), False, eta[idx] < 1)
        wb = np.where(feas & ~np.isnan(w_bar[idx]), w_bar[idx], 0.0)
        return len(idx), float(feas.mean()), float(omni.mean()), float(wb.mean()), wb

    scale: dict[str, float] = {}  # the largest w̄_G of each hand in the study (gains.py)
    for h, w, f in zip(col["hand"], w_bar, feasible, strict=True):
        if f and np.isfinite(w):
            scale[h] = max(scale.get(h, 0.0), float(w))
    out = []
    for k, g in sorted(groups.items(), key=lambda kv: tuple(map(str, kv[0]))):
        nb, fb, ob, mb, vb = stats(np.array(g["basis"], int))
        nf, ff, of, mf, vf = stats(np.array(g["full"], int))
        s = scale.get(k[0], 0.0)
        nan = float("nan")
        gs = summarize_gains(vf, vb, s) if nb and nf and nb == nf else None
        out.append(dict(zip(KEYS, k, strict=True)) | {
            "points": max(nb, nf), "feasible_basis": fb, "feasible_full": ff,
            "omni_basis": ob, "omni_full": of, "mean_wbar_basis": mb, "mean_wbar_full": mf,
            "share_gain_gt_1pct": gs.share_gt_1pct if gs else nan,
            "median_gain": gs.median_relative if gs else nan,
            "max_gain": gs.max_relative if gs else nan,
            "points_relative": gs.relative if gs else 0,
            "max_abs_gain_small_basis": gs.max_absolute_small if gs else nan,
            "wbar_scale": s})
    return out


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's ρ of paired samples (NaN with fewer than 3 pairs, a constant sample or
    without scipy)."""
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return float("nan")
    try:
        from scipy.stats import spearmanr
    except ImportError:  # pragma: no cover - scipy comes with dmgrasp[capability]
        return float("nan")
    return float(spearmanr(x, y).statistic)


def summarize_capability(table) -> list[dict]:
    """One capability summary per group of :data:`KEYS` and method (module docstring);
    [] when the table has no capability columns."""
    if CAPABILITY_COLUMNS[0] not in table.column_names:
        return []
    col = {c: table.column(c).to_pylist() for c in (*KEYS, "method", "feasible")}
    val = {c: _floats(table.column(c).to_pylist()) for c in (*CAPABILITY_COLUMNS, "w_bar")}
    feasible = np.array([bool(v) for v in col["feasible"]])
    groups: dict[tuple, list[int]] = {}
    for i in range(table.num_rows):
        groups.setdefault(tuple(col[c][i] for c in (*KEYS, "method")), []).append(i)
    out = []
    for k, members in sorted(groups.items(), key=lambda kv: tuple(map(str, kv[0]))):
        idx = np.array(members, int)
        has = ~np.isnan(val["guaranteed_linear"][idx])
        sel = idx[has]
        means = [float(np.mean(val[c][sel])) if len(sel) else float("nan")
                 for c in CAPABILITY_COLUMNS]
        both = sel[~np.isnan(val["w_bar"][sel])]
        rho = _spearman(val["w_bar"][both], val["guaranteed_linear"][both])
        out.append(dict(zip((*KEYS, "method"), k, strict=True)) | dict(zip(
            CAPABILITY_SUMMARY, (len(idx), int(has.sum()),
                                 int(np.sum(feasible[idx] & ~has)), *means, rho),
            strict=True)))
    return out


METRICS_SUMMARY = ("rows", "with_metrics", "force_closure_share", "mean_eps_l1", "min_eps_l1",
                   "max_eps_l1", "mean_eps_linf", "rho_wbar_eps_l1", "rho_wbar_force_closure")


def summarize_metrics(table) -> list[dict]:
    """One metrics summary per group of :data:`KEYS` and method (module docstring); []
    when the table has no metrics columns."""
    if "eps_l1" not in table.column_names:
        return []
    col = {c: table.column(c).to_pylist() for c in (*KEYS, "method", "feasible",
                                                    "force_closure")}
    val = {c: _floats(table.column(c).to_pylist()) for c in ("eps_l1", "eps_linf", "w_bar")}
    fc = np.array([np.nan if v is None else float(v) for v in col["force_closure"]])
    feasible = np.array([bool(v) for v in col["feasible"]])
    w_bar = np.where(feasible & np.isfinite(val["w_bar"]), val["w_bar"], 0.0)
    groups: dict[tuple, list[int]] = {}
    for i in range(table.num_rows):
        groups.setdefault(tuple(col[c][i] for c in (*KEYS, "method")), []).append(i)
    out = []
    nan = float("nan")
    for k, members in sorted(groups.items(), key=lambda kv: tuple(map(str, kv[0]))):
        idx = np.array(members, int)
        sel = idx[np.isfinite(val["eps_l1"][idx])]
        eps = val["eps_l1"][sel]
        rho_e = spearman(snap_ties(w_bar[sel]), snap_ties(eps))[0] if len(sel) else nan
        rho_f = spearman(snap_ties(w_bar[sel]), snap_ties(fc[sel]))[0] if len(sel) else nan
        out.append(dict(zip((*KEYS, "method"), k, strict=True)) | dict(zip(
            METRICS_SUMMARY, (len(idx), len(sel),
                              float(np.nanmean(fc[sel])) if len(sel) else nan,
                              float(eps.mean()) if len(sel) else nan,
                              float(eps.min()) if len(sel) else nan,
                              float(eps.max()) if len(sel) else nan,
                              float(np.nanmean(val["eps_linf"][sel]))
                              if np.isfinite(val["eps_linf"][sel]).any() else nan,
                              rho_e, rho_f), strict=True)))
    return out


def _summary_csv(path: Path, head: tuple[str, ...], rows: list[dict]) -> None:
    """A summary table as CSV: the columns ``head`` of every row, NaN as an empty cell."""
    csv = [",".join(head)] + [",".join("" if isinstance(r[h], float) and np.isnan(r[h])
                                       else str(r[h]) for h in head) for r in rows]
    path.write_text("\n".join(csv) + "\n")


def _metrics_lines(out: Path, rows: list[dict]) -> list[str]:
    """The report's metrics table; writes metrics_summary.csv."""
    _summary_csv(out / "metrics_summary.csv", (*KEYS, "method", *METRICS_SUMMARY), rows)
    lines = ["", "## Classic grasp metrics of each row's pose", "",
             "GraspIt!'s conventions (unit normal force per contact edge, torques over the "
             "torque scale); over the rows whose pose could be analysed. ρ: Spearman's rank "
             "correlation of w̄_G (infeasible rows as 0) with ε_L1 and with force closure "
             "(1/0); values within 10⁻⁹ of each other tie, and n/a means a constant column — "
             "e.g. contacts fixed on the object give the same metrics at every pose.", "",
             "| hand | object | μ | gravity | objective | safety | method | rows with metrics "
             "| force closure | ε_L1 mean (min … max) | ε_L∞ mean | ρ(w̄_G, ε_L1) | "
             "ρ(w̄_G, force closure) |", "|" + "---|" * 13]
    for r in rows:
        lines.append(
            f"| {r['hand']} | {r['object']} | {r['mu']:g} | {r['gravity']} | {r['objective']} "
            f"| {r['friction_safety']:g} | {r['method']} | {r['with_metrics']} of {r['rows']} "
            f"| {_pct(r['force_closure_share'])} | {_num(r['mean_eps_l1'])} "
            f"({_num(r['min_eps_l1'])} … {_num(r['max_eps_l1'])}) | "
            f"{_num(r['mean_eps_linf'])} | {_num(r['rho_wbar_eps_l1'])} | "
            f"{_num(r['rho_wbar_force_closure'])} |")
    return lines + ["", "Data: `metrics_summary.csv`."]


def _capability_lines(out: Path, rows: list[dict]) -> list[str]:
    """The report's capability table; writes capability_summary.csv."""
    _summary_csv(out / "capability_summary.csv", (*KEYS, "method", *CAPABILITY_SUMMARY),
                 rows)
    lines = ["", "## Capability set at each row's internal force", "",
             "Box torques, the true friction cones, f_I held at the row's search result; "
             "means over the rows with a capability value (feasible rows; infeasible ones "
             "have no internal force). ρ: Spearman's rank correlation of w̄_G and the "
             "guaranteed linear acceleration over those rows.", "",
             "| hand | object | μ | gravity | objective | safety | method | rows with a value "
             "| feasible without | mean guaranteed linear [m/s²] | mean guaranteed angular "
             "[rad/s²] | mean inscribed radius | ρ(w̄_G, linear) |", "|" + "---|" * 13]
    for r in rows:
        lines.append(
            f"| {r['hand']} | {r['object']} | {r['mu']:g} | {r['gravity']} | {r['objective']} "
            f"| {r['friction_safety']:g} | {r['method']} | {r['with_capability']} of "
            f"{r['rows']} | {r['feasible_without']} | {_num(r['mean_guaranteed_linear'])} | "
            f"{_num(r['mean_guaranteed_angular'])} | {_num(r['mean_capability_radius'])} | "
            f"{_num(r['rho_wbar_linear'])} |")
    return lines + ["", "Data: `capability_summary.csv`."]


def _pct(x: float, digits: int = 0) -> str:
    return percent(x, digits)


def _num(x: float) -> str:
    return "n/a" if np.isnan(x) else f"{x:.3f}"


GRAVITY_STYLE = {"none": ("o", 0.0), "down": ("v", -1.0), "up": ("^", 1.0)}
METHOD_STYLE = {"basis": (0, (5, 2.5)), "full": "-"}  # dashed basis, solid full search
ZOOM_RATIO = 10.0  # a second panel when the curves' tops differ by more than this factor


def mu_figure(series: dict[tuple, list], name: str):
    """Mean w̄_G against μ, one colour and marker per (hand, object, gravity, objective,
    safety) series: thin, dashed, with large open markers for the basis search, drawn over
    thick, solid, with small filled markers for the full search (both visible where they
    coincide).  Series of different gravity are shifted by ±1 % of
    the μ range so that curves on the same values (e.g. all 0) stay apart; when some
    series stay below 1/ZOOM_RATIO of the largest value, a second panel shows them on
    their own scale.  ``series``: key → [(μ, mean basis, mean full)]."""
    from planner.maps.plots import _plt

    plt = _plt()
    keys = sorted(series, key=str)
    mus = sorted({p[0] for pts in series.values() for p in pts})
    span = (mus[-1] - mus[0]) if len(mus) > 1 else 1.0
    tops = {k: np.nanmax([max(p[1], p[2]) for p in series[k]] + [0.0]) for k in keys}
    top = max(tops.values(), default=0.0)
    small = [k for k in keys if tops[k] < top / ZOOM_RATIO]
    if not any(tops[k] > 0 for k in small):
        small = []  # nothing to see on a scale of its own (all 0)
    panels = [keys] + ([small] if small and len(small) < len(keys) else [])
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels) + 2.6, 4.4),
                             constrained_layout=True, squeeze=False)
    for ax, sel in zip(axes[0], panels, strict=True):
        for j, key in enumerate(keys):
            if key not in sel:
                continue
            pts = sorted(series[key])
            marker, shift = GRAVITY_STYLE.get(key[2], ("s", 0.0))
            mu = np.array([p[0] for p in pts]) + 0.01 * span * shift
            color = f"C{j % 10}"
            label = ", ".join(str(x) for x in (key[0], key[1] if key[1] != "default" else None,
                                               f"gravity {key[2]}") if x)
            # full: thick, filled small markers, below; basis: thin dashed, open larger
            # markers, on top — where the two coincide both stay visible
            ax.plot(mu, [p[1] for p in pts], ls=METHOD_STYLE["basis"], marker=marker,
                    color=color, mfc="none", ms=7.5, mew=1.2, lw=1.2, zorder=3,
                    label=f"{label}: basis")
            ax.plot(mu, [p[2] for p in pts], ls=METHOD_STYLE["full"], marker=marker,
                    color=color, ms=4, lw=2.6, alpha=0.55, zorder=2, label=f"{label}: full")
        ax.set_xlabel(r"friction coefficient $\mu$ [-]")
        ax.set_ylabel(r"mean $\bar w_G$ over the workspace (0 where infeasible)")
        ax.set_ylim(bottom=-0.04 * ax.get_ylim()[1])  # markers on 0 stay whole
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(f"{name}: basis (dashed) vs full search (solid)", fontsize=10)
    if len(panels) > 1:
        axes[0, 1].set_title(f"the series below {1 / ZOOM_RATIO:g} × the largest value, "
                             "on their own scale", fontsize=9)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=7, handlelength=4.0,
               title="series: search", title_fontsize=7)
    return fig


def write_report(out: Path, table, info: dict) -> Path:
    """report.md, summary.csv and wbar_vs_mu.png (and capability_summary.csv,
    metrics_summary.csv) in ``out``; returns report.md's path."""
    rows = summarize(table)
    name = info["name"]
    lines = [f"# Study report: {name}", "",
             f"{table.num_rows} rows; statuses: " +
             ", ".join(f"{k} {v}" for k, v in sorted(info["statuses"].items()))]
    if not info["complete"]:
        lines.append(f"PARTIAL: {info['chunks_done']} of {info['chunks']} chunks "
                     f"({info['rows']} of {info['rows_expected']} rows)"
                     + (f"; {len(info['damaged'])} damaged or foreign chunk files are left out"
                        if info["damaged"] else "") + " — run the study again to finish it.")
    floor = f"{100 * RELATIVE_FLOOR:g} %"
    lines += ["", "Shares are of all workspace points (unreachable points count as infeasible); "
              "mean w̄_G counts infeasible points as 0. Gains compare the two methods point by "
              f"point: relative (full / basis − 1) where the basis w̄_G is at least {floor} "
              "of the scale S (the hand's largest w̄_G in this study, either method), and "
              "absolute (Δw̄_G = full − basis, in the units of w̄_G) where it is below — a "
              "relative gain over a near-zero reference says nothing. \"gain > 1 %\": "
              f"Δw̄_G > 1 % of max(basis, {floor} of S).", "",
              "| hand | object | μ | gravity | objective | safety | points | feasible "
              "basis/full | omnidirectional basis/full | mean w̄_G basis → full | gain > 1 % "
              f"| median relative gain (points) | largest relative gain | largest Δw̄_G, basis "
              f"< {floor} of S |", "|" + "---|" * 14]
    csv = ["hand,object,mu,gravity,objective,friction_safety,points,feasible_basis,"
           "feasible_full,omni_basis,omni_full,mean_wbar_basis,mean_wbar_full,"
           "share_gain_gt_1pct,median_gain,max_gain,points_relative,"
           "max_abs_gain_small_basis,wbar_scale"]
    series: dict[tuple, list] = {}
    for r in rows:
        lines.append(
            f"| {r['hand']} | {r['object']} | {r['mu']:g} | {r['gravity']} | {r['objective']} "
            f"| {r['friction_safety']:g} | {r['points']} | {_pct(r['feasible_basis'])} / "
            f"{_pct(r['feasible_full'])} | {_pct(r['omni_basis'])} / {_pct(r['omni_full'])} | "
            f"{_num(r['mean_wbar_basis'])} → {_num(r['mean_wbar_full'])} | "
            f"{_pct(r['share_gain_gt_1pct'])} | {_pct(r['median_gain'], 1)} "
            f"({r['points_relative']}) | {_pct(r['max_gain'], 1)} | "
            f"{absolute(r['max_abs_gain_small_basis'])} |")
        csv.append(",".join("" if isinstance(v, float) and np.isnan(v) else str(v)
                            for v in r.values()))
        series.setdefault((r["hand"], r["object"], r["gravity"], r["objective"],
                           r["friction_safety"]), []).append(
            (r["mu"], r["mean_wbar_basis"], r["mean_wbar_full"]))
    (out / "summary.csv").write_text("\n".join(csv) + "\n")
    try:
        from planner.maps.plots import _plt

        plt = _plt()
        fig = mu_figure(series, name)
        fig.savefig(out / "wbar_vs_mu.png", dpi=200)
        plt.close(fig)
        lines += ["", "![mean w̄_G vs μ](wbar_vs_mu.png)"]
    except PlannerError:
        lines += ["", "(install matplotlib for the plot)"]
    cap = summarize_capability(table)
    if cap:
        lines += _capability_lines(out, cap)
    met = summarize_metrics(table)
    if met:
        lines += _metrics_lines(out, met)
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
