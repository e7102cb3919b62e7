/* The smallest face margin along lines (planner/search/lines.py, Lines.margin), in C.
 *
 * For line j of configuration n and parameter t: s^2 = 1 - (r00 + 2 t r01 + t^2 r11) and
 * min over the faces f of a0_f + a1_f t - kappa_f s (s = sqrt(max(s^2, 0))), -inf where
 * s^2 < 0.  Arrays: a0, a1, kappa (lines x faces), r00, r01, r11 (lines), t (lines x T),
 * out (lines x T); a line is one (configuration, line) pair, row-major.
 * And Lines.feasible (the sign of the same margin) and Lines.polish (below).
 */

#include <math.h>
#include <stdlib.h>

/* one line: its F faces' a0, a1, kappa and the coefficients of s^2 */
typedef struct {
  const double *A0, *A1, *K;
  long long F;
  double r00, r01, r11;
} line_t;

/* line l of arrays a0, a1, kappa (lines x F) and r00, r01, r11 (lines) */
static line_t line_of(long long l, long long F, const double *a0, const double *a1,
                      const double *kappa, const double *r00, const double *r01,
                      const double *r11) {
  line_t ln = {a0 + l * F, a1 + l * F, kappa + l * F, F, r00[l], r01[l], r11[l]};
  return ln;
}

/* the margin of one line at t (a0 + a1 t equals a1 t + a0 bit for bit: the numpy
 * expressions of Lines.margin and Lines.margin_at alike) */
static double margin_at(const line_t *ln, double t) {
  const double *A0 = ln->A0, *A1 = ln->A1, *K = ln->K;
  double s2 = 1.0 - (ln->r00 + 2 * t * ln->r01 + t * t * ln->r11);
  double s = sqrt(s2 > 0 ? s2 : 0.0), m = INFINITY;
  for (long long f = 0; f < ln->F; ++f) {
    double g = A0[f] + A1[f] * t - K[f] * s;
    if (g < m || isnan(g)) m = g; /* NaN propagates, as in numpy's min */
    if (isnan(m)) break;
  }
  return s2 >= 0 ? m : -INFINITY;
}

/* margin_at(t) >= 0, stopping at the first failing face (false for NaN) */
static int feasible_at(const line_t *ln, double t) {
  const double *A0 = ln->A0, *A1 = ln->A1, *K = ln->K;
  double s2 = 1.0 - (ln->r00 + 2 * t * ln->r01 + t * t * ln->r11);
  if (!(s2 >= 0)) return 0;
  double s = sqrt(s2 > 0 ? s2 : 0.0);
  for (long long f = 0; f < ln->F; ++f)
    if (!(A1[f] * t + A0[f] - K[f] * s >= 0)) return 0;
  return 1;
}

/* the margin at every t (out lines x T) or, with sign_only, whether it is >= 0 (1/0:
 * s^2 >= 0 and no face negative or NaN, each point stopping at its first failing face) */
int dmgrasp_lines_margin(long long n_lines, long long n_faces, long long n_t,
                         long long sign_only, const double *a0, const double *a1,
                         const double *kappa, const double *r00, const double *r01,
                         const double *r11, const double *t, double *out) {
  for (long long l = 0; l < n_lines; ++l) {
    line_t ln = line_of(l, n_faces, a0, a1, kappa, r00, r01, r11);
    for (long long j = 0; j < n_t; ++j) {
      double tj = t[l * n_t + j];
      out[l * n_t + j] = sign_only ? feasible_at(&ln, tj) : margin_at(&ln, tj);
    }
  }
  return 0;
}

/* the feasible end of one bracket [bad, good]: regula falsi with the Illinois modification
 * on the smallest face margin, at most `steps` evaluations, to a relative width t_tol */
static double polish_one(const line_t *ln, double bad, double good, long long steps,
                         double t_tol) {
  double fb = margin_at(ln, bad);
  double fg = margin_at(ln, good);
  if (!isfinite(fb)) fb = -1.0;
  int side = 0;
  for (long long it = 0; it < steps; ++it) {
    if (!(fabs(good - bad) > t_tol * fmax(1.0, fabs(good)))) break;
    double x = good - fg * (good - bad) / (fg - fb);
    if (!(isfinite(x) && (x - bad) * (x - good) < 0)) x = 0.5 * (bad + good);
    double fx = margin_at(ln, x);
    if (!isfinite(fx)) fx = -1.0;
    if (fx >= 0) {
      good = x, fg = fx;
      if (side == 1) fb /= 2;
      side = 1;
    } else {
      bad = x, fb = fx;
      if (side == -1) fg /= 2;
      side = -1;
    }
  }
  return good;
}

/* Lines.polish: the feasible ends of M brackets [bad, good] (one line each: a0, a1, kappa
 * M x F, r00, r01, r11 M) — the numpy loop's iterations row by row; good (M) in, the
 * polished ends out. */
