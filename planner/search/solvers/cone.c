/* The exact test of a force ellipsoid in a circular friction cone, in C, for the hooks of
 * the interior-point loop (ipm.c): the same semi-infinite form as
 * planner/dynamics/friction.py (``_stationary``, ``tangent_angles``).
 *
 * In the local frame (n, t1, t2) of a contact, with c the ellipsoid centre and G its Gram
 * matrix, h(phi) sqrt(1 + mu^2) = mu c_n - c_1 cos(phi) - c_2 sin(phi) - sqrt(Q(phi)).  Its
 * stationary points solve 4 lin^2 Q - Q'^2 = 0, a trigonometric polynomial of degree 4:
 * sampled at 16 angles, its Fourier coefficients are exact, and with t = tan(phi/2) it is a
 * polynomial of degree 8.  The candidates are all its real roots — isolated exactly
 * between the real roots of its derivative (recursively, each root polished by safeguarded
 * Newton steps inside its bracket) — the roots of its derivative (near-double roots), the
 * 24 fixed angles of friction.py and the angle of the centre's tangential part; the margin
 * is the smallest h over them.  More candidates can only lower the minimum: this test is
 * never more lenient than friction.py's, and every point the searches return is verified
 * by friction.py itself.
 */

#include <math.h>
#include <stddef.h>

typedef long long ll;

#define CONE_DEG 8
#define CONE_MAXC (4 * CONE_DEG + 24 + 1)

static double cone_T_re[9][9], cone_T_im[9][9];
static double cone_co[16], cone_si[16], cone_dft_re[9][16], cone_dft_im[9][16];
static double cone_fix_co[24], cone_fix_si[24];
static int cone_T_ready = 0;

/* (1 + t^2)^4 e^{ik phi} = (1 + it)^{4+k} (1 - it)^{4-k}, k = -4..4, ascending powers */
static void cone_init(void) {
  if (cone_T_ready) return;
  for (int row = 0; row < 9; ++row) {
    int k = row - 4;
    double re[9] = {1.0}, im[9] = {0.0};
    int deg = 0;
    for (int f = 0; f < 8; ++f) {
      double s = f < 4 + k ? 1.0 : -1.0; /* multiply by (1 + s i t) */
      double nre[9] = {0}, nim[9] = {0};
      for (int d = 0; d <= deg; ++d) {
        nre[d] += re[d];
        nim[d] += im[d];
        nre[d + 1] += -s * im[d];
        nim[d + 1] += s * re[d];
      }
      ++deg;
      for (int d = 0; d <= deg; ++d) re[d] = nre[d], im[d] = nim[d];
    }
    for (int d = 0; d < 9; ++d) cone_T_re[row][d] = re[d], cone_T_im[row][d] = im[d];
    for (int j = 0; j < 16; ++j) { /* e^{-2 pi i j k / 16} / 16 */
      double a = -2 * M_PI * j * k / 16;
      cone_dft_re[row][j] = cos(a) / 16;
      cone_dft_im[row][j] = sin(a) / 16;
    }
  }
  for (int j = 0; j < 16; ++j) cone_co[j] = cos(j * (2 * M_PI / 16)), cone_si[j] = sin(j * (2 * M_PI / 16));
  for (int j = 0; j < 24; ++j)
    cone_fix_co[j] = cos(j * (2 * M_PI / 24)), cone_fix_si[j] = sin(j * (2 * M_PI / 24));
  cone_T_ready = 1;
}

static double poly_eval(const double *c, int deg, double t) {
  double v = c[deg];
  for (int i = deg - 1; i >= 0; --i) v = v * t + c[i];
  return v;
}

/* the root of c in the bracket [a, b] (c(a) c(b) < 0, c monotone there): Newton steps
 * kept inside the shrinking bracket, bisection where a step would leave it */
static double poly_bracket_root(const double *c, const double *d, int deg, double a, double b) {
  double fa = poly_eval(c, deg, a);
  double x = 0.5 * (a + b);
  for (int it = 0; it < 100; ++it) {
    double fx = poly_eval(c, deg, x);
    if (fx == 0.0) return x;
    if ((fx < 0) == (fa < 0)) a = x, fa = fx;
    else b = x;
    double dx = poly_eval(d, deg - 1, x);
    double xn = dx != 0.0 ? x - fx / dx : 0.5 * (a + b);
    if (!(xn > a && xn < b)) xn = 0.5 * (a + b);
    if (fabs(xn - x) <= 1e-15 * fmax(1e-3, fabs(x)) || b - a <= 1e-15) return xn;
    x = xn;
  }
  return x;
}

