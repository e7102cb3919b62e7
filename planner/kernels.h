/* The calling convention of CasADi's generated code (planner/kernels.py), for the C loops
 * that call kernels through the pointers Python passes (planner/search/solvers/ipm.c,
 * planner/search/checks.c): a function f(arg, res, iw, w, mem) and its work-size query
 * f_work(sz_arg, sz_res, sz_iw, sz_w) — the functions of a kernel's compiled library, or
 * callbacks into CasADi's virtual machine while it compiles
 * (BatchFunction.c_function). */

#ifndef DMGRASP_KERNELS_H
#define DMGRASP_KERNELS_H

#include <stdlib.h>

typedef long long ll;
typedef int (*kernel_fn)(const double **arg, double **res, ll *iw, double *w, int mem);
typedef int (*work_fn)(ll *sz_arg, ll *sz_res, ll *sz_iw, ll *sz_w);

/* one kernel: its arguments, results and work memory */
typedef struct {
  const double *arg[8];
  double *res[8];
  ll *iw;
  double *w;
  kernel_fn fn;
} kernel_mem;

/* work memory of a kernel: 0, 1 (no memory) or 2 (more arguments than kernel_mem has) */
static int kernel_alloc(kernel_mem *m, kernel_fn fn, work_fn work) {
  ll sz_arg, sz_res, sz_iw, sz_w;
  m->iw = NULL;
  m->w = NULL;
  m->fn = fn;
  work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  if (sz_arg > 8 || sz_res > 8) return 2;
  m->iw = (ll *)malloc(sizeof(ll) * (sz_iw > 0 ? sz_iw : 1));
  m->w = (double *)malloc(sizeof(double) * (sz_w > 0 ? sz_w : 1));
  return m->iw == NULL || m->w == NULL;
}

static void kernel_free(kernel_mem *m) {
  free(m->iw);
  free(m->w);
}

#endif
