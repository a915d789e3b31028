/* The C simulation backend's loop (formation simulate --backend c).
 *
 * Calls the CasADi-generated team_step (one controller period of the whole
 * team: leader tracker, every follower's controller, eq. (3) by RK4) once per
 * period, writes every period's log column straight into the caller's arrays,
 * and stops like the Python backend: on a non-finite logged value, or when a
 * follower reaches l <= r (G singular, Remark 4). Part of formation-smc; the
 * step function it calls is generated at run time from runtime/step.py.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "team_step.h"

#define FSIM_OK 0
#define FSIM_TOO_CLOSE 1
#define FSIM_NONFINITE 2
#define FSIM_NO_MEMORY 3

static int all_finite(const double *v, long long n) {
  long long i;
  for (i = 0; i < n; ++i) {
    if (!isfinite(v[i])) return 0;
  }
  return 1;
}

/* logs[j] is a row-major array of log_rows[j] values per logged period: period n
 * (n % log_every == 0) at logs[j] + (n / log_every) * log_rows[j]; the other
 * periods go to a scratch column (still checked). The first log is l (F rows).
 * X, ref and Theta hold the initial values and receive the final ones. Returns
 * an FSIM_* code; *done = periods run, *who and *l_bad = the follower and its l
 * for FSIM_TOO_CLOSE. */
int formation_sim_run(long long n_periods, double T, double radius, long long log_every,
                      int n_logs, const long long *log_rows, long long n_x, long long n_ref,
                      long long n_theta, double *X, double *ref, double *Theta,
                      double **logs, long long *done, int *who, double *l_bad) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  const casadi_real **arg;
  casadi_real **res;
  casadi_int *iw;
  casadi_real *w, *x_next, *ref_next, *theta_next, *scratch, *theta_cur, *swap;
  long long n, f, total_rows = 0, offset;
  int j, code = FSIM_OK;
  double t;

  team_step_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  arg = (const casadi_real **)malloc(sizeof(*arg) * (size_t)(sz_arg > 4 ? sz_arg : 4));
  res = (casadi_real **)malloc(sizeof(*res) * (size_t)(sz_res > 3 + n_logs ? sz_res : 3 + n_logs));
  iw = (casadi_int *)malloc(sizeof(*iw) * (size_t)(sz_iw > 0 ? sz_iw : 1));
  w = (casadi_real *)malloc(sizeof(*w) * (size_t)(sz_w > 0 ? sz_w : 1));
  x_next = (casadi_real *)malloc(sizeof(double) * (size_t)n_x);
  ref_next = (casadi_real *)malloc(sizeof(double) * (size_t)n_ref);
  theta_next = (casadi_real *)malloc(sizeof(double) * (size_t)n_theta);
  for (j = 0; j < n_logs; ++j) total_rows += log_rows[j];
  scratch = (casadi_real *)malloc(sizeof(double) * (size_t)(total_rows > 0 ? total_rows : 1));
  theta_cur = Theta;
  *done = 0;
  *who = -1;
  if (!arg || !res || !iw || !w || !x_next || !ref_next || !theta_next || !scratch) {
    code = FSIM_NO_MEMORY;
    goto cleanup;
  }
  for (n = 0; n < n_periods; ++n) {
    t = (double)n * T;
    arg[0] = &t;
    arg[1] = X;
    arg[2] = ref;
    arg[3] = theta_cur;
    res[0] = x_next;
    res[1] = ref_next;
    res[2] = theta_next;
    offset = 0;
    for (j = 0; j < n_logs; ++j) {
      res[3 + j] = (n % log_every == 0) ? logs[j] + (n / log_every) * log_rows[j]
                                        : scratch + offset;
      offset += log_rows[j];
    }
    team_step(arg, res, iw, w, 0);
    for (j = 0; j < n_logs; ++j) {
      if (!all_finite(res[3 + j], log_rows[j])) {
        *done = n;
        code = FSIM_NONFINITE;
        goto cleanup;
      }
    }
    for (f = 0; f < log_rows[0]; ++f) {
      if (res[3][f] <= radius) {
        *done = n + 1;
        *who = (int)f;
        *l_bad = res[3][f];
        code = FSIM_TOO_CLOSE;
        goto cleanup;
      }
    }
    memcpy(X, x_next, sizeof(double) * (size_t)n_x);
    memcpy(ref, ref_next, sizeof(double) * (size_t)n_ref);
    /* Theta is the large part of the state (M x 2F): swap buffers, don't copy */
    swap = theta_cur;
    theta_cur = theta_next;
    theta_next = swap;
  }
  *done = n_periods;
  if (!all_finite(X, n_x)) code = FSIM_NONFINITE;
cleanup:
  if (theta_cur != Theta && theta_cur != NULL) {
    /* the latest Theta lives in the work buffer: hand it back, free the caller's twin */
    memcpy(Theta, theta_cur, sizeof(double) * (size_t)n_theta);
    theta_next = theta_cur;
  }
  free((void *)arg);
  free(res);
  free(iw);
  free(w);
  free(x_next);
  free(ref_next);
  free(theta_next);
  free(scratch);
  return code;
}
