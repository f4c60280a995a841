/* tests/test_break.c - tether breaks (sim/break.h): momentum through a break, the free
 * aerostat's terminal velocity, a break by load, the LAR settling on two tethers against the
 * statics of the reduced system, the ground under a falling tether, and the unbreakable
 * models untouched. Named tolerances below; the numbers are printed for the closing note. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "api/runner.h"
#include "api/scenario.h"
#include "sim/break.h"
#include "sim/consts.h"
#include "sim/integrate.h"
#include "sim/run.h"
#include "sim/statics.h"
#include "tests/models.h"
#include "tests/support.h"

#define TOL_MOMENTUM_REL 1e-9  /* momentum of each part after the break, of m |v|max (-) */
#define TOL_TERMINAL_REL 0.02  /* the 2% on the terminal velocity (-) */
#define TOL_LAR_STATICS  0.005 /* receiver position vs the reduced statics, of its height (-) */

/* Momentum of the free nodes [n0, n1) (kg m/s) (3). */
static void momentum(const sim_model *m, const sim_data *d, int n0, int n1, double p[3]) {
  p[0] = p[1] = p[2] = 0.0;
  const double *v = d->y + 3 * m->n_free;
  for (int n = n0; n < n1; n++)
    for (int j = 0; j < 3; j++)
      p[j] += v[3 * n + j] / d->inv_mass[n];
}

/* Momentum of the listed free nodes (kg m/s) (3). */
static void part_momentum(const sim_model *m, const sim_data *d, const int *nodes, int n,
                          double p[3]) {
  p[0] = p[1] = p[2] = 0.0;
  for (int i = 0; i < n; i++)
    for (int j = 0; j < 3; j++)
      p[j] += d->y[3 * m->n_free + 3 * nodes[i] + j] / d->inv_mass[nodes[i]];
}

/* A free line in vacuum without gravity: two 5 kg end points, 10 m of 10 elements stretched
 * 5%, a transverse kick on one end; element 4 (0-based) breaks at t_break. */
static void free_line(sim_system_def *def, sim_point_def pts[2], sim_line_def *line,
                      sim_event_def *ev, double t_break) {
  *def = sim_default_system_def();
  def->gravity_m_s2 = 0.0;
  def->wind.speed_m_s = 0.0;
  for (int i = 0; i < 2; i++) {
    pts[i] = sim_default_point_def();
    snprintf(pts[i].name, sizeof pts[i].name, "end%d", i);
    pts[i].mass_kg = 5.0;
    pts[i].pos_m[2] = 100.0;
  }
  pts[1].pos_m[0] = 10.5;
  *line = sim_default_line_def();
  snprintf(line->name, sizeof line->name, "rope");
  line->point_a = 0;
  line->point_b = 1;
  line->length_m = 10.0;
  line->n_elements = 10;
  line->material.cd_normal = 0.0;
  line->material.cd_tangential_ratio = 0.0;
  ev->t_s = t_break;
  ev->line = 0;
  ev->element = 4;
  def->points = pts;
  def->n_points = 2;
  def->lines = line;
  def->n_lines = 1;
  def->events = ev;
  def->n_events = 1;
}

