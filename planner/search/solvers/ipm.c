/* The interior-point loop of planner/search/solvers/ipm.py, one problem at a time, in C.
 *
 * The same algorithm, step for step, as the numpy loop there (its module docstring gives
 * the method; the constants come from Python): the numpy loop vectorizes over the
 * problems of a batch, this loop runs each problem to its end with the CasADi-generated
 * kernels FG (x, p -> J, g) and DER (x, p, lam -> J, g, dJ, Jg, H) called through the
 * pointers Python passes — no numpy temporaries per iteration.  They follow CasADi's
 * calling convention of generated code (the functions of the kernels' own compiled
 * libraries, or Python callbacks into CasADi's virtual machine while those compile), so
 * this library is one for every problem structure.  Dense linear algebra: cyclic
 * Jacobi for the eigenvalues of the condensed matrix (inertia correction), Gaussian
 * elimination with partial pivoting for the step (LAPACK's gesv does the same).  The
 * tangency hooks of spatial point contacts (planner/search/tangency.py) are the exact cone
 * test of planner/dynamics/friction/cone.c (declared in cone.h), called through pointers
 * into its own library too: this loop compiles alone, in about a second.
 */

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <stdint.h>

#include "cone.h"
#include "kernels.h"

typedef struct {
  ll nx, ng, np, nc;
  ll n_lo, n_up, n_xlo, n_xup;
  const ll *ilo, *iup, *jlo, *jup;
  const double *lbg, *ubg;
  double mu0, tol, kappa_sigma, reset_below;
  ll max_iter, n_backtrack, n_tiny, n_stall;
  double tiny;
} ipm_problem;


/* the hooks of cone.h, from the library of cone.c */
static int (*cone_accept_fn)(const cone_layout *, const double *, const double *);
static int (*cone_refresh_fn)(const cone_layout *, const double *, double *, int);

/* c(x) >= 0: [g[ilo] - lbg, ubg - g[iup], x[jlo] - lbx, ubx - x[jup]] */
static void rows_c(const ipm_problem *q, const double *x, const double *g, const double *lbx,
                   const double *ubx, double *c) {
  ll r = 0;
  for (ll i = 0; i < q->n_lo; ++i) c[r++] = g[q->ilo[i]] - q->lbg[q->ilo[i]];
  for (ll i = 0; i < q->n_up; ++i) c[r++] = q->ubg[q->iup[i]] - g[q->iup[i]];
  for (ll i = 0; i < q->n_xlo; ++i) c[r++] = x[q->jlo[i]] - lbx[q->jlo[i]];
  for (ll i = 0; i < q->n_xup; ++i) c[r++] = ubx[q->jup[i]] - x[q->jup[i]];
}

/* A = dc/dx (nc x nx, row-major) from Jg (ng x nx, column-major as CasADi stores it) */
static void rows_A(const ipm_problem *q, const double *Jg, double *A) {
  ll nx = q->nx, ng = q->ng, r = 0;
  memset(A, 0, sizeof(double) * q->nc * nx);
  for (ll i = 0; i < q->n_lo; ++i, ++r)
    for (ll j = 0; j < nx; ++j) A[r * nx + j] = Jg[j * ng + q->ilo[i]];
  for (ll i = 0; i < q->n_up; ++i, ++r)
    for (ll j = 0; j < nx; ++j) A[r * nx + j] = -Jg[j * ng + q->iup[i]];
  for (ll i = 0; i < q->n_xlo; ++i, ++r) A[r * nx + q->jlo[i]] = 1.0;
  for (ll i = 0; i < q->n_xup; ++i, ++r) A[r * nx + q->jup[i]] = -1.0;
}

static void lam_of_z(const ipm_problem *q, const double *z, double *lam) {
  memset(lam, 0, sizeof(double) * q->ng);
  for (ll i = 0; i < q->n_lo; ++i) lam[q->ilo[i]] -= z[i];
  for (ll i = 0; i < q->n_up; ++i) lam[q->iup[i]] += z[q->n_lo + i];
}