int dmgrasp_lines_polish(long long M, long long F, long long steps, double t_tol,
                         const double *a0, const double *a1, const double *kappa,
                         const double *r00, const double *r01, const double *r11,
                         const double *bad_in, double *good_io) {
  for (long long i = 0; i < M; ++i) {
    line_t ln = line_of(i, F, a0, a1, kappa, r00, r01, r11);
    good_io[i] = polish_one(&ln, bad_in[i], good_io[i], steps, t_tol);
  }
  return 0;
}


static int cmp_double(const void *x, const void *y) {
  double a = *(const double *)x, b = *(const double *)y;
  return a < b ? -1 : a > b ? 1 : 0;
}

/* Lines.breakpoints of one line: lo, hi and the real zeros in [lo, hi] of s^2 and of every
 * face's (a0 + a1 t)^2 - kappa^2 s^2, sorted (the numpy expressions in their order), into
 * out (2F + 4); returns how many (the rest NaN). */
static long long breakpoints_one(const line_t *ln, double lo, double hi, double *out) {
  const double *A0 = ln->A0, *A1 = ln->A1, *K = ln->K;
  long long F = ln->F;
  double r00 = ln->r00, r01 = ln->r01, r11 = ln->r11;
  long long n = 0, nan_lo = !(lo == lo), nan_hi = !(hi == hi);
  if (!nan_lo) out[n++] = lo;
  for (long long f = -1; f < F; ++f) {
    double qa, qb, qc;
    if (f < 0) {
      qa = r11, qb = 2 * r01, qc = r00 - 1;
    } else {
      double k2 = K[f] * K[f];
      qa = A1[f] * A1[f] + k2 * r11;
      qb = 2 * A0[f] * A1[f] + 2 * k2 * r01;
      qc = A0[f] * A0[f] - k2 * (1 - r00);
    }
    double disc = qb * qb - 4 * qa * qc;
    double sq = sqrt(disc > 0 ? disc : 0.0);
    int lin = fabs(qa) <= 1e-300;
    double r[2];
    r[0] = lin ? -qc / qb : (-qb - sq) / (2 * qa);
    r[1] = lin ? NAN : (-qb + sq) / (2 * qa);
    for (int j = 0; j < 2; ++j) {
      double x = r[j];
      if (disc < 0 || !isfinite(x) || x < lo || x > hi) continue;
      out[n++] = x;
    }
  }
  if (!nan_hi) out[n++] = hi;
  if (n <= 24) { /* insertion sort: few candidates (planar hands) */
    for (long long i = 1; i < n; ++i) {
      double v = out[i];
      long long j = i - 1;
      while (j >= 0 && out[j] > v) { out[j + 1] = out[j]; --j; }
      out[j + 1] = v;
    }
  } else {
    qsort(out, (size_t)n, sizeof(double), cmp_double);
  }
  for (long long i = n; i < 2 * F + 4; ++i) out[i] = NAN;
  return n;
}

/* what a pass over lines does with each line's breakpoints, and where it writes */
typedef struct {
  long long steps; /* evaluations of a polish */
  double t_tol;    /* its relative bracket width */
  double *left, *right, *valid, *count; /* intervals (n_lines x (2F + 3), n_lines) */
  double *out;                          /* smallest (n_lines) */
} scan_t;

typedef void (*visit_t)(const line_t *ln, long long l, const double *c, long long n,
                        long long B, const scan_t *sc);

/* every line's sorted breakpoints (breakpoints_one: n of them in c, B = 2F + 4 slots),
 * handed to `visit` line by line */
static int each_line(long long n_lines, long long F, const double *a0, const double *a1,
                     const double *kappa, const double *r00, const double *r01,
                     const double *r11, const double *lo, const double *hi, visit_t visit,
                     const scan_t *sc) {
  long long B = 2 * F + 4;
  double *c = (double *)malloc(sizeof(double) * (size_t)B);
  if (c == NULL) return 1;
  for (long long l = 0; l < n_lines; ++l) {
    line_t ln = line_of(l, F, a0, a1, kappa, r00, r01, r11);
    visit(&ln, l, c, breakpoints_one(&ln, lo[l], hi[l], c), B, sc);
  }
  free(c);
  return 0;
}

/* the feasible segments of one line (see dmgrasp_lines_intervals) */
static void intervals_visit(const line_t *ln, long long l, const double *c, long long n,
                            long long B, const scan_t *sc) {
  sc->count[l] = (double)n;
  double *L = sc->left + l * (B - 1), *R = sc->right + l * (B - 1);
  double *V = sc->valid + l * (B - 1);
  for (long long j = 0; j < B - 1; ++j) {
    L[j] = R[j] = NAN;
    V[j] = 0.0;
    if (j + 1 >= n || !isfinite(c[j]) || !isfinite(c[j + 1])) continue;
    double a = c[j], b = c[j + 1], mid = 0.5 * (a + b);
    if (!feasible_at(ln, mid)) continue;
    V[j] = 1.0;
    L[j] = feasible_at(ln, a) ? a : polish_one(ln, a, mid, sc->steps, sc->t_tol);
    R[j] = feasible_at(ln, b) ? b : polish_one(ln, b, mid, sc->steps, sc->t_tol);
  }
}