/* real roots (ascending) of c (degree deg, c[deg] != 0) in [lo, hi]: between consecutive
 * roots of the derivative c is monotone, so a sign change brackets exactly one root */
static int poly_real_roots(const double *c, int deg, double lo, double hi, double *roots,
                           double *crit_out, int *n_crit) {
  if (n_crit != NULL) *n_crit = 0;
  if (deg <= 0) return 0;
  if (deg == 1) {
    double r = -c[0] / c[1];
    if (r >= lo && r <= hi) {
      roots[0] = r;
      return 1;
    }
    return 0;
  }
  double d[CONE_DEG], crit[CONE_DEG];
  for (int i = 0; i < deg; ++i) d[i] = (i + 1) * c[i + 1];
  int nc = poly_real_roots(d, deg - 1, lo, hi, crit, NULL, NULL);
  double pts[CONE_DEG + 2];
  int np = 0;
  pts[np++] = lo;
  for (int i = 0; i < nc; ++i)
    if (crit[i] > lo && crit[i] < hi) pts[np++] = crit[i];
  if (crit_out != NULL) { /* the roots of the derivative, for the caller */
    for (int i = 0; i < nc; ++i) crit_out[i] = crit[i];
    *n_crit = nc;
  }
  pts[np++] = hi;
  int nr = 0;
  double fprev = poly_eval(c, deg, pts[0]);
  for (int i = 0; i + 1 < np; ++i) {
    double fn = poly_eval(c, deg, pts[i + 1]);
    if (fprev == 0.0) roots[nr++] = pts[i];
    else if ((fprev < 0) != (fn < 0) && fn != 0.0)
      roots[nr++] = poly_bracket_root(c, d, deg, pts[i], pts[i + 1]);
    fprev = fn;
  }
  if (fprev == 0.0) roots[nr++] = pts[np - 1];
  return nr;
}

/* angles phi = 2 atan(t) of the real roots of c (degree deg, t = tan(phi/2)) and of its
 * derivative: |t| <= 1 directly, |t| > 1 as the roots u = 1/t of the reversed polynomial;
 * returns their number (at most 4 deg) */
static int poly_root_angles(const double *c, int deg, double *out) {
  double rev[CONE_DEG + 1], r[2 * CONE_DEG];
  int n = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const double *p = c;
    if (pass == 1) {
      for (int i = 0; i <= deg; ++i) rev[i] = c[deg - i];
      p = rev;
    }
    int dg = deg;
    while (dg > 0 && p[dg] == 0.0) --dg;
    int nd = 0;
    int nr = poly_real_roots(p, dg, -1.0, 1.0, r, r + CONE_DEG, &nd);
    for (int i = 0; i < nd; ++i) r[nr + i] = r[CONE_DEG + i];
    for (int i = 0; i < nr + nd; ++i) {
      if (pass == 0) out[n++] = 2 * atan(r[i]);
      else if (r[i] != 0.0) out[n++] = 2 * atan(1.0 / r[i]);
    }
  }
  return n;
}

static double cone_h_cs(double co, double si, const double *cl, const double *Gl, double mu) {
  double Q = mu * mu * Gl[0] - 2 * mu * (Gl[1] * co + Gl[2] * si) + Gl[4] * co * co
             + 2 * Gl[5] * co * si + Gl[8] * si * si;
  return mu * cl[0] - cl[1] * co - cl[2] * si - sqrt(Q > 0 ? Q : 0.0);
}

static double cone_h(double phi, const double *cl, const double *Gl, double mu) {
  double co = cos(phi), si = sin(phi);
  double Q = mu * mu * Gl[0] - 2 * mu * (Gl[1] * co + Gl[2] * si) + Gl[4] * co * co
             + 2 * Gl[5] * co * si + Gl[8] * si * si;
  return mu * cl[0] - cl[1] * co - cl[2] * si - sqrt(Q > 0 ? Q : 0.0);
}

/* candidates and h sqrt(1+mu^2) at them for one contact (local frame: cl (3), Gl (3x3,
 * row-major, symmetric)); returns their number */