static void test_momentum_through_break(void **state) {
  (void)state;
  sim_system_def def;
  sim_point_def pts[2];
  sim_line_def line;
  sim_event_def ev;
  const double dt = 2e-5, t_break = 4e-4; /* before the ends' release wave arrives */
  free_line(&def, pts, &line, &ev, t_break);
  sim_model *m;
  sim_data *d;
  support_build(&def, &m, &d);
  assert_int_equal(m->breakable, 1);
  d->y[3 * m->n_free + 3 * m->point_node[1] + 1] = 0.7; /* a transverse kick on end1 */
  /* the parts: end0 and the interior nodes of elements 0..4 (nodes 2..5), and the rest */
  const int e_brk = m->line_elem0[0] + 4;
  int part_a[16], na = 0, part_b[16], nb = 0, mark[32] = {0};
  for (int k = 0; k < m->n_elements; k++) {
    if (k == e_brk) continue;
    const int ends[2] = {m->elements[k].a, m->elements[k].b};
    for (int j = 0; j < 2; j++) {
      if (mark[ends[j]]) continue;
      mark[ends[j]] = 1;
      if (k < e_brk)
        part_a[na++] = ends[j];
      else
        part_b[nb++] = ends[j];
    }
  }
  double p_before[3] = {0}, p_after[3] = {0}, pa0[3], pb0[3];
  const sim_integrator_type *it = &sim_integrator_rk4;
  double vmax = 0.0;
  while (d->n_breaks == 0) {
    it->step(m, d, dt);
    if (d->t > 2 * t_break) break;
    momentum(m, d, 0, m->n_free, p_before);
    sim_break_check(m, d, dt);
  }
  assert_int_equal(d->n_breaks, 1);
  assert_int_equal(d->breaks[0].element, 4);
  assert_int_equal(d->breaks[0].scheduled, 1);
  assert_true(d->breaks[0].tension_N > 0.0); /* it broke under load */
  momentum(m, d, 0, m->n_free, p_after);
  for (int j = 0; j < 3; j++)
    assert_true(p_after[j] == p_before[j]); /* the break itself moves nothing */
  /* each part's momentum at the break, then after 0.2 s of free flight */
  part_momentum(m, d, part_a, na, pa0);
  part_momentum(m, d, part_b, nb, pb0);
  for (int n = 0; n < m->n_free; n++)
    for (int j = 0; j < 3; j++)
      vmax = fmax(vmax, fabs(d->y[3 * m->n_free + 3 * n + j]));
  const double t1 = d->t;
  while (d->t < t1 + 0.2)
    it->step(m, d, dt);
  sim_update_outputs(m, d);
  double pa1[3], pb1[3], pt[3];
  part_momentum(m, d, part_a, na, pa1);
  part_momentum(m, d, part_b, nb, pb1);
  momentum(m, d, 0, m->n_free, pt);
  double mtot = 10.0 + line.material.mass_per_length_kg_m * 10.0, scale = mtot * vmax, worst = 0.0;
  for (int j = 0; j < 3; j++) {
    worst = fmax(worst, fmax(fabs(pa1[j] - pa0[j]), fabs(pb1[j] - pb0[j])));
    worst = fmax(worst, fabs(pt[j] - p_before[j]));
  }
  print_message("momentum: total and per part after 0.2 s of free flight differ by %.3g kg m/s "
                "(%.3g of m |v|max = %.4g kg m/s); before/after the break identical\n",
                worst, worst / scale, scale);
  assert_true(worst <= TOL_MOMENTUM_REL * scale);
  /* the parts flew apart: the removed element is longer than it was */
  assert_true(d->elem_strain[e_brk] > 0.05);
  assert_true(d->elem_tension[e_brk] == 0.0);
  /* rewinding restores the element */
  sim_data_reset(m, d);
  assert_int_equal(d->n_breaks, 0);
  assert_true(d->elements[e_brk].ea == m->elements[e_brk].ea);
  assert_true(d->el_kd[e_brk] == m->elements[e_brk].kd);
  support_release(m, d);
}

/* A spherical aerostat (constant C_d) on 100 m of tether; the top element breaks at 2 s. */
typedef struct balloon {
  sim_system_def def;
  sim_point_def pts[2];
  sim_line_def line;
  sim_event_def ev;
} balloon;

static void make_balloon(balloon *b, double wind, double break_load, int scheduled) {
  b->def = sim_default_system_def();
  b->def.wind.profile = SIM_WIND_PROFILE_CONSTANT;
  b->def.wind.speed_m_s = wind;
  b->pts[0] = sim_default_point_def();
  snprintf(b->pts[0].name, sizeof b->pts[0].name, "anchor");
  b->pts[0].kind = SIM_POINT_FIXED;
  b->pts[1] = sim_default_point_def();
  snprintf(b->pts[1].name, sizeof b->pts[1].name, "aerostat");
  b->pts[1].mass_kg = 100.0;
  b->pts[1].diameter_m = 5.0;
  b->pts[1].drag = SIM_DRAG_CONSTANT;
  b->pts[1].cd = 0.5;
  b->pts[1].lift_N = 2000.0;
  b->pts[1].is_aerostat = 1;
  b->pts[1].pos_m[2] = 100.0;
  b->line = sim_default_line_def();
  snprintf(b->line.name, sizeof b->line.name, "tether");
  b->line.point_a = 0;
  b->line.point_b = 1;
  b->line.length_m = 100.0;
  b->line.n_elements = 10;
  b->line.breaking_load_N = break_load;
  b->ev.t_s = 2.0;
  b->ev.line = 0;
  b->ev.element = 9;
  b->def.points = b->pts;
  b->def.n_points = 2;
  b->def.lines = &b->line;
  b->def.n_lines = 1;
  b->def.events = scheduled ? &b->ev : NULL;
  b->def.n_events = scheduled ? 1 : 0;
}

