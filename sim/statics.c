/* sim/statics.c - network statics: Newton with line search, relaxation, inverse statics.
 * The algorithms and their constants are described in sim/statics.h. */
#include "sim/statics.h"

#include "sim/ballonet.h"

#include "sim/quat.h"
#include "sim/rigid.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SIM_STATICS_LOOSE_TOL 1e-4 /* relaxation between Newton attempts, residual / scale */

const char *const sim_statics_method_names[SIM_STATICS_METHOD_COUNT] = {"newton", "relax+newton",
                                                                        "relax"};

sim_relax_config sim_default_relax_config(void) {
  sim_relax_config c = {.tol_rel = 1e-9, .max_iter = 2000000, .attitude = 0, .cancel = {0}};
  return c;
}

static int stop_asked(const sim_cancel *c) {
  return c && c->stop && c->stop(c->user);
}

/* Largest constant nodal force or element tension after an evaluation (N): the scale the
 * residual is measured against. */
static double max_force(const sim_model *m, const sim_data *d) {
  double s = 0.0;
  for (int n = 0; n < m->n_nodes; n++) {
    const double *f = d->f_const + 3 * n;
    double a = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    if (a > s) s = a;
  }
  for (int k = 0; k < m->n_elements; k++)
    if (d->elem_tension[k] > s) s = d->elem_tension[k];
  return s;
}

/* Static forces at y (velocities ignored: the data's velocities are zero); with attitude,
 * the bodies' moments about O / hull length too. */
static double residual(const sim_model *m, sim_data *d, int attitude, double *scale) {
  double *dydt = d->k[1];
  sim_derivative(m, d, d->t, d->y, dydt);
  double rmax = 0.0;
  for (int n = 0; n < m->n_free; n++) {
    const double *f = d->force + 3 * n;
    double r = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    if (r > rmax) rmax = r;
  }
  for (int i = 0; attitude && i < m->n_rigid; i++) {
    const double *mo = d->rigid_moment + 3 * i;
    double r = sqrt(mo[0] * mo[0] + mo[1] * mo[1] + mo[2] * mo[2]) / m->rigids[i].hull.length_m;
    if (!(r <= rmax)) rmax = r;
  }
  if (scale) *scale = max_force(m, d);
  return rmax;
}

/* Fictitious rotational inertia of each body for the relaxation (sim/statics.h), after an
 * evaluation (the tensions and forces of d). */
static void rot_inertia(const sim_model *m, const sim_data *d, double *fj) {
  for (int i = 0; i < m->n_rigid; i++) {
    const sim_rigid *r = &m->rigids[i];
    double s = fabs(r->lift) *
                   sqrt(r->r_b[0] * r->r_b[0] + r->r_b[1] * r->r_b[1] + r->r_b[2] * r->r_b[2]) +
               r->mass * m->gravity *
                   sqrt(r->r_g[0] * r->r_g[0] + r->r_g[1] * r->r_g[1] + r->r_g[2] * r->r_g[2]);
    for (int k = 0; k < r->n_attach; k++) {
      const double *rk = r->attach_r[k], *fk = d->force + 3 * (r->attach_node0 + k);
      double r2 = rk[0] * rk[0] + rk[1] * rk[1] + rk[2] * rk[2];
      s += sqrt(r2) * sqrt(fk[0] * fk[0] + fk[1] * fk[1] + fk[2] * fk[2]);
      for (int e = 0; e < m->n_elements; e++) {
        const sim_element *el = &d->elements[e];
        if (el->a == r->attach_node0 + k || el->b == r->attach_node0 + k)
          s += el->ea * el->inv_lu * r2;
      }
    }
    const double *u = d->air_vel + 3 * r->node;
    s += d->rho[r->node] * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) *
         pow(r->hull.volume_m3, 2.0 / 3.0) * r->hull.length_m;
    fj[i] = 2.0 * (s > 0.0 ? s : 1.0);
  }
}

