/* tests/test_scenario.c - the scenario parser: example, defaults, schema agreement,
 * the golden corpus of invalid scenarios, robustness (truncations, mutations, limits). */
#include "tests/support.h"

#include <cjson/cJSON.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/scenario.h"
#include "sim/consts.h"
#include "sim/integrate.h"
#include "sim/rigid.h"

#define EXAMPLE         "api/examples/lar-spherical.json"
#define SCHEMA          "api/scenario.schema.json"
#define INVALID_DIR     "tests/data/invalid"
#define WIND_EXAMPLE    "tests/data/wind_scenario.json"
#define TABLE_EXAMPLE   "api/examples/lar-streamlined-table.json"
#define HARNESS_EXAMPLE "api/examples/tcom365-harness.json"
#define TOL_EXACT       1e-12 /* values that are copied or computed in one operation (rel) */

/* ---- helpers ---- */

/* snprintf into a char array that must not truncate */
#define FMT(buf, ...) assert_true(snprintf(buf, sizeof buf, __VA_ARGS__) < (int)sizeof buf)

/* Parses from an exact-size heap copy so ASan sees any read past the end. */
static int parse_exact(const char *text, size_t len, api_scenario **s, api_errors *e) {
  char *copy = malloc(len ? len : 1);
  assert_non_null(copy);
  if (len) memcpy(copy, text, len);
  int rc = api_scenario_parse(copy, len, s, e);
  free(copy);
  return rc;
}

static void print_errors(const api_errors *e) {
  for (int i = 0; i < e->n; i++)
    print_message("    %s: %s\n", e->items[i].pointer, e->items[i].message);
}

static int has_error(const api_errors *e, const char *pointer, const char *substr) {
  for (int i = 0; i < e->n; i++)
    if (strcmp(e->items[i].pointer, pointer) == 0 &&
        (!substr || strstr(e->items[i].message, substr)))
      return 1;
  return 0;
}

/* An error at pointer or inside it ("/a/b" covers "/a/b/c", not "/a/bc"). */
static int has_error_under(const api_errors *e, const char *pointer) {
  size_t n = strlen(pointer);
  for (int i = 0; i < e->n; i++) {
    const char *p = e->items[i].pointer;
    if (strncmp(p, pointer, n) == 0 && (p[n] == '\0' || p[n] == '/')) return 1;
  }
  return 0;
}

static cJSON *load_json(const char *path) {
  return support_load_json(path);
}

static api_scenario *parse_ok(const char *text) {
  api_scenario *s = NULL;
  api_errors e;
  int rc = api_scenario_parse(text, strlen(text), &s, &e);
  if (rc != 0) print_errors(&e);
  assert_int_equal(rc, 0);
  assert_int_equal(e.n, 0);
  assert_non_null(s);
  return s;
}

/* The scenario file at path, parsed from exactly its bytes, asserting it is valid. */
static api_scenario *parse_file(const char *path) {
  size_t len = 0;
  char *text = support_read_file(path, &len);
  assert_non_null(text);
  api_scenario *s = NULL;
  api_errors e;
  int rc = parse_exact(text, len, &s, &e);
  if (rc) print_errors(&e);
  free(text);
  assert_int_equal(rc, 0);
  return s;
}

static int point_index(const api_scenario *s, const char *name) {
  for (int i = 0; i < s->system.n_points; i++)
    if (strcmp(s->points[i].name, name) == 0) return i;
  return -1;
}

/* ---- the example ---- */

static void test_example_fields(void **state) {
  (void)state;
  api_scenario *s = parse_file(EXAMPLE);

  assert_string_equal(s->name, "lar-spherical");
  assert_int_equal(s->seed, 0);
  assert_int_equal(s->system.n_points, 5);
  assert_int_equal(s->system.n_lines, 4);
  assert_ptr_equal(s->system.points, s->points);
  assert_ptr_equal(s->system.lines, s->lines);
  const double g = 9.80665, d = 0.0185, area = SIM_PI * d * d / 4.0;
  assert_rel(s->system.gravity_m_s2, g, TOL_EXACT);

  int w2 = point_index(s, "winch2"), rx = point_index(s, "receiver"),
      ae = point_index(s, "aerostat");
  assert_true(w2 >= 0 && rx >= 0 && ae >= 0);
  assert_int_equal(s->points[w2].kind, SIM_POINT_FIXED);
  assert_rel(s->points[w2].pos_m[1], 1039.2305, TOL_EXACT);
  assert_rel(s->points[w2].pos_m[0], -600.0, TOL_EXACT);
  assert_int_equal(s->roles[w2], API_ROLE_ANCHOR);
  assert_int_equal(s->points[rx].kind, SIM_POINT_FREE);
  assert_int_equal(s->points[rx].drag, SIM_DRAG_SPHERE_RE);
  assert_rel(s->points[rx].diameter_m, 6.0, TOL_EXACT);
  assert_rel(s->points[rx].mass_kg, 500.0, TOL_EXACT);
  assert_near(s->points[rx].lift_N, 0.0, 0.0);
  assert_int_equal(s->points[rx].is_aerostat, 0);
  assert_int_equal(s->roles[rx], API_ROLE_RECEIVER);
  assert_true(s->points[rx].added_mass_kg < 0.0); /* left to the sim: half displaced air */
  assert_true(s->points[rx].drag_area_m2 < 0.0);  /* left to the sim: pi d^2/4 */
  assert_int_equal(s->points[ae].is_aerostat, 1);
  assert_rel(s->points[ae].pos_m[2], 530.0, TOL_EXACT);
  assert_rel(s->points[ae].diameter_m, 19.7, TOL_EXACT);
  /* lift = net buoyancy + m g */
  assert_rel(s->points[ae].lift_N, 34895.0 + 610.0 * g, TOL_EXACT);
  assert_int_equal(s->points[ae].lift_scales_with_density, 0);

  const sim_line_def *t1 = &s->lines[0], *leash = &s->lines[3];
  assert_string_equal(t1->name, "tether1");
  assert_int_equal(t1->point_a, point_index(s, "winch1"));
  assert_int_equal(t1->point_b, rx);
  assert_int_equal(t1->n_elements, 10);
  assert_rel(t1->length_m, 1296.0, TOL_EXACT);
  /* EA = E pi d^2/4, mass per length = rho pi d^2/4 */
  assert_rel(t1->material.axial_stiffness_N, 3.74e10 * area, TOL_EXACT);
  assert_rel(t1->material.mass_per_length_kg_m, 840.0 * area, TOL_EXACT);
  assert_rel(t1->material.diameter_m, d, TOL_EXACT);
  assert_rel(t1->material.cd_normal, 1.2, TOL_EXACT);
  assert_rel(t1->material.damping_ratio, 0.017, TOL_EXACT);
  assert_rel(t1->material.cd_tangential_ratio, 0.02, TOL_EXACT); /* default */
  assert_string_equal(leash->name, "leash");
  assert_int_equal(leash->point_a, rx);
  assert_int_equal(leash->point_b, ae);
  assert_int_equal(leash->n_elements, 2);
  assert_rel(leash->length_m, 30.0, TOL_EXACT);

  assert_int_equal(s->system.wind.profile, SIM_WIND_PROFILE_POWER);
  assert_rel(s->system.wind.speed_m_s, 5.0, TOL_EXACT);
  assert_rel(s->system.wind.reference_height_m, 500.0, TOL_EXACT);
  assert_rel(s->system.wind.exponent, 0.19, TOL_EXACT);
  assert_near(s->system.wind.direction_rad, 0.0, 0.0);

  assert_rel(s->run.duration_s, 300.0, TOL_EXACT);
  assert_rel(s->run.dt_s, 0.001, TOL_EXACT);
  assert_rel(s->run.output_dt_s, 0.1, TOL_EXACT);
  assert_ptr_equal(s->run.integrator, &sim_integrator_rk4);
  assert_int_equal(s->initial, API_INITIAL_STATIC_EQUILIBRIUM);
  assert_rel(s->total_steps, 300000.0, TOL_EXACT);
  assert_int_equal(s->total_nodes, 5 + 3 * 9 + 1);

  /* the definitions compile into a model with the node count we promised */
  sim_model *m = NULL;
  sim_error err;
  int rc = sim_model_create(&s->system, &m, &err);
  if (rc) print_error("sim_model_create: %s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  assert_int_equal(m->n_nodes, s->total_nodes);
  sim_model_free(m);
  api_scenario_free(s);
}

/* The harness example: attachment points on the body, line ends "point.attachment" resolved
 * to the point and the attachment name, the model built with the attachment nodes. */
static void test_harness_example(void **state) {
  (void)state;
  api_scenario *s = parse_file(HARNESS_EXAMPLE);
  int ae = point_index(s, "aerostat"), cf = point_index(s, "confluence");
  assert_true(ae >= 0 && cf >= 0);
  const sim_rigid_def *r = s->points[ae].rigid;
  assert_non_null(r);
  assert_null(s->points[cf].rigid);
  assert_int_equal(r->n_attach, 4);
  assert_string_equal(r->attach[0].name, "fore_left");
  assert_rel(r->attach[0].pos_m[0], 20.0, TOL_EXACT);
  assert_rel(r->attach[3].pos_m[1], -5.907, TOL_EXACT);
  assert_rel(r->harness_cda_m2 + 1.0, 1.0, TOL_EXACT); /* default 0 */
  int found = 0;
  for (int i = 0; i < s->system.n_lines; i++) {
    const sim_line_def *l = &s->lines[i];
    if (strcmp(l->name, "harness_aft_right") != 0) continue;
    found = 1;
    assert_int_equal(l->point_a, cf);
    assert_int_equal(l->point_b, ae);
    assert_string_equal(l->attach_a, "");
    assert_string_equal(l->attach_b, "aft_right");
  }
  assert_true(found);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&s->system, &m, &err), 0);
  assert_int_equal(m->n_slaved, 4);
  assert_int_equal((long)m->n_nodes, s->total_nodes);
  sim_model_free(m);
  api_scenario_free(s);
  /* a drag area instead of modelled harness lines */
  s = parse_ok(
      "{\"points\": [{\"name\": \"g\", \"kind\": \"fixed\", \"position_m\": [0,0,0]},"
      " {\"name\": \"a\", \"position_m\": [0,0,100], \"mass_kg\": 100,"
      " \"body\": {\"hull\": {}, \"lift_N\": 3000, \"harness_drag_area_m2\": 2.5}}],"
      " \"lines\": [{\"name\": \"t\", \"from\": \"g\", \"to\": \"a\", \"length_m\": 100}]}");
  assert_rel(s->points[1].rigid->harness_cda_m2, 2.5, TOL_EXACT);
  assert_int_equal(s->points[1].rigid->n_attach, 0);
  api_scenario_free(s);
}