static void run_for(const sim_model *m, sim_data *d, const sim_channels *ch, double duration,
                    double dt, sim_run_report *rep) {
  sim_run_config cfg = sim_default_run_config();
  cfg.duration_s = duration;
  cfg.dt_s = dt;
  cfg.output_dt_s = 0.1;
  double *row = calloc((size_t)ch->n, sizeof(double));
  sim_stats *st = calloc((size_t)ch->n, sizeof(sim_stats));
  sim_error err;
  int rc = sim_run(m, d, ch, &cfg, NULL, row, st, rep, &err);
  if (rc) print_message("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  free(row);
  free(st);
}

static void test_free_aerostat_terminal_velocity(void **state) {
  (void)state;
  balloon b;
  const double wind = 3.0;
  make_balloon(&b, wind, 0.0, 1);
  sim_model *m;
  sim_data *d;
  support_build(&b.def, &m, &d);
  sim_statics_config scfg = sim_default_statics_config();
  sim_statics_report srep;
  sim_error err;
  assert_int_equal(sim_statics_solve(m, d, &scfg, &srep, &err), 0);
  sim_channels *ch = sim_channels_create(m);
  int kb = -1;
  for (int k = 0; k < ch->n; k++)
    if (strcmp(ch->ch[k].name, "tether.broken_element") == 0) kb = k;
  assert_true(kb >= 0); /* the channel exists for a line that can break */
  sim_run_report rep;
  run_for(m, d, ch, 60.0, 2e-3, &rep);
  assert_int_equal(rep.breaks, 1);
  assert_int_equal(d->line_broken[0], 10);
  const int n = m->point_node[1];
  const double *p = d->y + 3 * n, *v = d->y + 3 * m->n_free + 3 * n;
  double rho, u;
  sim_model_air(m, p[2], &rho, &u, NULL);
  /* free lift: gross lift less the body's weight and the half element it keeps */
  const double m_real = d->node_mass[n], net = 2000.0 - m_real * m->gravity;
  const double area = SIM_PI * 25.0 / 4.0;
  const double vt = sqrt(2.0 * net / (rho * 0.5 * area));
  const double vr = sqrt((v[0] - u) * (v[0] - u) + v[1] * v[1] + v[2] * v[2]);
  print_message("free aerostat at z = %.1f m: rise %.4f m/s, air-relative %.4f m/s, terminal "
                "sqrt(2 (L - m g)/(rho Cd A)) = %.4f m/s: error %.3f%%; drift %.3f m/s (wind "
                "%.1f)\n",
                p[2], v[2], vr, vt, 100.0 * (vr / vt - 1.0), v[0], wind);
  assert_rel(vr, vt, TOL_TERMINAL_REL);
  assert_near(v[0], wind, 0.02 * wind);
  assert_true(p[2] > 400.0);
  /* the lower part lies on the ground near the anchor (the ground holds it) */
  for (int k = 1; k < 9; k++) {
    const double *q = d->y + 3 * m->elements[k].a;
    assert_true(q[2] > -0.5 && q[2] < 1.0);
  }
  sim_channels_free(ch);
  support_release(m, d);
}

/* on_sample: the first time the channel col exceeded the level */
typedef struct first_over {
  int col;
  double level, t;
} first_over;

static int on_first_over(void *user, double t, const double *row, int n) {
  first_over *f = user;
  (void)n;
  if (f->t < 0.0 && row[f->col] > f->level) f->t = t;
  return 0;
}

static void test_break_by_load(void **state) {
  (void)state;
  balloon b;
  /* the load a little above the static top tension: the transient of a start from the given
     (unstretched) positions exceeds it; the same run without a load says when */
  const double load = 1.3 * (2000.0 - 100.0 * 9.80665);
  make_balloon(&b, 0.0, 0.0, 0);
  sim_model *m;
  sim_data *d;
  support_build(&b.def, &m, &d);
  assert_int_equal(m->breakable, 0);
  sim_channels *ch = sim_channels_create(m);
  first_over fo = {-1, load, -1.0};
  for (int k = 0; k < ch->n; k++)
    if (strcmp(ch->ch[k].name, "tether.e10.tension") == 0) fo.col = k;
  assert_true(fo.col >= 0);
  sim_run_config cfg = sim_default_run_config();
  cfg.duration_s = 2.0;
  cfg.dt_s = 1e-3;
  cfg.output_dt_s = 0.0; /* every step */
  double *row = calloc((size_t)ch->n, sizeof(double));
  sim_stats *st = calloc((size_t)ch->n, sizeof(sim_stats));
  sim_run_hooks hooks = {.user = &fo, .on_sample = on_first_over};
  sim_run_report rep;
  sim_error err;
  assert_int_equal(sim_run(m, d, ch, &cfg, &hooks, row, st, &rep, &err), 0);
  assert_true(fo.t > 0.0);
  free(row);
  free(st);
  sim_channels_free(ch);
  support_release(m, d);

  make_balloon(&b, 0.0, load, 0);
  support_build(&b.def, &m, &d);
  assert_int_equal(m->breakable, 1);
  ch = sim_channels_create(m);
  run_for(m, d, ch, 10.0, 1e-3, &rep);
  assert_int_equal(rep.breaks, 1);
  const sim_break_record *r = &d->breaks[0];
  print_message("break by load: element %d at t = %.4f s (the unbreakable run first exceeds the "
                "load at %.4f s), tension %.1f N for a load of %.1f N\n",
                r->element + 1, r->t_s, fo.t, r->tension_N, load);
  assert_int_equal(r->scheduled, 0);
  assert_true(r->tension_N > load);
  assert_near(r->t_s, fo.t, 1e-9); /* at the first step that ends above the load */
  assert_int_equal(r->element, 9); /* the top element carries the most */
  sim_channels_free(ch);
  support_release(m, d);
}

/* The LAR without control: tether1's top element breaks at 1 s; the receiver settles on the
 * two others; against the statics of the system without tether1, the receiver carrying the
 * half element it keeps. */
static void test_lar_settles_on_two_tethers(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 5.0);
  sim_event_def ev = {.t_s = 1.0, .line = 0, .element = 9};
  def.events = &ev;
  def.n_events = 1;
  sim_model *m;
  sim_data *d;
  support_build(&def, &m, &d);
  sim_statics_config scfg = sim_default_statics_config();
  sim_statics_report srep;
  sim_error err;
  assert_int_equal(sim_statics_solve(m, d, &scfg, &srep, &err), 0);
  sim_channels *ch = sim_channels_create(m);
  sim_run_report rep;
  const double T = 600.0;
  run_for(m, d, ch, T, 2e-3, &rep);
  assert_int_equal(rep.breaks, 1);
  double pr[3], pa[3];
  memcpy(pr, d->pos + 3 * m->point_node[3], sizeof pr);
  memcpy(pa, d->pos + 3 * m->point_node[4], sizeof pa);
  const double kept = 0.5 * d->elements[9].mass;
  /* the reduced system */
  sim_system_def red;
  tm_lar_spherical(&red, 5.0);
  red.points[3].mass_kg += kept;
  memmove(&red.lines[0], &red.lines[1], sizeof(sim_line_def) * 3);
  red.n_lines = 3; /* the line ends are point indices: unchanged */
  sim_model *m2;
  sim_data *d2;
  support_build(&red, &m2, &d2);
  memcpy(d2->y + 3 * m2->point_node[3], pr, sizeof pr); /* start near the answer */
  memcpy(d2->y + 3 * m2->point_node[4], pa, sizeof pa);
  assert_int_equal(sim_statics_solve(m2, d2, &scfg, &srep, &err), 0);
  sim_update_outputs(m2, d2);
  const double *qr = d2->pos + 3 * m2->point_node[3];
  double e = sqrt((pr[0] - qr[0]) * (pr[0] - qr[0]) + (pr[1] - qr[1]) * (pr[1] - qr[1]) +
                  (pr[2] - qr[2]) * (pr[2] - qr[2]));
  /* the tensions of the two remaining tethers at the receiver */
  double t2 = sim_line_end_tension(m, d, 1, 1), t3 = sim_line_end_tension(m, d, 2, 1);
  double s2 = sim_line_end_tension(m2, d2, 0, 1), s3 = sim_line_end_tension(m2, d2, 1, 1);
  print_message("LAR after tether1 broke (t = %.0f s): receiver (%.2f, %.2f, %.2f) m, reduced "
                "statics (%.2f, %.2f, %.2f) m: %.3g m apart (%.4f%% of its height); tensions "
                "%.1f / %.1f N vs statics %.1f / %.1f N\n",
                T, pr[0], pr[1], pr[2], qr[0], qr[1], qr[2], e, 100.0 * e / qr[2], t2, t3, s2, s3);
  assert_true(e <= TOL_LAR_STATICS * qr[2]);
  assert_rel(t2, s2, 0.01);
  assert_rel(t3, s3, 0.01);
  support_release(m2, d2);
  tm_free(&red);
  sim_channels_free(ch);
  support_release(m, d);
  tm_free(&def);
}

