/* sim/system.c - evaluating a tethered system: the derivative and the derived outputs.
 *
 * DESIGN
 * sim_derivative() is the hot path: gather positions and velocities (free from y,
 * fixed from the data, slaved from their bodies), sample the air per node, start the node
 * forces from the constants, add point-body forces (sim/body.c), then one pass over the
 * elements adds tension, damping and drag to both end nodes (sim_line_element_eval, shared
 * with the output code), and divides by the masses; the rigid bodies' equations last
 * (sim/rigid.c). No allocation, no libm call but sqrt.
 */
#include "sim/system.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "sim/body.h"
#include "sim/break.h"
#include "sim/line.h"
#include "sim/rigid.h"

sim_data *sim_data_create(const sim_model *m) {
  sim_data *d = sim_data_alloc(m);
  if (d) sim_update_outputs(m, d);
  return d;
}

void sim_data_reset(const sim_model *m, sim_data *d) {
  sim_data_rewind(m, d);
  sim_update_outputs(m, d);
}

#if defined(__x86_64__) && !defined(SIM_NO_AVX2)
#include <immintrin.h>
#define SIM_HAVE_AVX2_AIR 1
/* The air of nodes [0, SIM_PAD4(nn)), four at a time: sim_model_table_index and the linear
 * reads of density and mean wind with the same operations (bit-identical). Returns the count. */
__attribute__((target("avx2"))) static int air_avx2(const sim_model *m, sim_data *d, int nn,
                                                    int windy, double dx, double dy) {
  const __m256d zero = _mm256_setzero_pd(), z0 = _mm256_set1_pd(m->table_z0),
                inv = _mm256_set1_pd(m->table_inv_dz), top = _mm256_set1_pd(m->table_n - 1.000001);
  const __m128i three = _mm_setr_epi32(0, 3, 6, 9);
  const int n4 = SIM_PAD4(nn); /* the padding nodes sit at 0 (sim/model.h) */
  for (int n = 0; n < n4; n += 4) {
    __m256d z = _mm256_i32gather_pd(d->pos + 3 * n + 2, three, 8);
    __m256d s = _mm256_mul_pd(_mm256_sub_pd(z, z0), inv);
    s = _mm256_and_pd(_mm256_cmp_pd(s, zero, _CMP_GT_OQ), s); /* !(s > 0): 0, NaN too */
    s = _mm256_blendv_pd(s, top, _mm256_cmp_pd(s, top, _CMP_GT_OQ));
    __m128i k = _mm256_cvttpd_epi32(s);
    __m256d w = _mm256_sub_pd(s, _mm256_cvtepi32_pd(k));
    __m256d r0 = _mm256_i32gather_pd(m->table_rho, k, 8),
            r1 = _mm256_i32gather_pd(m->table_rho + 1, k, 8);
    _mm256_storeu_pd(d->rho + n, _mm256_add_pd(r0, _mm256_mul_pd(w, _mm256_sub_pd(r1, r0))));
    if (!windy) continue;
    __m256d u0 = _mm256_i32gather_pd(m->table_u, k, 8),
            u1 = _mm256_i32gather_pd(m->table_u + 1, k, 8);
    double u[4];
    _mm256_storeu_pd(u, _mm256_add_pd(u0, _mm256_mul_pd(w, _mm256_sub_pd(u1, u0))));
    for (int j = 0; j < 4; j++) {
      d->air_vel[3 * (n + j)] = u[j] * dx;
      d->air_vel[3 * (n + j) + 1] = u[j] * dy;
      d->air_vel[3 * (n + j) + 2] = 0.0;
    }
  }
  return n4;
}

/* The gather of the element forces into the nodes, in element order: (x, y, z, -0) added to
 * the node's x y z and the next node's x (+ -0 leaves every value, -0 included, unchanged; the
 * force array has one padding double). Returns the slack elements. */
__attribute__((target("avx2"))) static int gather_forces_avx2(int ne, const sim_data *d,
                                                              double *force) {
  int slack = 0;
  for (int k = 0; k < ne; k++) {
    const double *f = d->el_f + 8 * k;
    double *Fa = force + 3 * d->el_a[k], *Fb = force + 3 * d->el_b[k];
    _mm256_storeu_pd(Fa, _mm256_add_pd(_mm256_loadu_pd(Fa), _mm256_loadu_pd(f)));
    _mm256_storeu_pd(Fb, _mm256_add_pd(_mm256_loadu_pd(Fb), _mm256_loadu_pd(f + 4)));
    slack += d->elem_strain[k] <= 0.0;
  }
  return slack;
}
#else
#define SIM_HAVE_AVX2_AIR 0
#endif