/* The wind perturbation keys land in the sim definitions; the model compiles them. */
static void test_wind_keys(void **state) {
  (void)state;
  size_t len = 0;
  char *text = support_read_file(WIND_EXAMPLE, &len);
  assert_non_null(text);
  api_scenario *s = NULL;
  api_errors e;
  int rc = api_scenario_parse(text, len, &s, &e);
  if (rc) print_errors(&e);
  assert_int_equal(rc, 0);
  const sim_wind_def *w = &s->system.wind;
  assert_true(s->system.seed == 7ull);
  assert_int_equal(w->turbulence.model, SIM_TURB_VON_KARMAN);
  assert_rel(w->turbulence.intensity[2], 0.06, TOL_EXACT);
  assert_rel(w->turbulence.scale_length_m[0], 280.0, TOL_EXACT);
  assert_int_equal(w->n_gusts, 2);
  assert_int_equal(w->gusts[0].kind, SIM_GUST_STEP);
  assert_rel(w->gusts[0].t_start_s, 5.0, TOL_EXACT);
  assert_int_equal(w->gusts[1].kind, SIM_GUST_ONE_MINUS_COSINE);
  assert_rel(w->gusts[1].relative_direction_rad, 30.0 * SIM_DEG, TOL_EXACT);
  assert_int_equal(w->gusts[1].follow_profile, 1);
  assert_int_equal(w->series.n, 3); /* header and comment skipped, v w read */
  assert_rel(w->series.u_m_s[2], 1.0, TOL_EXACT);
  assert_rel(w->series.v_m_s[1], 0.1, TOL_EXACT);
  assert_rel(w->series.w_m_s[2], -0.1, TOL_EXACT);
  assert_rel(w->series.convection_m_s, -1.0, TOL_EXACT);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&s->system, &m, &err), 0);
  assert_non_null(m->gust);
  sim_model_free(m);
  api_scenario_free(s);
  free(text);
  /* inline arrays, v and w absent */
  s = parse_ok("{\"points\":[{\"name\":\"a\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
               "{\"name\":\"b\",\"position_m\":[0,0,100],\"mass_kg\":2}],"
               "\"environment\":{\"wind\":{\"series\":{\"t_s\":[0,2,5],\"u_m_s\":[1,2,3]}}},"
               "\"lines\":[{\"name\":\"l\",\"from\":\"a\",\"to\":\"b\",\"length_m\":100}]}");
  assert_int_equal(s->system.wind.series.n, 3);
  assert_rel(s->system.wind.series.t_s[2], 5.0, TOL_EXACT);
  assert_rel(s->system.wind.series.w_m_s[1], 0.0, TOL_EXACT);
  assert_int_equal(s->system.wind.turbulence.model, SIM_TURB_NONE);
  api_scenario_free(s);
}

/* body.coefficients: degrees to radians, rows per beta station of values per alpha station
 * into c[k][ib n_alpha + ia], the flat row without beta_deg, ownership, the model's copy. */
#define COEF_SCENARIO                                                                              \
  "{\"points\":[{\"name\":\"g\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"                       \
  "{\"name\":\"s\",\"position_m\":[0,0,100],\"mass_kg\":4000,\"body\":{\"diameter_m\":2}},"        \
  "{\"name\":\"a\",\"position_m\":[0,0,130],\"mass_kg\":4539,\"body\":{\"hull\":{\"length_m\":"    \
  "41.94,\"diameter_m\":17.94},\"net_buoyancy_N\":30000,\"coefficients\":%s}}],"                   \
  "\"lines\":[{\"name\":\"l\",\"from\":\"g\",\"to\":\"s\",\"length_m\":100},"                      \
  "{\"name\":\"m\",\"from\":\"s\",\"to\":\"a\",\"length_m\":30}]}"