/* the multipliers of the variable bounds (CasADi's convention, _Rows.lam_x of ipm.py) */
static void lam_x_of_z(const ipm_problem *q, const double *z, double *lam) {
  const double *zx = z + q->n_lo + q->n_up;
  memset(lam, 0, sizeof(double) * q->nx);
  for (ll i = 0; i < q->n_xlo; ++i) lam[q->jlo[i]] -= zx[i];
  for (ll i = 0; i < q->n_xup; ++i) lam[q->jup[i]] += zx[q->n_xlo + i];
}

static int all_positive(const double *c, ll n) {
  for (ll i = 0; i < n; ++i)
    if (!(c[i] > 0)) return 0;
  return 1;
}

/* smallest eigenvalue and largest |eigenvalue| of the symmetric n x n matrix S (copied) */
static void eig_range(const double *S, ll n, double *work, double *ev_min, double *ev_abs) {
  double *a = work;
  memcpy(a, S, sizeof(double) * n * n);
  for (int sweep = 0; sweep < 60; ++sweep) {
    double off = 0.0;
    for (ll i = 0; i < n; ++i)
      for (ll j = i + 1; j < n; ++j) off += fabs(a[i * n + j]);
    if (off == 0.0) break;
    for (ll p = 0; p < n - 1; ++p)
      for (ll r = p + 1; r < n; ++r) {
        double apr = a[p * n + r];
        if (apr == 0.0) continue;
        /* negligible against both diagonal entries: zero (the cyclic Jacobi threshold of
         * Numerical Recipes; the eigenvalues move by far less than their rounding) */
        double g = 100.0 * fabs(apr);
        if (fabs(a[p * n + p]) + g == fabs(a[p * n + p]) &&
            fabs(a[r * n + r]) + g == fabs(a[r * n + r])) {
          a[p * n + r] = a[r * n + p] = 0.0;
          continue;
        }
        double theta = (a[r * n + r] - a[p * n + p]) / (2.0 * apr);
        double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
        double cs = 1.0 / sqrt(t * t + 1.0), sn = t * cs;
        for (ll k = 0; k < n; ++k) { /* rows p, r */
          double akp = a[p * n + k], akr = a[r * n + k];
          a[p * n + k] = cs * akp - sn * akr;
          a[r * n + k] = sn * akp + cs * akr;
        }
        for (ll k = 0; k < n; ++k) { /* columns p, r */
          double akp = a[k * n + p], akr = a[k * n + r];
          a[k * n + p] = cs * akp - sn * akr;
          a[k * n + r] = sn * akp + cs * akr;
        }
      }
  }
  double lo = INFINITY, ab = 0.0;
  for (ll i = 0; i < n; ++i) {
    double d = a[i * n + i];
    if (d < lo) lo = d;
    if (fabs(d) > ab) ab = fabs(d);
  }
  *ev_min = lo;
  *ev_abs = ab;
}

/* whether S - theta I (n x n, symmetric) has a Cholesky factor (work: n x n) */
static int cholesky_ok(const double *S, ll n, double theta, double *L) {
  for (ll j = 0; j < n; ++j) {
    double d = S[j * n + j] - theta;
    for (ll k = 0; k < j; ++k) d -= L[j * n + k] * L[j * n + k];
    if (!(d > 0)) return 0;
    d = sqrt(d);
    L[j * n + j] = d;
    for (ll i = j + 1; i < n; ++i) {
      double v = S[i * n + j];
      for (ll k = 0; k < j; ++k) v -= L[i * n + k] * L[j * n + k];
      L[i * n + j] = v / d;
    }
  }
  return 1;
}

/* solve M y = b (n x n, row-major, overwritten) by partial pivoting; y overwrites b */
static int lu_solve(double *M, double *b, ll n) {
  for (ll k = 0; k < n; ++k) {
    ll piv = k;
    double best = fabs(M[k * n + k]);
    for (ll i = k + 1; i < n; ++i)
      if (fabs(M[i * n + k]) > best) best = fabs(M[i * n + k]), piv = i;
    if (best == 0.0) return 1;
    if (piv != k) {
      for (ll j = 0; j < n; ++j) {
        double t = M[k * n + j]; M[k * n + j] = M[piv * n + j]; M[piv * n + j] = t;
      }
      double t = b[k]; b[k] = b[piv]; b[piv] = t;
    }
    for (ll i = k + 1; i < n; ++i) {
      double l = M[i * n + k] / M[k * n + k];
      if (l == 0.0) continue;
      for (ll j = k; j < n; ++j) M[i * n + j] -= l * M[k * n + j];
      b[i] -= l * b[k];
    }
  }
  for (ll k = n - 1; k >= 0; --k) {
    double s = b[k];
    for (ll j = k + 1; j < n; ++j) s -= M[k * n + j] * b[j];
    b[k] = s / M[k * n + k];
  }
  return 0;
}

