/* sim/model.c - default definitions, the model's queries and a run's data: allocation and
 * copying driven by SIM_DATA_ARRAYS, rewinding, line lengths. */
#include "sim/model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/ballonet.h"
#include "sim/break.h"
#include "sim/consts.h"
#include "sim/rigid.h"

const char *const sim_point_kind_names[SIM_POINT_KIND_COUNT] = {"fixed", "free"};
const char *const sim_drag_model_names[SIM_DRAG_MODEL_COUNT] = {"none", "constant",
                                                                "sphere_reynolds"};

sim_point_def sim_default_point_def(void) {
  sim_point_def p;
  memset(&p, 0, sizeof p);
  p.kind = SIM_POINT_FREE;
  p.drag = SIM_DRAG_NONE;
  p.cd = 1.0;
  p.drag_area_m2 = -1.0;
  p.added_mass_kg = -1.0;
  return p;
}

sim_material_def sim_default_material_def(void) {
  /* Puget Sound Plasma rope, 1.85 cm, 840 kg/m^3, E = 3.74e10 Pa (seed 000 §III.A). */
  const double d = 0.0185, area = SIM_PI * d * d / 4.0;
  sim_material_def mat = {
      .diameter_m = d,
      .axial_stiffness_N = 3.74e10 * area,
      .mass_per_length_kg_m = 840.0 * area,
      .cd_normal = 1.2,
      .cd_tangential_ratio = 0.02,
      .damping_ratio = 0.017,
  };
  return mat;
}

sim_line_def sim_default_line_def(void) {
  sim_line_def l;
  memset(&l, 0, sizeof l);
  l.point_a = -1;
  l.point_b = -1;
  l.n_elements = 10;
  l.material = sim_default_material_def();
  return l;
}

sim_system_def sim_default_system_def(void) {
  sim_system_def s;
  memset(&s, 0, sizeof s);
  s.gravity_m_s2 = SIM_ISA_G0_M_S2;
  s.atmosphere = sim_default_atmosphere_def();
  s.wind = sim_default_wind_def();
  s.ceiling_m = 0.0;
  return s;
}

void sim_model_free(sim_model *m) {
  if (m) sim_gust_free(m->gust);
  free(m);
}

/* Element count of an array, at least 1 (so every pointer is valid). */
static size_t at_least_one(long long n) {
  return n > 0 ? (size_t)n : 1u;
}

sim_data *sim_data_alloc(const sim_model *m) {
  sim_carve c = {NULL, 0};
  sim_data *d = NULL;
  for (int pass = 0; pass < 2; pass++) {
    c.off = 0;
    d = sim_carve_take(&c, sizeof(sim_data));
#define TAKE(type, member, count)                                                                  \
  {                                                                                                \
    type *p_ = sim_carve_take(&c, sizeof(type) * at_least_one((long long)(count)));                \
    if (d) d->member = p_;                                                                         \
  }
    SIM_DATA_ARRAYS(TAKE)
#undef TAKE
    if (pass == 0) {
      c.base = calloc(1, c.off + 64);
      if (!c.base) return NULL;
    }
  }
  if (sim_gust_cache_size(m->gust, m->n_nodes) == 0) d->gust_cache = NULL;
  for (int l = 0; l < m->n_lines; l++)
    d->line_length[l] = d->line_mass_length[l] = m->lines[l].length_m;
  for (int i = 0; i < m->n_rigid; i++) {
    d->rigid_minv[SIM_RIGID_CACHE * i + 36] = NAN;
    d->bal_minv[SIM_BALLONET_CACHE * i + 49] = NAN;
  }
  if (m->n_elements) memcpy(d->elements, m->elements, sizeof(sim_element) * (size_t)m->n_elements);
  sim_data_sync_elements(d, 0, m->n_elements);
  memcpy(d->node_mass, m->node_mass, sizeof(double) * (size_t)m->n_nodes);
  memcpy(d->inv_mass, m->inv_mass, sizeof(double) * (size_t)m->n_free);
  memcpy(d->f_const, m->f_const, sizeof(double) * 3 * (size_t)m->n_nodes);
  sim_data_rewind(m, d);
  return d;
}

void sim_data_sync_elements(sim_data *d, int k0, int k1) {
  for (int k = k0; k < k1; k++) {
    const sim_element *el = &d->elements[k];
    d->el_a[k] = el->a;
    d->el_b[k] = el->b;
    d->el_lu[k] = el->lu;
    d->el_inv_lu[k] = el->inv_lu;
    d->el_ea[k] = el->ea;
    d->el_cv[k] = el->cv;
    d->el_kd[k] = el->kd;
    d->el_mu[k] = el->mu;
  }
}

void sim_data_copy(const sim_model *m, sim_data *dst, const sim_data *src) {
#define COPY_SCALAR(type, member) dst->member = src->member;
  SIM_DATA_SCALARS(COPY_SCALAR)
#undef COPY_SCALAR
#define COPY(type, member, count)                                                                  \
  if ((count) > 0 && dst->member && src->member)                                                   \
    memcpy(dst->member, src->member, sizeof(type) * (size_t)(count));
  SIM_DATA_ARRAYS(COPY)
#undef COPY
}

void sim_data_free(sim_data *d) {
  free(d);
}

