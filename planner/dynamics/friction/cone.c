/* The exact test of a force ellipsoid in a circular friction cone, in C: the semi-infinite
 * form of planner/dynamics/friction/spatial.py (``_stationary``, ``tangent_angles``) for
 * the searches' own checks (``exact_spatial_margins``) and for the tangency hooks of the
 * interior-point loop (planner/search/solvers/ipm.c).  Its own translation unit: what other
 * C code calls is declared in cone.h.
 *
 * In the local frame (n, t1, t2) of a contact, with c the ellipsoid centre and G its Gram
 * matrix, h(phi) sqrt(1 + mu^2) = mu c_n - c_1 cos(phi) - c_2 sin(phi) - sqrt(Q(phi)).  Its
 * stationary points solve 4 lin^2 Q - Q'^2 = 0, a trigonometric polynomial of degree 4:
 * sampled at 16 angles, its Fourier coefficients are exact, and with t = tan(phi/2) it is a
 * polynomial of degree 8.  The candidates are its real roots and those of its derivative
 * (near-double roots), with |t| <= 1 directly and |t| > 1 through the reversed polynomial,
 * each isolated in the Bernstein basis (Descartes' rule: no sign change, no root; one, one
 * root, polished by safeguarded Newton steps) — then the 24 fixed angles of spatial.py
 * and the direction of the centre's tangential part; the margin is the smallest h over
 * them.  spatial.py takes the real parts of all eigenvalues of the companion matrix
 * instead; the two agree to ~1e-13 N and to ~1e-8 N where the ellipsoids vanish at the
 * shell of (45) (the polynomial degenerates) — tests/dynamics/test_friction.py — and every point
 * the searches return is verified by spatial.py itself.
 */

#include <math.h>

#include "cone.h"

#define CONE_DEG 8
#define CONE_ROOTS (3 * CONE_DEG) /* candidates of one polynomial on [-1, 1] */
#define CONE_MAXC (4 * CONE_ROOTS + 24 + 1)

static double cone_T_re[9][9], cone_T_im[9][9];
static double cone_co[16], cone_si[16], cone_dft_re[9][16], cone_dft_im[9][16];
static double cone_fix_co[24], cone_fix_si[24], cone_s48_co[48], cone_s48_si[48];
static double binom[CONE_DEG + 1][CONE_DEG + 1];
static int cone_T_ready = 0;

/* (1 + t^2)^4 e^{ik phi} = (1 + it)^{4+k} (1 - it)^{4-k}, k = -4..4, ascending powers */
void cone_init(void) {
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
  for (int j = 0; j < 48; ++j)
    cone_s48_co[j] = cos(j * (2 * M_PI / 48)), cone_s48_si[j] = sin(j * (2 * M_PI / 48));
  for (int n = 0; n <= CONE_DEG; ++n)
    for (int k = 0; k <= n; ++k)
      binom[n][k] = k == 0 || k == n ? 1.0 : binom[n - 1][k - 1] + binom[n - 1][k];
  cone_T_ready = 1;
}

static double poly_eval(const double *c, int deg, double t) {
  double v = c[deg];
  for (int i = deg - 1; i >= 0; --i) v = v * t + c[i];
  return v;
}

/* the root of c in [a, b] where c changes sign exactly once: Newton steps kept inside the
 * shrinking bracket, bisection where a step would leave it; to 1e-10 in t after the last
 * step (quadratic convergence: the root to ~1e-20) — h is stationary there, so an angle
 * error e moves the margin by O(e^2) */
static double poly_bracket_root(const double *c, int deg, double a, double fa, double b,
                                double x) {
  if (!(x > a && x < b)) x = 0.5 * (a + b);
  for (int it = 0; it < 100; ++it) {
    double fx = c[deg], dx = 0.0; /* p and p' in one Horner pass */
    for (int i = deg - 1; i >= 0; --i) {
      dx = dx * x + fx;
      fx = fx * x + c[i];
    }
    if (fx == 0.0) return x;
    if ((fx < 0) == (fa < 0)) a = x, fa = fx;
    else b = x;
    double xn = dx != 0.0 ? x - fx / dx : 0.5 * (a + b);
    if (!(xn > a && xn < b)) xn = 0.5 * (a + b);
    if (fabs(xn - x) <= 1e-10 * fmax(1e-3, fabs(x)) || b - a <= 1e-15) return xn;
    x = xn;
  }
  return x;
}

typedef struct {
  const double *c; /* the polynomial in t on [-1, 1] */
  int deg, n;
  double *roots;
} bern_job;

static void add_root(bern_job *J, double t) {
  if (J->n < CONE_ROOTS) J->roots[J->n++] = t;
}