/* the smallest feasible parameter of one line (see dmgrasp_lines_smallest) */
static void smallest_visit(const line_t *ln, long long l, const double *c, long long n,
                           long long B, const scan_t *sc) {
  (void)B;
  sc->out[l] = NAN;
  for (long long j = 0; j < n; ++j) {
    if (isfinite(c[j]) && feasible_at(ln, c[j])) {
      sc->out[l] = c[j];
      return;
    }
    if (j + 1 < n && isfinite(c[j]) && isfinite(c[j + 1])) {
      double mid = 0.5 * (c[j] + c[j + 1]);
      if (feasible_at(ln, mid)) {
        sc->out[l] = polish_one(ln, c[j], mid, sc->steps, sc->t_tol);
        return;
      }
    }
  }
}

/* Lines.intervals for n_lines lines (a0, a1, kappa n_lines x F; r00, r01, r11, lo, hi
 * n_lines): per line up to 2F + 3 segments between consecutive breakpoints, those whose
 * midpoint is feasible with their ends (each polished toward the midpoint where it is not
 * feasible itself, `steps` evaluations) in left, right and valid (1/0) (n_lines x
 * (2F + 3), NaN ends elsewhere); count (n_lines): the breakpoints of each line. */
int dmgrasp_lines_intervals(long long n_lines, long long F, long long steps, double t_tol,
                            const double *a0, const double *a1, const double *kappa,
                            const double *r00, const double *r01, const double *r11,
                            const double *lo, const double *hi, double *left,
                            double *right, double *valid, double *count) {
  scan_t sc = {steps, t_tol, left, right, valid, count, NULL};
  return each_line(n_lines, F, a0, a1, kappa, r00, r01, r11, lo, hi, intervals_visit, &sc);
}

/* Lines.smallest_feasible for n_lines lines: the first feasible breakpoint, or the
 * polished start of the first feasible segment before it (`steps` evaluations), NaN where
 * none (out, n_lines). */
int dmgrasp_lines_smallest(long long n_lines, long long F, long long steps, double t_tol,
                           const double *a0, const double *a1, const double *kappa,
                           const double *r00, const double *r01, const double *r11,
                           const double *lo, const double *hi, double *out) {
  scan_t sc = {steps, t_tol, NULL, NULL, NULL, NULL, out};
  return each_line(n_lines, F, a0, a1, kappa, r00, r01, r11, lo, hi, smallest_visit, &sc);
}

/* Lines.interval_starts (planner/search/lines.py, its numpy path the twin): per
 * configuration (n_cfg of them, L lines each, rows of the arrays above line by line) the
 * lines' feasible segments as dmgrasp_lines_intervals finds them, then per line the
 * segments' midpoints, then their left ends, packed to the front: the points O + t V
 * (P, n_cfg x W x k; O, V the lines' origins and steps, n_cfg L x k) and their margins
 * (M, n_cfg x W); count (n_cfg) how many; W = L (4F + 6).  Returns 1 when memory could not
 * be had. */
int dmgrasp_lines_starts(long long n_cfg, long long L, long long F, long long k,
                         long long steps, double t_tol, const double *a0, const double *a1,
                         const double *kappa, const double *r00, const double *r01,
                         const double *r11, const double *lo, const double *hi,
                         const double *O, const double *V, double *P, double *M,
                         double *count) {
  long long B = 2 * F + 4, W = L * 2 * (B - 1);
  double *buf = (double *)malloc(sizeof(double) * (size_t)(B + 3 * (B - 1) + 1));
  if (buf == NULL) return 1;
  double *c = buf, *left = c + B, *right = left + (B - 1), *valid = right + (B - 1);
  double *cnt = valid + (B - 1);
  for (long long r = 0; r < n_cfg; ++r) {
    long long at = 0;
    double *Pr = P + r * W * k, *Mr = M + r * W;
    for (long long q = 0; q < L; ++q) {
      long long l = r * L + q;
      line_t ln = line_of(l, F, a0, a1, kappa, r00, r01, r11);
      scan_t sc = {steps, t_tol, left, right, valid, cnt, NULL};
      intervals_visit(&ln, 0, c, breakpoints_one(&ln, lo[l], hi[l], c), B, &sc);
      for (int ends = 0; ends < 2; ++ends) /* the midpoints, then the left ends */
        for (long long j = 0; j < B - 1; ++j) {
          if (!(valid[j] > 0)) continue;
          double t = ends ? left[j] : 0.5 * (left[j] + right[j]);
          for (long long i = 0; i < k; ++i) Pr[at * k + i] = O[l * k + i] + t * V[l * k + i];
          Mr[at++] = margin_at(&ln, t);
        }
    }
    count[r] = (double)at;
  }
  free(buf);
  return 0;
}
