/* Checks of candidate points of the full search, compiled (planner/search/checks.py):
 *
 * dmgrasp_kkt_conditions: the conditions of the first-order KKT certificate
 * (planner/search/nlp.py, kkt_residual) besides stationarity.  The numpy function
 * _kkt_conditions of checks.py is the twin: the same comparisons and products element by
 * element, so the two agree bit for bit.  Per solver point (row r of N) the constraint
 * rows g (N x ng) with their bounds lbg, ubg (ng, one per problem) and multipliers LAM_G
 * (N x ng), then the variables X (N x nx) with their bounds LBX, UBX (N x nx) and
 * multipliers LAM_X (N x nx); CasADi's convention: lam < 0 at an active lower bound,
 * > 0 at an active upper bound; bounds infinite where there are none.  ok[r] = 1 where
 * every value is finite, every bound holds to feas_tol, a multiplier of a missing bound
 * is zero (to 1e-12) and every complementarity product |lam| * slack is at most
 * compl_tol; else 0.  A NaN multiplier counts as a wrong sign unless both of its bounds
 * exist (numpy's minimum and maximum keep NaN; the stationarity residual refuses it).
 *
 * dmgrasp_kkt_residual: the whole certificate (nlp.kkt_residual; its numpy path is the
 * twin): the kernel DER (x, p, lam_g -> J, g, dJ, Jg, H) of the problem at every solver
 * point, called through the pointers Python passes (kernels.h), the stationarity residual
 * ||dJ + Jg' lam_g + lam_x||_inf (the sums in index order; numpy's einsum may add in
 * another: the two agree to rounding) and the conditions above; inf where they fail or the
 * residual is not finite. */

#include <math.h>

#include "kernels.h"

/* one entry: 0 where a condition fails; *worst: the largest complementarity product */
static int kkt_entry(double v, double lam, double lo, double hi, double feas_tol,
                     double *worst) {
  double neg = isnan(lam) ? lam : (lam < 0 ? lam : 0.0);
  double pos = isnan(lam) ? lam : (lam > 0 ? lam : 0.0);
  int fin_lo = isfinite(lo), fin_hi = isfinite(hi);
  double d_lo = v - lo, d_hi = hi - v;
  int good = (neg >= -1e-12 || fin_lo) && (pos <= 1e-12 || fin_hi);
  good = good && (d_lo >= -feas_tol || !fin_lo) && (d_hi >= -feas_tol || !fin_hi);
  good = good && isfinite(v);
  double a = neg < 0 ? -neg * d_lo : 0.0, b = pos > 0 ? pos * d_hi : 0.0;
  double c = (isnan(a) || isnan(b)) ? INFINITY : (a > b ? a : b);
  if (c > *worst) *worst = c;
  return good;
}

/* the conditions of one point: its rows g, lam_g (ng) and variables x, lbx, ubx, lam_x (nx) */
static int kkt_row(ll ng, ll nx, const double *g, const double *lbg, const double *ubg,
                   const double *lam_g, const double *x, const double *lbx,
                   const double *ubx, const double *lam_x, double compl_tol,
                   double feas_tol) {
  int good = 1;
  double worst = 0.0;
  for (ll j = 0; j < ng && good; ++j)
    good = kkt_entry(g[j], lam_g[j], lbg[j], ubg[j], feas_tol, &worst);
  for (ll j = 0; j < nx && good; ++j)
    good = kkt_entry(x[j], lam_x[j], lbx[j], ubx[j], feas_tol, &worst);
  return good && worst <= compl_tol;
}

int dmgrasp_kkt_conditions(ll N, ll ng, ll nx, const double *g, const double *lbg,
                           const double *ubg, const double *LAM_G, const double *X,
                           const double *LBX, const double *UBX, const double *LAM_X,
                           double compl_tol, double feas_tol, ll *ok) {
  for (ll r = 0; r < N; ++r)
    ok[r] = kkt_row(ng, nx, g + r * ng, lbg, ubg, LAM_G + r * ng, X + r * nx, LBX + r * nx,
                    UBX + r * nx, LAM_X + r * nx, compl_tol, feas_tol);
  return 0;
}