static int sign_changes(const double *b, int deg) {
  int v = 0, last = 0;
  for (int i = 0; i <= deg; ++i) {
    int s = b[i] > 0 ? 1 : (b[i] < 0 ? -1 : 0);
    if (s != 0) {
      if (last != 0 && s != last) ++v;
      last = s;
    }
  }
  return v;
}

/* the real roots in u in [lo, hi] of the polynomial with Bernstein coefficients b on
 * [lo, hi] (u in [0, 1], t = 2u - 1): no sign change in b, no root; one, exactly one
 * (Descartes' rule for the Bernstein basis), polished on the power form in t; more, the
 * halves (de Casteljau) — down to a width of 1e-12, where the midpoint is a candidate
 * (a cluster of roots).  A zero at lo is recorded where lo is new (the start, a split
 * point).  Rounding can misplace a root next to a split point: where the power form does
 * not change sign over a one-sign-change interval, both ends are candidates (extra
 * candidates only lower the minimum over them). */
static void bern_isolate(bern_job *J, const double *b, double lo, double hi, int depth,
                         int new_lo) {
  int deg = J->deg;
  if (new_lo && b[0] == 0.0) add_root(J, 2 * lo - 1);
  int v = sign_changes(b, deg);
  if (v == 0) return;
  if (v == 1 && (b[0] < 0) != (b[deg] < 0) && b[0] != 0.0 && b[deg] != 0.0) {
    double ta = 2 * lo - 1, tb = 2 * hi - 1;
    double fa = poly_eval(J->c, deg, ta), fb = poly_eval(J->c, deg, tb);
    if ((fa < 0) == (fb < 0) || fa == 0.0 || fb == 0.0) {
      add_root(J, ta);
      add_root(J, tb);
      return;
    }
    /* Newton from where the control polygon crosses zero (close to the root) */
    double u = 0.5;
    for (int i = 0; i < deg; ++i)
      if ((b[i] < 0) != (b[i + 1] < 0) && b[i] != b[i + 1]) {
        u = (i + b[i] / (b[i] - b[i + 1])) / deg;
        break;
      }
    add_root(J, poly_bracket_root(J->c, deg, ta, fa, tb, 2 * (lo + (hi - lo) * u) - 1));
    return;
  }
  if (depth > 45 || hi - lo < 1e-12) {
    add_root(J, lo + hi - 1); /* t of the midpoint */
    return;
  }
  double tmp[CONE_DEG + 1], left[CONE_DEG + 1], right[CONE_DEG + 1];
  for (int i = 0; i <= deg; ++i) tmp[i] = b[i];
  left[0] = tmp[0];
  right[deg] = tmp[deg];
  for (int r = 1; r <= deg; ++r) {
    for (int i = 0; i <= deg - r; ++i) tmp[i] = 0.5 * (tmp[i] + tmp[i + 1]);
    left[r] = tmp[0];
    right[deg - r] = tmp[deg - r];
  }
  double mid = 0.5 * (lo + hi);
  bern_isolate(J, left, lo, mid, depth + 1, 0);
  bern_isolate(J, right, mid, hi, depth + 1, 1);
}

/* real roots of c (ascending, degree deg <= CONE_DEG) in t in [-1, 1] (candidates: a few
 * more where rounding blurs them); their number, at most CONE_ROOTS */
static int poly_roots_unit(const double *c, int deg, double *roots) {
  while (deg > 0 && c[deg] == 0.0) --deg;
  if (deg <= 0) return 0;
  /* a(u) = c(2u - 1) by Horner on polynomials */
  double a[CONE_DEG + 1] = {0};
  a[0] = c[deg];
  for (int i = deg - 1; i >= 0; --i) {
    for (int k = deg - i; k >= 1; --k) a[k] = 2 * a[k - 1] - a[k];
    a[0] = -a[0] + c[i];
  }
  double b[CONE_DEG + 1];
  for (int k = 0; k <= deg; ++k) { /* power basis on [0, 1] to Bernstein */
    double s = 0.0;
    for (int j = 0; j <= k; ++j) s += binom[k][j] / binom[deg][j] * a[j];
    b[k] = s;
  }
  bern_job J = {c, deg, 0, roots};
  bern_isolate(&J, b, 0.0, 1.0, 0, 1);
  if (b[deg] == 0.0) add_root(&J, 1.0);
  return J.n;
}

static double cone_h_cs(double co, double si, const double *cl, const double *Gl, double mu) {
  double Q = mu * mu * Gl[0] - 2 * mu * (Gl[1] * co + Gl[2] * si) + Gl[4] * co * co
             + 2 * Gl[5] * co * si + Gl[8] * si * si;
  return mu * cl[0] - cl[1] * co - cl[2] * si - sqrt(Q > 0 ? Q : 0.0);
}