static void test_coefficients(void **state) {
  (void)state;
  char text[4096];
  FMT(text, COEF_SCENARIO,
      "{\"alpha_deg\":[-20,0,10],\"beta_deg\":[-5,5],\"ref_area_m2\":368,\"ref_length_m\":42,"
      "\"CX\":[[0.1,0.2,0.3],[0.4,0.5,0.6]],\"CY\":[[1,2,3],[4,5,6]],\"CZ\":[[7,8,9],[10,11,12]],"
      "\"Cl\":[[0,0,0],[0,0,-1]],\"Cm\":[[0,0,0],[0,-2,0]],\"Cn\":[[3,0,0],[0,0,0]]}");
  api_scenario *s = parse_ok(text);
  assert_null(s->coef_tables[0]);
  assert_null(s->coef_tables[1]); /* a sphere: no table, no allocation */
  const sim_coef_table *t = s->coef_tables[2];
  assert_non_null(t);
  assert_ptr_equal(s->rigid_defs[2]->coef_table, t);
  assert_int_equal(t->n_alpha, 3);
  assert_int_equal(t->n_beta, 2);
  assert_rel(t->alpha_rad[0], -20.0 * SIM_DEG, TOL_EXACT);
  assert_rel(t->alpha_rad[2], 10.0 * SIM_DEG, TOL_EXACT);
  assert_rel(t->beta_rad[1], 5.0 * SIM_DEG, TOL_EXACT);
  assert_rel(t->ref_area_m2, 368.0, TOL_EXACT);
  assert_rel(t->ref_length_m, 42.0, TOL_EXACT);
  assert_rel(t->c[SIM_COEF_CX][1], 0.2, TOL_EXACT);  /* beta -5, alpha 0 */
  assert_rel(t->c[SIM_COEF_CX][3], 0.4, TOL_EXACT);  /* beta 5, alpha -20 */
  assert_rel(t->c[SIM_COEF_CZ][5], 12.0, TOL_EXACT); /* beta 5, alpha 10 */
  assert_rel(t->c[SIM_COEF_CL][5], -1.0, TOL_EXACT);
  assert_rel(t->c[SIM_COEF_CM][4], -2.0, TOL_EXACT);
  assert_rel(t->c[SIM_COEF_CN][0], 3.0, TOL_EXACT);
  /* the bilinear value between the stations: alpha 5, beta 0 */
  double c[SIM_COEF_N];
  sim_coef_table_eval(t, 5.0 * SIM_DEG, 0.0, c);
  assert_rel(c[SIM_COEF_CY], 0.5 * (0.5 * (2 + 3) + 0.5 * (5 + 6)), 1e-12);
  /* the model copies it and uses it */
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&s->system, &m, &err), 0);
  assert_int_equal(m->n_rigid, 1);
  assert_int_equal(m->rigids[0].use_table, 1);
  assert_rel(m->rigids[0].table.c[SIM_COEF_CZ][4], 11.0, TOL_EXACT);
  assert_ptr_equal(s->rigid_defs[2]->coef_table, t); /* the scenario's copy is kept */
  sim_model_free(m);
  api_scenario_free(s);

  /* no beta_deg: one station at 0, the flat row and the one-row form are the same */
  FMT(text, COEF_SCENARIO,
      "{\"alpha_deg\":[-10,10],\"ref_area_m2\":1,\"ref_length_m\":1,\"CX\":[0.03,0.04],"
      "\"CY\":[[0,0]],\"CZ\":[-0.5,0.5],\"Cl\":[0,0],\"Cm\":[[0.1,-0.1]],\"Cn\":[0,0]}");
  s = parse_ok(text);
  t = s->coef_tables[2];
  assert_non_null(t);
  assert_int_equal(t->n_beta, 1);
  assert_near(t->beta_rad[0], 0.0, 0.0);
  assert_rel(t->c[SIM_COEF_CX][1], 0.04, TOL_EXACT);
  assert_rel(t->c[SIM_COEF_CM][1], -0.1, TOL_EXACT);
  sim_coef_table_eval(t, 30.0 * SIM_DEG, 40.0 * SIM_DEG, c); /* outside: the end values */
  assert_rel(c[SIM_COEF_CZ], 0.5, 1e-12);
  api_scenario_free(s);

  /* one beta station given: the flat row too */
  FMT(text, COEF_SCENARIO,
      "{\"alpha_deg\":[-10,10],\"beta_deg\":[3],\"ref_area_m2\":1,\"ref_length_m\":1,"
      "\"CX\":[0.03,0.04],\"CY\":[0,0],\"CZ\":[-0.5,0.5],\"Cl\":[0,0],\"Cm\":[0,0],\"Cn\":[0,0]}");
  s = parse_ok(text);
  assert_rel(s->coef_tables[2]->beta_rad[0], 3.0 * SIM_DEG, TOL_EXACT);
  api_scenario_free(s);

  /* the optional rate coefficients: the same layout, flat row allowed with one beta station;
     the absent ones are zero and their rate_mask bits clear */
  FMT(text, COEF_SCENARIO,
      "{\"alpha_deg\":[-20,0,10],\"beta_deg\":[-5,5],\"ref_area_m2\":368,\"ref_length_m\":42,"
      "\"CX\":[[0,0,0],[0,0,0]],\"CY\":[[0,0,0],[0,0,0]],\"CZ\":[[0,0,0],[0,0,0]],"
      "\"Cl\":[[0,0,0],[0,0,0]],\"Cm\":[[0,0,0],[0,0,0]],\"Cn\":[[0,0,0],[0,0,0]],"
      "\"Cm_q\":[[-0.1,-0.2,-0.3],[-0.4,-0.5,-0.6]],\"Cn_r\":[[-1,-2,-3],[-4,-5,-6]],"
      "\"CX_r\":[[0.01,0.02,0.03],[0.04,0.05,0.06]]}");
  s = parse_ok(text);
  t = s->coef_tables[2];
  assert_non_null(t);
  assert_int_equal(t->rate_mask,
                   (1 << SIM_COEF_CM_Q) | (1 << SIM_COEF_CN_R) | (1 << SIM_COEF_CX_R));
  assert_rel(t->rate[SIM_COEF_CM_Q][1], -0.2, TOL_EXACT); /* beta -5, alpha 0 */
  assert_rel(t->rate[SIM_COEF_CN_R][5], -6.0, TOL_EXACT); /* beta 5, alpha 10 */
  assert_rel(t->rate[SIM_COEF_CX_R][3], 0.04, TOL_EXACT); /* beta 5, alpha -20 */
  for (int i = 0; i < 6; i++)
    assert_near(t->rate[SIM_COEF_CL_P][i], 0.0, 0.0);
  double cr[SIM_COEF_NRATE];
  sim_coef_table_eval_rates(t, 5.0 * SIM_DEG, 0.0, cr); /* between the stations */
  assert_rel(cr[SIM_COEF_CN_R], 0.5 * (0.5 * (-2 - 3) + 0.5 * (-5 - 6)), 1e-12);
  assert_near(cr[SIM_COEF_CY_R], 0.0, 0.0);
  assert_int_equal(sim_model_create(&s->system, &m, &err), 0); /* the model's copy has them */
  assert_int_equal(m->rigids[0].table.rate_mask, t->rate_mask);
  assert_rel(m->rigids[0].table.rate[SIM_COEF_CN_R][4], -5.0, TOL_EXACT);
  sim_model_free(m);
  api_scenario_free(s);
  FMT(text, COEF_SCENARIO,
      "{\"alpha_deg\":[-10,10],\"ref_area_m2\":1,\"ref_length_m\":1,\"CX\":[0.03,0.04],"
      "\"CY\":[0,0],\"CZ\":[-0.5,0.5],\"Cl\":[0,0],\"Cm\":[0,0],\"Cn\":[0,0],"
      "\"Cl_p\":[-0.15,-0.16],\"CZ_q\":[[0.5,0.6]],\"CY_r\":[0.5,0.6],\"CX_q\":[0,0.01]}");
  s = parse_ok(text);
  t = s->coef_tables[2];
  assert_int_equal(t->rate_mask, (1 << SIM_COEF_CL_P) | (1 << SIM_COEF_CZ_Q) |
                                     (1 << SIM_COEF_CY_R) | (1 << SIM_COEF_CX_Q));
  assert_rel(t->rate[SIM_COEF_CL_P][1], -0.16, TOL_EXACT);
  assert_rel(t->rate[SIM_COEF_CZ_Q][0], 0.5, TOL_EXACT);
  assert_rel(t->rate[SIM_COEF_CX_Q][1], 0.01, TOL_EXACT);
  api_scenario_free(s);
  /* without any: quasi-steady (rate_mask 0) */
  FMT(text, COEF_SCENARIO,
      "{\"alpha_deg\":[-10,10],\"ref_area_m2\":1,\"ref_length_m\":1,\"CX\":[0.03,0.04],"
      "\"CY\":[0,0],\"CZ\":[-0.5,0.5],\"Cl\":[0,0],\"Cm\":[0,0],\"Cn\":[0,0]}");
  s = parse_ok(text);
  assert_int_equal(s->coef_tables[2]->rate_mask, 0);
  api_scenario_free(s);

  /* a non-finite entry: rejected at its pointer, the table freed with the scenario (ASan) */
  FMT(text, COEF_SCENARIO,
      "{\"alpha_deg\":[-10,10],\"ref_area_m2\":1,\"ref_length_m\":1,\"CX\":[0.03,0.04],"
      "\"CY\":[0,0],\"CZ\":[-0.5,0.5],\"Cl\":[0,0],\"Cm\":[0,0],\"Cn\":[0,1e999]}");
  api_errors e;
  assert_int_equal(api_scenario_parse(text, strlen(text), &s, &e), -1);
  assert_null(s);
  assert_true(has_error(&e, "/points/2/body/coefficients/Cn/1", "non-finite"));
  /* a valid table on a fixed point's body: rejected, the table never handed over (freed) */
  FMT(text,
      "{\"points\":[{\"name\":\"g\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
      "{\"name\":\"a\",\"kind\":\"fixed\",\"position_m\":[0,0,130],\"mass_kg\":4539,"
      "\"body\":{\"hull\":{},\"coefficients\":{\"alpha_deg\":[-10,10],\"ref_area_m2\":1,"
      "\"ref_length_m\":1,\"CX\":[0.03,0.04],\"CY\":[0,0],\"CZ\":[-0.5,0.5],\"Cl\":[0,0],"
      "\"Cm\":[0,0],\"Cn\":[0,0]}}}],"
      "\"lines\":[{\"name\":\"l\",\"from\":\"g\",\"to\":\"a\",\"length_m\":100,\"elements\":2}]}");
  assert_int_equal(api_scenario_parse(text, strlen(text), &s, &e), -1);
  assert_true(has_error(&e, "/points/1/body", "fixed points may not have a body"));
}