int sim_statics_relax(const sim_model *m, sim_data *d, const sim_relax_config *cfg,
                      sim_relax_report *rep, sim_error *err) {
  const int nf = m->n_free, n3 = 3 * nf;
  double *x = d->y, *vel = d->y + n3;
  double *fm = d->k[2]; /* fictitious mass per free node, first nf entries */
  double *v = d->k[3];  /* pseudo velocities (n3) */
  memset(vel, 0, sizeof(double) * (size_t)n3);
  memset(fm, 0, sizeof(double) * (size_t)nf);
  for (int k = 0; k < m->n_elements; k++) {
    const sim_element *el = &d->elements[k];
    double kk = el->ea * el->inv_lu;
    int ca = sim_node_carrier(m, el->a), cb = sim_node_carrier(m, el->b);
    if (ca >= 0) fm[ca] += kk; /* an attachment node's stiffness goes to its body's node O */
    if (cb >= 0) fm[cb] += kk;
  }
  for (int n = 0; n < nf; n++)
    if (!(fm[n] > 0.0)) fm[n] = 1.0 / d->inv_mass[n]; /* a point with no line (rare) */
  const int nr = cfg->attitude ? m->n_rigid : 0;
  double *fj = d->k[2] + nf; /* fictitious rotational inertia per body (N m) (nr) */
  double *om = v + n3;       /* pseudo rotation per step per body, inertial (rad) (3 nr) */
  memset(v, 0, sizeof(double) * (size_t)(n3 + 3 * nr));
  double scale = 0.0, r = residual(m, d, nr, &scale), ke_prev = 0.0;
  if (nr) rot_inertia(m, d, fj);
  long it = 0;
  for (; it < cfg->max_iter; it++) {
    if (it % SIM_STATICS_POLL_ITER == 0 && stop_asked(&cfg->cancel)) {
      memset(vel, 0, sizeof(double) * (size_t)n3);
      sim_update_outputs(m, d);
      if (rep) {
        rep->iterations = it;
        rep->residual_N = r;
        rep->force_scale_N = scale;
      }
      return sim_error_set(err, SIM_CANCELLED, d->t, "statics",
                           "cancelled after %ld relaxation iterations", it);
    }
    if (it % 64 == 0) {
      residual(m, d, nr, &scale);
      if (nr) rot_inertia(m, d, fj);
    }
    if (r <= cfg->tol_rel * scale) break;
    double ke = 0.0;
    for (int n = 0; n < nf; n++) {
      const double *f = d->force + 3 * n;
      double im = 1.0 / fm[n];
      for (int j = 0; j < 3; j++) {
        v[3 * n + j] += f[j] * im;
        ke += fm[n] * v[3 * n + j] * v[3 * n + j];
      }
    }
    for (int i = 0; i < nr; i++)
      for (int j = 0; j < 3; j++) {
        om[3 * i + j] += d->rigid_moment[3 * i + j] / fj[i];
        ke += fj[i] * om[3 * i + j] * om[3 * i + j];
      }
    if (ke < ke_prev) {
      /* past a kinetic-energy peak: stop there and restart from rest */
      memset(v, 0, sizeof(double) * (size_t)(n3 + 3 * nr));
      ke_prev = 0.0;
    } else {
      for (int i = 0; i < n3; i++)
        x[i] += v[i];
      for (int i = 0; i < nr; i++)
        sim_quat_turn(om + 3 * i, d->y + m->rigids[i].y0, d->y + m->rigids[i].y0);
      ke_prev = ke;
    }
    r = residual(m, d, nr, NULL);
    if (!isfinite(r))
      return sim_error_set(err, SIM_ENOCONVERGE, d->t, "statics",
                           "relaxation diverged (non-finite force) after %ld iterations", it);
  }
  memset(vel, 0, sizeof(double) * (size_t)n3);
  sim_update_outputs(m, d);
  if (rep) {
    rep->iterations = it;
    rep->residual_N = r;
    rep->force_scale_N = scale;
  }
  if (r > cfg->tol_rel * scale)
    return sim_error_set(err, SIM_ENOCONVERGE, d->t, "statics",
                         "no equilibrium after %ld iterations: residual %.3g N against a "
                         "force scale of %.3g N (is every free point held by a taut line?)",
                         it, r, scale);
  return 0;
}

/* ---- Newton ---- */

sim_statics_config sim_default_statics_config(void) {
  sim_statics_config c = {.tol_rel = 1e-10,
                          .max_newton = 60,
                          .max_unknowns = 3000,
                          .hold_attitude = 0,
                          .relax = sim_default_relax_config()};
  return c;
}

/* Unknowns x (n = 3 n_free + 3 nb): the free nodes' positions (m), then per rigid body i a
 * rotation vector times the body length, L_i phi_i (m), applied to the base quaternion qb_i
 * (inertial axes: q = exp(phi_i / 2) (x) qb_i, normalised). Residuals F: the nodes' net forces
 * (N), then each body's net moment about O divided by L_i (N). nb = 0 (no rigid body, or
 * hold_attitude): the positions alone, exactly the node-only solver. */
typedef struct nwork {
  int n;        /* unknowns (3 n_free + 3 nb) */
  int np;       /* position unknowns (3 n_free) */
  int nb;       /* rigid bodies whose attitude is unknown (0 or n_rigid) */
  double *K;    /* tangent stiffness -dF/dx, row-major (n x n) */
  double *A;    /* K + mu D, factored in place (n x n) */
  int *piv;     /* row pivots (n) */
  double *y;    /* a state vector with zero velocities (n_state) */
  double *x;    /* unknowns (n), mapped into y by apply_x */
  double *qb;   /* base quaternions of the bodies (4 nb) */
  double *blen; /* body lengths L_i (m) (nb) */
  double *f;    /* F at x (n) */
  double *ft;   /* F at a trial point (n) */
  double *fp;   /* F for the differences (n) */
  double *dx;   /* step (n) */
  double *x0;   /* unknowns at the start of a line search (n) */
  double *diag; /* D: nodal stiffness sums, per unknown; |K_ii| for rotations (n) */
  double dmax;  /* largest nodal stiffness sum (N/m) */
  double h;     /* difference step (m) */
  double cap;   /* largest node move (or L phi) per step (m) */
  int evals;
  const sim_cancel *cancel; /* polled in the Jacobian, the LU and the Newton loop */
  int stopped;              /* the hook asked to stop */
} nwork;

/* Polls the hook every 32 calls of a loop (and sticks once it said stop). */
static int w_stop(nwork *w, int i) {
  if (!w) return 0;
  if (!w->stopped && i % 32 == 0 && stop_asked(w->cancel)) w->stopped = 1;
  return w->stopped;
}

static void nwork_free(nwork *w) {
  if (!w) return;
  free(w->K);
  free(w);
}