/* acc = force / mass per free node (3 each). */
#if SIM_HAVE_AVX2_AIR
__attribute__((target_clones("avx2", "default")))
#endif
static void
accelerations(int nf, const double *restrict force, const double *restrict inv_mass,
              double *restrict acc) {
  for (int n = 0; n < nf; n++) {
    double im = inv_mass[n];
    acc[3 * n] = force[3 * n] * im;
    acc[3 * n + 1] = force[3 * n + 1] * im;
    acc[3 * n + 2] = force[3 * n + 2] * im;
  }
}

/* Gathers positions/velocities, samples the air and sets the constant forces. */
static void gather(const sim_model *m, sim_data *d, const double *y, double t) {
  int nf = m->n_free, nn = m->n_nodes;
  memcpy(d->pos, y, sizeof(double) * 3 * (size_t)nf);
  memcpy(d->vel, y + 3 * nf, sizeof(double) * 3 * (size_t)nf);
  if (m->n_fixed) {
    memcpy(d->pos + 3 * nf, d->fixed_pos, sizeof(double) * 3 * (size_t)m->n_fixed);
    memcpy(d->vel + 3 * nf, d->fixed_vel, sizeof(double) * 3 * (size_t)m->n_fixed);
  }
  if (m->n_slaved) sim_rigid_slaved_kinematics(m, d, y); /* before the air: they sample it */
  memcpy(d->force, d->f_const, sizeof(double) * 3 * (size_t)nn);
  const double dx = m->wind_dir[0], dy = m->wind_dir[1];
  const int windy = m->wind.speed_m_s != 0.0 || m->gust;
  int n0 = 0;
#if SIM_HAVE_AVX2_AIR
  if (m->simd) n0 = air_avx2(m, d, nn, windy, dx, dy);
#endif
  for (int n = n0; n < nn; n++) {
    int i;
    double w;
    sim_model_table_index(m, d->pos[3 * n + 2], &i, &w);
    d->rho[n] = m->table_rho[i] + w * (m->table_rho[i + 1] - m->table_rho[i]);
    if (!windy) continue; /* air_vel stays zero (sim_data_create zeroes it) */
    double u = m->table_u[i] + w * (m->table_u[i + 1] - m->table_u[i]);
    d->air_vel[3 * n] = u * dx;
    d->air_vel[3 * n + 1] = u * dy;
    d->air_vel[3 * n + 2] = 0.0;
  }
  if (m->gust && !d->steady_air) /* after the mean wind */
    sim_gust_add_cached(m->gust, d->gust_cache, t, m->gust_nodes, d->pos, d->air_vel);
}

int sim_derivative(const sim_model *m, sim_data *d, double t, const double *y, double *dydt) {
  gather(m, d, y, t);
  sim_body_forces(m, d);
  double *force = d->force;
  const double *pos = d->pos, *vel = d->vel, *air = d->air_vel, *rho = d->rho;
  /* the element loop (sim/line.h: vector or scalar, bit-identical), then the gather of its
     forces into the nodes in element order */
  const int ne = m->n_elements;
  sim_line_forces(m->simd, ne, d, pos, vel, air, rho);
  int slack = 0;
#if SIM_HAVE_AVX2_AIR
  if (m->simd)
    slack = gather_forces_avx2(ne, d, force);
  else
#endif
    for (int k = 0; k < ne; k++) {
      const double *f = d->el_f + 8 * k;
      double *Fa = force + 3 * d->el_a[k], *Fb = force + 3 * d->el_b[k];
      Fa[0] += f[0];
      Fa[1] += f[1];
      Fa[2] += f[2];
      Fb[0] += f[4];
      Fb[1] += f[5];
      Fb[2] += f[6];
      slack += d->elem_strain[k] <= 0.0;
    }
  d->n_slack = slack;
  if (m->ground) sim_ground_forces(m, d); /* sim/break.h: only models that can break */
  int nf = m->n_free;
  memcpy(dydt, y + 3 * nf, sizeof(double) * 3 * (size_t)nf);
  accelerations(nf, force, d->inv_mass, dydt + 3 * nf);
  if (m->n_rigid) sim_rigid_derivative(m, d, y, dydt);
  return 0;
}

