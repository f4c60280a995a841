/* sim/compile.c - sim_model_create: a definition compiled into an immutable model.
 *
 * DESIGN
 * Named phases, in order: validate the definition; count the sizes (nodes, elements, bodies,
 * the air table's extent); allocate one block for the model and all its arrays; copy the
 * definitions; build the air table (density, mean wind, viscosity every 0.5 m); number the
 * nodes (free points, then line interiors line by line, then fixed points, then the rigid
 * bodies' attachment nodes); build the elements in line order so the element loop walks memory
 * forward, with the lumped line masses; lump the point masses, added masses, constant forces,
 * point bodies and rigid bodies, and invert the masses; estimate the stable step; compile the
 * wind's perturbations (sim/gust.h).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/ballonet.h"
#include "sim/body.h"
#include "sim/break.h"
#include "sim/consts.h"
#include "sim/line.h"
#include "sim/model.h"
#include "sim/quat.h"
#include "sim/rigid.h"

#define TABLE_DZ 0.5 /* air table spacing (m) */

static int check_finite_pos(const double p[3]) {
  return isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]);
}

/* Index of the attachment point called name on point p's rigid body, -1 if none. */
static int find_attach(const sim_point_def *p, const char *name) {
  if (!p->rigid || !name[0]) return -1;
  for (int k = 0; k < p->rigid->n_attach && k < SIM_RIGID_MAX_ATTACH; k++)
    if (strncmp(p->rigid->attach[k].name, name, SIM_NAME_MAX) == 0) return k;
  return -1;
}

/* Checks one end of line l (where names it); attach is its attachment name or "". */
static int check_line_end(const sim_system_def *def, int point, const char *attach,
                          const char *where, const char *end, sim_error *err) {
  if (memchr(attach, '\0', SIM_NAME_MAX) == NULL)
    return sim_error_set(err, SIM_EINVAL, 0, where, "attachment name of end %s is too long", end);
  if (!attach[0]) return 0;
  const sim_point_def *p = &def->points[point];
  if (!p->rigid || p->kind != SIM_POINT_FREE)
    return sim_error_set(err, SIM_EINVAL, 0, where,
                         "end %s names attachment point '%s' but point '%s' is not a rigid body",
                         end, attach, p->name);
  if (find_attach(p, attach) < 0)
    return sim_error_set(err, SIM_EINVAL, 0, where,
                         "end %s: point '%s' has no attachment point '%s'", end, p->name, attach);
  return 0;
}