static nwork *nwork_create(const sim_model *m, const sim_data *d, int hold_attitude) {
  nwork *w = calloc(1, sizeof *w);
  if (!w) return NULL;
  const size_t nb = hold_attitude ? 0 : (size_t)m->n_rigid;
  const size_t n3 = (size_t)(3 * m->n_free) + 3 * nb, ns = (size_t)m->n_state;
  w->n = (int)n3;
  w->np = 3 * m->n_free;
  w->nb = (int)nb;
  /* one block: K, A, then the vectors */
  w->K = malloc(sizeof(double) * (2 * n3 * n3 + ns + 8 * n3 + 5 * nb) + sizeof(int) * n3);
  if (!w->K) {
    free(w);
    return NULL;
  }
  w->A = w->K + n3 * n3;
  w->y = w->A + n3 * n3;
  w->f = w->y + ns;
  w->ft = w->f + n3;
  w->fp = w->ft + n3;
  w->dx = w->fp + n3;
  w->x0 = w->dx + n3;
  w->diag = w->x0 + n3;
  w->x = w->diag + n3;
  w->qb = w->x + n3;
  w->blen = w->qb + 4 * nb;
  w->piv = (int *)(w->blen + nb);
  for (size_t i = 0; i < nb; i++)
    w->blen[i] = m->rigids[i].hull.length_m > 0.0 ? m->rigids[i].hull.length_m : 1.0;
  double lmin = INFINITY;
  for (size_t i = 0; i < n3; i++)
    w->diag[i] = 0.0;
  for (int k = 0; k < m->n_elements; k++) {
    const sim_element *el = &d->elements[k];
    double kk = el->ea * el->inv_lu;
    int ca = sim_node_carrier(m, el->a), cb = sim_node_carrier(m, el->b);
    for (int j = 0; j < 3; j++) {
      if (ca >= 0) w->diag[3 * ca + j] += kk;
      if (cb >= 0) w->diag[3 * cb + j] += kk;
    }
    if (el->lu < lmin) lmin = el->lu;
  }
  if (!isfinite(lmin)) lmin = 1.0;
  for (size_t i = 0; i < (size_t)w->np; i++) {
    if (!(w->diag[i] > 0.0)) w->diag[i] = 1.0 / d->inv_mass[i / 3];
    if (w->diag[i] > w->dmax) w->dmax = w->diag[i];
  }
  for (size_t i = (size_t)w->np; i < n3; i++)
    w->diag[i] = w->dmax > 0.0 ? w->dmax : 1.0; /* replaced by |K_ii| at each Jacobian */
  w->h = 1e-6 * lmin;
  w->cap = 0.5 * lmin;
  return w;
}

/* w->y from the unknowns w->x: positions, and the bodies' quaternions exp(phi / 2) (x) qb. */
static void apply_x(const sim_model *m, nwork *w) {
  memcpy(w->y, w->x, sizeof(double) * (size_t)w->np);
  for (int i = 0; i < w->nb; i++) {
    const double *v = w->x + w->np + 3 * i, *b = w->qb + 4 * i;
    double inv_l = 1.0 / w->blen[i];
    double p[3] = {v[0] * inv_l, v[1] * inv_l, v[2] * inv_l};
    sim_quat_turn(p, b, w->y + m->rigids[i].y0);
  }
  sim_ballonet_set_equilibrium(m, w->y); /* the static shift of the ballonet air */
}

/* Folds the rotation unknowns into the base quaternions (the rotations become zero). */
static void rebase(const sim_model *m, nwork *w) {
  apply_x(m, w);
  for (int i = 0; i < w->nb; i++) {
    memcpy(w->qb + 4 * i, w->y + m->rigids[i].y0, sizeof(double) * 4);
    memset(w->x + w->np + 3 * i, 0, sizeof(double) * 3);
  }
}

/* F at w->x into f; returns the largest residual |F_i| (N): nodal forces and the bodies'
 * moments about O divided by their lengths. */
static double eval_f(const sim_model *m, sim_data *d, nwork *w, double *f) {
  apply_x(m, w);
  sim_derivative(m, d, d->t, w->y, d->k[1]);
  w->evals++;
  double rmax = 0.0;
  for (int n = 0; n < m->n_free; n++) {
    const double *fn = d->force + 3 * n;
    f[3 * n] = fn[0];
    f[3 * n + 1] = fn[1];
    f[3 * n + 2] = fn[2];
    double r = sqrt(fn[0] * fn[0] + fn[1] * fn[1] + fn[2] * fn[2]);
    if (!(r <= rmax)) rmax = r; /* NaN propagates */
  }
  for (int i = 0; i < w->nb; i++) {
    const double *mo = d->rigid_moment + 3 * i;
    double *fi = f + w->np + 3 * i, inv_l = 1.0 / w->blen[i];
    for (int j = 0; j < 3; j++)
      fi[j] = mo[j] * inv_l;
    double r = sqrt(fi[0] * fi[0] + fi[1] * fi[1] + fi[2] * fi[2]);
    if (!(r <= rmax)) rmax = r;
  }
  return rmax;
}

static double phi_of(const double *f, int n) {
  double s = 0.0;
  for (int i = 0; i < n; i++)
    s += f[i] * f[i];
  return 0.5 * s;
}

/* Force scale after an evaluation for Newton: max_force, 1 N when that is 0. */
static double force_scale(const sim_model *m, const sim_data *d) {
  double s = max_force(m, d);
  return s > 0.0 ? s : 1.0;
}