/* N solver points X (N x nx) with parameter rows P (N x np), multipliers LAM_G (N x ng),
 * LAM_X (N x nx), the bounds of dmgrasp_kkt_conditions; kern: DER and DER_WORK -> res (N).
 * Returns 0, 1 when memory could not be had, 2 when the kernel takes more arguments than
 * kernel_mem holds, 3 when it failed. */
int dmgrasp_kkt_residual(ll N, ll ng, ll nx, ll np_, const double *X, const double *P,
                         const double *LAM_G, const double *LAM_X, const double *lbg,
                         const double *ubg, const double *LBX, const double *UBX,
                         void *const *kern, double compl_tol, double feas_tol,
                         double *res) {
  kernel_mem m;
  int rc = kernel_alloc(&m, (kernel_fn)kern[0], (work_fn)kern[1]);
  double *buf = rc == 0 ? (double *)malloc(sizeof(double) * (ng + nx + ng * nx + 1)) : NULL;
  if (rc == 0 && buf == NULL) rc = 1;
  double J, *g = buf, *dJ = g + ng, *Jg = dJ + nx; /* (the Hessian is not asked for) */
  for (ll r = 0; r < N && rc == 0; ++r) {
    const double *x = X + r * nx, *lam = LAM_G + r * ng, *lx = LAM_X + r * nx;
    m.arg[0] = x; m.arg[1] = P + r * np_; m.arg[2] = lam;
    m.res[0] = &J; m.res[1] = g; m.res[2] = dJ; m.res[3] = Jg; m.res[4] = NULL;
    if (m.fn(m.arg, m.res, m.iw, m.w, 0)) {
      rc = 3;
      break;
    }
    double worst = 0.0; /* the largest |gradient entry|, NaN where one is NaN */
    for (ll j = 0; j < nx; ++j) {
      double s = 0.0; /* (Jg' lam)_j: Jg column-major (ng x nx) as CasADi stores it */
      for (ll i = 0; i < ng; ++i) s += Jg[j * ng + i] * lam[i];
      double v = fabs(dJ[j] + s + lx[j]);
      worst = isnan(v) || isnan(worst) ? NAN : (v > worst ? v : worst);
    }
    int ok = kkt_row(ng, nx, g, lbg, ubg, lam, x, LBX + r * nx, UBX + r * nx, lx, compl_tol,
                     feas_tol);
    res[r] = ok && isfinite(worst) ? worst : INFINITY;
  }
  free(buf);
  kernel_free(&m);
  return rc;
}

/* x' A x of an n-vector x and an n x n matrix A (column-major: A[i n + j] is A_ji), summed
 * as (x' A) x in index order */
static double quad_form(const double *x, const double *A, ll n) {
  double v = 0.0;
  for (ll i = 0; i < n; ++i) {
    double row = 0.0;
    for (ll j = 0; j < n; ++j) row += x[j] * A[i * n + j];
    v += row * x[i];
  }
  return v;
}

/* dmgrasp_point_measures: the closed forms of the measures (ProblemData.measures, the numpy
 * twin; docs/method.md (37)-(55)) at T internal forces per configuration, F (N x T x k),
 * from the configuration's parameter row (planner.search.problem's ParamTable, np entries,
 * matrices column-major) at the offsets o[5] of R (k x k), B (m x k), b_g (m), Q0inv
 * (m x m) and w_G(0): s2 = 1 - F'RF, b = b_g + B F, q = b' Q0inv b, eta = q / s2 (inf
 * where s2 <= 0), w_G = w_G(0) s2^(m/2) (0 there), w_bar = (1 - eta) w_G where eta <= 1,
 * else 0 -> out (4 x N x T: w_bar, w_G, eta, s2).  The sums in index order (numpy's
 * matmul and einsum may add in another: the two agree to rounding). */