static void test_defaults_and_conversions(void **state) {
  (void)state;
  api_scenario *s = parse_ok(
      "{\"points\":[{\"name\":\"a\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
      "{\"name\":\"b\",\"position_m\":[0,0,100],\"mass_kg\":2,"
      " \"body\":{\"diameter_m\":2,\"net_buoyancy_N\":10}}],"
      "\"environment\":{\"gravity_m_s2\":10,\"wind\":{\"direction_deg\":90,\"profile\":\"log\"}},"
      "\"lines\":[{\"name\":\"l\",\"from\":\"a\",\"to\":\"b\",\"length_m\":100,"
      " \"material\":{\"diameter_m\":0.01,\"axial_stiffness_N\":1e6,"
      "  \"mass_per_length_kg_m\":0.1}}],"
      "\"simulation\":{\"integrator\":\"euler\",\"initial\":\"as_given\",\"statics_tolerance\":1e-"
      "6,"
      " \"statics_max_iterations\":5000,\"check_every\":7,\"output_dt_s\":0}}");
  const sim_system_def ds = sim_default_system_def();
  const sim_run_config dr = sim_default_run_config();
  const sim_point_def dp = sim_default_point_def();
  assert_rel(s->system.wind.direction_rad, SIM_PI / 2.0, TOL_EXACT);
  assert_int_equal(s->system.wind.profile, SIM_WIND_PROFILE_LOG);
  assert_rel(s->system.wind.reference_height_m, ds.wind.reference_height_m, TOL_EXACT);
  assert_rel(s->system.atmosphere.site_altitude_m, ds.atmosphere.site_altitude_m, TOL_EXACT);
  assert_int_equal(s->points[1].kind, SIM_POINT_FREE);     /* kind default free */
  assert_int_equal(s->points[1].drag, SIM_DRAG_SPHERE_RE); /* default with a body */
  assert_int_equal(s->points[0].drag, SIM_DRAG_NONE);      /* no body: none */
  assert_int_equal(s->roles[1], API_ROLE_NONE);
  assert_rel(s->points[1].cd, dp.cd, TOL_EXACT);
  assert_rel(s->points[1].lift_N, 10.0 + 2.0 * 10.0, TOL_EXACT); /* net + m g with g = 10 */
  assert_rel(s->lines[0].material.axial_stiffness_N, 1e6, TOL_EXACT);
  assert_rel(s->lines[0].material.mass_per_length_kg_m, 0.1, TOL_EXACT);
  assert_rel(s->lines[0].material.cd_normal, sim_default_material_def().cd_normal, TOL_EXACT);
  assert_int_equal(s->lines[0].n_elements, sim_default_line_def().n_elements);
  assert_ptr_equal(s->run.integrator, &sim_integrator_euler);
  assert_int_equal(s->initial, API_INITIAL_AS_GIVEN);
  assert_rel(s->relax.tol_rel, 1e-6, TOL_EXACT);
  assert_int_equal(s->relax.max_iter, 5000);
  assert_int_equal(s->run.check_every, 7);
  assert_near(s->run.output_dt_s, 0.0, 0.0);
  assert_rel(s->run.duration_s, dr.duration_s, TOL_EXACT);
  assert_rel(s->run.dt_s, dr.dt_s, TOL_EXACT);
  api_scenario_free(s);

  /* no materials at all: the default Plasma rope */
  s = parse_ok("{\"points\":[{\"name\":\"a\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
               "{\"name\":\"b\",\"position_m\":[1,0,0]}],"
               "\"lines\":[{\"name\":\"l\",\"from\":\"a\",\"to\":\"b\",\"length_m\":1}]}");
  const sim_material_def dm = sim_default_material_def();
  assert_rel(s->lines[0].material.axial_stiffness_N, dm.axial_stiffness_N, TOL_EXACT);
  assert_rel(s->lines[0].material.mass_per_length_kg_m, dm.mass_per_length_kg_m, TOL_EXACT);
  assert_rel(s->system.gravity_m_s2, ds.gravity_m_s2, TOL_EXACT);
  assert_int_equal(s->seed, 0);
  assert_int_equal(s->total_nodes, 2 + 9);
  api_scenario_free(s);
}

/* ---- schema <-> parser agreement ---- */

typedef struct walker {
  const cJSON *schema;
  int cases;
  int failures;
} walker;

static const cJSON *get(const cJSON *o, const char *k) {
  return cJSON_GetObjectItemCaseSensitive(o, k);
}

static const cJSON *resolve(const walker *w, const cJSON *s) {
  for (int depth = 0; s && depth < 16; depth++) {
    const cJSON *ref = get(s, "$ref");
    if (!cJSON_IsString(ref)) return s;
    assert_true(strncmp(ref->valuestring, "#/$defs/", 8) == 0);
    s = get(get(w->schema, "$defs"), ref->valuestring + 8);
    assert_non_null(s);
  }
  return s;
}

static int is_type(const cJSON *s, const char *t) {
  const cJSON *ty = get(s, "type");
  return cJSON_IsString(ty) && strcmp(ty->valuestring, t) == 0;
}

/* Resolves an RFC 6901 pointer in doc (no escapes needed by these tests but handled). */
static cJSON *json_at(cJSON *doc, const char *ptr) {
  cJSON *cur = doc;
  const char *p = ptr;
  while (cur && *p == '/') {
    char seg[128];
    size_t n = 0;
    for (p++; *p && *p != '/' && n + 1 < sizeof seg; p++) {
      if (*p == '~' && (p[1] == '0' || p[1] == '1')) {
        seg[n++] = p[1] == '0' ? '~' : '/';
        p++;
      } else {
        seg[n++] = *p;
      }
    }
    seg[n] = '\0';
    cur = cJSON_IsArray(cur) ? cJSON_GetArrayItem(cur, atoi(seg))
                             : cJSON_GetObjectItemCaseSensitive(cur, seg);
  }
  return cur;
}

static int in_required(const cJSON *alt, const char *key) {
  const cJSON *req = get(alt, "required"), *it;
  cJSON_ArrayForEach(it, req) if (cJSON_IsString(it) && strcmp(it->valuestring, key) == 0) return 1;
  return 0;
}

static void remove_required(cJSON *obj, const cJSON *alt, const char *keep) {
  const cJSON *it;
  cJSON_ArrayForEach(it, get(alt, "required")) if (strcmp(it->valuestring, keep) != 0)
      cJSON_DeleteItemFromObjectCaseSensitive(obj, it->valuestring);
}

/* Removes from obj the keys of the other alternatives of a oneOf of "required" sets. */
static void remove_other_alternatives(cJSON *obj, const cJSON *one_of, const char *key) {
  const cJSON *alt, *other;
  cJSON_ArrayForEach(alt, one_of) {
    if (!in_required(alt, key)) continue;
    cJSON_ArrayForEach(other, one_of) if (other != alt) remove_required(obj, other, key);
  }
}

/* Removes the keys that the schema says cannot appear together with key: the other
 * alternatives of a oneOf of "required" sets (also inside allOf), and the partners in
 * a "not": {"required": [...]} (also inside allOf). */
static void remove_conflicts(cJSON *obj, const cJSON *schema, const char *key) {
  if (!schema) return;
  const cJSON *it;
  remove_other_alternatives(obj, get(schema, "oneOf"), key);
  cJSON_ArrayForEach(it, get(schema, "allOf")) {
    remove_other_alternatives(obj, get(it, "oneOf"), key);
    const cJSON *n2 = get(it, "not"); /* "allOf": [{"not": {"required": [a, b]}}, ...] */
    if (n2 && in_required(n2, key)) remove_required(obj, n2, key);
  }
  const cJSON *not_ = get(schema, "not");
  if (not_ && in_required(not_, key)) remove_required(obj, not_, key);
}

/* Sets container[key] (object) or container[index] (array) to value in a copy of base,
 * parses it and checks whether an error is reported at or under that pointer. */
static void check_case(walker *w, cJSON *base, const char *cont_ptr, const char *key, int index,
                       cJSON *value, const cJSON *cont_schema, int expect_error, const char *what) {
  cJSON *doc = cJSON_Duplicate(base, 1);
  cJSON *cont = json_at(doc, cont_ptr);
  assert_non_null(cont);
  char ptr[256];
  char *shown = cJSON_PrintUnformatted(value);
  if (key) {
    FMT(ptr, "%s/%s", cont_ptr, key);
    remove_conflicts(cont, cont_schema, key);
    cJSON_DeleteItemFromObjectCaseSensitive(cont, key);
    cJSON_AddItemToObject(cont, key, value);
  } else {
    FMT(ptr, "%s/%d", cont_ptr, index);
    assert_true(cJSON_ReplaceItemInArray(cont, index, value));
  }
  char *text = cJSON_PrintUnformatted(doc);
  api_scenario *s = NULL;
  api_errors e;
  int rc = api_scenario_parse(text, strlen(text), &s, &e);
  int got = has_error_under(&e, ptr);
  w->cases++;
  if (got != expect_error) {
    w->failures++;
    print_error("schema/parser disagree at %s = %.80s (%s): parser %s\n", ptr, shown, what,
                got ? "rejects it" : "accepts it");
    print_errors(&e);
  }
  if (rc == 0) assert_int_equal(e.n, 0);
  api_scenario_free(s);
  free(text);
  free(shown);
  cJSON_Delete(doc);
}

static double bound_delta(double b, int integer) {
  if (integer) return fmax(1.0, fabs(b) * 1e-6); /* cJSON prints 15 digits when close */
  return b != 0.0 ? fabs(b) * 1e-6 : 1e-6;
}