/* A model without a breaking load or schedule: nothing of this runs (bit for bit). */
static void test_unbreakable_model_unchanged(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 5.0);
  sim_model *m;
  sim_data *d;
  support_build(&def, &m, &d);
  assert_int_equal(m->breakable, 0);
  assert_int_equal(m->ground, 0);
  sim_channels *ch = sim_channels_create(m);
  for (int k = 0; k < ch->n; k++)
    assert_null(strstr(ch->ch[k].name, "broken"));
  sim_channels_free(ch);
  support_release(m, d);
  tm_free(&def);
}

/* ---- the scenario's "events" and breaking loads, the examples ---- */

/* The errors of the LAR example with `patch` merged into its root (NULL: valid). */
static int parse_with(const char *key, const char *json, api_errors *e) {
  cJSON *doc = support_load_json("api/examples/lar-spherical.json");
  cJSON *v = cJSON_Parse(json);
  assert_non_null(v);
  if (strcmp(key, "breaking_load_N") == 0) {
    cJSON *l0 = cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "lines"), 0);
    cJSON_AddItemToObject(l0, key, v);
  } else {
    cJSON_AddItemToObject(doc, key, v);
  }
  char *text = cJSON_PrintUnformatted(doc);
  api_scenario *s = NULL;
  int rc = api_scenario_parse(text, strlen(text), &s, e);
  if (rc == 0) {
    assert_int_equal(s->system.n_events, cJSON_IsArray(v) ? cJSON_GetArraySize(v) : 0);
    api_scenario_free(s);
  }
  free(text);
  cJSON_Delete(doc);
  return rc;
}

