/* sim/implicit.c - the linearly implicit integrator ros2 (sim/implicit.h). */
#include "sim/implicit.h"

#include <math.h>
#include <string.h>

#include "sim/break.h"
#include "sim/quat.h"
#include "sim/rigid.h"
#include "sim/system.h"

/* 3x3 matrices, row major. */
static void m3_mul(const double *a, const double *b, double *c) { /* c = a b */
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      c[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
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

/* Small dense products, row major, inner dimension 3: c (3 x n) = a (3 x 3) b (3 x n);
 * c (r x n) = a^T b with a 3 x r, b 3 x n. */
static inline void mul3(const double *restrict a, const double *restrict b, double *restrict c,
                        int n) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < n; j++)
      c[i * n + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[n + j] + a[3 * i + 2] * b[2 * n + j];
}

static inline void tmul3(const double *restrict a, const double *restrict b, double *restrict c,
                         int r, int n) {
  for (int i = 0; i < r; i++)
    for (int j = 0; j < n; j++)
      c[i * n + j] = a[i] * b[j] + a[r + i] * b[n + j] + a[2 * r + i] * b[2 * n + j];
}

/* General: c (r x n) = a (r x k) b (k x n). */
static void mul(const double *a, const double *b, double *c, int r, int k, int n) {
  for (int i = 0; i < r; i++)
    for (int j = 0; j < n; j++) {
      double t = 0.0;
      for (int l = 0; l < k; l++)
        t += a[i * k + l] * b[l * n + j];
      c[i * n + j] = t;
    }
}

/* S block at unknowns (i0, j0) += s B (r x c), S of order n. */
static inline void hub_add(double *S, int n, int i0, int j0, const double *b, int r, int c,
                           double s) {
  for (int i = 0; i < r; i++)
    for (int j = 0; j < c; j++)
      S[(i0 + i) * n + j0 + j] += s * b[i * c + j];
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

/* Where the hubs' arrays are in d->imp_hub (sim/model.h). */
typedef struct hubs {
  int n;       /* unknowns (-) */
  double *S;   /* matrix, then its Cholesky factor (n x n) */
  double *b;   /* right-hand side (n) */
  double *x;   /* solution (n); the hubs' r_x while the right-hand side is built */
  double *hub; /* per hub: rotation matrix (9), mass block (36) */
  double *T;   /* per line: the maps of its ends a, b (18 each) */
  double *st;  /* the factor's t (s), h (s), steps since, breaks */
} hubs;

static hubs hubs_of(const sim_model *m, sim_data *d) {
  hubs h;
  h.n = m->hub_off[m->n_hubs];
  h.S = d->imp_hub;
  h.b = h.S + (size_t)h.n * (size_t)h.n;
  h.x = h.b + h.n;
  h.hub = h.x + h.n;
  h.T = h.hub + 45 * (size_t)m->n_hubs;
  h.st = h.T + 36 * (size_t)m->n_lines;
  return h;
}

/* T (3 x dof) of line l's end j on hub h: the end's displacement T u_h from the hub's unknowns,
 * [I] for a point mass, [I, -[rho]x] for a rigid body (rho = R r_k the attachment point's offset
 * from O, inertial; 0 at O). Returns dof. */
static int end_map(const sim_model *m, const hubs *H, int l, int j, int h, double *T) {
  const int r = m->hub_rigid[h], dof = r >= 0 ? 6 : 3;
  memset(T, 0, sizeof(double) * 3 * (size_t)dof);
  for (int i = 0; i < 3; i++)
    T[i * dof + i] = 1.0;
  const int k = m->line_att[2 * l + j];
  if (r < 0 || k < 0) return dof;
  const double *R = H->hub + 45 * h, *rk = m->rigids[r].attach_r[k];
  double p[3];
  for (int i = 0; i < 3; i++)
    p[i] = R[3 * i] * rk[0] + R[3 * i + 1] * rk[1] + R[3 * i + 2] * rk[2];
  /* -[rho]x */
  T[0 * 6 + 4] = p[2];
  T[0 * 6 + 5] = -p[1];
  T[1 * 6 + 3] = -p[2];
  T[1 * 6 + 5] = p[0];
  T[2 * 6 + 3] = p[1];
  T[2 * 6 + 4] = -p[0];
  return dof;
}

/* The hubs' rotation matrices and mass blocks (m for a point; R6 M6 R6^T for a rigid body: its
 * 6x6 mass matrix about O, body axes, sim/rigid.h, turned to inertial axes), into H->hub and
 * onto the diagonal of S. */
static void hub_masses(const sim_model *m, sim_data *d, const hubs *H) {
  for (int h = 0; h < m->n_hubs; h++) {
    const int o = m->hub_off[h], r = m->hub_rigid[h];
    double *R = H->hub + 45 * h, *M = R + 9;
    if (r < 0) {
      M[0] = 1.0 / d->inv_mass[m->hub_node[h]];
      for (int i = 0; i < 3; i++)
        H->S[(o + i) * H->n + o + i] = M[0];
      continue;
    }
    const sim_rigid *rb = &m->rigids[r];
    sim_quat_to_matrix(d->y + rb->y0, R);
    double R6[36] = {0}, R6t[36], T6[36];
    for (int i = 0; i < 3; i++)
      for (int j = 0; j < 3; j++)
        R6[6 * i + j] = R6[6 * (i + 3) + j + 3] = R[3 * i + j];
    for (int i = 0; i < 6; i++)
      for (int j = 0; j < 6; j++)
        R6t[6 * i + j] = R6[6 * j + i];
    mul(R6, rb->m6, T6, 6, 6, 6);
    mul(T6, R6t, M, 6, 6, 6);
    hub_add(H->S, H->n, o, o, M, 6, 6, 1.0);
  }
}

void sim_implicit_elements(const sim_model *m, const sim_data *d, double h, double *out) {
  const double gh = SIM_ROS2_GAMMA * h, gh2 = gh * gh;
  for (int k = 0; k < m->n_elements; k++) {
    double *e = out + SIM_IMP_EL * k;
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
}

void sim_implicit_stiffness(const sim_model *m, const sim_data *d, const double *el_data,
                            const double *v, double *out) {
  memset(out, 0, sizeof(double) * 3 * (size_t)m->n_free);
  for (int k = 0; k < m->n_elements; k++) {
    const double *e = el_data + SIM_IMP_EL * k;
    if (e[3] == 0.0 && e[4] == 0.0) continue;
    const sim_element *el = &d->elements[k];
    const int ca = sim_node_carrier(m, el->a), cb = sim_node_carrier(m, el->b);
    double u[3];
    for (int i = 0; i < 3; i++)
      u[i] = (cb >= 0 ? v[3 * cb + i] : 0.0) - (ca >= 0 ? v[3 * ca + i] : 0.0);
    const double qu = e[0] * u[0] + e[1] * u[1] + e[2] * u[2];
    for (int i = 0; i < 3; i++) {
      const double ku = e[3] * qu * e[i] + e[4] * u[i];
      if (ca >= 0) out[3 * ca + i] -= ku;
      if (cb >= 0) out[3 * cb + i] += ku;
    }
  }
}

#if defined(__x86_64__) && !defined(SIM_NO_AVX2)
__attribute__((target_clones("avx2", "default")))
#endif
int sim_implicit_factor(const sim_model *m, sim_data *d, double h) {
  sim_implicit_elements(m, d, h, d->imp_el);
  const hubs H = hubs_of(m, d);
  const int n = H.n;
  double *S = H.S;
  memset(S, 0, sizeof(double) * (size_t)n * (size_t)n);
  hub_masses(m, d, &H);
  double G0[9], G1[9], G2[9], D[9], P[18], E[18], T[36], GT[18];
  for (int l = 0; l < m->n_lines; l++) {
    const int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
    const int ha = m->line_hub[2 * l], hb = m->line_hub[2 * l + 1];
    double *Ta = H.T + 36 * l, *Tb = Ta + 18;
    const int da = ha >= 0 ? end_map(m, &H, l, 0, ha, Ta) : 0;
    const int db = hb >= 0 ? end_map(m, &H, l, 1, hb, Tb) : 0;
    const int oa = ha >= 0 ? m->hub_off[ha] : 0, ob = hb >= 0 ? m->hub_off[hb] : 0;
    el_block(d->imp_el + SIM_IMP_EL * e0, G0);
    if (ne == 1) {
      if (ha >= 0) {
        mul3(G0, Ta, GT, da);
        tmul3(Ta, GT, T, da, da);
        hub_add(S, n, oa, oa, T, da, da, 1.0);
      }
      if (hb >= 0) {
        mul3(G0, Tb, GT, db);
        tmul3(Tb, GT, T, db, db);
        hub_add(S, n, ob, ob, T, db, db, 1.0);
      }
      if (ha >= 0 && hb >= 0) {
        tmul3(Ta, GT, T, da, db); /* GT = G Tb */
        hub_add(S, n, oa, ob, T, da, db, -1.0);
        mul3(G0, Ta, GT, da);
        tmul3(Tb, GT, T, db, da);
        hub_add(S, n, ob, oa, T, db, da, -1.0);
      }
      continue;
    }
    if (ha >= 0) { /* S_aa += Ta^T G Ta; P = -G Ta: the first node's coupling to hub a */
      mul3(G0, Ta, P, da);
      tmul3(Ta, P, T, da, da);
      hub_add(S, n, oa, oa, T, da, da, 1.0);
      for (int i = 0; i < 3 * da; i++)
        P[i] = -P[i];
    }
    el_block(d->imp_el + SIM_IMP_EL * (e0 + 1), G1);
    {
      const int node = d->elements[e0 + 1].a;
      const double mi = 1.0 / d->inv_mass[node];
      d->imp_node[SIM_IMP_NODE * node + 48] = mi;
      for (int i = 0; i < 9; i++)
        D[i] = G0[i] + G1[i] + (i % 4 == 0 ? mi : 0.0);
    }
    for (int j = 1; j < ne; j++) {
      const int node = d->elements[e0 + j].a;
      double *f = d->imp_node + SIM_IMP_NODE * node, *Dinv = f, *U = f + 9, *V = f + 27;
      if (!m3_inv_spd(D, Dinv)) return SIM_EDIVERGED;
      const int last = j == ne - 1;
      if (ha >= 0) {
        mul3(Dinv, P, V, da);
        tmul3(P, V, T, da, da);
        hub_add(S, n, oa, oa, T, da, da, -1.0);
      }
      if (!last) {
        /* the next node: D = M I + G_j + G_j+1 - E U with E = -G_j, P = -E V */
        for (int i = 0; i < 9; i++)
          E[i] = -G1[i];
        m3_mul(Dinv, E, U);
        const int nn = d->elements[e0 + j + 1].a;
        el_block(d->imp_el + SIM_IMP_EL * (e0 + j + 1), G2);
        m3_mul(E, U, T);
        const double mi = 1.0 / d->inv_mass[nn];
        d->imp_node[SIM_IMP_NODE * nn + 48] = mi;
        for (int i = 0; i < 9; i++)
          D[i] = G1[i] + G2[i] - T[i] + (i % 4 == 0 ? mi : 0.0);
        if (ha >= 0) {
          mul3(E, V, T, da);
          for (int i = 0; i < 3 * da; i++)
            P[i] = -T[i];
        }
        memcpy(G1, G2, sizeof G1);
      } else if (hb >= 0) {
        /* the last node's coupling to hub b, E = -G Tb; S_bb += Tb^T G Tb */
        mul3(G1, Tb, GT, db);
        tmul3(Tb, GT, T, db, db);
        hub_add(S, n, ob, ob, T, db, db, 1.0);
        for (int i = 0; i < 3 * db; i++)
          E[i] = -GT[i];
        mul3(Dinv, E, U, db);
        tmul3(E, U, T, db, db);
        hub_add(S, n, ob, ob, T, db, db, -1.0);
        if (ha >= 0) {
          tmul3(P, U, T, da, db);
          hub_add(S, n, oa, ob, T, da, db, -1.0);
          tmul3(E, V, T, db, da);
          hub_add(S, n, ob, oa, T, db, da, -1.0);
        }
      }
    }
  }
  return n == 0 || cholesky(S, n) ? 0 : SIM_EDIVERGED;
}

/* ku = gamma h K_e (x_b - x_a) of element e (imp_el). */
static inline void el_ku(const double *e, const double *xa, const double *xb, double gh,
                         double ku[3]) {
  const double u0 = xb[0] - xa[0], u1 = xb[1] - xa[1], u2 = xb[2] - xa[2];
  const double qu = e[0] * u0 + e[1] * u1 + e[2] * u2, a = gh * e[3] * qu, b = gh * e[4];
  ku[0] = a * e[0] + b * u0;
  ku[1] = a * e[1] + b * u1;
  ku[2] = a * e[2] + b * u2;
}

/* y (3) = A (3 x n) x and y (n) = A^T x, A row major; n is a constant in every inlined copy. */
#define AT_INLINE static inline __attribute__((always_inline))
AT_INLINE void mvc(const double *restrict a, const double *restrict x, double *restrict y,
                   const int n) {
  for (int i = 0; i < 3; i++) {
    double t = 0.0;
    for (int k = 0; k < n; k++)
      t += a[i * n + k] * x[k];
    y[i] = t;
  }
}

AT_INLINE void tmvc_sub(const double *restrict a, const double *restrict x, double *restrict y,
                        const int n) {
  for (int k = 0; k < n; k++)
    y[k] -= a[k] * x[0] + a[n + k] * x[1] + a[2 * n + k] * x[2];
}

/* Line l's forward pass of sim_implicit_solve: the right-hand side M r_v - gamma h K r_x of its
 * interior nodes (into their c slots) and of its end hubs (H->b), each node eliminated as soon as
 * its c is complete (onto the next node and hub a). da, db: the end hubs' unknowns (0 = fixed
 * end), constants in each copy (LINE_DISPATCH). */
AT_INLINE void line_forward(const sim_model *m, sim_data *d, const hubs *H, int l, double gh,
                            const double *rx, const double *rv, const int da, const int db) {
  static const double zero[3] = {0, 0, 0};
  const int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
  const double *Ta = H->T + 36 * l, *Tb = Ta + 18;
  double *bha = da ? H->b + m->hub_off[m->line_hub[2 * l]] : NULL;
  double *bhb = db ? H->b + m->hub_off[m->line_hub[2 * l + 1]] : NULL;
  double xa_end[3], xb_end[3], ku[3], mku[3];
  if (da)
    mvc(Ta, H->x + m->hub_off[m->line_hub[2 * l]], xa_end, da);
  else
    memcpy(xa_end, zero, sizeof xa_end);
  if (db)
    mvc(Tb, H->x + m->hub_off[m->line_hub[2 * l + 1]], xb_end, db);
  else
    memcpy(xb_end, zero, sizeof xb_end);
  const double *e = d->imp_el + SIM_IMP_EL * e0;
  if (ne == 1) {
    el_ku(e, xa_end, xb_end, gh, ku);
    for (int i = 0; i < 3; i++)
      mku[i] = -ku[i];
    if (da) tmvc_sub(Ta, mku, bha, da);
    if (db) tmvc_sub(Tb, ku, bhb, db);
    return;
  }
  int node = d->elements[e0 + 1].a;
  double *c = d->imp_node + SIM_IMP_NODE * node + 45;
  el_ku(e, xa_end, rx + 3 * node, gh, ku);
  for (int i = 0; i < 3; i++)
    c[i] = c[3] * rv[3 * node + i] - ku[i];
  if (da) {
    for (int i = 0; i < 3; i++)
      mku[i] = -ku[i];
    tmvc_sub(Ta, mku, bha, da);
  }
  for (int j = 1; j < ne - 1; j++) { /* interior: the next node is a node */
    const double *U = c - 45 + 9, *V = c - 45 + 27;
    const int next = d->elements[e0 + j + 1].a;
    el_ku(e + SIM_IMP_EL * j, rx + 3 * node, rx + 3 * next, gh, ku);
    for (int i = 0; i < 3; i++)
      c[i] += ku[i];
    if (da) tmvc_sub(V, c, bha, da); /* eliminate the node: hub a */
    double *cn = d->imp_node + SIM_IMP_NODE * next + 45;
    for (int i = 0; i < 3; i++)
      cn[i] = cn[3] * rv[3 * next + i] - ku[i];
    tmvc_sub(U, c, cn, 3);
    node = next;
    c = cn;
  }
  { /* the last interior node: onto hub b */
    const double *U = c - 45 + 9, *V = c - 45 + 27;
    el_ku(e + SIM_IMP_EL * (ne - 1), rx + 3 * node, xb_end, gh, ku);
    for (int i = 0; i < 3; i++)
      c[i] += ku[i];
    if (da) tmvc_sub(V, c, bha, da);
    if (db) {
      tmvc_sub(Tb, ku, bhb, db);
      tmvc_sub(U, c, bhb, db);
    }
  }
}

/* Line l's back-substitution: its interior nodes' k_v into rv from the hubs' H->x. */
AT_INLINE void line_back(const sim_model *m, sim_data *d, const hubs *H, int l, double *rv,
                         const int da, const int db) {
  const int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
  if (ne < 2) return;
  const double *xa = da ? H->x + m->hub_off[m->line_hub[2 * l]] : NULL;
  const double *xb = db ? H->x + m->hub_off[m->line_hub[2 * l + 1]] : NULL;
  int node = d->elements[e0 + ne - 1].a;
  const double *f = d->imp_node + SIM_IMP_NODE * node;
  double *x = rv + 3 * node, t[3];
  mvc(f, f + 45, x, 3); /* D^-1 c */
  if (db) {
    mvc(f + 9, xb, t, db);
    for (int i = 0; i < 3; i++)
      x[i] -= t[i];
  }
  if (da) {
    mvc(f + 27, xa, t, da);
    for (int i = 0; i < 3; i++)
      x[i] -= t[i];
  }
  for (int j = ne - 2; j >= 1; j--) {
    const double *xn = x;
    node = d->elements[e0 + j].a;
    f = d->imp_node + SIM_IMP_NODE * node;
    x = rv + 3 * node;
    double t1[3], t2[3];
    mvc(f, f + 45, t1, 3);
    mvc(f + 9, xn, t2, 3);
    for (int i = 0; i < 3; i++)
      x[i] = t1[i] - t2[i];
    if (da) {
      mvc(f + 27, xa, t, da);
      for (int i = 0; i < 3; i++)
        x[i] -= t[i];
    }
  }
}

/* Unknowns of hub h (3 a node, 6 a rigid body); 0 for no hub (h < 0). */
static inline int hub_size(const sim_model *m, int h) {
  return h >= 0 ? m->hub_off[h + 1] - m->hub_off[h] : 0;
}

/* F(..., da, db) with da, db in {0, 3, 6} as constants. */
#define LINE_DISPATCH(F, da, db, ...)                                                              \
  switch (3 * ((da) / 3) + (db) / 3) {                                                             \
  case 0:                                                                                          \
    F(__VA_ARGS__, 0, 0);                                                                          \
    break;                                                                                         \
  case 1:                                                                                          \
    F(__VA_ARGS__, 0, 3);                                                                          \
    break;                                                                                         \
  case 2:                                                                                          \
    F(__VA_ARGS__, 0, 6);                                                                          \
    break;                                                                                         \
  case 3:                                                                                          \
    F(__VA_ARGS__, 3, 0);                                                                          \
    break;                                                                                         \
  case 4:                                                                                          \
    F(__VA_ARGS__, 3, 3);                                                                          \
    break;                                                                                         \
  case 5:                                                                                          \
    F(__VA_ARGS__, 3, 6);                                                                          \
    break;                                                                                         \
  case 6:                                                                                          \
    F(__VA_ARGS__, 6, 0);                                                                          \
    break;                                                                                         \
  case 7:                                                                                          \
    F(__VA_ARGS__, 6, 3);                                                                          \
    break;                                                                                         \
  default:                                                                                         \
    F(__VA_ARGS__, 6, 6);                                                                          \
    break;                                                                                         \
  }

/* Elementwise and fixed-order (no reassociation, no contraction): the AVX2 clone gives the same
 * numbers as the default one. */
#if defined(__x86_64__) && !defined(SIM_NO_AVX2)
__attribute__((target_clones("avx2", "default")))
#endif
void sim_implicit_solve(const sim_model *m, sim_data *d, double h, double *r) {
  const double gh = SIM_ROS2_GAMMA * h;
  const int nf = m->n_free;
  const hubs H = hubs_of(m, d);
  double *rx = r, *rv = r + 3 * nf;
  /* the hubs: b = M a (a rigid body's (a_O, R r_omega)), and their r_x (a rigid body's rotation
     2 R (q* (x) r_q)_vec, inertial) into H.x while the right-hand side is built */
  for (int hh = 0; hh < m->n_hubs; hh++) {
    const int o = m->hub_off[hh], node = m->hub_node[hh], rr = m->hub_rigid[hh];
    const double *R = H.hub + 45 * hh, *M = R + 9;
    double acc[6];
    for (int i = 0; i < 3; i++) {
      H.x[o + i] = rx[3 * node + i];
      acc[i] = rv[3 * node + i];
    }
    if (rr < 0) {
      for (int i = 0; i < 3; i++)
        H.b[o + i] = M[0] * acc[i];
      continue;
    }
    const sim_rigid *rb = &m->rigids[rr];
    const double *q = d->y + rb->y0, *rq = r + rb->y0, *rw = r + rb->y0 + 4;
    /* (q* (x) r_q)_vec = w r_v - r_0 v - v x r_v */
    double t[3] = {q[0] * rq[1] - rq[0] * q[1] - (q[2] * rq[3] - q[3] * rq[2]),
                   q[0] * rq[2] - rq[0] * q[2] - (q[3] * rq[1] - q[1] * rq[3]),
                   q[0] * rq[3] - rq[0] * q[3] - (q[1] * rq[2] - q[2] * rq[1])};
    for (int i = 0; i < 3; i++) {
      H.x[o + 3 + i] = 2.0 * (R[3 * i] * t[0] + R[3 * i + 1] * t[1] + R[3 * i + 2] * t[2]);
      acc[3 + i] = R[3 * i] * rw[0] + R[3 * i + 1] * rw[1] + R[3 * i + 2] * rw[2];
    }
    mul(M, acc, H.b + o, 6, 6, 1);
  }
  /* per line, one pass from end a to end b (line_forward), the hubs' dense solve, then back along
     every line (line_back); each specialised on the end hubs' sizes */
  for (int l = 0; l < m->n_lines; l++)
    LINE_DISPATCH(line_forward, hub_size(m, m->line_hub[2 * l]),
                  hub_size(m, m->line_hub[2 * l + 1]), m, d, &H, l, gh, rx, rv);
  if (H.n) cholesky_solve(H.S, H.n, H.b, H.x);
  for (int l = 0; l < m->n_lines; l++)
    LINE_DISPATCH(line_back, hub_size(m, m->line_hub[2 * l]), hub_size(m, m->line_hub[2 * l + 1]),
                  m, d, &H, l, rv);
  /* the hubs: k_v of O; a rigid body's k_omega = R^T k_theta, k_q = r_q + gamma h Q k_omega */
  for (int hh = 0; hh < m->n_hubs; hh++) {
    const int o = m->hub_off[hh], node = m->hub_node[hh], rr = m->hub_rigid[hh];
    for (int i = 0; i < 3; i++)
      rv[3 * node + i] = H.x[o + i];
    if (rr < 0) continue;
    const sim_rigid *rb = &m->rigids[rr];
    const double *R = H.hub + 45 * hh, *kt = H.x + o + 3, *q = d->y + rb->y0;
    double *kq = r + rb->y0, *kw = r + rb->y0 + 4;
    for (int i = 0; i < 3; i++)
      kw[i] = R[i] * kt[0] + R[3 + i] * kt[1] + R[6 + i] * kt[2];
    /* Q k_omega = 1/2 q (x) (0, k_omega) = 1/2 (-v.k, w k + v x k) */
    const double hq = 0.5 * gh;
    kq[0] -= hq * (q[1] * kw[0] + q[2] * kw[1] + q[3] * kw[2]);
    kq[1] += hq * (q[0] * kw[0] + q[2] * kw[2] - q[3] * kw[1]);
    kq[2] += hq * (q[0] * kw[1] + q[3] * kw[0] - q[1] * kw[2]);
    kq[3] += hq * (q[0] * kw[2] + q[1] * kw[1] - q[2] * kw[0]);
  }
  for (int i = 0; i < 3 * nf; i++)
    rx[i] += gh * rv[i];
}

#if defined(__x86_64__) && !defined(SIM_NO_AVX2)
__attribute__((target_clones("avx2", "default")))
#endif
int sim_implicit_step_ros2(const sim_model *m, sim_data *d, double dt) {
  const int ns = m->n_state;
  double *y = d->y, *k1 = d->k[0], *k2 = d->k[1], *yt = d->ytmp;
  const double t = d->t;
  sim_derivative(m, d, t, y, k1);
  /* W is rebuilt every SIM_ROS2_REFACTOR steps, and every step while an element is slack,
     after a break, a change of step or a rewind: a step not after the factor's time
     (sim/implicit.h) */
  const hubs H = hubs_of(m, d);
  double *st = H.st;
  if (st[2] >= SIM_ROS2_REFACTOR || d->n_slack > 0 || st[1] != dt || !(t > st[0]) ||
      st[3] != (double)d->n_breaks) {
    if (sim_implicit_factor(m, d, dt)) return SIM_EDIVERGED;
    st[0] = t;
    st[1] = dt;
    st[2] = 0.0;
    st[3] = (double)d->n_breaks;
  }
  st[2] += 1.0;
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