/* K = -dF/dx by central differences at w->x; D of the rotation unknowns = |K_ii|. */
static void jacobian(const sim_model *m, sim_data *d, nwork *w) {
  const int n = w->n;
  const double inv2h = 0.5 / w->h;
  for (int j = 0; j < n; j++) {
    if (w_stop(w, j)) return;
    double xj = w->x[j];
    w->x[j] = xj + w->h;
    eval_f(m, d, w, w->fp);
    w->x[j] = xj - w->h;
    eval_f(m, d, w, w->ft);
    w->x[j] = xj;
    for (int i = 0; i < n; i++)
      w->K[(size_t)i * n + j] = -(w->fp[i] - w->ft[i]) * inv2h;
  }
  if (w->nb) apply_x(m, w);
  for (int i = w->np; i < n; i++)
    w->diag[i] = fabs(w->K[(size_t)i * n + i]) + 1e-9 * w->dmax;
}

/* LU with partial pivoting of A (n x n, row-major) in place. Returns 0, -1 if singular, -2
 * if w's hook asked to stop. */
static int lu_factor(nwork *w, double *A, int *piv, int n) {
  double amax = 0.0;
  for (size_t i = 0; i < (size_t)n * n; i++)
    if (fabs(A[i]) > amax) amax = fabs(A[i]);
  if (!(amax > 0.0) || !isfinite(amax)) return -1;
  for (int k = 0; k < n; k++) {
    if (w_stop(w, k)) return -2;
    int p = k;
    double best = fabs(A[(size_t)k * n + k]);
    for (int i = k + 1; i < n; i++)
      if (fabs(A[(size_t)i * n + k]) > best) {
        best = fabs(A[(size_t)i * n + k]);
        p = i;
      }
    piv[k] = p;
    if (!(best > 1e-14 * amax)) return -1;
    if (p != k)
      for (int j = 0; j < n; j++) {
        double t = A[(size_t)k * n + j];
        A[(size_t)k * n + j] = A[(size_t)p * n + j];
        A[(size_t)p * n + j] = t;
      }
    const double *rk = A + (size_t)k * n;
    double inv = 1.0 / rk[k];
    for (int i = k + 1; i < n; i++) {
      double *ri = A + (size_t)i * n;
      double l = ri[k] * inv;
      if (l == 0.0) continue;
      ri[k] = l;
      for (int j = k + 1; j < n; j++)
        ri[j] -= l * rk[j];
    }
  }
  return 0;
}

/* Solves A x = b in place (b becomes x) with the factors of lu_factor. */
static void lu_solve(const double *A, const int *piv, int n, double *b) {
  /* the factorisation swapped whole rows (L multipliers included): permute b first */
  for (int k = 0; k < n; k++)
    if (piv[k] != k) {
      double t = b[k];
      b[k] = b[piv[k]];
      b[piv[k]] = t;
    }
  for (int i = 1; i < n; i++) {
    double s = b[i];
    const double *ri = A + (size_t)i * n;
    for (int j = 0; j < i; j++)
      s -= ri[j] * b[j];
    b[i] = s;
  }
  for (int i = n - 1; i >= 0; i--) {
    double s = b[i];
    for (int j = i + 1; j < n; j++)
      s -= A[(size_t)i * n + j] * b[j];
    b[i] = s / A[(size_t)i * n + i];
  }
}

/* w->y = d->y with zero velocities and body rates; the unknowns: d's positions and zero
 * rotations about the bodies' quaternions in d (the attitude of held bodies is copied). */
static void load_y(const sim_model *m, const sim_data *d, nwork *w) {
  const int n = w->np;
  memcpy(w->y, d->y, sizeof(double) * (size_t)n);
  memset(w->y + n, 0, sizeof(double) * (size_t)n);
  for (int i = 2 * n; i < 2 * n + 7 * m->n_rigid; i++)
    w->y[i] = (i - 2 * n) % 7 < 4 ? d->y[i] : 0.0;
  sim_ballonet_set_equilibrium(m, w->y); /* the static shift (sim/ballonet.h) */
  memcpy(w->x, d->y, sizeof(double) * (size_t)n);
  for (int i = 0; i < w->nb; i++) {
    const double *q = d->y + m->rigids[i].y0;
    double nq = 1.0 / sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int j = 0; j < 4; j++)
      w->qb[4 * i + j] = q[j] * nq;
    memset(w->x + n + 3 * i, 0, sizeof(double) * 3);
  }
}

