"""The paper's basis search against the full internal-force search.

The basis search (the paper's method) takes the smallest feasible internal force along one
direction; the full search maximizes w̄_G over the whole internal-force space with exact
friction cones.  On the paper's two-finger hand the internal-force space is a line (k = 1)
and both agree — the smallest feasible f̂_I is the optimum there, f̂_I = 0.509 and
f_Imax = 0.362 N as in the paper; on planar-3f (k = 3) the full search goes further.
"""

from planner import GraspAnalysis, basis_search, full_search, load_hand

for name, position in (("paper-2f", [-0.02, 0.07]), ("planar-3f", None)):
    ga = GraspAnalysis.at(load_hand(name), position, gravity="none")
    basis, full = basis_search(ga), full_search(ga)
    print(f"{name} k: {ga.k}")
    print(f"{name} basis f_hat: {basis.f_hat:.6f}")
    print(f"{name} basis f_I_max [N]: {basis.f_I_max:.6f}")
    print(f"{name} basis w_bar: {basis.w_bar:.6f}")
    print(f"{name} full status: {full.status}")
    print(f"{name} full w_bar: {full.w_bar:.6f}")
    print(f"{name} full f_I [N]: {' '.join(f'{x:.9f}' for x in full.f_I)}")
    print(f"{name} full KKT residual: {full.certificate.kkt_residual:.1e}")
    print(f"{name} gain [%]: {100 * (full.w_bar / basis.w_bar - 1):.2f}")