static void call_fg(kernel_mem *m, const double *x, const double *p, double *J, double *g) {
  m->arg[0] = x; m->arg[1] = p;
  m->res[0] = J; m->res[1] = g;
  m->fn(m->arg, m->res, m->iw, m->w, 0);
}

static double barrier(double J, double mu, const double *c, ll nc) {
  double s = 0.0;
  for (ll i = 0; i < nc; ++i) s += log(c[i]);
  return J - mu * s;
}

/* one problem from x (overwritten with the end point); z (nc) the duals at the end */
static void solve_one(const ipm_problem *q, kernel_mem *mf, kernel_mem *md, double *x,
                      double *p, const double *lbx, const double *ubx, double *z,
                      ll *conv, ll *iters, double *buf, const cone_layout *hooks) {
  ll nx = q->nx, ng = q->ng, nc = q->nc;
  double *g = buf, *dJ = g + ng, *Jg = dJ + nx, *H = Jg + ng * nx, *lam = H + nx * nx;
  double *c = lam + ng, *A = c + nc, *rd = A + nc * nx, *K = rd + nx, *Kw = K + nx * nx;
  double *gphi = Kw + nx * nx, *dx = gphi + nx, *dz = dx + nx, *dc = dz + nc;
  double *xt = dc + nc, *ct = xt + nx, *Sig = ct + nc, *pt = Sig + nc; /* pt: np */
  double J, Jt, mu = q->mu0;
  *conv = 0;
  *iters = 0;
  memset(z, 0, sizeof(double) * nc);
  call_fg(mf, x, p, &J, g);
  rows_c(q, x, g, lbx, ubx, c);
  for (ll i = 0; i < nc; ++i)
    if (!(c[i] > 0) || !isfinite(c[i])) return; /* not strictly inside: unchanged */
  for (ll i = 0; i < nc; ++i) z[i] = mu / c[i];
  double nc1 = nc > 1 ? (double)nc : 1.0;
  ll n_tiny = 0; /* consecutive steps accepted below TINY of the boundary step */
  ll n_same = 0; /* consecutive iterations without a barrier update */
  for (ll it = 0; it <= q->max_iter; ++it) {
    lam_of_z(q, z, lam);
    md->arg[0] = x; md->arg[1] = p; md->arg[2] = lam;
    md->res[0] = &J; md->res[1] = g; md->res[2] = dJ; md->res[3] = Jg; md->res[4] = H;
    md->fn(md->arg, md->res, md->iw, md->w, 0);
    rows_c(q, x, g, lbx, ubx, c);
    rows_A(q, Jg, A);
    double zs = 0.0, err_d = 0.0, ecz = 0.0;
    int finite = 1;
    for (ll i = 0; i < nc; ++i) zs += fabs(z[i]);
    double sd = fmax(100.0, zs / nc1) / 100.0;
    for (ll j = 0; j < nx; ++j) {
      double s = dJ[j];
      for (ll i = 0; i < nc; ++i) s -= A[i * nx + j] * z[i];
      rd[j] = s;
      finite &= isfinite(s);
      err_d = fmax(err_d, fabs(s));
    }
    err_d /= sd;
    for (ll i = 0; i < nc; ++i) {
      double v = fabs(c[i] * z[i]);
      finite &= isfinite(v);
      ecz = fmax(ecz, v);
    }
    double err0 = fmax(err_d, ecz / sd);
    int ok = finite && isfinite(err0);
    int done = ok && err0 <= q->tol;
    *conv = done;
    *iters = it;
    double mu_before = mu;
    for (int u = 0; u < 8; ++u) { /* barrier updates while the barrier problem is solved */
      double em = 0.0;
      for (ll i = 0; i < nc; ++i) {
        double v = fabs(c[i] * z[i] - mu);
        if (!(v <= em)) em = v;
      }
      double err_mu = fmax(err_d, em / sd);
      if (!(err_mu <= 10.0 * mu && mu > q->tol / 10)) break;
      mu = fmax(q->tol / 10, fmin(0.2 * mu, pow(mu, 1.5)));
    }
    if (it == q->max_iter || !ok || done) return;
    n_same = mu == mu_before ? n_same + 1 : 0;
    if (n_same >= q->n_stall) return; /* the barrier problem is not solved: stop */
    /* condensed Newton matrix K = H + A' diag(z/c) A, symmetrized, inertia-corrected */
    for (ll i = 0; i < nc; ++i) Sig[i] = z[i] / c[i];
    for (ll a = 0; a < nx; ++a)
      for (ll b = 0; b < nx; ++b) {
        double s = H[b * nx + a]; /* column-major */
        for (ll i = 0; i < nc; ++i) s += A[i * nx + a] * Sig[i] * A[i * nx + b];
        K[a * nx + b] = s;
      }
    for (ll a = 0; a < nx; ++a)
      for (ll b = a + 1; b < nx; ++b) {
        double s = 0.5 * (K[a * nx + b] + K[b * nx + a]);
        K[a * nx + b] = K[b * nx + a] = s;
      }
    /* the numpy loop's rule: shift by -ev_min + 1e-12 scale when ev_min < 1e-13 scale,
     * scale = max(1, max |ev|).  When K - theta I, theta = 1e-13 max(1, |K|_F) >= 1e-13
     * scale, has a Cholesky factor, ev_min > theta and there is no shift: the same decision
     * without the eigenvalues, which only the other case computes */
    double shift = 0.0, frob = 0.0;
    for (ll a = 0; a < nx * nx; ++a) frob += K[a] * K[a];
    double theta = 1e-13 * fmax(1.0, sqrt(frob));
    if (!cholesky_ok(K, nx, theta, Kw)) {
      double ev_min, ev_abs;
      eig_range(K, nx, Kw, &ev_min, &ev_abs);
      double scale = fmax(1.0, ev_abs);
      shift = ev_min < 1e-13 * scale ? -ev_min + 1e-12 * scale : 0.0;
    }
    for (ll a = 0; a < nx; ++a) K[a * nx + a] += shift;
    for (ll j = 0; j < nx; ++j) {
      double s = dJ[j];
      for (ll i = 0; i < nc; ++i) s -= A[i * nx + j] * (mu / c[i]);
      gphi[j] = s;
      dx[j] = -s;
    }
    memcpy(Kw, K, sizeof(double) * nx * nx);
    if (lu_solve(Kw, dx, nx)) return; /* singular even after the shift: stop */
    double tau = fmax(0.99, 1.0 - mu), ad = INFINITY, ap = INFINITY;
    for (ll i = 0; i < nc; ++i) {
      double s = 0.0;
      for (ll j = 0; j < nx; ++j) s += A[i * nx + j] * dx[j];
      dc[i] = s;
      dz[i] = mu / c[i] - z[i] - Sig[i] * s;
      if (dz[i] < 0) ad = fmin(ad, -tau * z[i] / dz[i]);
      if (s < 0) ap = fmin(ap, -tau * c[i] / s);
    }
    ad = fmin(1.0, ad);
    ap = fmin(1.0, ap);
    double phi0 = barrier(J, mu, c, nc), slope = 0.0;
    for (ll j = 0; j < nx; ++j) slope += gphi[j] * dx[j];
    double alpha = ap;
    int accepted = 0;
    for (ll ls = 0; ls < q->n_backtrack; ++ls) {
      for (ll j = 0; j < nx; ++j) xt[j] = x[j] + alpha * dx[j];
      call_fg(mf, xt, p, &Jt, g);
      rows_c(q, xt, g, lbx, ubx, ct);
      if (all_positive(ct, nc)) {
        double phit = barrier(Jt, mu, ct, nc);
        if (isfinite(phit) && phit <= phi0 + 1e-4 * alpha * fmin(slope, 0.0)
                                          + 1e-14 * fmax(1.0, fabs(phi0))) {
          if (hooks == NULL) {
            accepted = 1;
          } else if (hooks->sampled) {
            /* the tracked points moved to the lowest sampled minima at the trial point:
             * still strictly inside there (ct becomes c with the moved points; where no
             * point moved it is that already, and positive) */
            memcpy(pt, p, sizeof(double) * q->np);
            accepted = 1;
            if (cone_refresh_fn(hooks, xt, pt, 1)) {
              call_fg(mf, xt, pt, &Jt, g);
              rows_c(q, xt, g, lbx, ubx, ct);
              accepted = all_positive(ct, nc);
            }
          } else {
            accepted = cone_accept_fn(hooks, xt, p);
          }
          if (accepted) break;
        }
      }
      alpha *= 0.5;
    }
    if (!accepted) alpha = 0.0;
    for (ll j = 0; j < nx; ++j) x[j] += alpha * dx[j];
    if (hooks != NULL && accepted) {
      if (hooks->sampled) memcpy(p, pt, sizeof(double) * q->np);
      else cone_refresh_fn(hooks, x, p, 0);
    }
    /* else ct is already c at the new point (the sampled hooks: with the moved points) */
    if (!accepted || (hooks != NULL && !hooks->sampled)) {
      call_fg(mf, x, p, &Jt, g);
      rows_c(q, x, g, lbx, ubx, ct);
    }
    int lost = !all_positive(ct, nc); /* a guard: the accepted trial had c > 0 */
    int reset = alpha < q->reset_below * ap;
    for (ll i = 0; i < nc; ++i) {
      double cn = ct[i] > 0 ? ct[i] : 1.0;
      double zn = reset ? mu / cn : z[i] + ad * dz[i];
      double lo = mu / (q->kappa_sigma * cn), hi = q->kappa_sigma * mu / cn;
      z[i] = fmin(fmax(zn, lo), hi);
    }
    if (!accepted || lost) return; /* no acceptable step: stop (not converged) */
    n_tiny = alpha < q->tiny * ap ? n_tiny + 1 : 0;
    if (n_tiny >= q->n_tiny) return; /* crawling: stop (not converged) */
  }
}