/* candidate directions (cos, sin of phi) for one contact (local frame: cl (3), Gl (3x3,
 * row-major, symmetric)) and h sqrt(1+mu^2) at them; returns their number.  Roots t of the
 * degree-8 polynomial and of its derivative with |t| <= 1 directly, |t| > 1 as the roots
 * u = 1/t of the reversed polynomials: cos = (1 - t^2)/(1 + t^2), sin = 2t/(1 + t^2). */
static int cone_candidates(const double *cl, const double *Gl, double mu, double *co_out,
                           double *si_out, double *vals) {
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
  int nc = 0;
  double r[CONE_ROOTS], poly[CONE_DEG + 1], deriv[CONE_DEG];
  for (int pass = 0; pass < 2; ++pass) {
    for (int i = 0; i <= CONE_DEG; ++i) poly[i] = pass ? coef[CONE_DEG - i] : coef[i];
    for (int i = 0; i < CONE_DEG; ++i) deriv[i] = (i + 1) * poly[i + 1];
    for (int level = 0; level < 2; ++level) {
      int nr = poly_roots_unit(level ? deriv : poly, CONE_DEG - level, r);
      for (int i = 0; i < nr; ++i) {
        double t = r[i], t2 = t * t;
        if (pass == 0) co_out[nc] = (1 - t2) / (1 + t2), si_out[nc] = 2 * t / (1 + t2);
        else co_out[nc] = (t2 - 1) / (1 + t2), si_out[nc] = 2 * t / (1 + t2); /* t = 1/u */
        ++nc;
      }
    }
  }
  for (int i = 0; i < 24; ++i, ++nc) co_out[nc] = cone_fix_co[i], si_out[nc] = cone_fix_si[i];
  double ct = hypot(cl[1], cl[2]); /* the direction of the centre's tangential part */
  co_out[nc] = ct > 0 ? cl[1] / ct : 1.0;
  si_out[nc] = ct > 0 ? cl[2] / ct : 0.0;
  ++nc;
  for (int i = 0; i < nc; ++i) vals[i] = cone_h_cs(co_out[i], si_out[i], cl, Gl, mu);
  return nc;
}

/* the tangents t1, t2 (3 each) of the unit normal nv: friction.tangent_basis (t1 = n x
 * the axis of the smallest |n_i|, normalized; t2 = n x t1) */
static void tangent_frame(const double *nv, double *t1, double *t2) {
  double ax[3] = {0, 0, 0};
  int am = 0;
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
}

/* centre c (3) and Gram matrix G (3x3, row-major) in the frame (n, t1, t2) of the unit
 * normal nv (tangent_frame) */
static void cone_local(const double *c, const double *G, const double *nv, double *cl,
                       double *Gl) {
  double t1[3], t2[3];
  tangent_frame(nv, t1, t2);
  const double *B[3] = {nv, t1, t2};
  for (int r = 0; r < 3; ++r) {
    cl[r] = B[r][0] * c[0] + B[r][1] * c[1] + B[r][2] * c[2];
    for (int q = 0; q < 3; ++q) {
      double v = 0.0;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) v += B[r][a] * G[a * 3 + b] * B[q][b];
      Gl[r * 3 + q] = v;
    }
  }
}

/* the exact margin of one contact [units of c]: min h over the candidates */
static double cone_margin(const double *cl, const double *Gl, double mu) {
  double co[CONE_MAXC], si[CONE_MAXC], vals[CONE_MAXC];
  int nc = cone_candidates(cl, Gl, mu, co, si, vals);
  double m = INFINITY;
  for (int j = 0; j < nc; ++j) {
    if (isnan(vals[j])) return NAN;
    m = fmin(m, vals[j]);
  }
  return m / sqrt(1 + mu * mu);
}

/* the local frame of contact i at internal force f = x[0:k] from a parameter row p:
 * cl (3), Gl (3x3); returns mu */
static double cone_frame(const cone_layout *L, const double *x, const double *p, ll i,
                         double *cl, double *Gl) {
  ll n = L->on, k = L->k;
  double s2 = 1.0;
  for (ll a = 0; a < k; ++a)
    for (ll b = 0; b < k; ++b) s2 -= x[a] * p[L->oR + b * k + a] * x[b];
  if (s2 < 0) s2 = 0;
  double c[3], G[9], nv[3];
  for (int a = 0; a < 3; ++a) {
    double v = p[L->oc0 + a * n + i];
    for (ll j = 0; j < k; ++j) v += p[L->oCf + i * 3 * k + j * 3 + a] * x[j];
    c[a] = v;
    nv[a] = p[L->onrm + a * n + i];
    for (int b = 0; b < 3; ++b) G[a * 3 + b] = s2 * p[L->oG0 + i * 9 + b * 3 + a];
  }
  cone_local(c, G, nv, cl, Gl);
  return p[L->omu + i];
}

