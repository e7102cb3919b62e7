/* The results' independent exact test of circular friction cones, compiled
 * (planner/dynamics/friction/spatial.py: checked_spatial_margins; its numpy twin is
 * spatial_margins, the companion-matrix form).
 *
 * Per contact (the centre c, Gram matrix G = L L', unit normal n, mu): the local frame
 * (n, t1, t2) of friction.tangent_basis, the weights w of Q(phi) = a(phi)' G a(phi), the
 * stationarity polynomial 4 (c1 sin phi - c2 cos phi)^2 Q - Q'^2 sampled at 16 angles and
 * mapped to its coefficients in t = tan(phi/2) (degree 8, scaled to a largest coefficient
 * of 1, the leading one kept away from 0 by 1e-12 as numpy's companion matrix is built),
 * then ALL EIGHT complex roots of it by Aberth's simultaneous iteration -- not the real-root
 * isolation in the Bernstein basis of cone.c, the searches' own test, so that a result is
 * checked by another method than the one that found it.  The candidates are the real
 * parts of the roots (as angles 2 atan(re z)), the minimizer of the linear part and the 24
 * fixed angles; the margin is min h over them / sqrt(1 + mu^2).  The constant maps (the
 * 16 samples' rows, the discrete Fourier transform and half-angle map, the fixed angles)
 * come from Python, the same arrays numpy uses.  The two forms agree to rounding at the
 * minimum (a root error e moves h by O(e^2) there).  NaN where an input is not finite or
 * the iteration did not converge in 500 sweeps: the caller tests those contacts in numpy. */

#include <float.h>
#include <math.h>

typedef long long ll;

/* the layout of the constant maps: Q16 (6 x 16), DQ16 (6 x 16), LIN16 (2 x 16), TO_T
 * (16 x 9), Q_FIXED (6 x 24), CO_FIXED (24), SI_FIXED (24), row-major */
enum { O_Q = 0, O_DQ = 96, O_LIN = 192, O_T = 224, O_QF = 368, O_CO = 512, O_SI = 536 };

static double eval_q(const double *w, double co, double si) {
  return w[0] + w[1] * co + w[2] * si + w[3] * co * co + w[4] * co * si + w[5] * si * si;
}

/* complex numbers as pairs, the products and quotients written out (C's complex type
 * calls the library's NaN-careful multiply and divide: five times slower here) */
typedef struct {
  double re, im;
} cplx;

static cplx c_mul(cplx a, cplx b) { return (cplx){a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re}; }

static cplx c_div(cplx a, cplx b) {
  double d = b.re * b.re + b.im * b.im;
  return (cplx){(a.re * b.re + a.im * b.im) / d, (a.im * b.re - a.re * b.im) / d};
}

/* the roots z (8) of the monic z^8 + a[7] z^7 + ... + a[0] by Aberth's iteration from
 * points on a circle of Fujiwara's bound on their size; 1 when every root converged: its
 * step below rounding of max(|z|, 1) (an angle 2 atan t moves by at most twice the error
 * in t), or the polynomial there at the level of its own rounding */
static int aberth_roots(const double *a, cplx *z) {
  double r = 0.0;
  for (int j = 1; j <= 8; ++j) {
    double v = fabs(a[8 - j]) / (j == 8 ? 2.0 : 1.0);
    r = fmax(r, pow(v, 1.0 / j));
  }
  r = 2.0 * r;
  if (!(r > 0) || !isfinite(r)) r = 1.0;
  /* the start points' directions (cos, sin of 2 pi k / 8 + 0.4: off the real axis, whose
   * symmetry would keep conjugate pairs from separating), constants: no state to share */
  static const double circle[8][2] = {
      {0.9210609940028851, 0.3894183423086505},   {0.37592812418099114, 0.926648825310733},
      {-0.38941834230865036, 0.9210609940028851}, {-0.9266488253107329, 0.3759281241809912},
      {-0.9210609940028852, -0.3894183423086503}, {-0.37592812418099086, -0.9266488253107331},
      {0.38941834230865063, -0.921060994002885},  {0.9266488253107331, -0.3759281241809909}};
  for (int k = 0; k < 8; ++k) z[k] = (cplx){r * circle[k][0], r * circle[k][1]};
  int done[8] = {0}, n_done = 0;
  for (int it = 0; it < 500 && n_done < 8; ++it)
    for (int k = 0; k < 8; ++k) {
      if (done[k]) continue;
      cplx x = z[k], p = {1.0, 0.0}, dp = {0.0, 0.0};
      double ax = sqrt(x.re * x.re + x.im * x.im), bound = 1.0; /* sum |a_i| |x|^i */
      for (int i = 7; i >= 0; --i) {
        dp = c_mul(dp, x);
        dp.re += p.re, dp.im += p.im;
        p = c_mul(p, x);
        p.re += a[i];
        bound = bound * ax + fabs(a[i]);
      }
      /* p(x) at the level of its own rounding: x is a root as far as it can be computed
       * (a multiple root's steps would wander at the square root of that level) */
      double level = 16 * DBL_EPSILON * bound; /* (Horner's rounding of p there) */
      if (p.re * p.re + p.im * p.im <= level * level) {
        done[k] = 1, ++n_done;
        continue;
      }
      cplx ratio = c_div(p, dp), s = {0.0, 0.0};
      for (int j = 0; j < 8; ++j)
        if (j != k) {
          double dr = x.re - z[j].re, di = x.im - z[j].im, d = dr * dr + di * di;
          s.re += dr / d, s.im -= di / d;
        }
      cplx rs = c_mul(ratio, s);
      cplx step = c_div(ratio, (cplx){1.0 - rs.re, -rs.im});
      if (!isfinite(step.re) || !isfinite(step.im)) step = ratio;
      if (!isfinite(step.re) || !isfinite(step.im)) { /* p' = 0 here: a nudge */
        step = (cplx){1e-8 * fmax(fabs(x.re), 1.0), 1e-8 * fmax(fabs(x.im), 1.0)};
      }
      z[k].re = x.re - step.re, z[k].im = x.im - step.im;
      double size = fmax(z[k].re * z[k].re + z[k].im * z[k].im, 1.0);
      if (step.re * step.re + step.im * step.im <= 1e-30 * size) done[k] = 1, ++n_done;
    }
  return n_done == 8;
}