static int validate(const sim_system_def *def, sim_error *err) {
  if (def->n_points < 1 || !def->points)
    return sim_error_set(err, SIM_EINVAL, 0, "points", "a system needs at least one point");
  if (def->n_lines < 0 || (def->n_lines > 0 && !def->lines))
    return sim_error_set(err, SIM_EINVAL, 0, "lines", "line array missing");
  if (!(def->gravity_m_s2 >= 0.0) || !isfinite(def->gravity_m_s2))
    return sim_error_set(err, SIM_EINVAL, 0, "gravity", "gravity must be finite and >= 0");
  int n_free = 0;
  for (int i = 0; i < def->n_points; i++) {
    const sim_point_def *p = &def->points[i];
    char where[SIM_NAME_MAX + 16];
    snprintf(where, sizeof where, "point '%s'", p->name);
    if (p->kind < 0 || p->kind >= SIM_POINT_KIND_COUNT)
      return sim_error_set(err, SIM_EINVAL, 0, where, "unknown point kind");
    if (!check_finite_pos(p->pos_m))
      return sim_error_set(err, SIM_EINVAL, 0, where, "position must be finite");
    if (!(p->mass_kg >= 0.0) || !(p->diameter_m >= 0.0) || !isfinite(p->lift_N))
      return sim_error_set(err, SIM_EINVAL, 0, where, "mass and diameter must be >= 0");
    if (p->drag < 0 || p->drag >= SIM_DRAG_MODEL_COUNT)
      return sim_error_set(err, SIM_EINVAL, 0, where, "unknown drag model");
    if (p->drag != SIM_DRAG_NONE && p->drag_area_m2 < 0.0 && !(p->diameter_m > 0.0))
      return sim_error_set(err, SIM_EINVAL, 0, where, "drag needs a diameter or an area");
    if (p->drag == SIM_DRAG_SPHERE_RE && !(p->diameter_m > 0.0))
      return sim_error_set(err, SIM_EINVAL, 0, where, "sphere drag needs a diameter");
    for (int j = 0; j < i; j++)
      if (p->name[0] && strcmp(p->name, def->points[j].name) == 0)
        return sim_error_set(err, SIM_EINVAL, 0, where, "point name used twice");
    if (p->rigid && p->kind != SIM_POINT_FREE)
      return sim_error_set(err, SIM_EINVAL, 0, where, "only a free point can be a rigid body");
    if (p->rigid) {
      const sim_rigid_def *r = p->rigid;
      if (r->n_attach < 0 || r->n_attach > SIM_RIGID_MAX_ATTACH)
        return sim_error_set(err, SIM_EINVAL, 0, where, "a body has 0..%d attachment points",
                             SIM_RIGID_MAX_ATTACH);
      for (int k = 0; k < r->n_attach; k++) {
        const sim_attach_def *a = &r->attach[k];
        if (!a->name[0] || memchr(a->name, '\0', SIM_NAME_MAX) == NULL)
          return sim_error_set(err, SIM_EINVAL, 0, where,
                               "attachment point %d needs a name of 1..%d characters", k,
                               SIM_NAME_MAX - 1);
        if (!check_finite_pos(a->pos_m))
          return sim_error_set(err, SIM_EINVAL, 0, where,
                               "attachment point '%s': position must be finite", a->name);
        for (int j = 0; j < k; j++)
          if (strcmp(a->name, r->attach[j].name) == 0)
            return sim_error_set(err, SIM_EINVAL, 0, where, "attachment point '%s' named twice",
                                 a->name);
      }
    }
    if (p->kind == SIM_POINT_FREE) n_free++;
  }
  for (int i = 0; i < def->n_lines; i++) {
    const sim_line_def *l = &def->lines[i];
    const sim_material_def *mat = &l->material;
    char where[SIM_NAME_MAX + 16];
    snprintf(where, sizeof where, "line '%s'", l->name);
    if (l->point_a < 0 || l->point_a >= def->n_points || l->point_b < 0 ||
        l->point_b >= def->n_points)
      return sim_error_set(err, SIM_EINVAL, 0, where, "ends must be two different points");
    int rc = check_line_end(def, l->point_a, l->attach_a, where, "a", err);
    if (!rc) rc = check_line_end(def, l->point_b, l->attach_b, where, "b", err);
    if (rc) return rc;
    if (l->point_a == l->point_b && strcmp(l->attach_a, l->attach_b) == 0)
      return sim_error_set(err, SIM_EINVAL, 0, where,
                           "ends must be two different points (or two different attachment "
                           "points of one body)");
    if (l->n_elements < 1 || l->n_elements > 100000)
      return sim_error_set(err, SIM_EINVAL, 0, where, "n_elements must be in 1..100000");
    if (!(l->length_m > 0.0) || !isfinite(l->length_m))
      return sim_error_set(err, SIM_EINVAL, 0, where, "length must be > 0");
    if (!(mat->diameter_m > 0.0) || !(mat->axial_stiffness_N > 0.0) ||
        !(mat->mass_per_length_kg_m > 0.0) || !(mat->cd_normal >= 0.0) ||
        !(mat->cd_tangential_ratio >= 0.0) || !(mat->damping_ratio >= 0.0) ||
        !isfinite(mat->axial_stiffness_N) || !isfinite(mat->mass_per_length_kg_m))
      return sim_error_set(err, SIM_EINVAL, 0, where, "material values must be positive");
    if (!(l->breaking_load_N >= 0.0) || !isfinite(l->breaking_load_N) ||
        !(mat->breaking_load_N >= 0.0) || !isfinite(mat->breaking_load_N))
      return sim_error_set(err, SIM_EINVAL, 0, where, "breaking load must be finite and >= 0 N");
    n_free += l->n_elements - 1;
    for (int j = 0; j < i; j++)
      if (l->name[0] && strcmp(l->name, def->lines[j].name) == 0)
        return sim_error_set(err, SIM_EINVAL, 0, where, "line name used twice");
  }
  if (def->n_events < 0 || (def->n_events > 0 && !def->events))
    return sim_error_set(err, SIM_EINVAL, 0, "events", "event array missing");
  for (int i = 0; i < def->n_events; i++) {
    const sim_event_def *ev = &def->events[i];
    char where[32];
    snprintf(where, sizeof where, "event %d", i);
    if (!(ev->t_s >= 0.0) || !isfinite(ev->t_s))
      return sim_error_set(err, SIM_EINVAL, 0, where, "time must be finite and >= 0 s");
    if (ev->line < 0 || ev->line >= def->n_lines)
      return sim_error_set(err, SIM_EINVAL, 0, where, "no line %d", ev->line);
    if (ev->element < 0 || ev->element >= def->lines[ev->line].n_elements)
      return sim_error_set(err, SIM_EINVAL, 0, where, "line '%s' has no element %d",
                           def->lines[ev->line].name, ev->element + 1);
    for (int j = 0; j < i; j++)
      if (def->events[j].line == ev->line)
        return sim_error_set(err, SIM_EINVAL, 0, where, "line '%s' breaks once (also event %d)",
                             def->lines[ev->line].name, j);
  }
  if (n_free < 1) return sim_error_set(err, SIM_EINVAL, 0, "points", "nothing is free to move");
  return 0;
}

