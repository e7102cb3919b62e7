/* The smallest face margin along lines (planner/search/lines.py, Lines.margin), in C.
 *
 * For line j of configuration n and parameter t: s^2 = 1 - (r00 + 2 t r01 + t^2 r11) and
 * min over the faces f of a0_f + a1_f t - kappa_f s (s = sqrt(max(s^2, 0))), -inf where
 * s^2 < 0.  Arrays: a0, a1, kappa (lines x faces), r00, r01, r11 (lines), t (lines x T),
 * out (lines x T); a line is one (configuration, line) pair, row-major.
 * And Lines.polish (below).
 */

#include <math.h>

int dmgrasp_lines_margin(long long n_lines, long long n_faces, long long n_t,
                         const double *a0, const double *a1, const double *kappa,
                         const double *r00, const double *r01, const double *r11,
                         const double *t, double *out) {
  for (long long l = 0; l < n_lines; ++l) {
    const double *A0 = a0 + l * n_faces, *A1 = a1 + l * n_faces, *K = kappa + l * n_faces;
    for (long long j = 0; j < n_t; ++j) {
      double tj = t[l * n_t + j];
      double s2 = 1.0 - (r00[l] + 2 * tj * r01[l] + tj * tj * r11[l]);
      double s = sqrt(s2 > 0 ? s2 : 0.0), m = INFINITY;
      for (long long f = 0; f < n_faces; ++f) {
        double g = A1[f] * tj + A0[f] - K[f] * s;
        if (g < m || isnan(g)) m = g; /* a NaN face keeps NaN, as numpy's minimum does */
        if (isnan(m)) break;
      }
      out[l * n_t + j] = s2 >= 0 ? m : -INFINITY;
    }
  }
  return 0;
}

static double margin_at(const double *A0, const double *A1, const double *K, long long F,
                        double r00, double r01, double r11, double t) {
  double s2 = 1.0 - (r00 + 2 * t * r01 + t * t * r11);
  double s = sqrt(s2 > 0 ? s2 : 0.0), m = INFINITY;
  for (long long f = 0; f < F; ++f) {
    double g = A0[f] + A1[f] * t - K[f] * s;
    if (g < m || isnan(g)) m = g; /* NaN propagates, as in numpy's min */
    if (isnan(m)) break;
  }
  return s2 >= 0 ? m : -INFINITY;
}

/* Lines.polish: the feasible ends of M brackets [bad, good] (one line each: a0, a1, kappa
 * M x F, r00, r01, r11 M) by regula falsi with the Illinois modification, at most `steps`
 * evaluations each, to a relative width t_tol — the numpy loop's iterations row by row;
 * good (M) in, the polished ends out. */
int dmgrasp_lines_polish(long long M, long long F, long long steps, double t_tol,
                         const double *a0, const double *a1, const double *kappa,
                         const double *r00, const double *r01, const double *r11,
                         const double *bad_in, double *good_io) {
  for (long long i = 0; i < M; ++i) {
    const double *A0 = a0 + i * F, *A1 = a1 + i * F, *K = kappa + i * F;
    double bad = bad_in[i], good = good_io[i];
    double fb = margin_at(A0, A1, K, F, r00[i], r01[i], r11[i], bad);
    double fg = margin_at(A0, A1, K, F, r00[i], r01[i], r11[i], good);
    if (!isfinite(fb)) fb = -1.0;
    int side = 0;
    for (long long it = 0; it < steps; ++it) {
      if (!(fabs(good - bad) > t_tol * fmax(1.0, fabs(good)))) break;
      double x = good - fg * (good - bad) / (fg - fb);
      if (!(isfinite(x) && (x - bad) * (x - good) < 0)) x = 0.5 * (bad + good);
      double fx = margin_at(A0, A1, K, F, r00[i], r01[i], r11[i], x);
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
    good_io[i] = good;
  }
  return 0;
}