/* Newton iterations from d->y. Returns 0 when converged; *res and *scale set. */
static int newton(const sim_model *m, sim_data *d, nwork *w, const sim_statics_config *cfg,
                  int *iters, double *res, double *scale) {
  const int n = w->n;
  load_y(m, d, w);
  double r = eval_f(m, d, w, w->f), s = force_scale(m, d), mu = 0.0;
  int rc = -1;
  for (int it = 0; it <= cfg->max_newton; it++) {
    if (!isfinite(r) || w_stop(w, 0)) break;
    if (r <= cfg->tol_rel * s) {
      rc = 0;
      break;
    }
    if (it == cfg->max_newton) break;
    if (w->nb) rebase(m, w);
    jacobian(m, d, w);
    if (w->stopped) break;
    double phi0 = phi_of(w->f, n);
    int accepted = 0;
    for (int tries = 0; tries < 10 && !accepted; tries++) {
      memcpy(w->A, w->K, sizeof(double) * (size_t)n * n);
      for (int i = 0; i < n; i++)
        w->A[(size_t)i * n + i] += mu * w->diag[i];
      int lu = lu_factor(w, w->A, w->piv, n);
      if (lu == -2) break;
      if (lu != 0) {
        mu = mu > 0.0 ? 10.0 * mu : 1e-6;
        continue;
      }
      memcpy(w->dx, w->f, sizeof(double) * (size_t)n);
      lu_solve(w->A, w->piv, n, w->dx);
      double big = 0.0;
      for (int k = 0; k < n / 3; k++) {
        const double *v = w->dx + 3 * k;
        double a = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        if (!(a <= big)) big = a;
      }
      if (!isfinite(big)) {
        mu = mu > 0.0 ? 10.0 * mu : 1e-6;
        continue;
      }
      double alpha = big > w->cap ? w->cap / big : 1.0;
      memcpy(w->x0, w->x, sizeof(double) * (size_t)n);
      for (int ls = 0; ls < 12; ls++, alpha *= 0.5) {
        for (int i = 0; i < n; i++)
          w->x[i] = w->x0[i] + alpha * w->dx[i];
        double rt = eval_f(m, d, w, w->ft);
        double pt = phi_of(w->ft, n);
        if (isfinite(rt) && pt <= (1.0 - 1e-4 * alpha) * phi0) {
          memcpy(w->f, w->ft, sizeof(double) * (size_t)n);
          r = rt;
          s = force_scale(m, d);
          accepted = 1;
          break;
        }
      }
      if (!accepted) {
        memcpy(w->x, w->x0, sizeof(double) * (size_t)n);
        mu = mu > 0.0 ? 10.0 * mu : 1e-4;
      } else {
        mu = mu > 1e-9 ? 0.1 * mu : 0.0;
      }
    }
    (*iters)++;
    if (w->stopped) break;
    if (!accepted) {
      /* at the round-off floor the line search cannot improve: accept if close */
      if (r <= 10.0 * cfg->tol_rel * s) rc = 0;
      break;
    }
  }
  apply_x(m, w);
  memcpy(d->y, w->y, sizeof(double) * (size_t)w->np);
  if (isfinite(r))
    for (int i = 0; i < w->nb; i++)
      memcpy(d->y + m->rigids[i].y0, w->y + m->rigids[i].y0, sizeof(double) * 4);
  sim_ballonet_set_equilibrium(m, d->y);
  *res = r;
  *scale = s;
  return rc;
}

/* Newton with the attitudes held (positions alone), then with every unknown. */
static int newton_staged(const sim_model *m, sim_data *d, nwork *w, const sim_statics_config *cfg,
                         int *iters, double *res, double *scale) {
  const int n_all = w->n, nb = w->nb;
  w->n = w->np;
  w->nb = 0;
  int rc = newton(m, d, w, cfg, iters, res, scale);
  w->n = n_all;
  w->nb = nb;
  return rc == 0 ? newton(m, d, w, cfg, iters, res, scale) : rc;
}

/* A free node that no element touches and that carries a net constant force can never be
 * in equilibrium: say so before iterating. Returns the node or -1. */
static int unheld_node(const sim_model *m, const sim_data *d) {
  for (int n = 0; n < m->n_free; n++) {
    int held = 0;
    for (int k = 0; k < m->n_elements && !held; k++) /* at the node or an attachment point */
      held =
          sim_node_carrier(m, d->elements[k].a) == n || sim_node_carrier(m, d->elements[k].b) == n;
    const double *f = d->f_const + 3 * n;
    if (!held && (f[0] != 0.0 || f[1] != 0.0 || f[2] != 0.0)) return n;
  }
  return -1;
}