/* ---- the compiler's phases ---- */

/* Sizes of the model, counted from the definition (phase 2). */
typedef struct sizes {
  int n_free_pts, n_fixed, n_interior, n_elem, n_bodies, n_rigid, n_slaved;
  int n_free, n_nodes;
  int breakable;      /* a line can break (sim/break.h) */
  double z0, ceiling; /* air table extent (m) */
  int table_n;
} sizes;

static int count_sizes(const sim_system_def *def, sizes *z, sim_error *err) {
  memset(z, 0, sizeof *z);
  for (int i = 0; i < def->n_points; i++) {
    const sim_point_def *p = &def->points[i];
    if (p->kind == SIM_POINT_FREE)
      z->n_free_pts++;
    else
      z->n_fixed++;
    if (p->kind == SIM_POINT_FREE && p->rigid) {
      z->n_rigid++;
      z->n_slaved += p->rigid->n_attach;
    } else if (p->kind == SIM_POINT_FREE &&
               (p->drag != SIM_DRAG_NONE || p->lift_scales_with_density))
      z->n_bodies++;
  }
  for (int i = 0; i < def->n_lines; i++) {
    z->n_interior += def->lines[i].n_elements - 1;
    z->n_elem += def->lines[i].n_elements;
  }
  z->n_free = z->n_free_pts + z->n_interior;
  z->n_nodes = z->n_free + z->n_fixed + z->n_slaved;
  z->breakable = def->n_events > 0;
  for (int i = 0; i < def->n_lines; i++)
    z->breakable |= sim_line_breaking_load(&def->lines[i]) > 0.0;

  /* air table extent */
  double zmin = 0.0, zmax = 0.0;
  for (int i = 0; i < def->n_points; i++) {
    double h = def->points[i].pos_m[2];
    if (h < zmin) zmin = h;
    if (h > zmax) zmax = h;
  }
  double top_allowed = SIM_ISA_CEILING_M - def->atmosphere.site_altitude_m;
  /* a body freed by a break may rise far: the air up to the model's top (sim/break.h) */
  double ceiling = def->ceiling_m > 0.0 ? def->ceiling_m
                   : z->breakable       ? top_allowed
                                        : zmax + fmax(500.0, 0.5 * zmax);
  if (ceiling > top_allowed) ceiling = top_allowed;
  if (!(ceiling > zmax))
    return sim_error_set(err, SIM_EINVAL, 0, "ceiling",
                         "the air table ceiling (%.0f m) must be above every point", ceiling);
  z->ceiling = ceiling;
  z->z0 = fmin(zmin, 0.0) - 50.0;
  z->table_n = (int)ceil((ceiling - z->z0) / TABLE_DZ) + 2;
  return 0;
}