static int cone_candidates(const double *cl, const double *Gl, double mu, double *cand,
                           double *vals) {
  double y[16];
  for (int j = 0; j < 16; ++j) {
    double co = cone_co[j], si = cone_si[j];
    double Q = mu * mu * Gl[0] - 2 * mu * (Gl[1] * co + Gl[2] * si) + Gl[4] * co * co
               + 2 * Gl[5] * co * si + Gl[8] * si * si;
    double dQ = -2 * mu * (-Gl[1] * si + Gl[2] * co) - 2 * Gl[4] * co * si
                + 2 * Gl[5] * (co * co - si * si) + 2 * Gl[8] * si * co;
    double lin = cl[1] * si - cl[2] * co;
    y[j] = 4 * lin * lin * Q - dQ * dQ;
  }
  double coef[9] = {0};
  for (int row = 0; row < 9; ++row) { /* F_k (k = row - 4) times row `row` of T */
    double fre = 0.0, fim = 0.0;
    for (int j = 0; j < 16; ++j) {
      fre += y[j] * cone_dft_re[row][j];
      fim += y[j] * cone_dft_im[row][j];
    }
    for (int d = 0; d < 9; ++d) coef[d] += fre * cone_T_re[row][d] - fim * cone_T_im[row][d];
  }
  double scale = 0.0;
  for (int d = 0; d < 9; ++d) scale = fmax(scale, fabs(coef[d]));
  if (scale > 0)
    for (int d = 0; d < 9; ++d) coef[d] /= scale;
  if (fabs(coef[8]) < 1e-12) coef[8] = coef[8] < 0 ? -1e-12 : 1e-12;
  int nc = poly_root_angles(coef, CONE_DEG, cand);
  for (int i = 0; i < nc; ++i) vals[i] = cone_h(cand[i], cl, Gl, mu);
  for (int i = 0; i < 24; ++i, ++nc) {
    cand[nc] = i * (2 * M_PI / 24);
    vals[nc] = cone_h_cs(cone_fix_co[i], cone_fix_si[i], cl, Gl, mu);
  }
  double ct = hypot(cl[1], cl[2]); /* the angle of the centre's tangential part */
  cand[nc] = atan2(cl[2], cl[1]);
  vals[nc] = ct > 0 ? cone_h_cs(cl[1] / ct, cl[2] / ct, cl, Gl, mu) : cone_h(cand[nc], cl, Gl, mu);
  return nc + 1;
}

/* Where the tracked-tangency rows live in a parameter row (planner.search.problem's
 * ParamTable; matrices column-major): R (k x k), c0 (n x 3), Cf (n x 3 x k), G0
 * (n x 3 x 3), nrm (n x 3), mu (n), phi0 (n x nb). */
typedef struct {
  ll on, k, nb, oR, oc0, oCf, oG0, onrm, omu, ophi;
  double guard;
} cone_layout;

/* the local frame of contact i at internal force f: cl (3), Gl (3x3); returns mu */
static double cone_frame(const cone_layout *L, const double *x, const double *p, ll i,
                         double *cl, double *Gl) {
  ll n = L->on, k = L->k;
  double s2 = 1.0;
  for (ll a = 0; a < k; ++a)
    for (ll b = 0; b < k; ++b) s2 -= x[a] * p[L->oR + b * k + a] * x[b];
  if (s2 < 0) s2 = 0;
  double c[3], G[9], nv[3], ax[3] = {0, 0, 0}, t1[3], t2[3];
  for (int a = 0; a < 3; ++a) {
    double s = p[L->oc0 + a * n + i];
    for (ll j = 0; j < k; ++j) s += p[L->oCf + i * 3 * k + j * 3 + a] * x[j];
    c[a] = s;
    nv[a] = p[L->onrm + a * n + i];
    for (int b = 0; b < 3; ++b) G[a * 3 + b] = s2 * p[L->oG0 + i * 9 + b * 3 + a];
  }
  int am = 0; /* tangent basis of friction.tangent_basis: the axis of the smallest |n| */
  for (int a = 1; a < 3; ++a)
    if (fabs(nv[a]) < fabs(nv[am])) am = a;
  ax[am] = 1.0;
  t1[0] = nv[1] * ax[2] - nv[2] * ax[1];
  t1[1] = nv[2] * ax[0] - nv[0] * ax[2];
  t1[2] = nv[0] * ax[1] - nv[1] * ax[0];
  double nt = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
  for (int a = 0; a < 3; ++a) t1[a] /= nt;
  t2[0] = nv[1] * t1[2] - nv[2] * t1[1];
  t2[1] = nv[2] * t1[0] - nv[0] * t1[2];
  t2[2] = nv[0] * t1[1] - nv[1] * t1[0];
  const double *B[3] = {nv, t1, t2};
  for (int r = 0; r < 3; ++r) {
    cl[r] = B[r][0] * c[0] + B[r][1] * c[1] + B[r][2] * c[2];
    for (int s = 0; s < 3; ++s) {
      double v = 0.0;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) v += B[r][a] * G[a * 3 + b] * B[s][b];
      Gl[r * 3 + s] = v;
    }
  }
  return p[L->omu + i];
}