/* the exact margin of one contact [units of c] */
static double check_margin(const double *c, const double *G, const double *nv, double mu,
                           const double *maps) {
  /* the tangent basis: t1 = n x (the axis of the smallest |n_i|, the first of equals),
   * normalized; t2 = n x t1 */
  int am = 0;
  for (int i = 1; i < 3; ++i)
    if (fabs(nv[i]) < fabs(nv[am])) am = i;
  double ax[3] = {0.0, 0.0, 0.0}, t1[3], t2[3];
  ax[am] = 1.0;
  for (int j = 0; j < 3; ++j) t1[j] = nv[(j + 1) % 3] * ax[(j + 2) % 3] - nv[(j + 2) % 3] * ax[(j + 1) % 3];
  double nt = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
  for (int j = 0; j < 3; ++j) t1[j] /= nt;
  for (int j = 0; j < 3; ++j) t2[j] = nv[(j + 1) % 3] * t1[(j + 2) % 3] - nv[(j + 2) % 3] * t1[(j + 1) % 3];
  const double *B[3] = {nv, t1, t2};
  double cl[3], Gl[9];
  for (int r = 0; r < 3; ++r) {
    cl[r] = B[r][0] * c[0] + B[r][1] * c[1] + B[r][2] * c[2];
    for (int q = 0; q < 3; ++q) {
      double v = 0.0;
      for (int i = 0; i < 3; ++i) {
        double row = 0.0;
        for (int j = 0; j < 3; ++j) row += G[i * 3 + j] * B[q][j];
        v += B[r][i] * row;
      }
      Gl[r * 3 + q] = v;
    }
  }
  double w[6] = {mu * mu * Gl[0], -2 * mu * Gl[1], -2 * mu * Gl[2], Gl[4], 2 * Gl[5], Gl[8]};
  double y[16], coef[9] = {0};
  for (int j = 0; j < 16; ++j) {
    double q = 0.0, dq = 0.0;
    for (int i = 0; i < 6; ++i) {
      q += w[i] * maps[O_Q + i * 16 + j];
      dq += w[i] * maps[O_DQ + i * 16 + j];
    }
    double lin = cl[1] * maps[O_LIN + j] + cl[2] * maps[O_LIN + 16 + j];
    y[j] = 4 * lin * lin * q - dq * dq;
  }
  for (int d = 0; d < 9; ++d)
    for (int j = 0; j < 16; ++j) coef[d] += y[j] * maps[O_T + j * 9 + d];
  double scale = 0.0;
  for (int d = 0; d < 9; ++d) scale = fmax(scale, fabs(coef[d]));
  int finite = isfinite(scale) && isfinite(mu);
  for (int i = 0; i < 3; ++i) finite &= isfinite(cl[i]);
  for (int i = 0; i < 6; ++i) finite &= isfinite(w[i]);
  if (!finite) return NAN;
  if (scale > 0)
    for (int d = 0; d < 9; ++d) coef[d] /= scale;
  double lead = coef[8];
  if (fabs(lead) < 1e-12) lead = lead < 0 ? -1e-12 : 1e-12;
  double a[8];
  for (int i = 0; i < 8; ++i) a[i] = coef[i] / lead;
  cplx z[8];
  if (!aberth_roots(a, z)) return NAN; /* not decided here: the caller's numpy form decides */
  double base = mu * cl[0], best = INFINITY;
  for (int k = 0; k < 9; ++k) {
    double phi = k < 8 ? 2 * atan(z[k].re) : atan2(cl[2], cl[1]);
    double co = cos(phi), si = sin(phi);
    double h = base - cl[1] * co - cl[2] * si - sqrt(fmax(eval_q(w, co, si), 0.0));
    best = isnan(h) || isnan(best) ? NAN : fmin(best, h);
  }
  for (int j = 0; j < 24; ++j) {
    double co = maps[O_CO + j], si = maps[O_SI + j];
    double q = 0.0;
    for (int i = 0; i < 6; ++i) q += w[i] * maps[O_QF + i * 24 + j];
    double h = base - cl[1] * co - cl[2] * si - sqrt(fmax(q, 0.0));
    best = isnan(h) || isnan(best) ? NAN : fmin(best, h);
  }
  return best / sqrt(1 + mu * mu);
}

/* m contacts: C (m x 3), G (m x 3 x 3), Nrm (m x 3), Mu (m), the constant maps -> out (m) */
int dmgrasp_check_margins(ll m, const double *C, const double *G, const double *Nrm,
                          const double *Mu, const double *maps, double *out) {
  for (ll r = 0; r < m; ++r)
    out[r] = check_margin(C + 3 * r, G + 9 * r, Nrm + 3 * r, Mu[r], maps);
  return 0;
}