static size_t n1(int n) {
  return (size_t)(n ? n : 1);
}

/* One block for the model and all its arrays (phase 3); the model struct sits at offset 0,
 * so free(m) frees the whole block. *slave0: first attachment node of each point. */
static sim_model *allocate(const sim_system_def *def, const sizes *z, int **slave0,
                           sim_rigid_def **rdefs) {
  sim_carve c = {NULL, 0};
  sim_model *m = NULL;
  for (int pass = 0; pass < 2; pass++) {
    c.off = 0;
    m = sim_carve_take(&c, sizeof(sim_model));
    sim_point_def *points = sim_carve_take(&c, sizeof(sim_point_def) * (size_t)def->n_points);
    sim_line_def *lines = sim_carve_take(&c, sizeof(sim_line_def) * n1(def->n_lines));
    int *point_node = sim_carve_take(&c, sizeof(int) * (size_t)def->n_points);
    int *line_elem0 = sim_carve_take(&c, sizeof(int) * n1(def->n_lines));
    sim_element *elements = sim_carve_take(&c, sizeof(sim_element) * n1(z->n_elem));
    sim_body *bodies = sim_carve_take(&c, sizeof(sim_body) * n1(z->n_bodies));
    double *inv_mass = sim_carve_take(&c, sizeof(double) * (size_t)z->n_free);
    double *node_mass = sim_carve_take(&c, sizeof(double) * (size_t)z->n_nodes);
    double *f_const = sim_carve_take(&c, sizeof(double) * 3 * (size_t)z->n_nodes);
    double *pos0 = sim_carve_take(&c, sizeof(double) * 3 * (size_t)z->n_nodes);
    int *node_line = sim_carve_take(&c, sizeof(int) * (size_t)z->n_nodes);
    int *node_point = sim_carve_take(&c, sizeof(int) * (size_t)z->n_nodes);
    int *s0 = sim_carve_take(&c, sizeof(int) * (size_t)def->n_points);
    double *table = sim_carve_take(&c, sizeof(double) * 3 * (size_t)z->table_n);
    sim_rigid *rigids = sim_carve_take(&c, sizeof(sim_rigid) * n1(z->n_rigid));
    sim_rigid_def *rd = sim_carve_take(&c, sizeof(sim_rigid_def) * n1(z->n_rigid));
    double *elem_break = sim_carve_take(&c, sizeof(double) * n1(z->n_elem));
    int *line_breakable = sim_carve_take(&c, sizeof(int) * n1(def->n_lines));
    sim_event_def *events = sim_carve_take(&c, sizeof(sim_event_def) * n1(def->n_events));
    int *hub_of = sim_carve_take(&c, sizeof(int) * (size_t)z->n_free);
    int *hub_node = sim_carve_take(&c, sizeof(int) * (size_t)z->n_free);
    int *hub_rigid = sim_carve_take(&c, sizeof(int) * (size_t)z->n_free);
    int *hub_off = sim_carve_take(&c, sizeof(int) * ((size_t)z->n_free + 1));
    int *line_hub = sim_carve_take(&c, sizeof(int) * 2 * n1(def->n_lines));
    int *line_att = sim_carve_take(&c, sizeof(int) * 2 * n1(def->n_lines));
    if (pass == 0) {
      c.base = calloc(1, c.off + 64);
      if (!c.base) return NULL;
      continue;
    }
    m->points = points;
    m->lines = lines;
    m->point_node = point_node;
    m->line_elem0 = line_elem0;
    m->elements = elements;
    m->bodies = bodies;
    m->inv_mass = inv_mass;
    m->node_mass = node_mass;
    m->f_const = f_const;
    m->pos0 = pos0;
    m->node_line = node_line;
    m->node_point = node_point;
    m->table_rho = table;
    m->table_u = table + z->table_n;
    m->table_nu = table + 2 * z->table_n;
    m->rigids = rigids;
    m->elem_break = elem_break;
    m->line_breakable = line_breakable;
    m->events = events;
    m->hub_of = hub_of;
    m->hub_node = hub_node;
    m->hub_rigid = hub_rigid;
    m->hub_off = hub_off;
    m->line_att = line_att;
    m->line_hub = line_hub;
    *slave0 = s0;
    *rdefs = rd;
  }
  return m;
}