/* every contact's exact margin (sigma units) above the guard */
int cone_accept(const cone_layout *L, const double *x, const double *p) {
  double cl[3], Gl[9];
  for (ll i = 0; i < L->on; ++i) {
    double mu = cone_frame(L, x, p, i, cl, Gl);
    if (!(cone_margin(cl, Gl, mu) > L->guard)) return 0;
  }
  return 1;
}

/* the nb lowest local minima of h of one contact (friction.tangent_angles: the global
 * minimizer first, then the lowest local minima more than 1e-3 rad from those chosen, the
 * global one repeated where there are fewer), angles in [0, 2 pi) */
static void cone_minima(const double *cl, const double *Gl, double mu, ll nb, double *angles) {
  double co[CONE_MAXC], si[CONE_MAXC], vals[CONE_MAXC], score[CONE_MAXC];
  int out[8];
  const double cd = cos(1e-4), sd = sin(1e-4), near = cos(1e-3);
  int nc = cone_candidates(cl, Gl, mu, co, si, vals);
  int jmin = 0;
  for (int j = 0; j < nc; ++j) {
    double v = vals[j];
    int is_min = cone_h_cs(co[j] * cd - si[j] * sd, si[j] * cd + co[j] * sd, cl, Gl, mu) >= v
                 && cone_h_cs(co[j] * cd + si[j] * sd, si[j] * cd - co[j] * sd, cl, Gl, mu)
                        >= v;
    score[j] = is_min ? v : INFINITY;
    if (v < vals[jmin]) jmin = j;
  }
  out[0] = jmin;
  if (nb > 8) nb = 8;
  for (ll b = 1; b < nb; ++b) {
    int best = -1;
    for (int j = 0; j < nc; ++j) {
      int distinct = 1;
      for (ll q = 0; q < b; ++q) distinct &= co[j] * co[out[q]] + si[j] * si[out[q]] < near;
      if (distinct && isfinite(score[j]) && (best < 0 || score[j] < score[best])) best = j;
    }
    out[b] = best >= 0 ? best : out[0];
  }
  for (ll b = 0; b < nb; ++b) {
    double a = atan2(si[out[b]], co[out[b]]);
    angles[b] = a < 0 ? a + 2 * M_PI : a;
  }
}


/* the nb lowest local minima of h among its values at the 24 fixed angles (circular
 * neighbours; friction.sampled_tangent_angles): the lowest sample first, then the lowest
 * sampled local minima, the lowest sample repeated where there are fewer — start angles
 * for the tracked tangency points, not a test */
static void cone_sampled_minima(const double *cl, const double *Gl, double mu, ll nb,
                                double *angles) {
  double v[24];
  int out[8], jmin = 0;
  for (int j = 0; j < 24; ++j) {
    v[j] = cone_h_cs(cone_fix_co[j], cone_fix_si[j], cl, Gl, mu);
    if (v[j] < v[jmin]) jmin = j;
  }
  out[0] = jmin;
  if (nb > 8) nb = 8;
  for (ll b = 1; b < nb; ++b) {
    int best = -1;
    for (int j = 0; j < 24; ++j) {
      if (!(v[j] <= v[(j + 23) % 24] && v[j] <= v[(j + 1) % 24])) continue;
      int taken = 0;
      for (ll q = 0; q < b; ++q) taken |= out[q] == j;
      if (!taken && (best < 0 || v[j] < v[best])) best = j;
    }
    out[b] = best >= 0 ? best : jmin;
  }
  for (ll b = 0; b < nb; ++b) angles[b] = out[b] * (2 * M_PI / 24);
}

/* the tracked tangent angles phi0 of p moved to the nb lowest local minima of h at x:
 * exact (cone_minima) or, with `sampled`, among 24 samples (cone_sampled_minima, cheap);
 * returns whether an angle changed */
int cone_refresh(const cone_layout *L, const double *x, double *p, int sampled) {
  double cl[3], Gl[9], angles[8];
  ll n = L->on, nb = L->nb < 8 ? L->nb : 8;
  int moved = 0;
  for (ll i = 0; i < n; ++i) {
    double mu = cone_frame(L, x, p, i, cl, Gl);
    if (sampled) cone_sampled_minima(cl, Gl, mu, nb, angles);
    else cone_minima(cl, Gl, mu, nb, angles);
    for (ll b = 0; b < nb; ++b) {
      moved |= p[L->ophi + b * n + i] != angles[b];
      p[L->ophi + b * n + i] = angles[b];
    }
  }
  return moved;
}