static int solve_with(const sim_model *m, sim_data *d, nwork *w, const sim_statics_config *cfg,
                      sim_statics_report *rep, sim_error *err) {
  const int n3 = 3 * m->n_free;
  int loose = unheld_node(m, d);
  if (loose >= 0) {
    char where[128];
    sim_node_name(m, loose, where, sizeof where);
    const double *f = d->f_const + 3 * loose;
    return sim_error_set(err, SIM_ENOCONVERGE, d->t, where,
                         "no static equilibrium: %s is attached to no line and carries a net "
                         "force of %.4g N (weight and lift); attach it with a line",
                         where, sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]));
  }
  double r = INFINITY, s = 1.0;
  int rc = -1;
  memset(d->y + n3, 0, sizeof(double) * (size_t)n3);
  double *start = d->ytmp; /* free outside the integrator */
  memcpy(start, d->y, sizeof(double) * (size_t)m->n_state);
  const sim_cancel *cancel = &cfg->relax.cancel;
  if (w) {
    w->cancel = cancel;
    w->stopped = 0;
    rep->method = SIM_STATICS_NEWTON;
    rc = newton(m, d, w, cfg, &rep->newton_iterations, &r, &s);
    if (rc != 0 && w->nb && !w->stopped) {
      /* with attitudes unknown a rough start (slack lines, a harness far from its trim) can
         lead Newton astray: again from the start, positions first at the given attitudes */
      memcpy(d->y, start, sizeof(double) * (size_t)m->n_state);
      rc = newton_staged(m, d, w, cfg, &rep->newton_iterations, &r, &s);
    }
    if (rc != 0 && !w->stopped) {
      /* relax to a loose tolerance from where Newton stalled (or the start, if non-finite) */
      if (!isfinite(r)) memcpy(d->y, start, sizeof(double) * (size_t)n3);
      sim_relax_config rc1 = cfg->relax;
      rc1.tol_rel = fmax(SIM_STATICS_LOOSE_TOL, cfg->tol_rel);
      rc1.attitude = !cfg->hold_attitude;
      sim_relax_report rr = {0};
      int rr_rc = sim_statics_relax(m, d, &rc1, &rr, NULL);
      rep->relax_iterations += rr.iterations;
      rep->method = SIM_STATICS_RELAX_NEWTON;
      if (rr_rc == SIM_CANCELLED)
        w->stopped = 1;
      else
        rc = newton(m, d, w, cfg, &rep->newton_iterations, &r, &s);
    }
  }
  if ((w && w->stopped) || (rc != 0 && stop_asked(cancel))) {
    memset(d->y + n3, 0, sizeof(double) * (size_t)n3);
    sim_update_outputs(m, d);
    if (w) rep->evaluations += w->evals;
    return sim_error_set(err, SIM_CANCELLED, d->t, "statics",
                         "cancelled after %d Newton and %ld relaxation iterations",
                         rep->newton_iterations, rep->relax_iterations);
  }
  if (rc != 0) {
    sim_relax_config rc3 = cfg->relax;
    rc3.tol_rel = cfg->tol_rel;
    rc3.attitude = !cfg->hold_attitude;
    sim_relax_report rr = {0};
    rc = sim_statics_relax(m, d, &rc3, &rr, NULL);
    rep->relax_iterations += rr.iterations;
    if (rc == SIM_CANCELLED) {
      memset(d->y + n3, 0, sizeof(double) * (size_t)n3);
      sim_update_outputs(m, d);
      if (w) rep->evaluations += w->evals;
      return sim_error_set(err, SIM_CANCELLED, d->t, "statics",
                           "cancelled after %d Newton and %ld relaxation iterations",
                           rep->newton_iterations, rep->relax_iterations);
    }
    rep->method = SIM_STATICS_RELAX;
    r = rr.residual_N;
    s = rr.force_scale_N;
  }
  memset(d->y + n3, 0, sizeof(double) * (size_t)n3);
  sim_update_outputs(m, d);
  rep->residual_N = r;
  rep->force_scale_N = s;
  rep->n_slack = d->n_slack;
  if (w) rep->evaluations += w->evals;
  if (rc != 0) {
    /* the node with the largest residual, for the message */
    int worst = 0;
    double wr = -1.0;
    for (int k = 0; k < m->n_free; k++) {
      const double *f = d->force + 3 * k;
      double a = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
      if (a > wr) {
        wr = a;
        worst = k;
      }
    }
    char where[128];
    sim_node_name(m, worst, where, sizeof where);
    return sim_error_set(err, SIM_ENOCONVERGE, d->t, "statics",
                         "no static equilibrium: Newton (%d iterations) and relaxation (%ld "
                         "iterations) left a residual of %.3g N at %s against a force scale of "
                         "%.3g N (tolerance %.3g). Check that every free point is held by taut "
                         "lines and that the lift exceeds the weight it must carry",
                         rep->newton_iterations, rep->relax_iterations, r, where, s, cfg->tol_rel);
  }
  return 0;
}

int sim_statics_solve(const sim_model *m, sim_data *d, const sim_statics_config *cfg,
                      sim_statics_report *rep, sim_error *err) {
  sim_statics_config def = sim_default_statics_config();
  if (!cfg) cfg = &def;
  sim_statics_report local;
  if (!rep) rep = &local;
  memset(rep, 0, sizeof *rep);
  const int n3 = 3 * m->n_free + (cfg->hold_attitude ? 0 : 3 * m->n_rigid);
  nwork *w = NULL;
  if (n3 <= cfg->max_unknowns) {
    w = nwork_create(m, d, cfg->hold_attitude);
    if (!w) return sim_error_set(err, SIM_ENOMEM, d->t, "statics", "out of memory");
  }
  int steady = d->steady_air;
  d->steady_air = 1;
  int rc = solve_with(m, d, w, cfg, rep, err);
  d->steady_air = steady;
  if (!steady) sim_update_outputs(m, d);
  nwork_free(w);
  return rc;
}

/* ---- inverse statics ---- */

sim_inverse_config sim_default_inverse_config(void) {
  sim_inverse_config c;
  memset(&c, 0, sizeof c);
  c.point = -1;
  c.tol_m = 1e-6;
  c.max_iter = 40;
  c.start_from_chords = 1;
  c.statics = sim_default_statics_config();
  return c;
}

/* Places free points shifted by delta and interior nodes on their chords; L = 0.999 chord. */
static void chord_start(const sim_model *m, sim_data *d, const sim_inverse_config *cfg,
                        const double delta[3]) {
  for (int p = 0; p < m->n_points; p++) {
    int n = m->point_node[p];
    if (n >= m->n_free) continue;
    for (int j = 0; j < 3; j++)
      d->y[3 * n + j] += delta[j];
  }
  /* every end node's position, attachment points included (d->pos of the shifted state;
     the loop below moves interior nodes only) */
  sim_derivative(m, d, d->t, d->y, d->k[1]);
  for (int l = 0; l < m->n_lines; l++) {
    int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
    int na = d->elements[e0].a, nb = d->elements[e0 + ne - 1].b;
    const double *pa = d->pos + 3 * na, *pb = d->pos + 3 * nb;
    for (int k = 1; k < ne; k++) {
      int n = d->elements[e0 + k].a;
      double s = (double)k / ne;
      for (int j = 0; j < 3; j++)
        d->y[3 * n + j] = (1.0 - s) * pa[j] + s * pb[j];
    }
    for (int i = 0; i < cfg->n_lines; i++)
      if (cfg->lines[i] == l) {
        double c2 = 0.0;
        for (int j = 0; j < 3; j++)
          c2 += (pb[j] - pa[j]) * (pb[j] - pa[j]);
        if (c2 > 0.0) sim_data_set_line_length_exact(m, d, l, 0.999 * sqrt(c2));
      }
  }
}