/* Counts and copies of the definitions (phase 4); the rigid bodies' definitions are copied
 * into the block. */
static void copy_definitions(const sim_system_def *def, const sizes *z, sim_model *m,
                             sim_rigid_def *rdefs) {
  m->n_points = def->n_points;
  m->n_lines = def->n_lines;
  m->n_nodes = z->n_nodes;
  m->n_free = z->n_free;
  m->n_fixed = z->n_fixed;
  m->n_elements = z->n_elem;
  m->n_bodies = z->n_bodies;
  m->n_rigid = z->n_rigid;
  m->n_slaved = z->n_slaved;
  m->n_state = 6 * z->n_free + 7 * z->n_rigid;
  m->gravity = def->gravity_m_s2;
  m->atmosphere = def->atmosphere;
  m->wind = def->wind;
  sim_wind_direction(&m->wind, m->wind_dir);
  memcpy(m->points, def->points, sizeof(sim_point_def) * (size_t)def->n_points);
  if (def->n_lines) memcpy(m->lines, def->lines, sizeof(sim_line_def) * (size_t)def->n_lines);
  m->breakable = z->breakable;
  m->ground = z->breakable;
  m->n_events = def->n_events;
  for (int i = 0; i < def->n_events; i++) { /* insertion in time order (stable) */
    int j = i;
    while (j > 0 && m->events[j - 1].t_s > def->events[i].t_s) {
      m->events[j] = m->events[j - 1];
      j--;
    }
    m->events[j] = def->events[i];
  }
  for (int i = 0; i < def->n_events; i++)
    m->line_breakable[def->events[i].line] = 1;
  for (int i = 0, k = 0; i < def->n_points; i++)
    if (def->points[i].kind == SIM_POINT_FREE && def->points[i].rigid) {
      rdefs[k] = *def->points[i].rigid;
      m->points[i].rigid = &rdefs[k++];
    } else {
      m->points[i].rigid = NULL;
    }
}

/* The air table: density, mean wind and kinematic viscosity every TABLE_DZ (phase 5). */
static void build_air_table(const sim_system_def *def, const sizes *z, sim_model *m) {
  m->table_n = z->table_n;
  m->table_z0 = z->z0;
  m->table_inv_dz = 1.0 / TABLE_DZ;
  for (int i = 0; i < z->table_n; i++) {
    double h0 = z->z0 + i * TABLE_DZ, h = h0 + def->atmosphere.site_altitude_m;
    double rho = sim_atmosphere_density(&def->atmosphere, h);
    m->table_rho[i] = rho;
    m->table_u[i] = sim_wind_mean_speed(&def->wind, h0);
    m->table_nu[i] = sim_atmosphere_viscosity(&def->atmosphere, h) / rho;
  }
}

/* Node numbering (phase 6): free points, then line interiors (build_elements), then fixed
 * points, then the attachment nodes body by body. Returns the next free node. */
static int number_nodes(const sim_system_def *def, const sizes *z, sim_model *m, int *slave0) {
  int next_free = 0, next_fixed = z->n_free;
  for (int i = 0; i < z->n_nodes; i++) {
    m->node_line[i] = -1;
    m->node_point[i] = -1;
  }
  for (int i = 0; i < def->n_points; i++)
    if (def->points[i].kind == SIM_POINT_FREE) m->point_node[i] = next_free++;
  for (int i = 0; i < def->n_points; i++)
    if (def->points[i].kind != SIM_POINT_FREE) m->point_node[i] = next_fixed++;
  for (int i = 0, next_slaved = next_fixed; i < def->n_points; i++) {
    slave0[i] = -1;
    if (m->points[i].rigid) {
      slave0[i] = next_slaved;
      next_slaved += m->points[i].rigid->n_attach;
    }
  }
  for (int i = 0; i < def->n_points; i++) {
    int n = m->point_node[i];
    m->node_point[n] = i;
    memcpy(&m->pos0[3 * n], def->points[i].pos_m, sizeof(double) * 3);
  }
  return next_free;
}