void sim_update_outputs(const sim_model *m, sim_data *d) {
  sim_derivative(m, d, d->t, d->y, d->k[4]);
  for (int k = 0; k < m->n_elements; k++) {
    double n, s;
    double *ef = d->elem_force + 6 * k;
    sim_line_element_eval(&d->elements[k], d->pos, d->vel, d->air_vel, d->rho, ef, ef + 3, &n, &s);
    double hw = 0.5 * d->elements[k].mass * m->gravity;
    ef[2] -= hw;
    ef[5] -= hw;
  }
  if (m->n_rigid) sim_rigid_outputs(m, d);
}

double sim_energy(const sim_model *m, const sim_data *d) {
  double e = 0.0;
  int nf = m->n_free;
  const double *v = d->y + 3 * nf;
  for (int n = 0; n < nf; n++)
    e += 0.5 / d->inv_mass[n] *
         (v[3 * n] * v[3 * n] + v[3 * n + 1] * v[3 * n + 1] + v[3 * n + 2] * v[3 * n + 2]);
  for (int n = 0; n < m->n_nodes; n++)
    e -= d->f_const[3 * n + 2] * d->pos[3 * n + 2];
  for (int k = 0; k < m->n_elements; k++) {
    const sim_element *el = &d->elements[k];
    double s = d->elem_strain[k];
    if (s > 0.0) e += 0.5 * el->ea * s * s * el->lu;
  }
  if (m->n_rigid) e += sim_rigid_energy(m, d);
  return e;
}

int sim_check_state(const sim_model *m, const sim_data *d, sim_error *err) {
  int nf = m->n_free;
  double ceiling = m->table_z0 + (m->table_n - 2) / m->table_inv_dz;
  for (int n = 0; n < nf; n++) {
    const double *p = d->y + 3 * n, *v = d->y + 3 * nf + 3 * n;
    const char *what = NULL;
    char msg[200];
    if (!(isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]) && isfinite(v[0]) && isfinite(v[1]) &&
          isfinite(v[2]))) {
      what = "the state became non-finite (NaN or Inf)";
    } else {
      double sp = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
      if (sp > 1000.0) {
        snprintf(msg, sizeof msg, "ran away: speed %.3g m/s exceeds 1000 m/s", sp);
        what = msg;
      } else if (p[2] > ceiling || p[2] < m->table_z0 || fabs(p[0]) > 1e6 || fabs(p[1]) > 1e6) {
        snprintf(msg, sizeof msg,
                 "ran away: position (%.4g, %.4g, %.4g) m left the modelled air column "
                 "(z %.0f..%.0f m)",
                 p[0], p[1], p[2], m->table_z0, ceiling);
        what = msg;
      }
    }
    if (what) {
      char where[128];
      sim_node_name(m, n, where, sizeof where);
      return sim_error_set(err, SIM_EDIVERGED, d->t, where, "%s", what);
    }
  }
  for (int i = 0; i < m->n_rigid; i++) {
    const double *q = d->y + m->rigids[i].y0;
    int ok = 1;
    for (int j = 0; j < 7; j++)
      ok = ok && isfinite(q[j]);
    double w2 = q[4] * q[4] + q[5] * q[5] + q[6] * q[6];
    if (!ok || w2 > 1e4) {
      char where[128];
      sim_node_name(m, m->rigids[i].node, where, sizeof where);
      return sim_error_set(err, SIM_EDIVERGED, d->t, where,
                           ok ? "ran away: body rate %.3g rad/s exceeds 100 rad/s"
                              : "the attitude became non-finite (NaN or Inf)",
                           sqrt(w2));
    }
  }
  for (int k = 0; k < m->n_elements; k++) {
    if (sim_element_broken(d, k)) continue; /* its ends fly apart */
    if (d->elem_strain[k] > 1.0 || !isfinite(d->elem_strain[k])) {
      char where[128];
      int l = 0;
      while (l + 1 < m->n_lines && m->line_elem0[l + 1] <= k)
        l++;
      snprintf(where, sizeof where, "line '%s' element %d", m->lines[l].name,
               k - m->line_elem0[l] + 1);
      return sim_error_set(err, SIM_EDIVERGED, d->t, where, "ran away: strain %.3g exceeds 100%%",
                           d->elem_strain[k]);
    }
  }
  return 0;
}