void sim_data_rewind(const sim_model *m, sim_data *d) {
  d->t = 0.0;
  if (m->breakable) sim_break_reset(m, d);
  sim_gust_cache_reset(d->gust_cache);
  int nf = m->n_free;
  memcpy(d->y, m->pos0, sizeof(double) * 3 * (size_t)nf);
  memset(d->y + 3 * nf, 0, sizeof(double) * 3 * (size_t)nf);
  if (m->n_fixed) {
    memcpy(d->fixed_pos, m->pos0 + 3 * nf, sizeof(double) * 3 * (size_t)m->n_fixed);
    memset(d->fixed_vel, 0, sizeof(double) * 3 * (size_t)m->n_fixed);
  }
  for (int i = 0; i < m->n_rigid; i++) {
    double *q = d->y + m->rigids[i].y0;
    memcpy(q, m->rigids[i].q0, sizeof(double) * 4);
    q[4] = q[5] = q[6] = 0.0;
  }
  if (m->n_state > 6 * nf + 7 * m->n_rigid) sim_ballonet_set_equilibrium(m, d->y);
  for (int i = 0; m->n_gas && i < m->n_rigid; i++)
    d->gas_mass[i] = m->rigids[i].gas_mass0;
}

static int set_line_length(const sim_model *m, sim_data *d, int line, double length_m,
                           double lag_rel) {
  if (line < 0 || line >= m->n_lines || !(length_m > 0.0) || !isfinite(length_m)) return SIM_EINVAL;
  const int e0 = m->line_elem0[line], ne = m->lines[line].n_elements;
  const double s = length_m / m->lines[line].length_m, inv_s = 1.0 / s; /* element scale */
  d->line_length[line] = length_m;
  /* lu, 1/lu and kd are the only fields that change: they are written to the kernel's
     structure-of-arrays copies too (what sim_data_sync_elements would do) */
  for (int k = e0; k < e0 + ne; k++) {
    const sim_element *e = &m->elements[k];
    sim_element *el = &d->elements[k];
    el->lu = d->el_lu[k] = e->lu * s;
    el->inv_lu = d->el_inv_lu[k] = e->inv_lu * inv_s;
    el->kd = d->el_kd[k] = d->elem_broken[k] ? 0.0 : e->kd * s; /* removed stays removed */
  }
  const double lm = d->line_mass_length[line];
  if (fabs(length_m - lm) <= lag_rel * lm) return 0; /* masses lag (sim/system.h) */
  d->line_mass_length[line] = length_m;
  for (int k = e0; k < e0 + ne; k++) {
    sim_element *el = &d->elements[k];
    double mass = m->elements[k].mass * s, dm = 0.5 * (mass - el->mass);
    el->mass = mass;
    d->node_mass[el->a] += dm;
    d->node_mass[el->b] += dm;
  }
  /* inverse masses and weights of the line's nodes, from the model's values (no drift) */
  for (int k = e0; k <= e0 + ne; k++) {
    int n = k < e0 + ne ? d->elements[k].a : d->elements[k - 1].b;
    double dmass = d->node_mass[n] - m->node_mass[n];
    d->f_const[3 * n + 2] = m->f_const[3 * n + 2] - dmass * m->gravity;
    if (n < m->n_free) d->inv_mass[n] = 1.0 / (1.0 / m->inv_mass[n] + dmass);
  }
  return 0;
}

int sim_data_set_line_length(const sim_model *m, sim_data *d, int line, double length_m) {
  return set_line_length(m, d, line, length_m, SIM_MASS_LAG_REL);
}

int sim_data_set_line_length_exact(const sim_model *m, sim_data *d, int line, double length_m) {
  return set_line_length(m, d, line, length_m, -1.0);
}

void sim_model_air(const sim_model *m, double z, double *rho, double *u, double *nu) {
  int i;
  double w;
  sim_model_table_index(m, z, &i, &w);
  if (rho) *rho = m->table_rho[i] + w * (m->table_rho[i + 1] - m->table_rho[i]);
  if (u) *u = m->table_u[i] + w * (m->table_u[i + 1] - m->table_u[i]);
  if (nu) *nu = m->table_nu[i] + w * (m->table_nu[i + 1] - m->table_nu[i]);
}

const double *sim_point_pos(const sim_model *m, const sim_data *d, int point) {
  return d->pos + 3 * m->point_node[point];
}

void sim_node_name(const sim_model *m, int node, char *buf, size_t len) {
  if (node < 0 || node >= m->n_nodes) {
    snprintf(buf, len, "node %d", node);
    return;
  }
  if (m->node_point[node] >= 0) {
    snprintf(buf, len, "point '%s'", m->points[m->node_point[node]].name);
    return;
  }
  for (int i = 0; i < m->n_rigid; i++) {
    const sim_rigid *r = &m->rigids[i];
    if (r->n_attach && node >= r->attach_node0 && node < r->attach_node0 + r->n_attach) {
      snprintf(buf, len, "point '%s' attachment '%s'", m->points[r->point].name,
               m->points[r->point].rigid->attach[node - r->attach_node0].name);
      return;
    }
  }
  int l = m->node_line[node];
  if (l < 0) {
    snprintf(buf, len, "node %d", node);
    return;
  }
  int first = m->elements[m->line_elem0[l]].b;
  snprintf(buf, len, "line '%s' node %d", m->lines[l].name, node - first + 1);
}

int sim_node_carrier(const sim_model *m, int node) {
  if (node >= 0 && node < m->n_free) return node;
  for (int i = 0; i < m->n_rigid; i++) {
    const sim_rigid *r = &m->rigids[i];
    if (r->n_attach && node >= r->attach_node0 && node < r->attach_node0 + r->n_attach)
      return r->node;
  }
  return -1;
}
