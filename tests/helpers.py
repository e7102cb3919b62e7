"""Shared test helpers: sizes of the default and the slow run, random configurations, the
closed-form face data of a grasp, oracles, edited spec files, dense grids, and the checks
every optional column group of a study shares."""

from __future__ import annotations

import dataclasses
import re
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from planner import GraspAnalysis, Hand, ModelFileError, PlannerError, load_hand
from planner.model.hand import resolve_hand_path
from planner.options import SearchOptions
from planner.search.problem import ProblemData

ROOT = Path(__file__).resolve().parents[1]  # the repository
PAPER_POSITION = (-0.02, 0.07)
PAPER_SPEC = resolve_hand_path("paper-2f")
CYLINDER = ROOT / "models" / "examples" / "allegro-cylinder" / "hand.toml"
PINCH = ROOT / "models" / "examples" / "soft-pinch" / "hand.toml"
SOFT = ("soft-linear:0.01", "soft-elliptic:0.01")


def sizes(fast, full):
    """Parameter values of a sample size: ``fast`` in the default run, ``full`` (the size the
    test was written with) marked ``slow`` — the same assertions at both (ids fast / full)."""
    return [pytest.param(fast, id="fast"), pytest.param(full, id="full", marks=pytest.mark.slow)]


def random_positions(hand, n: int, seed: int = 0, gravity="none"):
    """n object positions where the planar grasp is reachable and regular, analysed."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        p = rng.uniform([-0.07, 0.0], [0.07, 0.14])
        try:
            out.append(GraspAnalysis.at(hand, p, gravity=gravity))
        except PlannerError:
            continue
    return out


def random_gravity(rng) -> np.ndarray:
    """A random in-plane gravity vector of magnitude 9.81 m/s²."""
    a = rng.uniform(0, 2 * np.pi)
    return 9.81 * np.array([np.cos(a), np.sin(a), 0.0])


def face_data(ga, n_dirs: int | None = None, friction_safety: float = 0.0):
    """Closed forms of one configuration: R, B, b_g, Q0inv, w_G0 and the cone faces
    (α, β, κ): planar the two exact edges, spatial the outer polyhedral cone of ``n_dirs``
    faces (default 32), with face_margins(f) and w_bar_w_G_eta(f)."""
    data = ProblemData(ga.batch, SearchOptions.parse(friction_safety=friction_safety))
    v = {k: np.asarray(x)[0] for k, x in data.values.items()}
    if data.structure.spatial:
        a, b, k = data.polyhedral_faces(inner=False, n_dirs=n_dirs or 32)
    else:
        a, b, k = data.planar_faces
    alpha, beta, kappa = a[0], b[0], k[0]
    m = data.structure.m

    def face_margins(f):
        f = np.asarray(f, dtype=float)
        s2 = 1.0 - f @ v["R"] @ f
        if s2 < 0:
            return np.full(alpha.shape, -np.inf)
        return alpha + beta @ f - kappa * np.sqrt(s2)

    def w_bar_w_G_eta(f):
        f = np.asarray(f, dtype=float)
        s2 = 1.0 - f @ v["R"] @ f
        if s2 <= 0:
            return 0.0, 0.0, float("inf")
        bb = v["b_g"] + v["B"] @ f
        eta = float(bb @ v["Q0inv"] @ bb) / s2
        w_G = float(v["w_G0"]) * s2 ** (m / 2)
        return ((1 - eta) * w_G if eta <= 1 else 0.0), w_G, eta

    return SimpleNamespace(alpha=alpha, beta=beta, kappa=kappa, R=v["R"], B=v["B"],
                           b_g=v["b_g"], Q0inv=v["Q0inv"], w_G0=float(v["w_G0"]),
                           face_margins=face_margins, w_bar_w_G_eta=w_bar_w_G_eta)


# ---------------------------------------------------------------------- oracles of any grasp
def direct_solve_error(ga, rng, n: int = 5) -> float:
    """Oracle 1: the closed forms against the direct solve of (19) at n random torques
    (relative error, worst over v̇_B and f_C)."""
    from planner.dynamics.matrices import direct_solve

    gm, red = ga.matrices, ga.reduction
    worst = 0.0
    for _ in range(n):
        tau = rng.uniform(-1, 1, gm.n_q) * gm.w_tau
        vdot, f_C = direct_solve(gm, tau)
        v_cf = np.linalg.solve(gm.M_B, red.G_BB @ (-gm.g_B) + red.G_BF @ (tau - gm.g_F))
        f_cf = red.H_B @ (-gm.g_B) + red.H_F @ (tau - gm.g_F)
        worst = max(worst, np.abs(vdot - v_cf).max() / np.abs(vdot).max(),
                    np.abs(f_C - f_cf).max() / np.abs(f_C).max())
    return worst


def monte_carlo(ga, f_I, rng, n: int = 2000):
    """Oracle 2: torques with Γ_F τ̂ = f_I, ‖τ̂‖ ≤ 1 (random, and on the principal axes)
    pushed through the direct solve.  Returns (largest normalized radius of the
    accelerations in {b + Γ_G u} — ≤ 1 —, smallest reach along the principal axes — ≈ 1 —,
    largest error of the internal force against f_I + f_Ig [N])."""
    from planner.dynamics.matrices import direct_solve

    gm, red = ga.matrices, ga.reduction
    meas = ga.measures(f_I)
    P = ga.Gamma_F_pinv  # the backward-stable SVD projector (Γ_F is ill-conditioned)
    _, s, Vt = np.linalg.svd(red.Gamma_F)
    Z = Vt[len(s):].T
    u = rng.normal(size=(n, Z.shape[1]))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    u *= rng.uniform(0, 1, (n, 1)) ** (1 / Z.shape[1])
    # Γ_G = s Γ_B N with N = Z Zᵀ from the SVD (stable); its principal axes: the SVD of
    # Γ_B Z, whose right singular vectors are the boundary torques
    U, sig, Wt = np.linalg.svd(red.Gamma_B @ Z, full_matrices=False)
    Q = (meas.s * U * sig) @ (meas.s * U * sig).T
    w, V = meas.s**2 * sig**2, U
    taus = [P @ f_I + meas.s * (ui @ Z.T) for ui in u]
    taus += [P @ f_I + meas.s * sg * Z @ Wt[k] for k in range(gm.m) for sg in (1, -1)]
    proj = np.linalg.pinv(gm.E) @ (np.eye(gm.D_B.shape[0]) -
                                   np.linalg.pinv(gm.D_B.T) @ gm.D_B.T)
    Qinv = np.linalg.inv(Q)
    quad, reach, ferr = 0.0, np.zeros((gm.m, 2)), 0.0
    for th in taus:
        vdot, f_C = direct_solve(gm, gm.w_tau * th)
        rel = gm.Wv_inv @ vdot - meas.b
        quad = max(quad, float(rel @ Qinv @ rel))
        ferr = max(ferr, float(np.abs(proj @ f_C - f_I - red.f_Ig).max()))
        for k in range(gm.m):
            for j, sg in enumerate((1, -1)):
                reach[k, j] = max(reach[k, j], sg * rel @ V[:, k] / np.sqrt(w[k]))
    return quad, float(reach.min()), ferr


def point_margins(X, normals, mu, gamma=None, codes=None):
    """Margins [N] of single contact forces X (..., c) — the per-point value whose minimum
    over an ellipsoid is its exact margin: μ/√(1+μ²) × the normal force the point can lose
    (point: (μ f_n − ‖f_t‖)/√(1+μ²); soft-linear: min of that and the torsional planes;
    soft-elliptic: μ/√(1+μ²) (f_n − (‖f_t‖²/μ² + m²/γ²)^½))."""
    X = np.asarray(X, float)
    n = np.asarray(normals, float)
    fn = np.einsum("...i,...i->...", X[..., :n.shape[-1]], n)
    ft = np.linalg.norm(X[..., :n.shape[-1]] - fn[..., None] * n, axis=-1)
    point = (mu * fn - ft) / np.sqrt(1 + mu**2)
    if codes is None or codes == 0:
        return point
    scale = mu / np.sqrt(1 + mu**2)
    m = X[..., 3]
    if codes == 1:
        return np.minimum(point, scale * (fn - np.abs(m) / gamma))
    return scale * (fn - np.sqrt(ft**2 / mu**2 + m**2 / gamma**2))


def sampled_margins(ga, f_I, rng, n: int = 20000) -> np.ndarray:
    """Oracle 3: per contact, the smallest margin over n points sampled on the surface of
    its force ellipsoid (an upper bound of the exact margin that converges to it)."""
    ell = ga.ellipsoids(f_I)
    gm = ga.matrices
    out = []
    for i in range(gm.n_contacts):
        c, L = ell.centres[i], ell.factors[i]
        u = rng.normal(size=(n, len(c)))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        X = c + u @ L.T
        code = int(gm.codes[i]) if gm.soft else 0
        out.append(point_margins(X, gm.normals[i], float(gm.mu), float(gm.gammas[i]),
                                 code).min())
    return np.array(out)


# ---------------------------------------------------------------------- spec files
def paper_spec_copy(tmp_path: Path, edit) -> Path:
    """The paper-2f spec edited by ``edit(text)`` in tmp_path, beside a copy of its URDF."""
    shutil.copy(PAPER_SPEC.parent / "paper_2f.urdf", tmp_path / "paper_2f.urdf")
    text = edit(PAPER_SPEC.read_text())
    (tmp_path / "hand.toml").write_text(text)
    return tmp_path / "hand.toml"


def edited_spec(tmp_path, src: Path, edit) -> Path:
    """The spec ``src`` edited by ``edit(text)`` in tmp_path, its URDF paths made absolute."""
    text = src.read_text()
    text = re.sub(r'^urdf = "(?!erd:)([^"]+)"', lambda m: f'urdf = "{(src.parent / m.group(1)).resolve()}"',
                  text, flags=re.M)
    (tmp_path / "hand.toml").write_text(edit(text))
    return tmp_path / "hand.toml"


# ---------------------------------------------------------------------- grids
# one of the benchmark's Allegro poses (scripts/bench_search.py, seed 0, pose 416): without
# gravity the sampled first pass of the η solve stalls there
ALLEGRO_CYCLING_POSE = ((0.09304465027258266, -0.003275237960940267, 0.004974935349601939),
                        (-0.06217074004038667, -0.011256735598241085, 0.19422022115866505))


def fibonacci_sphere(n: int) -> np.ndarray:
    """n nearly uniform unit vectors in 3-D (the Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (1 + 5**0.5) * i
    r = np.sqrt(1 - z**2)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def grid_best_3d(ga, objective, n_dir=6000, n_s=160):
    """Dense grid over the norm ellipsoid of a 3-D internal-force space (k = 3), radii
    dense near its shell (uniform in s), exactly tested with the closed-form faces:
    (best value, its f_I, the feasible points, face data)."""
    fd = face_data(ga)
    L = np.linalg.cholesky(fd.R)  # fᵀRf = ‖Lᵀ f‖²
    dirs = fibonacci_sphere(n_dir)
    s = np.linspace(1e-3, 1.0, n_s)
    r = np.sqrt(1 - s**2)
    Y = (r[:, None, None] * dirs[None]).reshape(-1, 3)
    F = np.linalg.solve(L.T, Y.T).T
    s2 = 1 - np.einsum("ni,ij,nj->n", F, fd.R, F)
    g = fd.alpha + F @ fd.beta.T - fd.kappa * np.sqrt(np.clip(s2, 0, None))[:, None]
    feas = g.min(axis=1) >= 0
    b = fd.b_g + F @ fd.B.T
    eta = np.einsum("ni,ij,nj->n", b, fd.Q0inv, b) / s2
    w_G = fd.w_G0 * s2 ** 1.5
    val = np.where(eta <= 1, (1 - eta) * w_G, 0.0) if objective == "wbar" else w_G
    val = np.where(feas, val, -np.inf)
    j = int(np.argmax(val))
    return val[j], F[j], F[feas], fd


def objective_value(fd, f, objective):
    """w̄_G or w_G at f from face data (closed forms)."""
    w_bar, w_G, _ = fd.w_bar_w_G_eta(f)
    return w_bar if objective == "wbar" else w_G


def refuses_the_columns_in_a_folder_without_them(tmp_path, planar_text: str, option: str,
                                                 what: str) -> None:
    """A study file that asks for an optional column group (``option``, e.g. "metrics =
    true\n"; ``what``: "metrics") run into a folder made without it: refused every time,
    also without the folder's manifest, and nothing is written into the folder."""
    from planner.studies import study

    folder = tmp_path / "plain-out"
    small = planar_text.replace("mu = [0.2, 0.5]", "mu = [0.5]").replace(
        'gravity = ["none", "down"]', 'gravity = ["none"]')
    plain, with_it = tmp_path / "plain-small.toml", tmp_path / "with.toml"
    plain.write_text(small.replace(option, ""))
    with_it.write_text(small)
    study.run(plain, folder, workers=1, quiet=True)
    n_chunks = len(list((folder / "chunks").glob("chunk-*.parquet")))
    for _ in range(2):
        with pytest.raises(study.StudyFolderError,
                           match=f"without the {what} columns, but the study file asks"):
            study.run(with_it, folder, workers=1, quiet=True)
        (folder / "manifest.json").unlink(missing_ok=True)
    assert len(list((folder / "chunks").glob("chunk-*.parquet"))) == n_chunks
    assert not (folder / "chunks" / "quarantine").exists()


def planar_study(name: str, option: str) -> str:
    """The paper-2f study file of an optional column group's tests (``option``, its
    line, e.g. ``metrics = true``): μ 0.2 makes part of the box infeasible, μ 0.5 all of it
    feasible; the corners (±0.04, 0.05) are out of the joint limits (error rows); five
    rows a chunk."""
    return (f'\nname = "{name}"\n{option}[grid]\nhand = ["paper-2f"]\nmu = [0.2, 0.5]\n'
            'gravity = ["none", "down"]\nmethod = ["basis", "full"]\n[workspace]\n'
            'kind = "box"\nx = [-0.04, 0.04, 3]\ny = [0.05, 0.09, 3]\n[run]\nchunk_size = 5\n')


def run_study(folder: Path, text: str) -> tuple[Path, Path]:
    """The study file ``text`` written into ``folder`` and run there, one process:
    (its path, its output folder)."""
    from planner.studies import study

    spec = folder / "planar.toml"
    spec.write_text(text)
    out = folder / "out"
    study.run(spec, out, workers=1, quiet=True)
    return spec, out


def one_point_study(tmp_path: Path, option: str) -> dict:
    """A basis-search study of one paper-2f pose with its column-group ``option`` line
    (e.g. "metrics = true\n") run in ``tmp_path``, one process: its table."""
    from planner.studies import study

    spec = tmp_path / "one.toml"
    spec.write_text(f'{option}[grid]\nmethod = ["basis"]\n'
                    '[workspace]\nkind = "list"\npoints = [[-0.02, 0.07]]\n')
    study.run(spec, tmp_path / "out", workers=1, quiet=True)
    return study_table(tmp_path / "out")


def report_summary(out, heading: str, csv_name: str) -> tuple[str, list[dict]]:
    """The study folder ``out``'s report, written now (it holds the section ``heading``),
    and the records of its summary table ``csv_name`` ({column: text})."""
    from planner.studies import study

    text = study.report(out).read_text()
    assert heading in text
    lines = (out / csv_name).read_text().splitlines()
    head = lines[0].split(",")
    return text, [dict(zip(head, ln.split(","), strict=True)) for ln in lines[1:]]


def study_table(out) -> dict:
    """A study folder's table as {column: values}, the times left out."""
    from planner.studies import study

    t = study.load(out)
    return {c: t.column(c).to_pylist() for c in t.column_names if c != "time_s"}


def hand_with_mu(name: str, mu: float) -> Hand:
    """A bundled hand with its object's friction coefficient replaced."""
    spec = load_hand(name).spec
    return Hand(dataclasses.replace(spec, object=dataclasses.replace(spec.object, mu=mu)))


def refuses_the_option(planar_text: str, option: str, text: str, needle: str) -> None:
    """A study file with its column-group ``option`` line (e.g. ``metrics = true``)
    replaced by ``text`` (a ``[table]`` appended, a top key prepended) is refused with one
    line holding ``needle``."""
    from planner.studies import study

    base = planar_text.replace(option, "").replace("[run]\nchunk_size = 5\n", "")
    text = base + text if text.startswith("[") else text + base
    with pytest.raises(ModelFileError) as exc:
        study.parse_study(text, "s.toml")
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def refuses_a_missing_library(spec, tmp_path, monkeypatch, module: str, match: str) -> None:
    """With ``module`` missing, running the study ``spec`` is refused (``match``) before
    any chunk is written."""
    from planner.studies import column_options, study

    monkeypatch.setattr(column_options, "first_missing",
                        lambda modules: module if module in modules else None)
    with pytest.raises(ModelFileError, match=match):
        study.run(spec, tmp_path / "x", workers=1, quiet=True)
    assert not (tmp_path / "x" / "chunks").exists()


def resumes_a_deleted_chunk(spec, out, tmp_path, chunk: str) -> None:
    """Deleting ``chunk`` of the study folder ``out`` and resuming computes that chunk
    alone and gives the same table; a process pool into a fresh folder gives it too."""
    from planner.studies import study

    ref = study_table(out)
    victim = out / "chunks" / chunk
    victim.unlink()
    res = study.run(spec, out, workers=1, quiet=True)
    assert res["computed"] == 1 and victim.exists()
    assert study_table(out) == ref
    other = tmp_path / "pool"
    study.run(spec, other, workers=2, quiet=True)
    assert study_table(other) == ref