int dmgrasp_point_measures(ll N, ll T, ll k, ll m, ll np_, const ll *o, const double *F,
                           const double *P, double *out) {
  double b[64];
  if (m > 64) return 1;
  ll NT = N * T;
  for (ll r = 0; r < N; ++r) {
    const double *p = P + r * np_;
    const double *R = p + o[0], *B = p + o[1], *bg = p + o[2], *Q = p + o[3];
    double wg0 = p[o[4]];
    for (ll t = 0; t < T; ++t) {
      const double *f = F + (r * T + t) * k;
      ll at = r * T + t;
      double s2 = 1.0 - quad_form(f, R, k);
      for (ll i = 0; i < m; ++i) {
        double v = 0.0;
        for (ll j = 0; j < k; ++j) v += f[j] * B[j * m + i];
        b[i] = bg[i] + v;
      }
      double q = quad_form(b, Q, m);
      int ok = s2 > 0;
      double e = ok ? q / s2 : INFINITY;
      double wg = ok ? wg0 * pow(s2, 0.5 * (double)m) : 0.0;
      out[at] = e <= 1 ? (1 - (e < 1 ? e : 1)) * wg : 0.0;
      out[NT + at] = wg;
      out[2 * NT + at] = e;
      out[3 * NT + at] = s2;
    }
  }
  return 0;
}

/* dmgrasp_face_margins: the smallest exact margin of planar contacts (ProblemData.
 * smallest_margins, the numpy twin) at T internal forces per configuration, F (N x T x k):
 * min over the nf faces of alpha + delta + beta' f - kappa s, s = sqrt(1 - F'RF), from the
 * parameter row at the offsets o[4] of R (k x k), alpha (nf), beta (nf x k), kappa (nf)
 * -> out (2 x N x T: F'RF, the margin; -inf outside (45)).  The sums in index order. */
int dmgrasp_face_margins(ll N, ll T, ll k, ll nf, ll np_, const ll *o, double delta,
                         const double *F, const double *P, double *out) {
  ll NT = N * T;
  for (ll r = 0; r < N; ++r) {
    const double *p = P + r * np_;
    const double *R = p + o[0], *alpha = p + o[1], *beta = p + o[2], *kappa = p + o[3];
    for (ll t = 0; t < T; ++t) {
      const double *f = F + (r * T + t) * k;
      ll at = r * T + t;
      double n2 = quad_form(f, R, k), s2 = 1.0 - n2, best = INFINITY;
      if (s2 < 0) best = -INFINITY;
      else {
        double sq = sqrt(s2);
        for (ll j = 0; j < nf; ++j) {
          double v = 0.0;
          for (ll i = 0; i < k; ++i) v += f[i] * beta[i * nf + j];
          double g = (alpha[j] + delta) + v - kappa[j] * sq;
          if (g < best || isnan(g)) best = g;
          if (isnan(best)) break;
        }
      }
      out[at] = n2;
      out[NT + at] = best;
    }
  }
  return 0;
}

/* dmgrasp_choose_starts: the choice of planner.search.starts.choose_starts (its numpy loop is
 * the twin: the same order and comparisons).  Per configuration (N rows of C candidates
 * F (N x C x k) with their feasibility ok, value val and eta (N x C)): the feasible
 * candidates in the order of decreasing val, then increasing eta, then their index
 * (numpy's lexsort); the first n_starts of them not within 1e-9 in every component of one
 * chosen before -> sel (N x n_starts): candidate indices, -1 after the last. */
int dmgrasp_choose_starts(ll N, ll C, ll k, ll n_starts, const double *F, const ll *ok,
                          const double *val, const double *eta, ll *sel) {
  ll idx[256];
  if (C > 256) return 1;
  for (ll r = 0; r < N; ++r) {
    const double *v = val + r * C, *e = eta + r * C, *Fr = F + r * C * k;
    ll m = 0;
    for (ll j = 0; j < C; ++j) {
      if (!ok[r * C + j]) continue;
      ll at = m++; /* insertion: before every later one in the order */
      while (at > 0) {
        ll p = idx[at - 1];
        double a = -v[p], b = -v[j]; /* -val ascending, then eta, NaN last in each */
        int eta_after = isnan(e[p]) ? !isnan(e[j]) : (!isnan(e[j]) && e[p] > e[j]);
        int after = isnan(a) ? !isnan(b) : (!isnan(b) && (a > b || (a == b && eta_after)));
        if (!after) break;
        idx[at] = p;
        --at;
      }
      idx[at] = j;
    }
    ll count = 0;
    for (ll q = 0; q < m && count < n_starts; ++q) {
      const double *f = Fr + idx[q] * k;
      int dup = 0;
      for (ll c = 0; c < count && !dup; ++c) {
        const double *h = Fr + sel[r * n_starts + c] * k;
        double d = 0.0;
        for (ll i = 0; i < k; ++i) {
          double x = fabs(f[i] - h[i]);
          if (x > d || isnan(x)) d = x;
        }
        dup = d <= 1e-9;
      }
      if (!dup) sel[r * n_starts + count++] = idx[q];
    }
    for (ll c = count; c < n_starts; ++c) sel[r * n_starts + c] = -1;
  }
  return 0;
}

