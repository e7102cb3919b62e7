/* The exact cone test of cone.c as other C code calls it: the tangency hooks of the
 * interior-point loop (planner/search/solvers/ipm.c).  Layout and meaning of the hooks:
 * planner/search/tangency.py (``SolverHooks``), the tests of the exact margin:
 * planner/dynamics/friction/spatial.py. */

#ifndef DMGRASP_CONE_H
#define DMGRASP_CONE_H

#include <stddef.h>

typedef long long ll;

/* Where the tracked-tangency rows live in a parameter row (planner.search.problem's
 * ParamTable; matrices column-major): R (k x k), c0 (n x 3), Cf (n x 3 x k), G0
 * (n x 3 x 3), nrm (n x 3), mu (n), phi0 (n x nb). */
typedef struct {
  ll on, k, nb, oR, oc0, oCf, oG0, onrm, omu, ophi;
  double guard;
  int sampled; /* the interior-point hooks: 0 exact test + exact refresh, 1 sampled refresh */
} cone_layout;

/* the tables of the test; call once before the others (idempotent) */
void cone_init(void);

/* 1 when every contact's exact margin at the point x (sigma units) exceeds L->guard */
int cone_accept(const cone_layout *L, const double *x, const double *p);

/* the tracked tangent angles phi0 of the parameter row p moved to the nb lowest local
 * minima of h at x: exact or, with `sampled`, among 24 samples; 1 when an angle changed */
int cone_refresh(const cone_layout *L, const double *x, double *p, int sampled);

#endif