/* ipm.py's interior_starts for one problem: a start not strictly inside moves toward its
 * anchor by the smallest of the n_theta increasing steps thetas that makes it strictly
 * inside (x + theta (anchor - x)); unchanged where none does (solve_one then returns it
 * unchanged, not converged).  buf: ng + nc + nx. */
static void move_inside(const ipm_problem *q, kernel_mem *mf, double *x, const double *p,
                        const double *lbx, const double *ubx, const double *anchor,
                        const double *thetas, ll n_theta, double *buf) {
  ll nx = q->nx, nc = q->nc;
  double *g = buf, *c = g + q->ng, *xt = c + nc, J;
  call_fg(mf, x, p, &J, g);
  rows_c(q, x, g, lbx, ubx, c);
  if (all_positive(c, nc)) return;
  for (ll t = 0; t < n_theta; ++t) {
    for (ll j = 0; j < nx; ++j) xt[j] = x[j] + thetas[t] * (anchor[j] - x[j]);
    call_fg(mf, xt, p, &J, g);
    rows_c(q, xt, g, lbx, ubx, c);
    if (all_positive(c, nc)) {
      memcpy(x, xt, sizeof(double) * nx);
      return;
    }
  }
}

/* The checks of a pass besides solving (planner/search/solvers/interface.py, PassChecks),
 * by the C functions of their Python paths, called through pointers (the same numbers):
 * io = [n, k, nb, sampled, nr, ophi, rows, angles_fn, margins_fn, kkt_fn, the six angle
 * forms (R, c0, Cf, G0, nrm, mu of the NLP rows: cone.c's dmgrasp_point_angles), the six
 * test forms (R, f_Cg, centre maps, Gram matrices, normals, mu_eff:
 * dmgrasp_point_margins)], io_d = [the margin floor, the norm ceiling, compl_tol,
 * feas_tol]; rows: the configuration of every problem in the forms (nr of them). */
