/* The smallest face margin along lines (planner/search/lines.py, Lines.margin), in C.
 *
 * For line j of configuration n and parameter t: s^2 = 1 - (r00 + 2 t r01 + t^2 r11) and
 * min over the faces f of a0_f + a1_f t - kappa_f s (s = sqrt(max(s^2, 0))), -inf where
 * s^2 < 0.  Arrays: a0, a1, kappa (lines x faces), r00, r01, r11 (lines), t (lines x T),
 * out (lines x T); a line is one (configuration, line) pair, row-major.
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
        if (g < m) m = g;
      }
      out[l * n_t + j] = s2 >= 0 ? m : -INFINITY;
    }
  }
  return 0;
}