/* friction.sampled_tangent_angles: m ellipsoids (as dmgrasp_spatial_margins) -> the nb
 * sampled minima (m x nb) */
int dmgrasp_sampled_angles(ll m, const double *C, const double *G, const double *Nrm,
                           const double *Mu, ll nb, double *out) {
  double cl[3], Gl[9];
  cone_init();
  for (ll r = 0; r < m; ++r) {
    cone_local(C + 3 * r, G + 9 * r, Nrm + 3 * r, cl, Gl);
    cone_sampled_minima(cl, Gl, Mu[r], nb, out + r * nb);
  }
  return 0;
}

/* for Python: the margins (m x n, sigma units) the loop's hooks apply at points X (m x nx)
 * with parameter rows P (m x np) — for its tests against spatial.py */
int dmgrasp_cone_margins(ll m, ll nx, ll np_, const ll *lay, double guard, const double *X,
                         const double *P, double *out) {
  cone_layout L = {lay[0], lay[1], lay[2], lay[3], lay[4], lay[5], lay[6], lay[7], lay[8],
                   lay[9], guard, 0};
  double cl[3], Gl[9];
  for (ll r = 0; r < m; ++r)
    for (ll i = 0; i < L.on; ++i) {
      double mu = cone_frame(&L, X + r * nx, P + r * np_, i, cl, Gl);
      out[r * L.on + i] = cone_margin(cl, Gl, mu);
    }
  return 0;
}

/* friction.exact_spatial_margins: m ellipsoids (centres m x 3, Gram matrices m x 3 x 3,
 * row-major), unit normals (m x 3), mu (m) -> exact margins (m) */
int dmgrasp_spatial_margins(ll m, const double *C, const double *G, const double *Nrm,
                            const double *Mu, double *out) {
  double cl[3], Gl[9];
  for (ll r = 0; r < m; ++r) {
    cone_local(C + 3 * r, G + 9 * r, Nrm + 3 * r, cl, Gl);
    out[r] = cone_margin(cl, Gl, Mu[r]);
  }
  return 0;
}

/* bounds of one contact's exact margin from h at 48 angles: *up = the lowest sample (h at
 * any angle bounds its minimum from above); *lo = the larger of two lower bounds: the
 * centre's distance to the cone minus the largest semi-axis (sqrt of the smaller of the
 * Gershgorin and trace bounds of G's largest eigenvalue), and the samples less the
 * Lipschitz constant of h in phi over half a spacing, per interval (h_j + h_j+1 - L d)/2:
 * |d/dphi (a.c)| <= |c_t| and sqrt(a'G a') is a seminorm of a, whose tangential part moves
 * at unit speed, so L = |c_t| + sqrt(largest eigenvalue of the tangential block of G) */
static void cone_bounds(const double *cl, const double *Gl, double mu, double *up,
                        double *lo, double *scale) {
  double w = sqrt(1 + mu * mu), h[48], u = INFINITY;
  int bad = !isfinite(w);
  for (int j = 0; j < 48; ++j) {
    h[j] = cone_h_cs(cone_s48_co[j], cone_s48_si[j], cl, Gl, mu);
    u = fmin(u, h[j]);
    bad |= !isfinite(h[j]);
  }
  if (bad) { /* NaN or overflow: no bounds, the exact test decides */
    *up = *lo = *scale = NAN;
    return;
  }
  double gersh = 0.0, trace = 0.0;
  for (int a = 0; a < 3; ++a) {
    double rs = 0.0;
    for (int b = 0; b < 3; ++b) rs += fabs(Gl[a * 3 + b]);
    gersh = fmax(gersh, rs);
    trace += fmax(Gl[a * 4], 0.0);
  }
  double ct = hypot(cl[1], cl[2]);
  double ball = (mu * cl[0] - ct) / w - sqrt(fmin(gersh, trace));
  double half = 0.5 * (Gl[4] - Gl[8]), mid = 0.5 * (Gl[4] + Gl[8]);
  double lt = mid + sqrt(half * half + Gl[5] * Gl[5]);
  double lip = (ct + sqrt(lt > 0 ? lt : 0.0)) * (2 * M_PI / 48), s = INFINITY;
  for (int j = 0; j < 48; ++j) s = fmin(s, 0.5 * (h[j] + h[(j + 1) % 48] - lip));
  *up = u / w;
  *lo = fmax(ball, s / w);
  /* the size of the terms of h / w: the bounds' rounding is a small multiple of eps times it */
  *scale = (1 + fabs(mu)) * sqrt(cl[0] * cl[0] + ct * ct) / w + sqrt(trace);
}