/* A value the schema accepts (the example's own value when there is one). */
static cJSON *valid_value(const walker *w, const cJSON *s, const cJSON *existing, int depth) {
  if (existing) return cJSON_Duplicate(existing, 1);
  s = resolve(w, s);
  const cJSON *v;
  if ((v = get(s, "default"))) return cJSON_Duplicate(v, 1);
  /* a schema example (an object whose parts depend on each other: a coefficient table) */
  if ((v = get(s, "examples")) && cJSON_IsArray(v) && v->child) return cJSON_Duplicate(v->child, 1);
  if ((v = get(s, "enum"))) return cJSON_Duplicate(v->child, 1);
  if ((v = get(s, "const"))) return cJSON_Duplicate(v, 1);
  if ((v = get(s, "oneOf"))) return valid_value(w, v->child, NULL, depth + 1);
  if (is_type(s, "number") || is_type(s, "integer")) {
    const cJSON *lo = get(s, "minimum"), *xlo = get(s, "exclusiveMinimum");
    const cJSON *hi = get(s, "maximum"), *xhi = get(s, "exclusiveMaximum");
    double l = lo ? lo->valuedouble : xlo ? xlo->valuedouble : 0.0;
    double h = hi ? hi->valuedouble : xhi ? xhi->valuedouble : l + 2.0;
    if (is_type(s, "integer")) return cJSON_CreateNumber(lo ? l : l + 1.0);
    return cJSON_CreateNumber((l + h) / 2.0);
  }
  if (is_type(s, "string")) return cJSON_CreateString(get(s, "pattern") ? "zz_valid" : "text");
  if (is_type(s, "boolean")) return cJSON_CreateTrue();
  if (is_type(s, "array")) {
    cJSON *a = cJSON_CreateArray();
    const cJSON *it;
    cJSON_ArrayForEach(it, get(s, "prefixItems"))
        cJSON_AddItemToArray(a, valid_value(w, it, NULL, depth + 1));
    return a;
  }
  assert_true(is_type(s, "object"));
  assert_true(depth < 8);
  cJSON *o = cJSON_CreateObject();
  const cJSON *props = get(s, "properties"), *it;
  cJSON_ArrayForEach(it, get(s, "required")) {
    cJSON_AddItemToObject(o, it->valuestring,
                          valid_value(w, get(props, it->valuestring), NULL, depth + 1));
  }
  const cJSON *groups[8];
  int ng = 0;
  if (get(s, "oneOf")) groups[ng++] = get(s, "oneOf");
  cJSON_ArrayForEach(it, get(s, "allOf")) if (get(it, "oneOf") && ng < 8) groups[ng++] =
      get(it, "oneOf");
  for (int g = 0; g < ng; g++) {
    const cJSON *k;
    cJSON_ArrayForEach(k, get(groups[g]->child, "required")) if (!get(o, k->valuestring))
        cJSON_AddItemToObject(o, k->valuestring,
                              valid_value(w, get(props, k->valuestring), NULL, depth + 1));
  }
  return o;
}

/* Bound checks of one numeric schema at container[key or index]. */
static void check_bounds(walker *w, cJSON *base, const char *cont_ptr, const char *key, int index,
                         const cJSON *ps, const cJSON *cont_schema) {
  int integer = is_type(ps, "integer");
  if (!integer && !is_type(ps, "number")) return;
  static const char *const names[4] = {"minimum", "exclusiveMinimum", "maximum",
                                       "exclusiveMaximum"};
  for (int b = 0; b < 4; b++) {
    const cJSON *bv = get(ps, names[b]);
    if (!cJSON_IsNumber(bv)) continue;
    double x = bv->valuedouble, dlt = bound_delta(x, integer);
    double dir = b < 2 ? -1.0 : 1.0; /* outward */
    double inside = (b == 0 || b == 2) ? x : x - dir * dlt;
    double outside = (b == 0 || b == 2) ? x + dir * dlt : x;
    char what[64];
    snprintf(what, sizeof what, "inside %s", names[b]);
    check_case(w, base, cont_ptr, key, index, cJSON_CreateNumber(inside), cont_schema, 0, what);
    snprintf(what, sizeof what, "outside %s", names[b]);
    check_case(w, base, cont_ptr, key, index, cJSON_CreateNumber(outside), cont_schema, 1, what);
  }
  check_case(w, base, cont_ptr, key, index, cJSON_CreateString("1"), cont_schema, 1,
             "a string for a number");
  if (integer) {
    const cJSON *lo = get(ps, "minimum");
    double v = (lo ? lo->valuedouble : 0.0) + 0.5;
    check_case(w, base, cont_ptr, key, index, cJSON_CreateNumber(v), cont_schema, 1,
               "a fraction for an integer");
  }
}

static void walk_object(walker *w, cJSON *base, const char *ptr, const cJSON *schema);

/* Walks into the value of property key of the object at ptr, which has schema ps. */
static void walk_into(walker *w, cJSON *base, const char *ptr, const char *key, const cJSON *ps,
                      int depth) {
  char sub[256];
  FMT(sub, "%s/%s", ptr, key);
  cJSON *inst = json_at(base, sub);
  if (get(ps, "properties")) {
    if (cJSON_IsObject(inst)) {
      walk_object(w, base, sub, ps);
    } else {
      /* absent (or another alternative): put a valid object there and walk it */
      cJSON *nb = cJSON_Duplicate(base, 1);
      cJSON *obj = json_at(nb, ptr);
      cJSON_DeleteItemFromObjectCaseSensitive(obj, key);
      cJSON_AddItemToObject(obj, key, valid_value(w, ps, NULL, 0));
      walk_object(w, nb, sub, ps);
      cJSON_Delete(nb);
    }
    return;
  }
  const cJSON *alt;
  if (depth < 2)
    cJSON_ArrayForEach(alt, get(ps, "oneOf"))
        walk_into(w, base, ptr, key, resolve(w, alt), depth + 1);
  if (is_type(ps, "array")) {
    const cJSON *items = get(ps, "items");
    const cJSON *pre = get(ps, "prefixItems"), *it;
    int i = 0;
    if (cJSON_IsArray(inst)) /* an absent optional array (e.g. a target's position_m beside
                                its zenith_deg) is covered by another example or the corpus */
      cJSON_ArrayForEach(it, pre) {
        check_bounds(w, base, sub, NULL, i, resolve(w, it), NULL);
        i++;
      }
    const cJSON *mn = get(ps, "minItems"), *mx = get(ps, "maxItems");
    if (cJSON_IsArray(inst) && inst->child) {
      if (mn && mn->valueint > 0) {
        cJSON *a = cJSON_CreateArray();
        for (int k = 0; k < mn->valueint - 1; k++)
          cJSON_AddItemToArray(a, cJSON_Duplicate(inst->child, 1));
        check_case(w, base, ptr, key, 0, a, NULL, 1, "below minItems");
      }
      if (mx) {
        cJSON *a = cJSON_CreateArray();
        for (int k = 0; k < mx->valueint + 1; k++)
          cJSON_AddItemToArray(a, cJSON_Duplicate(inst->child, 1));
        check_case(w, base, ptr, key, 0, a, NULL, 1, "above maxItems");
      }
    }
    const cJSON *ri = cJSON_IsObject(items) ? resolve(w, items) : NULL;
    if (ri && (is_type(ri, "number") || is_type(ri, "integer")) && cJSON_IsArray(inst) &&
        inst->child) /* an array of numbers (table stations): the bounds of its first entry */
      check_bounds(w, base, sub, NULL, 0, ri, NULL);
    if (ri && is_type(ri, "object") && cJSON_IsArray(inst)) {
      /* the richest element of the example array: the most members, then the longest text
         (the streamlined aerostat rather than the sphere receiver before it) */
      int best = -1, best_n = -1, idx = 0;
      size_t best_len = 0;
      cJSON_ArrayForEach(it, inst) {
        int n = cJSON_GetArraySize(it);
        char *t = cJSON_PrintUnformatted(it);
        size_t len = t ? strlen(t) : 0;
        free(t);
        if (n > best_n || (n == best_n && len > best_len)) best = idx, best_n = n, best_len = len;
        idx++;
      }
      if (best >= 0) {
        char el[256];
        FMT(el, "%s/%d", sub, best);
        walk_object(w, base, el, resolve(w, items));
      }
    }
  }
}