static void expect_error(const char *key, const char *json, const char *pointer,
                         const char *fragment) {
  api_errors e;
  assert_int_equal(parse_with(key, json, &e), -1);
  int hit = 0;
  for (int i = 0; i < e.n; i++) {
    print_message("    %s: %s\n", e.items[i].pointer, e.items[i].message);
    hit |= strcmp(e.items[i].pointer, pointer) == 0 && strstr(e.items[i].message, fragment);
  }
  assert_true(hit);
}

static void test_scenario_events(void **state) {
  (void)state;
  api_errors e;
  assert_int_equal(parse_with("events", "[{\"t_s\": 10, \"break\": \"tether2/10\"}]", &e), 0);
  assert_int_equal(parse_with("breaking_load_N", "50000", &e), 0);
  expect_error("events", "[{\"t_s\": 10, \"break\": \"tether2/11\"}]", "/events/0/break",
               "elements 1..10");
  expect_error("events", "[{\"t_s\": 10, \"break\": \"nope/1\"}]", "/events/0/break",
               "unknown line");
  expect_error("events", "[{\"t_s\": 10, \"break\": \"tether2\"}]", "/events/0/break",
               "line/element");
  expect_error("events", "[{\"t_s\": 400, \"break\": \"tether2/1\"}]", "/events/0/t_s",
               "duration_s");
  expect_error("events",
               "[{\"t_s\": 1, \"break\": \"tether2/1\"}, {\"t_s\": 2, \"break\": \"tether2/3\"}]",
               "/events/1/break", "breaks once");
  expect_error("events", "[{\"t_s\": -1, \"break\": \"tether2/1\"}]", "/events/0/t_s", ">= 0");
  expect_error("events", "[{\"t\": 1}]", "/events/0/t", "unknown key");
  expect_error("breaking_load_N", "-5", "/lines/0/breaking_load_N", "> 0");
}