/* friction.exact_smallest_margins: m points of n contacts each (the arrays of
 * dmgrasp_spatial_margins, m n rows, a point's contacts consecutive, n <= 64) -> the
 * smallest exact margin of each point (m), the same number as the minimum of
 * dmgrasp_spatial_margins over its contacts (NaN where one of them is NaN).  The exact
 * margins are computed in the order of the contacts' upper bounds (cone_bounds) and only
 * where a contact can be the smallest: a contact whose lower bound exceeds the smallest
 * margin found by more than 1e-9 (1 + |margin|) + 1e-12 scale (cone_bounds: the size of
 * its terms, whose rounding the bounds carry) is skipped. */
static double smallest_margin(ll n, const double *C, const double *G, const double *Nrm,
                              const double *Mu) {
  double cl[64][3], Gl[64][9], up[64], lo[64], sc[64];
  int order[64];
  for (ll i = 0; i < n; ++i) {
    cone_local(C + 3 * i, G + 9 * i, Nrm + 3 * i, cl[i], Gl[i]);
    cone_bounds(cl[i], Gl[i], Mu[i], up + i, lo + i, sc + i);
    int at = (int)i; /* insertion by the upper bound (NaN last) */
    while (at > 0 && (isnan(up[order[at - 1]]) || up[order[at - 1]] > up[i])) {
      order[at] = order[at - 1];
      --at;
    }
    order[at] = (int)i;
  }
  double best = INFINITY;
  for (ll q = 0; q < n; ++q) {
    int i = order[q];
    if (lo[i] > best + 1e-9 * (1 + fabs(best)) + 1e-12 * sc[i]) continue;
    double v = cone_margin(cl[i], Gl[i], Mu[i]);
    if (isnan(v)) return NAN;
    best = fmin(best, v);
  }
  return best;
}

int dmgrasp_smallest_margins(ll m, ll n, const double *C, const double *G, const double *Nrm,
                             const double *Mu, double *out) {
  if (n > 64) return 1;
  for (ll r = 0; r < m; ++r)
    out[r] = smallest_margin(n, C + 3 * r * n, G + 9 * r * n, Nrm + 3 * r * n, Mu + r * n);
  return 0;
}

/* One configuration's closed forms of its ellipsoids (44): R (k x k, the norm of (45)),
 * f_Cg (n x 3), the centre maps (n x 3 x k), the Gram matrices at s = 1 (n x 3 x 3),
 * normals (n x 3), mu (n).  point_ellipsoids: the centres C (n x 3) and Gram matrices G
 * (n x 3 x 3) at the internal force F (k), the factors scaled by s with s^2 = max(s2, 0)
 * (NaN kept, as numpy's maximum does), s2 = 1 - F' R F; returns F' R F. */
typedef struct {
  ll n, k;
  const double *R, *C0, *CM, *G, *Nrm, *Mu;
} point_job;

static double point_ellipsoids(const point_job *J, const double *F, double *C, double *G) {
  ll n = J->n, k = J->k;
  double n2 = 0.0; /* F' R F = (F' R) F, summed in index order (numpy's matmul and einsum
                    * may add in another: the twins agree to rounding, not bit for bit) */
  for (ll i = 0; i < k; ++i) {
    double row = 0.0;
    for (ll j = 0; j < k; ++j) row += F[j] * J->R[j * k + i];
    n2 += row * F[i];
  }
  double s2 = 1.0 - n2, sc = isnan(s2) ? s2 : (s2 > 0 ? s2 : 0.0);
  for (ll i = 0; i < 3 * n; ++i) {
    double c = 0.0;
    for (ll j = 0; j < k; ++j) c += J->CM[i * k + j] * F[j];
    C[i] = J->C0[i] + c;
  }
  for (ll i = 0; i < 9 * n; ++i) G[i] = sc * J->G[i];
  return n2;
}

/* the line f(t) = O + t S (k) of one configuration; line_margin: the smallest exact
 * margin at f(t) less delta (-inf outside (45)) */
typedef struct {
  point_job P;
  const double *O, *S;
  double delta;
} line_job;

static double line_margin(const line_job *J, double t) {
  double F[64], C[64 * 3], G[64 * 9];
  for (ll j = 0; j < J->P.k; ++j) F[j] = J->O[j] + t * J->S[j];
  if (1.0 - point_ellipsoids(&J->P, F, C, G) < 0) return -INFINITY;
  return smallest_margin(J->P.n, C, G, J->P.Nrm, J->P.Mu) - J->delta;
}

