/* sim/implicit.c - the linearly implicit integrator ros2 (sim/implicit.h). */
#include "sim/implicit.h"

#include <math.h>
#include <string.h>

#include "sim/break.h"
#include "sim/system.h"

/* 3x3 matrices, row major. */
static void m3_mul(const double *a, const double *b, double *c) { /* c = a b */
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      c[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
}

static void m3_tmul(const double *a, const double *b, double *c) { /* c = a^T b */
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      c[3 * i + j] = a[i] * b[j] + a[3 + i] * b[3 + j] + a[6 + i] * b[6 + j];
}

/* Inverse of a symmetric positive definite 3x3 matrix (its adjugate over the determinant);
 * 0 when the determinant is not positive (or NaN). */
static int m3_inv_spd(const double *a, double *r) {
  double c00 = a[4] * a[8] - a[5] * a[7], c01 = a[5] * a[6] - a[3] * a[8],
         c02 = a[3] * a[7] - a[4] * a[6];
  double det = a[0] * c00 + a[1] * c01 + a[2] * c02;
  if (!(det > 0.0)) return 0;
  double id = 1.0 / det;
  r[0] = c00 * id;
  r[1] = (a[2] * a[7] - a[1] * a[8]) * id;
  r[2] = (a[1] * a[5] - a[2] * a[4]) * id;
  r[3] = c01 * id;
  r[4] = (a[0] * a[8] - a[2] * a[6]) * id;
  r[5] = (a[2] * a[3] - a[0] * a[5]) * id;
  r[6] = c02 * id;
  r[7] = (a[1] * a[6] - a[0] * a[7]) * id;
  r[8] = (a[0] * a[4] - a[1] * a[3]) * id;
  return 1;
}

/* The block G = alpha q q^T + beta I of element k (imp_el). */
static void el_block(const double *e, double *g) {
  const double al = e[5], be = e[6];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      g[3 * i + j] = al * e[i] * e[j] + (i == j ? be : 0.0);
}

/* S block (i, j) += s B, S of order n (hubs). */
static void hub_add(double *S, int n, int i, int j, const double *b, double s) {
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++)
      S[(3 * i + r) * n + 3 * j + c] += s * b[3 * r + c];
}

/* Dense Cholesky of the hubs' matrix in place (lower triangle); 0 when not positive definite. */
static int cholesky(double *S, int n) {
  for (int j = 0; j < n; j++) {
    double s = S[j * n + j];
    for (int k = 0; k < j; k++)
      s -= S[j * n + k] * S[j * n + k];
    if (!(s > 0.0)) return 0;
    const double l = sqrt(s), il = 1.0 / l;
    S[j * n + j] = l;
    for (int i = j + 1; i < n; i++) {
      double t = S[i * n + j];
      for (int k = 0; k < j; k++)
        t -= S[i * n + k] * S[j * n + k];
      S[i * n + j] = t * il;
    }
  }
  return 1;
}

static void cholesky_solve(const double *L, int n, const double *b, double *x) {
  for (int i = 0; i < n; i++) {
    double t = b[i];
    for (int k = 0; k < i; k++)
      t -= L[i * n + k] * x[k];
    x[i] = t / L[i * n + i];
  }
  for (int i = n - 1; i >= 0; i--) {
    double t = x[i];
    for (int k = i + 1; k < n; k++)
      t -= L[k * n + i] * x[k];
    x[i] = t / L[i * n + i];
  }
}