static void walk_object(walker *w, cJSON *base, const char *ptr, const cJSON *schema) {
  schema = resolve(w, schema);
  cJSON *inst = json_at(base, ptr);
  assert_true(cJSON_IsObject(inst));
  const cJSON *addl = get(schema, "additionalProperties");
  assert_non_null(addl); /* "additionalProperties" everywhere */
  check_case(w, base, ptr, "zz_unknown_key", 0, cJSON_CreateNumber(1), schema, 1, "unknown key");
  if (cJSON_IsObject(addl)) {
    /* a map (materials): walk its first member; check maxProperties */
    if (inst->child) {
      char sub[256];
      FMT(sub, "%s/%s", ptr, inst->child->string);
      walk_object(w, base, sub, addl);
    }
    const cJSON *mx = get(schema, "maxProperties");
    if (mx && inst->child) {
      char parent[256];
      FMT(parent, "%s", ptr);
      char *slash = strrchr(parent, '/');
      assert_non_null(slash);
      char key[64];
      FMT(key, "%s", slash + 1);
      *slash = '\0';
      cJSON *m = cJSON_Duplicate(inst, 1);
      for (int k = 0; k < mx->valueint + 1; k++) {
        char nm[32];
        snprintf(nm, sizeof nm, "zz_m%d", k);
        cJSON_AddItemToObject(m, nm, cJSON_Duplicate(inst->child, 1));
      }
      check_case(w, base, parent, key, 0, m, NULL, 1, "above maxProperties");
    }
  }
  const cJSON *props = get(schema, "properties"), *p;
  cJSON_ArrayForEach(p, props) {
    const char *key = p->string;
    const cJSON *ps = resolve(w, p);
    check_case(w, base, ptr, key, 0, valid_value(w, ps, get(inst, key), 0), schema, 0,
               "a valid value");
    check_bounds(w, base, ptr, key, 0, ps, schema);
    const cJSON *en = get(ps, "enum"), *ev;
    cJSON_ArrayForEach(ev, en)
        check_case(w, base, ptr, key, 0, cJSON_Duplicate(ev, 1), schema, 0, "an enum value");
    if (en)
      check_case(w, base, ptr, key, 0, cJSON_CreateString("zz_not_in_enum"), schema, 1,
                 "a string outside the enum");
    if (is_type(ps, "boolean"))
      check_case(w, base, ptr, key, 0, cJSON_CreateNumber(1), schema, 1, "a number for a bool");
    if (is_type(ps, "string")) {
      check_case(w, base, ptr, key, 0, cJSON_CreateNumber(1), schema, 1, "a number for a string");
      const cJSON *ml = get(ps, "maxLength");
      if (ml && !get(ps, "enum")) {
        int n = ml->valueint;
        char *str = malloc((size_t)n + 2);
        assert_non_null(str);
        memset(str, 'x', (size_t)n + 1);
        str[n + 1] = '\0';
        check_case(w, base, ptr, key, 0, cJSON_CreateString(str), schema, 1, "above maxLength");
        str[n] = '\0';
        check_case(w, base, ptr, key, 0, cJSON_CreateString(str), schema, 0, "at maxLength");
        free(str);
      }
      if (get(ps, "pattern"))
        check_case(w, base, ptr, key, 0, cJSON_CreateString("not a name!"), schema, 1,
                   "a string outside the pattern");
    }
    if (is_type(ps, "object") || is_type(ps, "array"))
      check_case(w, base, ptr, key, 0, cJSON_CreateString("x"), schema, 1,
                 "a string for an object/array");
    walk_into(w, base, ptr, key, ps, 0);
  }
  /* required keys: removing one must be reported */
  const cJSON *r;
  cJSON_ArrayForEach(r, get(schema, "required")) {
    cJSON *doc = cJSON_Duplicate(base, 1);
    cJSON_DeleteItemFromObjectCaseSensitive(json_at(doc, ptr), r->valuestring);
    char *text = cJSON_PrintUnformatted(doc);
    api_errors e;
    api_scenario *s = NULL;
    int rc = api_scenario_parse(text, strlen(text), &s, &e);
    char rp[256];
    FMT(rp, "%s/%s", ptr, r->valuestring);
    w->cases++;
    if (rc == 0 || !has_error(&e, rp, "is required")) {
      w->failures++;
      print_error("required key %s not reported missing\n", rp);
    }
    api_scenario_free(s);
    free(text);
    cJSON_Delete(doc);
  }
}

static void test_schema_agrees_with_parser(void **state) {
  (void)state;
  cJSON *schema = load_json(SCHEMA);
  cJSON *example = load_json(EXAMPLE);
  walker w = {schema, 0, 0};
  walk_object(&w, example, "", schema);
  print_message("    schema/parser agreement: %d cases, %d disagreements\n", w.cases, w.failures);
  assert_true(w.cases > 300);
  assert_int_equal(w.failures, 0);
  cJSON_Delete(example);
  /* the same walk over every wind perturbation key (turbulence, gusts, series) */
  cJSON *windy = load_json(WIND_EXAMPLE);
  walker ww = {schema, 0, 0};
  walk_object(&ww, windy, "", schema);
  print_message("    schema/parser agreement (%s): %d cases, %d disagreements\n", WIND_EXAMPLE,
                ww.cases, ww.failures);
  assert_true(ww.cases > w.cases);
  assert_int_equal(ww.failures, 0);
  cJSON_Delete(windy);
  /* and over the streamlined (6-DOF) body's keys */
  cJSON *stream = load_json("api/examples/lar-streamlined.json");
  walker sw = {schema, 0, 0};
  walk_object(&sw, stream, "", schema);
  print_message("    schema/parser agreement (lar-streamlined): %d cases, %d disagreements\n",
                sw.cases, sw.failures);
  assert_true(sw.cases > 300);
  assert_int_equal(sw.failures, 0);
  cJSON_Delete(stream);
  /* and over a measured coefficient table (body.coefficients, rows per beta station) */
  cJSON *table = load_json(TABLE_EXAMPLE);
  walker tw = {schema, 0, 0};
  walk_object(&tw, table, "", schema);
  print_message("    schema/parser agreement (%s): %d cases, %d disagreements\n", TABLE_EXAMPLE,
                tw.cases, tw.failures);
  assert_true(tw.cases > 300);
  assert_int_equal(tw.failures, 0);
  cJSON_Delete(table);
  /* and over the harness keys: the body's attachments and harness_drag_area_m2, a harness
     line's "point.attachment" end (the rest of this example is covered above) */
  cJSON *harn = load_json(HARNESS_EXAMPLE);
  walker hw = {schema, 0, 0};
  const cJSON *defs = get(schema, "$defs");
  walk_object(&hw, harn, "/points/2", get(defs, "point"));
  walk_object(&hw, harn, "/lines/1", get(defs, "line"));
  print_message("    schema/parser agreement (tcom365-harness): %d cases, %d disagreements\n",
                hw.cases, hw.failures);
  assert_true(hw.cases > 150);
  assert_int_equal(hw.failures, 0);
  cJSON_Delete(harn);
  cJSON_Delete(schema);
}

/* Finds the schema of the object named by a table pattern ("/points/ * /body"). */
static const cJSON *schema_object(const walker *w, const char *pattern) {
  const cJSON *s = resolve(w, w->schema);
  char buf[128];
  snprintf(buf, sizeof buf, "%s", pattern);
  for (char *seg = strtok(buf, "/"); seg; seg = strtok(NULL, "/")) {
    if (strcmp(seg, "*") == 0) {
      const cJSON *items = get(s, "items");
      s = resolve(w, cJSON_IsObject(items) ? items : get(s, "additionalProperties"));
    } else {
      s = resolve(w, get(get(s, "properties"), seg));
    }
    assert_non_null(s);
    if (!get(s, "properties") && get(s, "oneOf")) { /* the object alternative */
      const cJSON *alt;
      cJSON_ArrayForEach(alt, get(s, "oneOf")) if (get(resolve(w, alt), "properties")) s =
          resolve(w, alt);
    }
  }
  return s;
}