/* whether the m row indices (NULL: 0 ... m - 1) address nr configurations */
static int rows_valid(ll m, ll nr, const ll *rows) {
  if (rows == NULL) return m <= nr;
  for (ll r = 0; r < m; ++r)
    if (rows[r] < 0 || rows[r] >= nr) return 0;
  return 1;
}

/* ProblemData.smallest_margins, compiled: per point row (m rows: the configuration
 * rows[r] of the nr closed forms of point_job, or r where rows is NULL; one mu per
 * configuration) T internal forces F (m x T x k) -> norm2 = F' R F (m x T) and the
 * smallest exact margin (m x T; -inf outside (45)) */
int dmgrasp_point_margins(ll m, ll n, ll k, ll T, const double *F, ll nr, const ll *rows,
                          const double *R, const double *C0, const double *CM,
                          const double *G, const double *Nrm, const double *mu,
                          double *norm2, double *margin) {
  if (n > 64 || k > 64) return 1;
  if (!rows_valid(m, nr, rows)) return 2;
  double C[64 * 3], Gs[64 * 9], Mu[64];
  for (ll r = 0; r < m; ++r) {
    ll c = rows != NULL ? rows[r] : r;
    for (ll i = 0; i < n; ++i) Mu[i] = mu[c];
    point_job J = {n, k, R + c * k * k, C0 + c * n * 3, CM + c * n * 3 * k, G + c * n * 9,
                   Nrm + c * n * 3, Mu};
    for (ll t = 0; t < T; ++t) {
      double n2 = point_ellipsoids(&J, F + (r * T + t) * k, C, Gs);
      norm2[r * T + t] = n2;
      margin[r * T + t] = 1.0 - n2 < 0 ? -INFINITY : smallest_margin(n, C, Gs, J.Nrm, Mu);
    }
  }
  return 0;
}

/* ProblemData.with_angles, compiled: per point row (m rows: the configuration rows[r] of
 * point_job's closed forms, or r where rows is NULL; mu per contact) the nb (<= 8) lowest
 * local minima of h of every contact at the internal force F (m x k), exact
 * (friction.exact_tangent_angles) or, with `sampled`, among the 24 fixed angles
 * (friction.sampled_tangent_angles) -> (m x n x nb).  Both return 0, 1 beyond 64 contacts
 * or dimensions (8 angles), 2 where a row index is outside [0, nr). */
int dmgrasp_point_angles(ll m, ll n, ll k, const double *F, ll nr, const ll *rows,
                         const double *R, const double *C0, const double *CM, const double *G,
                         const double *Nrm, const double *Mu, ll nb, ll sampled,
                         double *out) {
  if (n > 64 || k > 64 || nb > 8) return 1;
  if (!rows_valid(m, nr, rows)) return 2;
  double C[64 * 3], Gs[64 * 9], cl[3], Gl[9];
  cone_init();
  for (ll r = 0; r < m; ++r) {
    ll c = rows != NULL ? rows[r] : r;
    point_job J = {n, k, R + c * k * k, C0 + c * n * 3, CM + c * n * 3 * k, G + c * n * 9,
                   Nrm + c * n * 3, Mu + c * n};
    point_ellipsoids(&J, F + r * k, C, Gs);
    for (ll i = 0; i < n; ++i) {
      cone_local(C + 3 * i, Gs + 9 * i, J.Nrm + 3 * i, cl, Gl);
      double *a = out + (r * n + i) * nb;
      if (sampled) cone_sampled_minima(cl, Gl, J.Mu[i], nb, a);
      else cone_minima(cl, Gl, J.Mu[i], nb, a);
    }
  }
  return 0;
}

/* basis.py's convention inside the bracket: a margin that is not finite counts as -1 */
static double finite_or_minus_one(double m) { return isfinite(m) ? m : -1.0; }

/* planner.search.basis._exact_refine, compiled: per configuration (m rows, the inputs of
 * line_job row by row, T samples ts of t in increasing order) the first sample whose
 * margin is >= 0 and, where one before it is not, the crossing between the two by
 * regula falsi (Illinois) to a bracket of 1e-12, the feasible end returned; NaN where no
 * sample is feasible.  The numpy loop of basis.py is the twin: the same samples and
 * steps; the sums of line_margin in index order, numpy's in its own (the same f-hat to
 * the bracket, not bit for bit). */