int sim_implicit_factor(const sim_model *m, sim_data *d, double h) {
  const double gh = SIM_ROS2_GAMMA * h, gh2 = gh * gh;
  const int nh = m->n_hubs, n = 3 * nh;
  /* the elements' blocks from the last evaluation */
  for (int k = 0; k < m->n_elements; k++) {
    double *e = d->imp_el + SIM_IMP_EL * k;
    const double nk = d->elem_tension[k];
    memset(e, 0, sizeof(double) * SIM_IMP_EL);
    if (!(nk > 0.0) || sim_element_broken(d, k)) continue;
    const sim_element *el = &d->elements[k];
    const double *pa = d->pos + 3 * el->a, *pb = d->pos + 3 * el->b;
    double q[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
    double l = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    if (!(l > 0.0)) continue;
    const double il = 1.0 / l, kg = nk * il, ka = el->ea * el->inv_lu - kg;
    e[0] = q[0] * il;
    e[1] = q[1] * il;
    e[2] = q[2] * il;
    e[3] = ka;
    e[4] = kg;
    e[5] = gh * el->cv + gh2 * ka;
    e[6] = gh2 * kg;
  }
  double *S = d->imp_hub;
  memset(S, 0, sizeof(double) * (size_t)n * (size_t)n);
  for (int i = 0; i < nh; i++) {
    double mi = 1.0 / d->inv_mass[m->hub_node[i]];
    for (int r = 0; r < 3; r++)
      S[(3 * i + r) * n + 3 * i + r] = mi;
  }
  double G0[9], G1[9], D[9], P[9], E[9], T[9];
  for (int l = 0; l < m->n_lines; l++) {
    const int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
    const int ha = m->line_hub[2 * l], hb = m->line_hub[2 * l + 1];
    el_block(d->imp_el + SIM_IMP_EL * e0, G0);
    if (ne == 1) {
      if (ha >= 0) hub_add(S, n, ha, ha, G0, 1.0);
      if (hb >= 0) hub_add(S, n, hb, hb, G0, 1.0);
      if (ha >= 0 && hb >= 0) {
        hub_add(S, n, ha, hb, G0, -1.0);
        hub_add(S, n, hb, ha, G0, -1.0);
      }
      continue;
    }
    if (ha >= 0) hub_add(S, n, ha, ha, G0, 1.0);
    /* D = M_1 I + G_0 + G_1, P = -G_0 (the coupling to hub a) */
    for (int i = 0; i < 9; i++)
      P[i] = ha >= 0 ? -G0[i] : 0.0;
    for (int j = 1; j < ne; j++) {
      const int node = d->elements[e0 + j].a;
      double *f = d->imp_node + SIM_IMP_NODE * node, *Dinv = f, *U = f + 9, *V = f + 18;
      el_block(d->imp_el + SIM_IMP_EL * (e0 + j), G1);
      if (j == 1) {
        const double mi = 1.0 / d->inv_mass[node];
        for (int i = 0; i < 9; i++)
          D[i] = G0[i] + G1[i] + (i % 4 == 0 ? mi : 0.0);
      }
      if (!m3_inv_spd(D, Dinv)) return SIM_EDIVERGED;
      for (int i = 0; i < 9; i++)
        E[i] = -G1[i];
      const int last = j == ne - 1;
      if (ha >= 0) {
        m3_mul(Dinv, P, V);
        m3_tmul(P, V, T);
        hub_add(S, n, ha, ha, T, -1.0);
      } else {
        memset(V, 0, sizeof(double) * 9);
      }
      if (!last || hb >= 0)
        m3_mul(Dinv, E, U);
      else
        memset(U, 0, sizeof(double) * 9);
      if (!last) {
        /* the next node: D = M I + G_j + G_j+1 - E U, P = -E V */
        const int nn = d->elements[e0 + j + 1].a;
        double G2[9];
        el_block(d->imp_el + SIM_IMP_EL * (e0 + j + 1), G2);
        m3_mul(E, U, T);
        const double mi = 1.0 / d->inv_mass[nn];
        for (int i = 0; i < 9; i++)
          D[i] = G1[i] + G2[i] - T[i] + (i % 4 == 0 ? mi : 0.0);
        if (ha >= 0) {
          m3_mul(E, V, T);
          for (int i = 0; i < 9; i++)
            P[i] = -T[i];
        }
      } else if (hb >= 0) {
        hub_add(S, n, hb, hb, G1, 1.0);
        m3_mul(E, U, T);
        hub_add(S, n, hb, hb, T, -1.0);
        if (ha >= 0) {
          m3_tmul(P, U, T);
          hub_add(S, n, ha, hb, T, -1.0);
          m3_mul(E, V, T);
          hub_add(S, n, hb, ha, T, -1.0);
        }
      }
      memcpy(G0, G1, sizeof G0);
    }
  }
  return n == 0 || cholesky(S, n) ? 0 : SIM_EDIVERGED;
}

/* u_rel = x_b - x_a of an element's ends (NULL end: fixed, 0). */
static inline void rel(const double *xa, const double *xb, double *u) {
  for (int i = 0; i < 3; i++)
    u[i] = (xb ? xb[i] : 0.0) - (xa ? xa[i] : 0.0);
}

void sim_implicit_solve(const sim_model *m, sim_data *d, double h, double *r) {
  const double gh = SIM_ROS2_GAMMA * h;
  const int nf = m->n_free, nh = m->n_hubs, n = 3 * nh;
  double *rx = r, *rv = r + 3 * nf;
  double *bh = d->imp_hub + (size_t)n * (size_t)n, *xh = bh + n;
  /* b = M r_v - gamma h K r_x: interior nodes into their c slots, hubs into bh */
  for (int i = 0; i < nf; i++) {
    const double mi = 1.0 / d->inv_mass[i];
    const int hi = m->hub_of[i];
    double *b = hi >= 0 ? bh + 3 * hi : d->imp_node + SIM_IMP_NODE * i + 27;
    b[0] = mi * rv[3 * i];
    b[1] = mi * rv[3 * i + 1];
    b[2] = mi * rv[3 * i + 2];
  }
  for (int l = 0; l < m->n_lines; l++) {
    const int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
    const int ha = m->line_hub[2 * l], hb = m->line_hub[2 * l + 1];
    for (int j = 0; j < ne; j++) {
      const double *e = d->imp_el + SIM_IMP_EL * (e0 + j);
      if (e[3] == 0.0 && e[4] == 0.0) continue;
      const sim_element *el = &d->elements[e0 + j];
      const double *xa, *xb;
      double *ba, *bb;
      if (j == 0) {
        xa = ha >= 0 ? rx + 3 * m->hub_node[ha] : NULL;
        ba = ha >= 0 ? bh + 3 * ha : NULL;
      } else {
        xa = rx + 3 * el->a;
        ba = d->imp_node + SIM_IMP_NODE * el->a + 27;
      }
      if (j == ne - 1) {
        xb = hb >= 0 ? rx + 3 * m->hub_node[hb] : NULL;
        bb = hb >= 0 ? bh + 3 * hb : NULL;
      } else {
        xb = rx + 3 * el->b;
        bb = d->imp_node + SIM_IMP_NODE * el->b + 27;
      }
      double u[3];
      rel(xa, xb, u);
      const double qu = e[0] * u[0] + e[1] * u[1] + e[2] * u[2];
      for (int i = 0; i < 3; i++) {
        const double ku = gh * (e[3] * qu * e[i] + e[4] * u[i]);
        if (ba) ba[i] += ku;
        if (bb) bb[i] -= ku;
      }
    }
  }
  /* forward elimination along every line onto its hubs */
  for (int l = 0; l < m->n_lines; l++) {
    const int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
    const int ha = m->line_hub[2 * l], hb = m->line_hub[2 * l + 1];
    for (int j = 1; j < ne; j++) {
      const double *f = d->imp_node + SIM_IMP_NODE * d->elements[e0 + j].a, *U = f + 9,
                   *V = f + 18, *c = f + 27;
      double *cn = j < ne - 1 ? d->imp_node + SIM_IMP_NODE * d->elements[e0 + j + 1].a + 27
                   : hb >= 0  ? bh + 3 * hb
                              : NULL;
      for (int i = 0; i < 3; i++) {
        if (ha >= 0) bh[3 * ha + i] -= V[i] * c[0] + V[3 + i] * c[1] + V[6 + i] * c[2];
        if (cn) cn[i] -= U[i] * c[0] + U[3 + i] * c[1] + U[6 + i] * c[2];
      }
    }
  }
  if (n) cholesky_solve(d->imp_hub, n, bh, xh);
  /* the hubs' velocities, then back along every line */
  for (int i = 0; i < nh; i++)
    for (int c = 0; c < 3; c++)
      rv[3 * m->hub_node[i] + c] = xh[3 * i + c];
  for (int l = 0; l < m->n_lines; l++) {
    const int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
    const int ha = m->line_hub[2 * l], hb = m->line_hub[2 * l + 1];
    const double *xa = ha >= 0 ? xh + 3 * ha : NULL;
    const double *xn = hb >= 0 ? xh + 3 * hb : NULL;
    for (int j = ne - 1; j >= 1; j--) {
      const int node = d->elements[e0 + j].a;
      const double *f = d->imp_node + SIM_IMP_NODE * node, *Dinv = f, *U = f + 9, *V = f + 18,
                   *c = f + 27;
      double *x = rv + 3 * node;
      for (int i = 0; i < 3; i++) {
        double t = Dinv[3 * i] * c[0] + Dinv[3 * i + 1] * c[1] + Dinv[3 * i + 2] * c[2];
        if (xn) t -= U[3 * i] * xn[0] + U[3 * i + 1] * xn[1] + U[3 * i + 2] * xn[2];
        if (xa) t -= V[3 * i] * xa[0] + V[3 * i + 1] * xa[1] + V[3 * i + 2] * xa[2];
        x[i] = t;
      }
      xn = x;
    }
  }
  for (int i = 0; i < 3 * nf; i++)
    rx[i] += gh * rv[i];
}

int sim_implicit_step_ros2(const sim_model *m, sim_data *d, double dt) {
  const int ns = m->n_state;
  double *y = d->y, *k1 = d->k[0], *k2 = d->k[1], *yt = d->ytmp;
  const double t = d->t;
  sim_derivative(m, d, t, y, k1);
  if (sim_implicit_factor(m, d, dt)) return SIM_EDIVERGED;
  sim_implicit_solve(m, d, dt, k1);
  for (int i = 0; i < ns; i++)
    yt[i] = y[i] + dt * k1[i];
  sim_derivative(m, d, t + dt, yt, k2);
  for (int i = 0; i < ns; i++)
    k2[i] -= 2.0 * k1[i];
  sim_implicit_solve(m, d, dt, k2);
  for (int i = 0; i < ns; i++)
    y[i] += dt * (1.5 * k1[i] + 0.5 * k2[i]);
  d->t = t + dt;
  return 0;
}