/* Elements in line order, interior nodes on the chord, lumped line masses (phase 7). */
static void build_elements(const sim_system_def *def, sim_model *m, const int *slave0,
                           int next_free) {
  int e = 0;
  for (int l = 0; l < def->n_lines; l++) {
    const sim_line_def *ld = &def->lines[l];
    const sim_material_def *mat = &ld->material;
    int ka = find_attach(&m->points[ld->point_a], ld->attach_a);
    int kb = find_attach(&m->points[ld->point_b], ld->attach_b);
    int na = ka >= 0 ? slave0[ld->point_a] + ka : m->point_node[ld->point_a];
    int nb = kb >= 0 ? slave0[ld->point_b] + kb : m->point_node[ld->point_b];
    int first_interior = next_free;
    double lu = ld->length_m / ld->n_elements;
    double cv = sim_line_damping_coefficient(mat);
    const double brk = sim_line_breaking_load(ld);
    if (brk > 0.0) m->line_breakable[l] = 1;
    m->line_elem0[l] = e;
    for (int k = 1; k < ld->n_elements; k++) {
      int n = next_free++;
      m->node_line[n] = l;
      double s = (double)k / ld->n_elements;
      for (int j = 0; j < 3; j++)
        m->pos0[3 * n + j] =
            (1.0 - s) * def->points[ld->point_a].pos_m[j] + s * def->points[ld->point_b].pos_m[j];
    }
    for (int k = 0; k < ld->n_elements; k++, e++) {
      sim_element *el = &m->elements[e];
      el->a = k == 0 ? na : first_interior + k - 1;
      el->b = k == ld->n_elements - 1 ? nb : first_interior + k;
      el->lu = lu;
      el->inv_lu = 1.0 / lu;
      el->ea = mat->axial_stiffness_N;
      el->cv = cv;
      el->kd = 0.5 * mat->cd_normal * mat->diameter_m * lu;
      el->mu = mat->cd_tangential_ratio;
      el->mass = mat->mass_per_length_kg_m * lu;
      m->elem_break[e] = brk;
      m->node_mass[el->a] += 0.5 * el->mass;
      m->node_mass[el->b] += 0.5 * el->mass;
    }
  }
}

/* Point masses, added masses, constant forces (weight, constant lift), point bodies, rigid
 * bodies and their attachment nodes, then the inverse masses (phase 8). added: n_nodes
 * zeroed scratch. */