static void test_table_matches_schema(void **state) {
  (void)state;
  cJSON *schema = load_json(SCHEMA);
  walker w = {schema, 0, 0};
  int n = api_scenario_field_count(), bad = 0, props_total = 0;
  assert_true(n > 40);
  for (int i = 0; i < n; i++) {
    api_field_info f;
    assert_int_equal(api_scenario_field(i, &f), 0);
    const cJSON *obj = schema_object(&w, f.object);
    const cJSON *ps = resolve(&w, get(get(obj, "properties"), f.key));
    if (!ps) {
      print_error("%s/%s is in the table but not in the schema\n", f.object, f.key);
      bad++;
      continue;
    }
    /* a number or "auto" (simulation.dt_s): the number's alternative has the table's bounds,
       the default is "auto" (the parser's, api/scenario.c) */
    const cJSON *alt = get(ps, "oneOf");
    int or_auto = alt && cJSON_GetArraySize(alt) == 2 &&
                  cJSON_IsString(get(cJSON_GetArrayItem(alt, 1), "const")) &&
                  strcmp(get(cJSON_GetArrayItem(alt, 1), "const")->valuestring, "auto") == 0;
    if (or_auto) {
      if (!cJSON_IsString(get(ps, "default")) ||
          strcmp(get(ps, "default")->valuestring, "auto") != 0) {
        print_error("%s/%s: default \"auto\" expected\n", f.object, f.key);
        bad++;
      }
      const char *d0 = cJSON_GetStringValue(get(ps, "description"));
      ps = cJSON_GetArrayItem(alt, 0);
      if (!d0 || !strstr(d0, f.unit)) {
        print_error("%s/%s: unit %s not in the description\n", f.object, f.key, f.unit);
        bad++;
      }
    }
    int req = in_required(obj, f.key);
    if (req != f.required) {
      print_error("%s/%s: required %d in the table, %d in the schema\n", f.object, f.key,
                  f.required, req);
      bad++;
    }
    if (f.type == API_FIELD_NUMBER || f.type == API_FIELD_INTEGER) {
      if (!is_type(ps, f.type == API_FIELD_NUMBER ? "number" : "integer")) {
        print_error("%s/%s: type differs\n", f.object, f.key);
        bad++;
      }
      const cJSON *lo = get(ps, f.min_exclusive ? "exclusiveMinimum" : "minimum");
      const cJSON *hi = get(ps, f.max_exclusive ? "exclusiveMaximum" : "maximum");
      if (!lo || lo->valuedouble != f.min || !hi || hi->valuedouble != f.max) {
        print_error("%s/%s: bounds differ (table %g..%g)\n", f.object, f.key, f.min, f.max);
        bad++;
      }
      const char *desc = cJSON_GetStringValue(get(ps, "description"));
      if (!or_auto && (!desc || !strstr(desc, f.unit))) {
        print_error("%s/%s: unit %s not in the description\n", f.object, f.key, f.unit);
        bad++;
      }
    }
    const cJSON *def = get(ps, "default");
    if (or_auto) {
      continue;
    } else if (f.has_default) {
      double v = cJSON_IsBool(def) ? (cJSON_IsTrue(def) ? 1.0 : 0.0) : def ? def->valuedouble : NAN;
      if (!(v == f.default_value)) {
        print_error("%s/%s: default %g in the table, not in the schema\n", f.object, f.key,
                    f.default_value);
        bad++;
      }
    } else if (f.default_string) {
      if (!cJSON_IsString(def) || strcmp(def->valuestring, f.default_string) != 0) {
        print_error("%s/%s: default \"%s\" differs\n", f.object, f.key, f.default_string);
        bad++;
      }
    } else if (def) {
      print_error("%s/%s: schema has a default, the table none\n", f.object, f.key);
      bad++;
    }
  }
  /* and every schema property is in the table */
  static const char *const objs[] = {"",
                                     "/environment",
                                     "/environment/wind",
                                     "/materials/*",
                                     "/points/*",
                                     "/points/*/body",
                                     "/points/*/body/coefficients",
                                     "/lines/*",
                                     "/simulation",
                                     "/environment/wind/turbulence",
                                     "/environment/wind/gusts/*",
                                     "/environment/wind/series"};
  for (size_t o = 0; o < sizeof objs / sizeof objs[0]; o++) {
    const cJSON *p;
    cJSON_ArrayForEach(p, get(schema_object(&w, objs[o]), "properties")) {
      props_total++;
      int found = 0;
      for (int i = 0; i < n && !found; i++) {
        api_field_info f;
        api_scenario_field(i, &f);
        found = strcmp(f.object, objs[o]) == 0 && strcmp(f.key, p->string) == 0;
      }
      if (!found) {
        print_error("%s/%s is in the schema but not in the table\n", objs[o], p->string);
        bad++;
      }
    }
  }
  assert_true(props_total > 40);
  assert_int_equal(bad, 0);
  api_field_info f;
  assert_int_equal(api_scenario_field(n, &f), -1);
  assert_int_equal(api_scenario_field(-1, &f), -1);
  cJSON_Delete(schema);
}

/* ---- the golden corpus ---- */

static void test_invalid_corpus(void **state) {
  (void)state;
  DIR *dir = opendir(INVALID_DIR);
  assert_non_null(dir);
  int files = 0, bad = 0;
  struct dirent *de;
  while ((de = readdir(dir))) {
    size_t n = strlen(de->d_name);
    if (n < 6 || strcmp(de->d_name + n - 5, ".json") != 0) continue;
    char path[512], epath[512];
    snprintf(path, sizeof path, "%s/%s", INVALID_DIR, de->d_name);
    snprintf(epath, sizeof epath, "%s/%.*s.expect", INVALID_DIR, (int)(n - 5), de->d_name);
    size_t len = 0, elen = 0;
    char *text = support_read_file(path, &len);
    char *expect = support_read_file(epath, &elen);
    assert_non_null(text);
    if (!expect) {
      print_error("%s has no .expect file\n", path);
      bad++;
      free(text);
      continue;
    }
    files++;
    api_scenario *s = NULL;
    api_errors e;
    int rc = parse_exact(text, len, &s, &e);
    int file_bad = 0;
    if (rc != -1 || s != NULL || e.n == 0) {
      print_error("%s: accepted\n", path);
      file_bad = 1;
    }
    int lines = 0;
    for (char *line = strtok(expect, "\n"); line; line = strtok(NULL, "\n")) {
      if (!line[0] || line[0] == '#') continue;
      char *tab = strchr(line, '\t');
      if (!tab) {
        print_error("%s: expect line without a TAB: %s\n", epath, line);
        file_bad = 1;
        continue;
      }
      *tab = '\0';
      lines++;
      if (!has_error(&e, line, tab + 1)) {
        print_error("%s: missing error %s <%s>\n", path, line, tab + 1);
        file_bad = 1;
      }
    }
    if (lines == 0) {
      print_error("%s: empty .expect\n", epath);
      file_bad = 1;
    }
    if (file_bad) {
      print_errors(&e);
      bad++;
    }
    api_scenario_free(s);
    free(text);
    free(expect);
  }
  closedir(dir);
  print_message("    invalid corpus: %d files, %d failing\n", files, bad);
  assert_true(files >= 25);
  assert_int_equal(bad, 0);
}

/* ---- robustness: the in-suite fuzz ---- */