typedef int (*angles_fn)(ll m, ll n, ll k, const double *F, ll nr, const ll *rows,
                         const double *R, const double *C0, const double *CM, const double *G,
                         const double *Nrm, const double *Mu, ll nb, ll sampled, double *out);
typedef int (*margins_fn)(ll m, ll n, ll k, ll T, const double *F, ll nr, const ll *rows,
                          const double *R, const double *C0, const double *CM, const double *G,
                          const double *Nrm, const double *mu, double *norm2, double *margin);
typedef int (*kkt_fn)(ll N, ll ng, ll nx, ll np_, const double *X, const double *P,
                      const double *LAM_G, const double *LAM_X, const double *lbg,
                      const double *ubg, const double *LBX, const double *UBX,
                      void *const *kern, double compl_tol, double feas_tol, double *res);

static const double *io_ptr(const ll *io, int j) { return (const double *)(intptr_t)io[j]; }

/* the tracked tangent angles of problem r at its start x into its parameter row p (the
 * phi0 entry, column-major as the parameter table stores it); 0, or the callee's error */
static int pass_angles(const ll *io, const double *x, double *p, ll r) {
  ll n = io[0], nb = io[2], ophi = io[5];
  double out[64 * 8];
  if (n > 64 || nb > 8) return 1;
  int rc = ((angles_fn)(intptr_t)io[7])(1, n, io[1], x, io[4], (const ll *)(intptr_t)io[6] + r,
                                        io_ptr(io, 10), io_ptr(io, 11), io_ptr(io, 12),
                                        io_ptr(io, 13), io_ptr(io, 14), io_ptr(io, 15), nb,
                                        io[3], out);
  if (rc != 0) return rc;
  for (ll i = 0; i < n; ++i)
    for (ll b = 0; b < nb; ++b) p[ophi + b * n + i] = out[i * nb + b];
  return rc;
}