/* Solves the small dense system (n <= 16) a x = b by Gaussian elimination; -1 if singular. */
static int small_solve(double *a, double *b, int n) {
  int piv[SIM_INVERSE_MAX_LINES];
  if (lu_factor(NULL, a, piv, n) != 0) return -1;
  lu_solve(a, piv, n, b);
  return 0;
}

int sim_statics_inverse(const sim_model *m, sim_data *d, const sim_inverse_config *cfg,
                        double *lengths_m, sim_inverse_report *rep, sim_error *err) {
  sim_inverse_report local;
  if (!rep) rep = &local;
  memset(rep, 0, sizeof *rep);
  if (!cfg || cfg->point < 0 || cfg->point >= m->n_points || cfg->n_lines < 1 ||
      cfg->n_lines > SIM_INVERSE_MAX_LINES)
    return sim_error_set(err, SIM_EINVAL, d->t, "inverse statics", "give a point and 1..%d lines",
                         SIM_INVERSE_MAX_LINES);
  const int pn = m->point_node[cfg->point], nl = cfg->n_lines, nf = m->n_free, n3 = 3 * nf;
  if (pn >= nf)
    return sim_error_set(err, SIM_EINVAL, d->t, "inverse statics",
                         "point '%s' is fixed: only a free point can be placed",
                         m->points[cfg->point].name);
  for (int i = 0; i < nl; i++) {
    if (cfg->lines[i] < 0 || cfg->lines[i] >= m->n_lines)
      return sim_error_set(err, SIM_EINVAL, d->t, "inverse statics", "line index %d out of range",
                           cfg->lines[i]);
    for (int j = 0; j < i; j++)
      if (cfg->lines[j] == cfg->lines[i])
        return sim_error_set(err, SIM_EINVAL, d->t, "inverse statics", "line '%s' given twice",
                             m->lines[cfg->lines[i]].name);
  }
  const int nu = n3 + (cfg->statics.hold_attitude ? 0 : 3 * m->n_rigid);
  if (nu > cfg->statics.max_unknowns)
    return sim_error_set(err, SIM_EINVAL, d->t, "inverse statics",
                         "%d unknowns exceed the dense Newton limit of %d", nu,
                         cfg->statics.max_unknowns);
  nwork *w = nwork_create(m, d, cfg->statics.hold_attitude);
  double *xs = malloc(sizeof(double) * (size_t)nu * (2 + (size_t)nl));
  if (!w || !xs) {
    nwork_free(w);
    free(xs);
    return sim_error_set(err, SIM_ENOMEM, d->t, "inverse statics", "out of memory");
  }
  double *xsave = xs, *fl = xs + nu, *sens = xs + 2 * (size_t)nu; /* sens: nl columns of nu */
  int steady = d->steady_air;
  d->steady_air = 1;
  int rc = 0;
  sim_statics_report sr;
  memset(d->y + n3, 0, sizeof(double) * (size_t)n3);
  if (cfg->start_from_chords) {
    double delta[3];
    for (int j = 0; j < 3; j++)
      delta[j] = cfg->target_m[j] - d->y[3 * pn + j];
    chord_start(m, d, cfg, delta);
  }
  double L[SIM_INVERSE_MAX_LINES], dL[SIM_INVERSE_MAX_LINES];
  for (int i = 0; i < nl; i++)
    L[i] = d->line_length[cfg->lines[i]];
  memset(&sr, 0, sizeof sr);
  rc = solve_with(m, d, w, &cfg->statics, &sr, err);
  rep->forward_solves++;
  double r[3], e = INFINITY;
  w->cancel = &cfg->statics.relax.cancel;
  for (int it = 0; rc == 0; it++) {
    if (stop_asked(w->cancel)) {
      rc = sim_error_set(err, SIM_CANCELLED, d->t, "inverse statics",
                         "cancelled after %d iterations", it);
      break;
    }
    for (int j = 0; j < 3; j++)
      r[j] = d->y[3 * pn + j] - cfg->target_m[j];
    e = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    rep->iterations = it;
    if (e <= cfg->tol_m) break;
    if (it >= cfg->max_iter) {
      rc = sim_error_set(err, SIM_ENOCONVERGE, d->t, "inverse statics",
                         "no tether lengths found after %d iterations: the point is %.3g m from "
                         "the target",
                         it, e);
      break;
    }
    /* sensitivity dp/dL at the equilibrium: K dx = dF/dL dL */
    load_y(m, d, w);
    w->stopped = 0;
    jacobian(m, d, w);
    memcpy(w->A, w->K, sizeof(double) * (size_t)nu * nu);
    int lu = w->stopped ? -2 : lu_factor(w, w->A, w->piv, nu);
    if (lu == -2) {
      rc = sim_error_set(err, SIM_CANCELLED, d->t, "inverse statics",
                         "cancelled after %d iterations", it);
      break;
    }
    if (lu != 0) {
      rc = sim_error_set(err, SIM_ENOCONVERGE, d->t, "inverse statics",
                         "the equilibrium has no stiffness (singular tangent matrix): a line "
                         "is slack or a point is held by nothing");
      break;
    }
    double S[3 * SIM_INVERSE_MAX_LINES]; /* S[j nl + i] = dp_j / dL_i */
    for (int i = 0; i < nl; i++) {
      int l = cfg->lines[i];
      double hL = 1e-6 * L[i];
      sim_data_set_line_length_exact(m, d, l, L[i] + hL);
      eval_f(m, d, w, fl);
      sim_data_set_line_length_exact(m, d, l, L[i] - hL);
      eval_f(m, d, w, w->fp);
      sim_data_set_line_length_exact(m, d, l, L[i]);
      double *col = sens + (size_t)i * nu;
      for (int k = 0; k < nu; k++)
        col[k] = (fl[k] - w->fp[k]) / (2.0 * hL);
      lu_solve(w->A, w->piv, nu, col);
      for (int j = 0; j < 3; j++)
        S[j * nl + i] = col[3 * pn + j];
    }
    /* Newton step on L */
    int ok;
    if (nl == 3) {
      double a[9], b[3] = {-r[0], -r[1], -r[2]};
      memcpy(a, S, sizeof a);
      ok = small_solve(a, b, 3) == 0;
      for (int i = 0; i < 3; i++)
        dL[i] = b[i];
    } else if (nl > 3) { /* minimum norm: dL = S^T (S S^T)^-1 (-r) */
      double a[9], b[3] = {-r[0], -r[1], -r[2]};
      for (int p = 0; p < 3; p++)
        for (int q = 0; q < 3; q++) {
          double sum = 0.0;
          for (int i = 0; i < nl; i++)
            sum += S[p * nl + i] * S[q * nl + i];
          a[p * 3 + q] = sum;
        }
      ok = small_solve(a, b, 3) == 0;
      for (int i = 0; i < nl; i++)
        dL[i] = S[i] * b[0] + S[nl + i] * b[1] + S[2 * nl + i] * b[2];
    } else { /* least squares: (S^T S) dL = S^T (-r) */
      double a[SIM_INVERSE_MAX_LINES * SIM_INVERSE_MAX_LINES], b[SIM_INVERSE_MAX_LINES];
      for (int p = 0; p < nl; p++) {
        b[p] = 0.0;
        for (int j = 0; j < 3; j++)
          b[p] -= S[j * nl + p] * r[j];
        for (int q = 0; q < nl; q++) {
          double sum = 0.0;
          for (int j = 0; j < 3; j++)
            sum += S[j * nl + p] * S[j * nl + q];
          a[p * nl + q] = sum;
        }
      }
      ok = small_solve(a, b, nl) == 0;
      for (int i = 0; i < nl; i++)
        dL[i] = b[i];
    }
    if (!ok) {
      char names[200] = "";
      for (int i = 0; i < nl; i++) {
        int l = cfg->lines[i], e0 = m->line_elem0[l], sl = 0;
        for (int k = e0; k < e0 + m->lines[l].n_elements; k++)
          sl += d->elem_strain[k] <= 0.0;
        if (sl) {
          size_t u = strlen(names);
          snprintf(names + u, sizeof names - u, "%s'%s'", u ? ", " : "", m->lines[l].name);
        }
      }
      rc = sim_error_set(err, SIM_ENOCONVERGE, d->t, "inverse statics",
                         "the lengths do not control the position of '%s' there%s%s: the target "
                         "is out of reach of taut lines",
                         m->points[cfg->point].name, names[0] ? "; slack: " : "", names);
      break;
    }
    /* backtracking on |r| */
    memcpy(xsave, d->y, sizeof(double) * (size_t)n3);
    double alpha = 1.0;
    int accepted = 0;
    for (int ls = 0; ls < 10 && !accepted; ls++, alpha *= 0.5) {
      int bad = 0;
      for (int i = 0; i < nl; i++)
        bad |= !(L[i] + alpha * dL[i] > 0.0);
      if (bad) continue;
      for (int i = 0; i < nl; i++)
        sim_data_set_line_length_exact(m, d, cfg->lines[i], L[i] + alpha * dL[i]);
      memcpy(d->y, xsave, sizeof(double) * (size_t)n3);
      memset(&sr, 0, sizeof sr);
      int frc = solve_with(m, d, w, &cfg->statics, &sr, NULL);
      rep->forward_solves++;
      double e2 = 0.0;
      for (int j = 0; j < 3; j++) {
        double q = d->y[3 * pn + j] - cfg->target_m[j];
        e2 += q * q;
      }
      if (frc == 0 && sqrt(e2) < e) accepted = 1;
    }
    if (!accepted) {
      for (int i = 0; i < nl; i++)
        sim_data_set_line_length_exact(m, d, cfg->lines[i], L[i]);
      memcpy(d->y, xsave, sizeof(double) * (size_t)n3);
      if (stop_asked(w->cancel)) {
        rc = sim_error_set(err, SIM_CANCELLED, d->t, "inverse statics",
                           "cancelled after %d iterations", it);
        break;
      }
      rc = sim_error_set(err, SIM_ENOCONVERGE, d->t, "inverse statics",
                         "no length change brings '%s' closer to the target (%.3g m away)",
                         m->points[cfg->point].name, e);
      break;
    }
    for (int i = 0; i < nl; i++)
      L[i] = d->line_length[cfg->lines[i]];
  }
  memset(d->y + n3, 0, sizeof(double) * (size_t)n3);
  sim_update_outputs(m, d);
  d->steady_air = steady;
  if (!steady) sim_update_outputs(m, d);
  rep->error_m = e;
  rep->residual_N = sr.residual_N;
  if (lengths_m)
    for (int i = 0; i < nl; i++)
      lengths_m[i] = d->line_length[cfg->lines[i]];
  nwork_free(w);
  free(xs);
  return rc;
}