static int lump_masses(const sim_system_def *def, const sizes *z, sim_model *m, const int *slave0,
                       double *added, sim_error *err) {
  int nb_i = 0, nr_i = 0;
  for (int i = 0; i < def->n_points; i++) {
    const sim_point_def *p = &def->points[i];
    int n = m->point_node[i];
    double rho0;
    sim_model_air(m, p->pos_m[2], &rho0, NULL, NULL);
    if (m->points[i].rigid) {
      /* the body's mass, weight and lift act through its own equations (sim/rigid.c); the
         node keeps the lumped line mass, its inverse mass counts m + k1 rho V (dt, statics) */
      sim_rigid *r = &m->rigids[nr_i];
      int rc = sim_rigid_build(m, i, m->points[i].rigid, r, err);
      ((sim_rigid_def *)(uintptr_t)m->points[i].rigid)->coef_table = NULL; /* copied */
      if (rc) return rc;
      r->y0 = 6 * z->n_free + 7 * nr_i++;
      r->attach_node0 = slave0[i];
      added[n] = r->m6[0];
      /* initial positions of the attachment nodes: p_O + R(q0) r_k */
      double rot[9];
      sim_quat_to_matrix(r->q0, rot);
      for (int k = 0; k < r->n_attach; k++)
        for (int j = 0; j < 3; j++)
          m->pos0[3 * (slave0[i] + k) + j] = p->pos_m[j] + rot[3 * j] * r->attach_r[k][0] +
                                             rot[3 * j + 1] * r->attach_r[k][1] +
                                             rot[3 * j + 2] * r->attach_r[k][2];
      continue;
    }
    m->node_mass[n] += p->mass_kg;
    added[n] = p->added_mass_kg >= 0.0 ? p->added_mass_kg
                                       : 0.5 * rho0 * sim_body_sphere_volume(p->diameter_m);
    if (p->kind != SIM_POINT_FREE) continue;
    if (!p->lift_scales_with_density) m->f_const[3 * n + 2] += p->lift_N;
    if (p->drag != SIM_DRAG_NONE || p->lift_scales_with_density) {
      sim_body *b = &m->bodies[nb_i++];
      b->node = n;
      b->drag = p->drag;
      b->cd = p->cd;
      b->diameter = p->diameter_m;
      b->area =
          p->drag_area_m2 >= 0.0 ? p->drag_area_m2 : SIM_PI * p->diameter_m * p->diameter_m / 4.0;
      b->lift = p->lift_scales_with_density ? p->lift_N : 0.0;
      b->rho_ref = p->lift_scales_with_density ? rho0 : 0.0;
    }
  }
  /* interior nodes of lines that end at an attachment point: on the chord to it */
  for (int l = 0; z->n_slaved && l < def->n_lines; l++) {
    const sim_element *e0 = &m->elements[m->line_elem0[l]];
    const int ne = def->lines[l].n_elements, na = e0->a, nb = e0[ne - 1].b;
    if (na < z->n_free + z->n_fixed && nb < z->n_free + z->n_fixed) continue;
    for (int k = 1; k < ne; k++) {
      double s = (double)k / ne;
      for (int j = 0; j < 3; j++)
        m->pos0[3 * e0[k].a + j] = (1.0 - s) * m->pos0[3 * na + j] + s * m->pos0[3 * nb + j];
    }
  }
  for (int n = 0; n < z->n_nodes; n++)
    m->f_const[3 * n + 2] -= m->node_mass[n] * m->gravity;
  for (int n = 0; n < z->n_free; n++) {
    double mt = m->node_mass[n] + added[n];
    if (!(mt > 0.0)) {
      char where[128];
      sim_node_name(m, n, where, sizeof where);
      return sim_error_set(err, SIM_EINVAL, 0, where,
                           "a free point with no mass: give it mass_kg or attach a line");
    }
    m->inv_mass[n] = 1.0 / mt;
  }
  return 0;
}

/* Stable step (phase 9): omega_i^2 <= 2 sum_e k_e / m_i over the elements at free node i
 * (Gershgorin, sim/line.h); the element that sets it. ksum: n_nodes zeroed scratch. */
static void stable_step(sim_model *m, double *ksum) {
  for (int k = 0; k < m->n_elements; k++) {
    double kk = m->elements[k].ea * m->elements[k].inv_lu;
    ksum[m->elements[k].a] += kk;
    ksum[m->elements[k].b] += kk;
  }
  double w2max = 0.0;
  int worst = -1;
  for (int n = 0; n < m->n_free; n++) {
    double w2 = 2.0 * ksum[n] * m->inv_mass[n];
    if (w2 > w2max) {
      w2max = w2;
      worst = n;
    }
  }
  m->dt_stable = w2max > 0.0 ? 2.5 / sqrt(w2max) : INFINITY;
  m->stiffest_element = -1;
  if (worst >= 0) {
    double kbest = -1.0;
    for (int k = 0; k < m->n_elements; k++) {
      const sim_element *el = &m->elements[k];
      if ((el->a == worst || el->b == worst) && el->ea * el->inv_lu > kbest) {
        kbest = el->ea * el->inv_lu;
        m->stiffest_element = k;
      }
    }
  }
}