/* every contact's exact margin (sigma units) above the guard */
static int cone_accept(const cone_layout *L, const double *x, const double *p) {
  double cl[3], Gl[9], cand[CONE_MAXC], vals[CONE_MAXC];
  for (ll i = 0; i < L->on; ++i) {
    double mu = cone_frame(L, x, p, i, cl, Gl);
    int nc = cone_candidates(cl, Gl, mu, cand, vals);
    double m = INFINITY;
    for (int j = 0; j < nc; ++j) m = fmin(m, vals[j]);
    for (int j = 0; j < nc; ++j)
      if (isnan(vals[j])) return 0;
    if (!(m / sqrt(1 + mu * mu) > L->guard)) return 0;
  }
  return 1;
}

static double wrap_angle(double a) { /* to (-pi, pi] like numpy's angle(exp(i a)) */
  return atan2(sin(a), cos(a));
}

/* the tracked tangent angles phi0 of p moved to the nb lowest local minima of h at x */
static void cone_refresh(const cone_layout *L, const double *x, double *p) {
  double cl[3], Gl[9], cand[CONE_MAXC], vals[CONE_MAXC], score[CONE_MAXC], out[8];
  ll n = L->on;
  for (ll i = 0; i < n; ++i) {
    double mu = cone_frame(L, x, p, i, cl, Gl);
    int nc = cone_candidates(cl, Gl, mu, cand, vals);
    int jmin = 0;
    for (int j = 0; j < nc; ++j) {
      double v = vals[j];
      int is_min = cone_h(cand[j] + 1e-4, cl, Gl, mu) >= v &&
                   cone_h(cand[j] - 1e-4, cl, Gl, mu) >= v;
      score[j] = is_min ? v : INFINITY;
      if (v < vals[jmin]) jmin = j;
    }
    out[0] = cand[jmin];
    for (ll b = 1; b < L->nb && b < 8; ++b) {
      int best = -1;
      for (int j = 0; j < nc; ++j) {
        int distinct = 1;
        for (ll q = 0; q < b; ++q) distinct &= fabs(wrap_angle(cand[j] - out[q])) > 1e-3;
        if (distinct && isfinite(score[j]) && (best < 0 || score[j] < score[best])) best = j;
      }
      out[b] = best >= 0 ? cand[best] : out[0];
    }
    for (ll b = 0; b < L->nb && b < 8; ++b) {
      double a = fmod(out[b], 2 * M_PI);
      if (a < 0) a += 2 * M_PI;
      p[L->ophi + b * n + i] = a;
    }
  }
}

/* for Python: margins (sigma units) of every contact at points X (m x nx) with parameters
 * P (m x np) — the test the loop applies, for its tests against friction.py */
int dmgrasp_cone_margins(ll m, ll nx, ll np_, const ll *lay, double guard, const double *X,
                         const double *P, double *out) {
  cone_layout L = {lay[0], lay[1], lay[2], lay[3], lay[4], lay[5], lay[6], lay[7], lay[8],
                   lay[9], guard};
  cone_init();
  double cl[3], Gl[9], cand[CONE_MAXC], vals[CONE_MAXC];
  for (ll r = 0; r < m; ++r)
    for (ll i = 0; i < L.on; ++i) {
      double mu = cone_frame(&L, X + r * nx, P + r * np_, i, cl, Gl);
      int nc = cone_candidates(cl, Gl, mu, cand, vals);
      double v = INFINITY;
      for (int j = 0; j < nc; ++j) v = fmin(v, vals[j]);
      out[r * L.on + i] = v / sqrt(1 + mu * mu);
    }
  return 0;
}