/* the KKT certificate and the exact test of problem r's end point; 0, or an error */
static int pass_certify(const ll *io, const double *io_d, const ipm_problem *q,
                        const double *x, const double *p, const double *lam_g,
                        const double *lam_x, const double *lbx, const double *ubx,
                        void *const *der, ll r, double *kkt_out, ll *ver_out) {
  int rc = ((kkt_fn)(intptr_t)io[9])(1, q->ng, q->nx, q->np, x, p, lam_g, lam_x, q->lbg,
                                     q->ubg, lbx, ubx, der, io_d[2], io_d[3], kkt_out + r);
  if (rc != 0) return 10 + rc;
  double n2, m;
  int rm = ((margins_fn)(intptr_t)io[8])(1, io[0], io[1], 1, x, io[4],
                                         (const ll *)(intptr_t)io[6] + r, io_ptr(io, 16),
                                         io_ptr(io, 17), io_ptr(io, 18), io_ptr(io, 19),
                                         io_ptr(io, 20), io_ptr(io, 21), &n2, &m);
  if (rm != 0) return 20 + rm;
  int finite = 1;
  for (ll j = 0; j < io[1]; ++j) finite &= isfinite(x[j]);
  ver_out[r] = finite && m >= io_d[0] && n2 <= io_d[1];
  return 0;
}

/* n problems: X (n x nx, in/out), P (n x np; in/out: the hooks refresh it), LBX/UBX
 * (n x nx), Z (n x nc, out) and the multipliers it gives in CasADi's convention, LAMG
 * (n x ng, out) and LAMX (n x nx, out), conv/iters (n, out); anchors: NULL, or per problem a point
 * (n x nx) toward which a start not strictly inside first moves by the dims[11] steps
 * thetas (move_inside); lay: NULL, or the cone layout of the
 * tangency hooks (every trial point passes the exact cone test, the tracked tangency
 * points follow the lowest minima after every step; consts[6] != 0: the tracked points
 * move to the lowest sampled minima at every trial point, which must stay strictly inside
 * with them — no exact test); kern: the kernels FG, FG_WORK, DER, DER_WORK and cone.c's
 * cone_init, cone_accept, cone_refresh (NULL without a layout); io, io_d: NULL, or the
 * pass's checks (above): the tracked angles at every start before it moves inside, and
 * at every end point the KKT certificate (kkt, n) and the exact test (verified, n).
 * Returns 0; 1 when memory could not be had; 2 when a kernel takes more arguments than
 * kernel_mem holds; 10 + / 20 + the error of the certificate / the exact test, 30 that of
 * the angles (the callers check the sizes first: none of these is expected). */