/* NaN-propagating maximum (numpy's maximum) */
static double max_nan(double a, double b) { return isnan(a) || isnan(b) ? NAN : (a > b ? a : b); }

/* dmgrasp_choose: the choice of planner.search.candidates.choose (its numpy path is the
 * twin: the same comparisons and products).  M candidates of N configurations: cfg (M, in
 * [0, N)), ok (M: verified), val (M: w-bar or w_G, -inf where not ok), eta (M: inf where
 * not ok), kkt (M), stage (M: 0 a start, else the code of the objective its solve ended on),
 * iters (M); want_eta: the objective is w-bar (its zero falls back to eta, code eta_code);
 * obj: the objective's code.  Per configuration: its (N) the iterations, n_solves (N) the
 * solver points; use_eta (N) = want_eta and not (the best val > 0); the score (-eta
 * where use_eta, else val) and its best (value, N; NaN propagates as in numpy's maximum);
 * pick (N): the verified candidate of the best score, ties the first, a NaN score after
 * every number (numpy's lexsort), -1 where none is verified; confirmed (N): some certified
 * solver point (kkt <= kkt_tol, verified, of the chosen objective) scores within
 * tie max(1, |best|) of the best; kk (N): the smallest kkt among those (inf where none);
 * by (N): the last of those with that kkt (-1 where none). */
int dmgrasp_choose(ll N, ll M, const ll *cfg, const ll *ok, const double *val,
                   const double *eta, const double *kkt, const ll *stage, const ll *iters,
                   ll want_eta, ll obj, ll eta_code, double kkt_tol, double tie, ll *its,
                   ll *n_solves, ll *use_eta, double *value, ll *pick, ll *confirmed,
                   double *kk, ll *by) {
  double *best_val = kk, *it_sum = value; /* their memory, until it is written */
  for (ll c = 0; c < N; ++c) {
    n_solves[c] = 0, pick[c] = -1, confirmed[c] = 0, by[c] = -1;
    best_val[c] = -INFINITY, it_sum[c] = 0.0;
  }
  /* the iterations summed in floating point, as numpy's weighted bincount does */
  for (ll i = 0; i < M; ++i) it_sum[cfg[i]] += (double)iters[i];
  for (ll c = 0; c < N; ++c) its[c] = (ll)it_sum[c], value[c] = -INFINITY;
  for (ll i = 0; i < M; ++i) {
    ll c = cfg[i];
    n_solves[c] += stage[i] != 0;
    best_val[c] = max_nan(best_val[c], val[i]);
  }
  for (ll c = 0; c < N; ++c) use_eta[c] = want_eta && !(best_val[c] > 0.0);
  for (ll i = 0; i < M; ++i) {
    ll c = cfg[i];
    double score = use_eta[c] ? -eta[i] : val[i];
    value[c] = max_nan(value[c], score);
    if (!ok[i]) continue;
    double key = -score, at = pick[c] < 0 ? NAN : -(use_eta[c] ? -eta[pick[c]] : val[pick[c]]);
    if (pick[c] < 0 || (!isnan(key) && (isnan(at) || key < at))) pick[c] = i;
  }
  for (ll c = 0; c < N; ++c) kk[c] = INFINITY;
  for (int pass = 0; pass < 2; ++pass)
    for (ll i = 0; i < M; ++i) {
      ll c = cfg[i];
      ll chosen = use_eta[c] ? eta_code : obj;
      double score = use_eta[c] ? -eta[i] : val[i];
      double a = fabs(value[c]), t = tie * (isnan(a) ? NAN : (a > 1.0 ? a : 1.0));
      int confirm = stage[i] != 0 && kkt[i] <= kkt_tol && ok[i] && stage[i] == chosen &&
                    score >= value[c] - t;
      if (!confirm) continue;
      if (pass == 0) {
        confirmed[c] = 1;
        if (kkt[i] < kk[c]) kk[c] = kkt[i];
      } else if (kkt[i] == kk[c]) by[c] = i;
    }
  return 0;
}