static unsigned long long rng_state;
static unsigned rng_next(void) { /* splitmix64 */
  unsigned long long z = (rng_state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return (unsigned)((z ^ (z >> 31)) >> 32);
}

static void test_truncations(void **state) {
  (void)state;
  size_t len = 0;
  char *text = support_read_file(EXAMPLE, &len);
  assert_non_null(text);
  int ok = 0;
  for (size_t n = 0; n < len; n++) {
    api_scenario *s = NULL;
    api_errors e;
    int rc = parse_exact(text, n, &s, &e);
    if (rc == 0)
      ok++;
    else
      assert_true(e.n > 0 && s == NULL);
    api_scenario_free(s);
  }
  /* only prefixes that end in trailing whitespace after the closing brace can parse */
  assert_true(ok <= 1);
  free(text);
}

/* iters random byte edits of the file at path, each parsed: never a crash, a leak (ASan) or a
 * result without errors that is not a scenario. */
static void mutate(const char *path, int iters, unsigned long long seed) {
  size_t len = 0;
  char *text = support_read_file(path, &len);
  assert_non_null(text);
  char *buf = malloc(len + 8);
  assert_non_null(buf);
  static const char alphabet[] = "{}[]\":,0123456789.eE+-tfnul \\/~aZ\x01\x7f\xff";
  rng_state = seed;
  int accepted = 0, compiled = 0;
  for (int iter = 0; iter < iters; iter++) {
    memcpy(buf, text, len);
    size_t n = len;
    int edits = 1 + (int)(rng_next() % 4);
    for (int k = 0; k < edits; k++) {
      size_t at = rng_next() % n;
      unsigned op = rng_next() % 4;
      char ch = (rng_next() % 2) ? alphabet[rng_next() % (sizeof alphabet - 1)]
                                 : (char)(rng_next() & 0xff);
      if (op == 0 && n > 1) { /* delete */
        memmove(buf + at, buf + at + 1, n - at - 1);
        n--;
      } else if (op == 1 && n < len + 8) { /* insert */
        memmove(buf + at + 1, buf + at, n - at);
        buf[at] = ch;
        n++;
      } else {
        buf[at] = ch;
      }
    }
    api_scenario *s = NULL;
    api_errors e;
    int rc = parse_exact(buf, n, &s, &e);
    if (rc == 0) {
      accepted++;
      assert_non_null(s);
      assert_int_equal(e.n, 0);
      /* a valid scenario compiles or is refused with a message, and one derivative
         evaluation runs (under `make SANITIZER=...` the sanitizers watch it) */
      sim_model *m = NULL;
      sim_error err;
      if (sim_model_create(&s->system, &m, &err) == 0) {
        sim_data *d = sim_data_create(m);
        assert_non_null(d);
        sim_derivative(m, d, 0.0, d->y, d->k[0]);
        compiled++;
        sim_data_free(d);
        sim_model_free(m);
      } else {
        assert_true(err.message[0] != '\0');
      }
    } else {
      assert_null(s);
      assert_true(e.n > 0);
    }
    api_scenario_free(s);
  }
  assert_true(compiled > 0); /* the mutants reach the model, not only the parser */
  print_message(
      "    mutations of %s: %d parsed, %d still valid, %d of them compiled and evaluated\n", path,
      iters, accepted, compiled);
  free(buf);
  free(text);
}

static void test_mutations(void **state) {
  (void)state;
  mutate(EXAMPLE, 4000, 20240601u);
  mutate(TABLE_EXAMPLE, 1500, 20240602u);   /* most edits land in the coefficient table */
  mutate(HARNESS_EXAMPLE, 1500, 20240603u); /* attachments and "point.attachment" ends */
}

static void expect_rejected(const char *text, size_t len, const char *pointer, const char *sub) {
  api_scenario *s = NULL;
  api_errors e;
  int rc = parse_exact(text, len, &s, &e);
  if (rc != -1 || !has_error(&e, pointer, sub)) {
    print_error("expected %s <%s>\n", pointer, sub);
    print_errors(&e);
  }
  assert_int_equal(rc, -1);
  assert_null(s);
  assert_true(has_error(&e, pointer, sub));
}

static char *build_points(int n_points, int elements) {
  size_t cap = (size_t)n_points * 96 + 512;
  char *t = malloc(cap);
  assert_non_null(t);
  size_t o = (size_t)snprintf(t, cap, "{\"points\":[");
  for (int i = 0; i < n_points; i++)
    o += (size_t)snprintf(t + o, cap - o, "%s{\"name\":\"p%d\",\"position_m\":[%d,0,0]}",
                          i ? "," : "", i, i);
  snprintf(t + o, cap - o,
           "],\"lines\":[{\"name\":\"l\",\"from\":\"p0\",\"to\":\"p1\",\"length_m\":1,"
           "\"elements\":%d}]}",
           elements);
  return t;
}

static void test_limits_and_hostile_inputs(void **state) {
  (void)state;
  /* empty, NULL, whitespace */
  expect_rejected("", 0, "", "empty input");
  api_errors e;
  api_scenario dummy, *s = &dummy; /* must be reset to NULL */
  assert_int_equal(api_scenario_parse(NULL, 10, &s, &e), -1);
  assert_null(s);
  expect_rejected("   ", 3, "", "invalid JSON at byte");
  expect_rejected("[]", 2, "", "must be an object");
  expect_rejected("{} x", 4, "", "unexpected data after the JSON value");
  /* deep nesting */
  size_t depth = 200000;
  char *deep = malloc(depth * 2);
  assert_non_null(deep);
  memset(deep, '[', depth);
  memset(deep + depth, ']', depth);
  expect_rejected(deep, depth * 2, "", "invalid JSON");
  for (size_t i = 0; i < depth; i++)
    deep[i] = (i % 2) ? '[' : '{';
  expect_rejected(deep, depth, "", "invalid JSON");
  /* nesting cJSON accepts (below its limit) where the parser expects a number */
  char nest[4096];
  size_t o = (size_t)snprintf(nest, sizeof nest, "{\"seed\":");
  for (int i = 0; i < 500; i++)
    nest[o++] = '[';
  for (int i = 0; i < 500; i++)
    nest[o++] = ']';
  o += (size_t)snprintf(nest + o, sizeof nest - o, ",\"points\":[],\"lines\":[]}");
  expect_rejected(nest, o, "/seed", "must be an integer");
  free(deep);
  /* NULs: raw inside a string, raw between tokens, escaped */
  static const char raw_nul[] = "{\"name\":\"a\0b\",\"points\":[],\"lines\":[]}";
  expect_rejected(raw_nul, sizeof raw_nul - 1, "", "control character inside a string");
  static const char nul_ws[] = "{\"points\":[],\0\"lines\":[]}";
  expect_rejected(nul_ws, sizeof nul_ws - 1, "", "control character outside a string");
  static const char esc_nul[] = "{\"name\":\"a\\u0000b\",\"points\":[],\"lines\":[]}";
  expect_rejected(esc_nul, sizeof esc_nul - 1, "", "NUL");
  /* huge arrays: capped, not parsed element by element */
  char *big = build_points(API_MAX_POINTS + 1, 1);
  expect_rejected(big, strlen(big), "/points", "at most 1024");
  free(big);
  big = build_points(API_MAX_POINTS, 1);
  api_scenario *ok = parse_ok(big);
  assert_int_equal(ok->system.n_points, API_MAX_POINTS);
  api_scenario_free(ok);
  free(big);
  /* too many nodes */
  char *two = build_points(2, 10000);
  ok = parse_ok(two); /* 10001 nodes: fine */
  assert_int_equal(ok->total_nodes, 2 + 9999);
  api_scenario_free(ok);
  free(two);
  char many[2048];
  o = (size_t)snprintf(many, sizeof many,
                       "{\"points\":[{\"name\":\"a\",\"position_m\":[0,0,0]},"
                       "{\"name\":\"b\",\"position_m\":[1,0,0]}],\"lines\":[");
  for (int i = 0; i < 3; i++)
    o += (size_t)snprintf(many + o, sizeof many - o,
                          "%s{\"name\":\"l%d\",\"from\":\"a\",\"to\":\"b\",\"length_m\":1,"
                          "\"elements\":10000}",
                          i ? "," : "", i);
  snprintf(many + o, sizeof many - o, "]}");
  expect_rejected(many, strlen(many), "/lines", "the limit is 20000");
  /* more errors than fit: truncated, never overflowing */
  big = malloc(200000);
  assert_non_null(big);
  o = (size_t)snprintf(big, 200000, "{\"points\":[],\"lines\":[]");
  for (int i = 0; i < 5000; i++)
    o += (size_t)snprintf(big + o, 200000 - o, ",\"k%d\":1", i);
  snprintf(big + o, 200000 - o, "}");
  assert_int_equal(api_scenario_parse(big, strlen(big), &s, &e), -1);
  assert_int_equal(e.n, API_MAX_ERRORS);
  assert_int_equal(e.truncated, 1);
  free(big);
  /* a key too long for the pointer buffer, with characters to escape */
  char longkey[1024];
  o = (size_t)snprintf(longkey, sizeof longkey, "{\"materials\":{\"a/b~c");
  memset(longkey + o, 'k', 400);
  o += 400;
  snprintf(longkey + o, sizeof longkey - o, "\":{}},\"points\":[],\"lines\":[]}");
  assert_int_equal(api_scenario_parse(longkey, strlen(longkey), &s, &e), -1);
  assert_true(strncmp(e.items[0].pointer, "/materials/a~1b~0c", 18) == 0);
  /* errs may be NULL */
  assert_int_equal(api_scenario_parse("{", 1, &s, NULL), -1);
  api_scenario_free(NULL);
}

static void test_error_text(void **state) {
  (void)state;
  static const char t[] = "{\"points\":[{\"name\":\"a\",\"position_m\":[0,0,0],\"kind\":\"fixed\"},"
                          "{\"name\":\"b\",\"position_m\":[0,0,1]}],"
                          "\"lines\":[{\"name\":\"l\",\"from\":\"a\",\"to\":\"b\",\"length_m\":1},"
                          "{\"name\":\"m\",\"from\":\"a\",\"to\":\"b\",\"length_m\":1},"
                          "{\"name\":\"n\",\"from\":\"a\",\"to\":\"b\",\"length_m\":-3}],"
                          "\"environment\":{\"wind\":{\"direction_deg\":1e999}}}";
  expect_rejected(t, sizeof t - 1, "/lines/2/length_m", "must be a number > 0 and <= 1e5 (m)");
  expect_rejected(t, sizeof t - 1, "/lines/2/length_m", "got -3");
  expect_rejected(t, sizeof t - 1, "/environment/wind/direction_deg", "non-finite");
  static const char bogus[] = "{\"points\":[],\"lines\":[],\"bogus\":1}";
  expect_rejected(bogus, sizeof bogus - 1, "/bogus",
                  "unknown key; allowed: name, description, seed, environment, materials, "
                  "points, lines, simulation");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_example_fields),
      cmocka_unit_test(test_defaults_and_conversions),
      cmocka_unit_test(test_schema_agrees_with_parser),
      cmocka_unit_test(test_table_matches_schema),
      cmocka_unit_test(test_invalid_corpus),
      cmocka_unit_test(test_wind_keys),
      cmocka_unit_test(test_coefficients),
      cmocka_unit_test(test_harness_example),
      cmocka_unit_test(test_truncations),
      cmocka_unit_test(test_mutations),
      cmocka_unit_test(test_limits_and_hostile_inputs),
      cmocka_unit_test(test_error_text),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