int dmgrasp_ipm(ll n, const ll *dims, const ll *idx, const double *lbg, const double *ubg,
                const double *consts, double *X, double *P, const double *LBX,
                const double *UBX, double *Z, double *LAMG, double *LAMX, ll *conv,
                ll *iters, const double *anchors,
                const double *thetas, const ll *lay, void *const *kern, const ll *io,
                const double *io_d, double *kkt, ll *verified) {
  ipm_problem q;
  q.nx = dims[0]; q.ng = dims[1]; q.np = dims[2];
  q.n_lo = dims[3]; q.n_up = dims[4]; q.n_xlo = dims[5]; q.n_xup = dims[6];
  q.max_iter = dims[7]; q.n_backtrack = dims[8]; q.n_tiny = dims[9]; q.n_stall = dims[10];
  q.nc = q.n_lo + q.n_up + q.n_xlo + q.n_xup;
  q.ilo = idx; q.iup = q.ilo + q.n_lo; q.jlo = q.iup + q.n_up; q.jup = q.jlo + q.n_xlo;
  q.lbg = lbg; q.ubg = ubg;
  q.mu0 = consts[0]; q.tol = consts[1]; q.kappa_sigma = consts[2]; q.reset_below = consts[3];
  q.tiny = consts[5];
  cone_layout hooks;
  const cone_layout *hp = NULL;
  if (lay != NULL) {
    cone_layout h = {lay[0], lay[1], lay[2], lay[3], lay[4], lay[5], lay[6], lay[7],
                     lay[8], lay[9], consts[4], consts[6] != 0};
    hooks = h;
    hp = &hooks;
    ((void (*)(void))kern[4])();
    cone_accept_fn = (int (*)(const cone_layout *, const double *, const double *))kern[5];
    cone_refresh_fn = (int (*)(const cone_layout *, const double *, double *, int))kern[6];
  }
  kernel_mem mf = {0}, md = {0};
  ll nx = q.nx, ng = q.ng, nc = q.nc;
  /* what solve_one carves from buf: g, lam (ng); dJ, rd, gphi, dx, xt (nx); Jg (ng nx);
   * H, K, Kw (nx^2); A (nc nx); c, dz, dc, ct, Sig (nc); pt (np) */
  ll nbuf = 2 * ng + 5 * nx + ng * nx + 3 * nx * nx + nc * nx + 5 * nc + q.np;
  int rc = kernel_alloc(&mf, (kernel_fn)kern[0], (work_fn)kern[1]);
  if (rc == 0) rc = kernel_alloc(&md, (kernel_fn)kern[2], (work_fn)kern[3]);
  double *buf = rc == 0 ? (double *)malloc(sizeof(double) * (nbuf > 0 ? nbuf : 1)) : NULL;
  if (rc == 0 && buf == NULL) rc = 1;
  for (ll r = 0; r < n && rc == 0; ++r) {
    if (io != NULL) rc = pass_angles(io, X + r * nx, P + r * q.np, r) ? 30 : 0;
    if (rc != 0) break;
    if (anchors != NULL)
      move_inside(&q, &mf, X + r * nx, P + r * q.np, LBX + r * nx, UBX + r * nx,
                  anchors + r * nx, thetas, dims[11], buf);
    solve_one(&q, &mf, &md, X + r * nx, P + r * q.np, LBX + r * nx, UBX + r * nx,
              Z + r * nc, conv + r, iters + r, buf, hp);
    lam_of_z(&q, Z + r * nc, LAMG + r * ng);
    lam_x_of_z(&q, Z + r * nc, LAMX + r * nx);
    if (io != NULL)
      rc = pass_certify(io, io_d, &q, X + r * nx, P + r * q.np, LAMG + r * ng, LAMX + r * nx,
                        LBX + r * nx, UBX + r * nx, kern + 2, r, kkt, verified);
  }
  free(buf);
  kernel_free(&mf);
  kernel_free(&md);
  return rc;
}