/* The linearly implicit integrator's structure (sim/implicit.h): every free point is a hub,
 * numbered in node order, with 3 unknowns (6 for a rigid body); each line end's hub is that of
 * its node's carrier (an attachment point's body node O), -1 for a fixed end. */
static void hub_structure(sim_model *m) {
  m->n_hubs = 0;
  m->hub_off[0] = 0;
  for (int n = 0; n < m->n_free; n++) {
    m->hub_of[n] = -1;
    if (m->node_line[n] >= 0) continue;
    int h = m->n_hubs++, r = -1;
    for (int i = 0; i < m->n_rigid; i++)
      if (m->rigids[i].node == n) r = i;
    m->hub_node[h] = n;
    m->hub_rigid[h] = r;
    m->hub_off[h + 1] = m->hub_off[h] + (r >= 0 ? 6 : 3);
    m->hub_of[n] = h;
  }
  for (int l = 0; l < m->n_lines; l++) {
    const sim_element *e0 = &m->elements[m->line_elem0[l]];
    const int ends[2] = {e0->a, e0[m->lines[l].n_elements - 1].b};
    for (int j = 0; j < 2; j++) {
      int c = sim_node_carrier(m, ends[j]), h = c >= 0 ? m->hub_of[c] : -1;
      m->line_hub[2 * l + j] = h;
      m->line_att[2 * l + j] = -1;
      if (h >= 0 && m->hub_rigid[h] >= 0 && ends[j] != c)
        m->line_att[2 * l + j] = ends[j] - m->rigids[m->hub_rigid[h]].attach_node0;
    }
  }
}

int sim_model_create(const sim_system_def *def, sim_model **out, sim_error *err) {
  *out = NULL;
  int rc = validate(def, err); /* phase 1 */
  if (rc) return rc;
  sizes z;
  rc = count_sizes(def, &z, err);
  if (rc) return rc;
  int *slave0 = NULL;
  sim_rigid_def *rdefs = NULL;
  sim_model *m = allocate(def, &z, &slave0, &rdefs);
  double *scratch = m ? calloc((size_t)z.n_nodes, sizeof(double)) : NULL;
  if (!scratch) {
    free(m);
    return sim_error_set(err, SIM_ENOMEM, 0, "model", "out of memory");
  }
  copy_definitions(def, &z, m, rdefs);
  build_air_table(def, &z, m);
  int next_free = number_nodes(def, &z, m, slave0);
  build_elements(def, m, slave0, next_free);
  rc = lump_masses(def, &z, m, slave0, scratch, err);
  if (!rc) hub_structure(m);
  for (int i = 0; !rc && i < m->n_rigid; i++)
    m->n_gas += m->rigids[i].gas_on;
  for (int i = 0; !rc && i < m->n_rigid; i++) /* the ballonets' states after the bodies' */
    if (m->rigids[i].bal_on) {
      m->rigids[i].bal_y = m->n_state;
      m->n_state += 2;
    }
  if (!rc) {
    memset(scratch, 0, sizeof(double) * (size_t)z.n_nodes);
    stable_step(m, scratch);
    /* phase 10: the wind's perturbations, compiled once on the air table's height grid */
    sim_gust_grid grid = {m->table_z0, TABLE_DZ, m->table_n};
    rc = sim_gust_create(&def->wind, def->seed, &grid, &m->gust, err);
    m->gust_nodes = m->n_nodes;
    if (!rc && m->gust && !m->n_slaved) /* fixed nodes come after the free ones */
      while (m->gust_nodes > m->n_free &&
             sim_gust_calm_at(m->gust, m->pos0 + 3 * (m->gust_nodes - 1)))
        m->gust_nodes--;
  }
  free(scratch);
  if (rc) {
    free(m);
    return rc;
  }
  m->simd = sim_line_simd_available();
  *out = m;
  return 0;
}

int sim_model_set_simd(sim_model *m, int on) {
  m->simd = on && sim_line_simd_available();
  return m->simd;
}