int dmgrasp_line_refine(ll m, ll n, ll k, ll T, const double *O, const double *S,
                        const double *R, const double *C0, const double *CM, const double *G,
                        const double *Nrm, const double *Mu, double delta, const double *ts,
                        double *out) {
  if (n > 64 || k > 64) return 1;
  for (ll r = 0; r < m; ++r) {
    line_job J = {{n, k, R + r * k * k, C0 + r * n * 3, CM + r * n * 3 * k, G + r * n * 9,
                   Nrm + r * n * 3, Mu + r * n}, O + r * k, S + r * k, delta};
    const double *t = ts + r * T;
    double fa = -1.0, fb = -1.0;
    ll j = 0;
    for (; j < T; ++j) {
      fb = line_margin(&J, t[j]);
      if (fb >= 0) break;
      fa = fb;
    }
    if (j == T) { out[r] = NAN; continue; }
    if (j == 0) { out[r] = t[0]; continue; }
    fa = finite_or_minus_one(fa);
    double a = t[j - 1], b = t[j];
    int side = 0;
    for (int it = 0; it < 60 && b - a > 1e-12; ++it) {
      double x = b - fb * (b - a) / (fb - fa);
      if (!(isfinite(x) && x > a && x < b)) x = 0.5 * (a + b);
      double fx = finite_or_minus_one(line_margin(&J, x));
      if (fx >= 0) {
        b = x, fb = fx;
        if (side == 1) fa /= 2;
        side = 1;
      } else {
        a = x, fa = fx;
        if (side == -1) fb /= 2;
        side = -1;
      }
    }
    out[r] = b;
  }
  return 0;
}

/* friction.exact_tangent_angles: m contacts as above -> the count (<= 8) lowest local
 * minima of h each (m x count) */
int dmgrasp_tangent_angles(ll m, const double *C, const double *G, const double *Nrm,
                           const double *Mu, ll count, double *out) {
  double cl[3], Gl[9];
  for (ll r = 0; r < m; ++r) {
    cone_local(C + 3 * r, G + 9 * r, Nrm + 3 * r, cl, Gl);
    cone_minima(cl, Gl, Mu[r], count, out + r * count);
  }
  return 0;
}

/* ProblemData.polyhedral_faces, compiled (point contacts): per configuration (m rows)
 * and contact (n) the d planes tangent to the circular cone at d equally spaced tangent
 * angles (friction.polyhedral_faces; `inner`: for mu cos(pi / d), inscribed) and their
 * closed-form margins alpha + beta' f - kappa s (ProblemData's face_coefficients) from the
 * ellipsoids' closed forms: f_Cg (n x 3) shifted by the minimum margin delta along the
 * normal, the centre maps (n x 3 x k), the Gram matrices at s = 1 (n x 3 x 3), the normals
 * (n x 3) and mu (one per configuration) -> alpha (m x n d), beta (m x n d x k), kappa
 * (m x n d).  The same operations in the same order as the numpy twin. */
int dmgrasp_polyhedral_faces(ll m, ll n, ll k, ll d, ll inner, double delta,
                             const double *C0, const double *CM, const double *G,
                             const double *Nrm, const double *Mu, double *alpha,
                             double *beta, double *kappa) {
  for (ll r = 0; r < m; ++r) {
    double mu = Mu[r], mu_f = inner ? mu * cos(M_PI / (double)d) : mu;
    double shift = delta * sqrt(1 + mu * mu) / mu, scale = sqrt(1 + mu_f * mu_f);
    for (ll i = 0; i < n; ++i) {
      const double *nv = Nrm + (r * n + i) * 3, *cm = CM + (r * n + i) * 3 * k;
      const double *S = G + (r * n + i) * 9;
      double t1[3], t2[3], c0[3];
      tangent_frame(nv, t1, t2);
      for (int a = 0; a < 3; ++a) c0[a] = C0[(r * n + i) * 3 + a] - shift * nv[a];
      for (ll j = 0; j < d; ++j) {
        double phi = (double)j * (2 * M_PI / (double)d), co = cos(phi), si = sin(phi), f[3];
        for (int a = 0; a < 3; ++a) f[a] = (mu_f * nv[a] - co * t1[a] - si * t2[a]) / scale;
        ll at = r * n * d + i * d + j;
        alpha[at] = f[0] * c0[0] + f[1] * c0[1] + f[2] * c0[2];
        for (ll q = 0; q < k; ++q)
          beta[at * k + q] = f[0] * cm[q] + f[1] * cm[k + q] + f[2] * cm[2 * k + q];
        double v = 0.0;
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) v += f[a] * S[a * 3 + b] * f[b];
        kappa[at] = sqrt(v > 0 ? v : 0.0);
      }
    }
  }
  return 0;
}

/* the tables of the test (once, when the library is loaded) */
int dmgrasp_cone_init(void) {
  cone_init();
  return 0;
}