/* Runs an example; returns its summary (cJSON_Delete). */
static cJSON *run_example(const char *path) {
  cJSON *doc = support_load_json(path);
  api_scenario *sc = support_parse_doc(doc);
  cJSON *sum = NULL;
  sim_error err;
  int rc = api_run(sc, NULL, &sum, &err);
  if (rc) print_message("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  api_scenario_free(sc);
  cJSON_Delete(doc);
  return sum;
}

static double num(const cJSON *o, const char *k) {
  const cJSON *v = cJSON_GetObjectItem(o, k);
  assert_true(cJSON_IsNumber(v));
  return v->valuedouble;
}

static void test_break_examples(void **state) {
  (void)state;
  /* the TCOM 365 in the storm: the tether breaks by load at the storm's peak (the unbroken
     run, api/examples/tcom365-thunderstorm.json, peaks at 111.9 kN at 183.4 s) */
  cJSON *sum = run_example("api/examples/tcom365-break.json");
  const cJSON *ev = cJSON_GetArrayItem(cJSON_GetObjectItem(sum, "events"), 0);
  assert_non_null(ev);
  assert_string_equal(cJSON_GetObjectItem(ev, "cause")->valuestring, "load");
  double t = num(ev, "t_s"), tn = num(ev, "tension_N");
  print_message("tcom365-break: tether broke at t = %.3f s, element %.0f, %.0f N\n", t,
                num(ev, "element"), tn);
  assert_true(t > 150.0 && t < 190.0);
  assert_true(tn > 1e5 && tn < 1.02e5);
  const cJSON *z = cJSON_GetObjectItem(cJSON_GetObjectItem(sum, "channels"), "aerostat.z");
  print_message("tcom365-break: aerostat climbs to %.0f m (levels off where lift = weight)\n",
                num(z, "max"));
  assert_true(num(z, "max") > 6000.0 && num(z, "max") < 12000.0);
  int warned = 0;
  cJSON *w;
  cJSON_ArrayForEach(w, cJSON_GetObjectItem(sum, "warnings")) warned |=
      strcmp(cJSON_GetObjectItem(w, "code")->valuestring, "tether-break") == 0;
  assert_true(warned);
  cJSON_Delete(sum);
  /* the LAR: tether1 breaks at 100 s at its winch; the receiver settles on the other two */
  sum = run_example("api/examples/lar-spherical-break.json");
  ev = cJSON_GetArrayItem(cJSON_GetObjectItem(sum, "events"), 0);
  assert_non_null(ev);
  assert_string_equal(cJSON_GetObjectItem(ev, "line")->valuestring, "tether1");
  assert_near(num(ev, "t_s"), 100.0, 1e-9);
  const cJSON *ch = cJSON_GetObjectItem(sum, "channels");
  const cJSON *rx = cJSON_GetObjectItem(ch, "receiver.x"),
              *bk = cJSON_GetObjectItem(ch, "tether1.broken_element");
  assert_near(num(bk, "max"), 1.0, 0.0);
  assert_true(num(rx, "min") < -400.0); /* away from winch1 (x = +1200 m) */
  cJSON_Delete(sum);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_momentum_through_break),
      cmocka_unit_test(test_free_aerostat_terminal_velocity),
      cmocka_unit_test(test_break_by_load),
      cmocka_unit_test(test_lar_settles_on_two_tethers),
      cmocka_unit_test(test_unbreakable_model_unchanged),
      cmocka_unit_test(test_scenario_events),
      cmocka_unit_test(test_break_examples),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
