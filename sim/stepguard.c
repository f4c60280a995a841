/* sim/stepguard.c - omega_max by power iteration on the stiffness (sim/stepguard.h). */
#include "sim/stepguard.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sim/implicit.h"
#include "sim/system.h"

sim_omega *sim_omega_create(const sim_model *m) {
  size_t n3 = 3 * (size_t)m->n_free, ns = (size_t)m->n_state;
  size_t nl = (size_t)m->n_lines;
  size_t ne = SIM_IMP_EL * (size_t)m->n_elements;
  sim_omega *o = calloc(1, sizeof *o + sizeof(double) * (3 * n3 + 3 * ns + nl + ne));
  if (!o) return NULL;
  double *base = (double *)(o + 1);
  o->n3 = (int)n3;
  o->w = base;
  o->v = base + n3;
  o->y1 = base + 2 * n3;
  o->f0 = o->y1 + ns;
  o->f1 = o->f0 + ns;
  o->len_ref = o->f1 + ns;
  o->kv = o->len_ref + nl;
  o->el = o->kv + n3;
  o->line = -1;
  return o;
}

void sim_omega_free(sim_omega *o) {
  free(o);
}

double sim_omega_dt_limit(const char *name) {
  if (strcmp(name, "rk4") == 0) return 2.0 * sqrt(2.0);
  if (strcmp(name, "semi_implicit_euler") == 0) return 2.0;
  if (strcmp(name, "ros2") == 0) return 0.5;
  return 0.0;
}

/* The alternating (Nyquist) pattern along every line, plus a small deterministic spread
 * over all free nodes and directions so that every mode has a component. Into o->v. */
static void start_vector(const sim_model *m, const sim_data *d, sim_omega *o) {
  unsigned long long s = 0x9e3779b97f4a7c15ull;
  for (int i = 0; i < o->n3; i++) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    o->v[i] = 0.1 * ((double)(s >> 11) / 9007199254740992.0 - 0.5);
  }
  for (int l = 0; l < m->n_lines; l++) {
    const int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
    const double *pa = d->pos + 3 * d->elements[e0].a,
                 *pb = d->pos + 3 * d->elements[e0 + ne - 1].b;
    double q[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
    double ql = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    if (!(ql > 0.0)) continue;
    for (int k = 0; k < ne; k++) {
      int n = d->elements[e0 + k].b;
      if (n >= m->n_free) continue;
      double sg = (k % 2) ? -1.0 : 1.0;
      for (int j = 0; j < 3; j++)
        o->v[3 * n + j] += sg * q[j] / ql;
    }
  }
}

/* The line holding the largest strain energy of the mode v (o->line). */
static void attribute_line(const sim_model *m, const sim_data *d, sim_omega *o) {
  double best = -1.0;
  o->line = -1;
  for (int l = 0; l < m->n_lines; l++) {
    double e = 0.0;
    for (int k = m->line_elem0[l]; k < m->line_elem0[l] + m->lines[l].n_elements; k++) {
      const sim_element *el = &d->elements[k];
      if (!(d->elem_strain[k] > 0.0)) continue;
      int ca = sim_node_carrier(m, el->a), cb = sim_node_carrier(m, el->b);
      const double *pa = d->pos + 3 * el->a, *pb = d->pos + 3 * el->b;
      double dq[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
      double ql = sqrt(dq[0] * dq[0] + dq[1] * dq[1] + dq[2] * dq[2]), dv = 0.0;
      if (!(ql > 0.0)) continue;
      for (int j = 0; j < 3; j++)
        dv +=
            ((cb >= 0 ? o->v[3 * cb + j] : 0.0) - (ca >= 0 ? o->v[3 * ca + j] : 0.0)) * dq[j] / ql;
      e += el->ea * el->inv_lu * dv * dv;
    }
    if (e > best) {
      best = e;
      o->line = l;
    }
  }
}

double sim_omega_estimate(const sim_model *m, sim_data *d, sim_omega *o, int n_iter) {
  const int n3 = o->n3, ns = m->n_state, save = d->steady_air;
  if (n3 == 0) return 0.0;
  if (n_iter <= 0) n_iter = o->started ? SIM_OMEGA_ITER_WARM : SIM_OMEGA_ITER_FIRST;
  d->steady_air = 1;
  sim_derivative(m, d, d->t, d->y, o->f0);
  if (o->residual) sim_implicit_elements(m, d, 0.0, o->el); /* K_W at the state */
  if (!o->started) {
    start_vector(m, d, o);
    for (int i = 0; i < n3; i++)
      o->w[i] = o->v[i] / sqrt(d->inv_mass[i / 3]);
    o->started = 1;
  }
  double lmin = INFINITY;
  for (int k = 0; k < m->n_elements; k++)
    lmin = fmin(lmin, d->elements[k].lu);
  const double h = 1e-6 * (isfinite(lmin) ? lmin : 1.0); /* largest displacement (m) */
  double rq = 0.0;
  for (int it = 0; it < n_iter; it++) {
    double nw = 0.0;
    for (int i = 0; i < n3; i++)
      nw += o->w[i] * o->w[i];
    nw = sqrt(nw);
    if (!(nw > 0.0) || !isfinite(nw)) { /* restart from the pattern */
      o->started = 0;
      break;
    }
    double vmax = 0.0;
    for (int i = 0; i < n3; i++) {
      o->w[i] /= nw;
      o->v[i] = o->w[i] * sqrt(d->inv_mass[i / 3]);
      vmax = fmax(vmax, fabs(o->v[i]));
    }
    const double eps = h / vmax;
    memcpy(o->y1, d->y, sizeof(double) * (size_t)ns);
    for (int i = 0; i < n3; i++)
      o->y1[i] += eps * o->v[i];
    sim_derivative(m, d, d->t, o->y1, o->f1);
    if (o->residual) sim_implicit_stiffness(m, d, o->el, o->v, o->kv);
    rq = 0.0;
    for (int i = 0; i < n3; i++) {
      const double im = d->inv_mass[i / 3];
      double av = -(o->f1[n3 + i] - o->f0[n3 + i]) / eps;
      if (o->residual) av -= im * o->kv[i];
      double bw = av / sqrt(im);
      rq += o->w[i] * bw;
      o->w[i] = bw;
    }
  }
  attribute_line(m, d, o);
  d->steady_air = save;
  o->omega2 = rq;
  return rq > 0.0 ? sqrt(rq) : 0.0;
}
