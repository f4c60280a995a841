/* tests/test_runner.c - scenario -> initial state -> run -> summary (api/runner.c). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/file.h"
#include "api/runner.h"
#include "sim/consts.h"
#include "sim/rigid.h"
#include "sim/system.h"
#include "tests/models.h"
#include "tests/support.h"

/* A balloon on one 100 m tether in a 5 m/s wind, started as given (it swings). */
static const char scenario[] =
    "{\"name\":\"runner\",\"points\":["
    "{\"name\":\"anchor\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
    "{\"name\":\"balloon\",\"position_m\":[0,0,100],\"mass_kg\":20,"
    "\"body\":{\"diameter_m\":3,\"net_buoyancy_N\":800}}],"
    "\"lines\":[{\"name\":\"tether\",\"from\":\"anchor\",\"to\":\"balloon\",\"length_m\":100,"
    "\"elements\":5}],"
    "\"environment\":{\"wind\":{\"profile\":\"constant\",\"speed_m_s\":5}},"
    "\"simulation\":{\"duration_s\":20,\"dt_s\":0.001,\"output_dt_s\":0.5,"
    "\"initial\":\"%s\"}}";

typedef struct sink_rec {
  int headers, rows, progress, cancel_after_rows, n_channels;
  double last_t, sum_x;
} sink_rec;

static int on_header(void *u, const sim_channels *ch) {
  sink_rec *r = u;
  r->headers++;
  r->n_channels = ch->n;
  return 0;
}

static int on_sample(void *u, double t, const double *row, int n) {
  sink_rec *r = u;
  assert_int_equal(n, r->n_channels);
  r->rows++;
  r->last_t = t;
  r->sum_x += row[3]; /* balloon.x */
  return r->cancel_after_rows > 0 && r->rows >= r->cancel_after_rows;
}

static int on_progress(void *u, double t, double frac) {
  sink_rec *r = u;
  (void)t;
  assert_true(frac >= 0.0 && frac <= 1.0);
  r->progress++;
  return 0;
}

static api_scenario *parse(const char *initial) {
  char text[2048];
  snprintf(text, sizeof text, scenario, initial);
  api_scenario *sc = NULL;
  api_errors e;
  assert_int_equal(api_scenario_parse(text, strlen(text), &sc, &e), 0);
  return sc;
}

static double get(const cJSON *o, const char *a, const char *b, const char *c) {
  const cJSON *x = cJSON_GetObjectItem(o, a);
  if (b) x = cJSON_GetObjectItem(x, b);
  if (c) x = cJSON_GetObjectItem(x, c);
  assert_true(cJSON_IsNumber(x));
  return x->valuedouble;
}

static void test_summary_and_sink(void **state) {
  (void)state;
  api_scenario *sc = parse("as_given");
  sink_rec r = {0};
  api_run_sink sink = {&r, on_header, on_sample, on_progress};
  cJSON *sum = NULL;
  sim_error err;
  assert_int_equal(api_run(sc, &sink, &sum, &err), 0);
  assert_int_equal(r.headers, 1);
  assert_int_equal(r.rows, 41); /* 0, 0.5, ..., 20 s */
  assert_near(r.last_t, 20.0, 1e-9);
  assert_true(r.progress >= 100);
  assert_near(get(sum, "run", "steps", NULL), 20000, 0);
  assert_near(get(sum, "run", "samples", NULL), 41, 0);
  assert_true(get(sum, "run", "real_time_factor", NULL) > 1.0);
  /* the summary's statistics are those of the rows the sink saw */
  assert_rel(get(sum, "channels", "balloon.x", "mean"), r.sum_x / 41.0, 1e-12);
  assert_true(get(sum, "channels", "balloon.x", "std") > 0.0); /* it swings downwind */
  assert_near(get(sum, "channels", "anchor.z", "max"), 0.0, 0.0);
  cJSON_Delete(sum);
  api_scenario_free(sc);
}

static void test_static_start_is_at_rest(void **state) {
  (void)state;
  api_scenario *sc = parse("static_equilibrium");
  cJSON *sum = NULL;
  sim_error err;
  assert_int_equal(api_run(sc, NULL, &sum, &err), 0);
  /* in steady wind from equilibrium nothing moves: std of the balloon's x is tiny */
  assert_true(get(sum, "channels", "balloon.x", "std") < 1e-6);
  assert_true(get(sum, "channels", "balloon.x", "mean") > 2.0); /* blown downwind (4.9 m) */
  assert_true(get(sum, "initial", "residual_N", NULL) < 1e-3);
  cJSON_Delete(sum);
  api_scenario_free(sc);
}

static void test_sink_cancels(void **state) {
  (void)state;
  api_scenario *sc = parse("as_given");
  sink_rec r = {.cancel_after_rows = 5};
  api_run_sink sink = {&r, on_header, on_sample, NULL};
  cJSON *sum = NULL;
  sim_error err;
  assert_int_equal(api_run(sc, &sink, &sum, &err), SIM_CANCELLED);
  assert_null(sum);
  assert_int_equal(r.rows, 5);
  api_scenario_free(sc);
}

/* The TCOM 365 example is set up for seed 002 Table 1's flight condition: the network
 * statics put it at 8830 ft (2691 m) with the 5.4 deg equilibrium pitch in the 25 kn wind,
 * and report the streamlined body's attitude and incidence. */
static void test_statics_reports_attitude(void **state) {
  (void)state;
  size_t len = 0;
  char *text = api_read_file("api/examples/tcom365-thunderstorm.json", 1 << 20, &len);
  assert_non_null(text);
  api_scenario *sc = NULL;
  api_errors e;
  assert_int_equal(api_scenario_parse(text, len, &sc, &e), 0);
  free(text);
  cJSON *o = NULL;
  sim_error err;
  assert_int_equal(api_statics_network(sc, &o, &err), 0);
  const cJSON *p = cJSON_GetObjectItem(cJSON_GetObjectItem(o, "points"), "aerostat");
  const cJSON *pos = cJSON_GetObjectItem(p, "position_m"),
              *att = cJSON_GetObjectItem(p, "attitude_deg");
  assert_int_equal(cJSON_GetArraySize(att), 3);
  double z = cJSON_GetArrayItem(pos, 2)->valuedouble;
  double psi = cJSON_GetArrayItem(att, 0)->valuedouble,
         theta = cJSON_GetArrayItem(att, 1)->valuedouble;
  double phi = cJSON_GetArrayItem(att, 2)->valuedouble;
  printf("tcom365 statics: z %.1f m (2691), theta %.2f deg (5.4), psi %.1f, phi %.2g\n", z, theta,
         psi, phi);
  assert_true(fabs(z - 2691.4) < 5.0);         /* 8830 ft */
  assert_true(fabs(theta - 5.4) < 0.1);        /* Table 1 */
  assert_true(fabs(fabs(psi) - 180.0) < 1e-6); /* nose into the wind blowing toward +X */
  assert_true(fabs(phi) < 1e-6);
  /* in the horizontal mean wind the incidence is the pitch, the airspeed the wind speed */
  assert_true(fabs(get(o, "points", "aerostat", "alpha_deg") - theta) < 1e-6);
  assert_true(fabs(get(o, "points", "aerostat", "beta_deg")) < 1e-6);
  assert_true(fabs(get(o, "points", "aerostat", "airspeed_m_s") - 12.861) < 1e-6);
  cJSON_Delete(o);
  api_scenario_free(sc);
}

/* ---- measured coefficient tables through the JSON path (body.coefficients) ---- */

#define STREAMLINED   "api/examples/lar-streamlined.json"
#define TABLE_EXAMPLE "api/examples/lar-streamlined-table.json"
#define COEF_RUN_S    60.0 /* simulated time of the table runs (s) */
#define COEF_WIND     12.0 /* their wind at 500 m (m/s): 2.4 x the example's, loads 5.8 x */
#define REPRO_POS_M   2e-3 /* table run vs estimate run: largest position difference (m) */
#define REPRO_ANG_RAD (0.02 * SIM_DEG) /* and attitude difference */
#define CX2_LO        0.8 /* doubled CX: measured / force-balance downwind shift, lower bound */
#define CX2_HI        1.2 /* upper bound */
/* the example's table vs the estimate at its stations, printed with 6 significant digits */
#define EXAMPLE_ABS 2e-6 /* (-) */
#define EXAMPLE_REL 2e-5 /* (-) */

enum { TK_X, TK_Y, TK_Z, TK_PSI, TK_THETA, TK_PHI, TK_ALPHA, TK_BETA, TK_RX, TK_RZ, TK_T, TK_N };
/* the angle channels are output in degrees (api_channel_out); the track keeps rad */
static const char *const track_names[TK_N] = {
    "aerostat.x",         "aerostat.y",       "aerostat.z",         "aerostat.psi_deg",
    "aerostat.theta_deg", "aerostat.phi_deg", "aerostat.alpha_deg", "aerostat.beta_deg",
    "receiver.x",         "receiver.z",       "leash.tension_b"};
#define TRACK_MAX 1024

/* The tracked channels of every sample of a run. */
typedef struct track {
  int ch[TK_N];
  int n;
  double v[TRACK_MAX][TK_N];
} track;

static int track_header(void *u, const sim_channels *ch) {
  track *tr = u;
  for (int k = 0; k < TK_N; k++) {
    tr->ch[k] = -1;
    for (int i = 0; i < ch->n; i++)
      if (strcmp(ch->ch[i].name, track_names[k]) == 0) tr->ch[k] = i;
    assert_true(tr->ch[k] >= 0);
  }
  return 0;
}

static int track_sample(void *u, double t, const double *row, int n) {
  track *tr = u;
  (void)t;
  (void)n;
  assert_true(tr->n < TRACK_MAX);
  for (int k = 0; k < TK_N; k++)
    tr->v[tr->n][k] = row[tr->ch[k]] * (k >= TK_PSI && k <= TK_BETA ? SIM_DEG : 1.0);
  tr->n++;
  return 0;
}

static double track_mean(const track *tr, int k) {
  double s = 0.0;
  for (int i = 0; i < tr->n; i++)
    s += tr->v[i][k];
  return s / tr->n;
}

static track *run_tracked(const api_scenario *sc) {
  track *tr = calloc(1, sizeof *tr);
  assert_non_null(tr);
  api_run_sink sink = {tr, track_header, track_sample, NULL};
  cJSON *sum = NULL;
  sim_error err;
  int rc = api_run(sc, &sink, &sum, &err);
  if (rc) print_message("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  cJSON_Delete(sum);
  assert_true(tr->n > 10);
  return tr;
}

/* The lar-streamlined example as a cJSON document, shortened to duration_s, with the wind
 * speed_m_s at 500 m (0: the example's). */
static cJSON *streamlined_doc(const char *path, double duration_s, double speed_m_s) {
  cJSON *doc = support_load_json(path);
  cJSON *sim = cJSON_GetObjectItem(doc, "simulation");
  cJSON_ReplaceItemInObject(sim, "duration_s", cJSON_CreateNumber(duration_s));
  cJSON_ReplaceItemInObject(sim, "output_dt_s", cJSON_CreateNumber(0.5));
  if (speed_m_s > 0.0)
    cJSON_ReplaceItemInObject(cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "environment"), "wind"),
                              "speed_m_s", cJSON_CreateNumber(speed_m_s));
  return doc;
}

static cJSON *aerostat_body(cJSON *doc) {
  cJSON *pt;
  cJSON_ArrayForEach(pt, cJSON_GetObjectItem(doc, "points")) {
    if (strcmp(cJSON_GetStringValue(cJSON_GetObjectItem(pt, "name")), "aerostat") == 0)
      return cJSON_GetObjectItem(pt, "body");
  }
  fail_msg("no aerostat point");
  return NULL;
}

static api_scenario *parse_doc(const cJSON *doc) {
  return support_parse_doc(doc);
}

static int aerostat_index(const api_scenario *sc) {
  for (int i = 0; i < sc->system.n_points; i++)
    if (strcmp(sc->points[i].name, "aerostat") == 0) return i;
  fail_msg("no aerostat point");
  return -1;
}

/* The hull + fin estimate of the scenario's aerostat on the stations (deg) into a new table;
 * *rho_out, *u_out: the air density and mean wind at height z_m (kg/m^3, m/s) when non-NULL. */
static sim_coef_table *estimate_table(const api_scenario *sc, int n_a, const double *alpha_deg,
                                      int n_b, const double *beta_deg, double z_m, double *rho_out,
                                      double *u_out) {
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&sc->system, &m, &err), 0);
  assert_int_equal(m->n_rigid, 1);
  assert_int_equal(m->rigids[0].use_table, 0);
  double al[SIM_COEF_MAX_ALPHA], be[SIM_COEF_MAX_BETA];
  for (int i = 0; i < n_a; i++)
    al[i] = alpha_deg[i] * SIM_DEG;
  for (int i = 0; i < n_b; i++)
    be[i] = beta_deg[i] * SIM_DEG;
  sim_coef_table *t = calloc(1, sizeof *t);
  assert_non_null(t);
  tm_coef_from_estimate(&m->rigids[0], n_a, al, n_b, be, t);
  assert_int_equal(sim_coef_table_check(t, &err), 0);
  sim_model_air(m, z_m, rho_out, u_out, NULL);
  sim_model_free(m);
  return t;
}

/* A coefficient array of table values v (n_beta rows of n_alpha), scaled. */
static cJSON *coef_rows(const sim_coef_table *t, const double *v, double scale) {
  cJSON *rows = cJSON_CreateArray();
  for (int ib = 0; ib < t->n_beta; ib++) {
    double row[SIM_COEF_MAX_ALPHA];
    for (int ia = 0; ia < t->n_alpha; ia++)
      row[ia] = v[ib * t->n_alpha + ia] * scale;
    cJSON_AddItemToArray(rows, cJSON_CreateDoubleArray(row, t->n_alpha));
  }
  return rows;
}

static const char *const rate_names[SIM_COEF_NRATE] = {"CX_q", "CX_r", "CY_r", "CZ_q",
                                                       "Cl_p", "Cm_q", "Cn_r"};

/* body.coefficients of table t (stations in deg), every number exact (%.17g round trip);
 * CX scaled by cx_scale; with its rate coefficients when rates (those of t->rate_mask). */
static cJSON *coef_json(const sim_coef_table *t, const double *alpha_deg, const double *beta_deg,
                        double cx_scale, int rates) {
  static const char *const names[SIM_COEF_N] = {"CX", "CY", "CZ", "Cl", "Cm", "Cn"};
  cJSON *o = cJSON_CreateObject();
  cJSON_AddItemToObject(o, "alpha_deg", cJSON_CreateDoubleArray(alpha_deg, t->n_alpha));
  cJSON_AddItemToObject(o, "beta_deg", cJSON_CreateDoubleArray(beta_deg, t->n_beta));
  cJSON_AddNumberToObject(o, "ref_area_m2", t->ref_area_m2);
  cJSON_AddNumberToObject(o, "ref_length_m", t->ref_length_m);
  for (int k = 0; k < SIM_COEF_N; k++)
    cJSON_AddItemToObject(o, names[k], coef_rows(t, t->c[k], k == SIM_COEF_CX ? cx_scale : 1.0));
  for (int k = 0; k < SIM_COEF_NRATE && rates; k++)
    if (t->rate_mask & (1 << k))
      cJSON_AddItemToObject(o, rate_names[k], coef_rows(t, t->rate[k], 1.0));
  return o;
}

/* The stations of the reproduction test: alpha -30..30 by 1 deg, beta -14..14 by 2 deg. */
#define REPRO_NA 61
#define REPRO_NB 15
static void repro_stations(double *al, double *be) {
  for (int i = 0; i < REPRO_NA; i++)
    al[i] = -30.0 + i;
  for (int i = 0; i < REPRO_NB; i++)
    be[i] = -14.0 + 2.0 * i;
}

/* A table sampled from the estimate of the lar-streamlined body, given as JSON, reproduces
 * the estimate-driven run: aerostat position and attitude at every sample. */
static void test_coefficients_reproduce_estimate(void **state) {
  (void)state;
  cJSON *doc = streamlined_doc(STREAMLINED, COEF_RUN_S, COEF_WIND);
  api_scenario *se = parse_doc(doc);
  const int ai = aerostat_index(se);
  assert_null(se->coef_tables[ai]);
  double al[REPRO_NA], be[REPRO_NB];
  repro_stations(al, be);
  sim_coef_table *tab = estimate_table(se, REPRO_NA, al, REPRO_NB, be, 530.0, NULL, NULL);
  cJSON_AddItemToObject(aerostat_body(doc), "coefficients", coef_json(tab, al, be, 1.0, 1));
  api_scenario *st = parse_doc(doc);
  /* one table, for the aerostat only, handed to its rigid definition; the same numbers */
  for (int i = 0; i < st->system.n_points; i++)
    if (i != ai) assert_null(st->coef_tables[i]);
  const sim_coef_table *pt = st->coef_tables[ai];
  assert_non_null(pt);
  assert_ptr_equal(st->rigid_defs[ai]->coef_table, pt);
  assert_ptr_equal(st->points[ai].rigid, st->rigid_defs[ai]);
  assert_int_equal(pt->n_alpha, REPRO_NA);
  assert_int_equal(pt->n_beta, REPRO_NB);
  assert_rel(pt->ref_area_m2, tab->ref_area_m2, 1e-15);
  assert_rel(pt->ref_length_m, tab->ref_length_m, 1e-15);
  for (int i = 0; i < REPRO_NA; i++)
    assert_near(pt->alpha_rad[i], tab->alpha_rad[i], 1e-15);
  for (int i = 0; i < REPRO_NB; i++)
    assert_near(pt->beta_rad[i], tab->beta_rad[i], 1e-15);
  for (int k = 0; k < SIM_COEF_N; k++)
    for (int i = 0; i < REPRO_NA * REPRO_NB; i++)
      assert_near(pt->c[k][i], tab->c[k][i], 1e-15 * fabs(tab->c[k][i]));
  assert_int_equal(pt->rate_mask, SIM_COEF_RATES_ALL); /* and its rate coefficients */
  for (int k = 0; k < SIM_COEF_NRATE; k++)
    for (int i = 0; i < REPRO_NA * REPRO_NB; i++)
      assert_near(pt->rate[k][i], tab->rate[k][i], 1e-15 * fabs(tab->rate[k][i]));
  track *te = run_tracked(se), *tt = run_tracked(st);
  assert_int_equal(te->n, tt->n);
  double dpos = 0.0, dang = 0.0, spread = 0.0;
  for (int i = 0; i < te->n; i++) {
    double d2 = 0.0;
    for (int k = TK_X; k <= TK_Z; k++)
      d2 += (tt->v[i][k] - te->v[i][k]) * (tt->v[i][k] - te->v[i][k]);
    dpos = fmax(dpos, sqrt(d2));
    for (int k = TK_PSI; k <= TK_PHI; k++) {
      const double d = tt->v[i][k] - te->v[i][k]; /* psi near +-180 deg: wrapped */
      dang = fmax(dang, fabs(atan2(sin(d), cos(d))));
    }
    spread = fmax(spread, fabs(te->v[i][TK_X] - te->v[0][TK_X]));
  }
  print_message("    table (JSON) vs estimate over %g s in %g m/s: position %.3e m, attitude %.3e "
                "deg; the estimate's aerostat at x %.3f m (drift %.1e m), theta %.3f deg, "
                "psi %.3f deg\n",
                COEF_RUN_S, COEF_WIND, dpos, dang / SIM_DEG, track_mean(te, TK_X), spread,
                track_mean(te, TK_THETA) / SIM_DEG, track_mean(te, TK_PSI) / SIM_DEG);
  assert_true(dpos <= REPRO_POS_M);
  assert_true(dang <= REPRO_ANG_RAD);
  /* the comparison has teeth: the body is blown well downwind and pitched */
  assert_true(track_mean(te, TK_X) - track_mean(te, TK_RX) > 0.5);
  assert_true(fabs(track_mean(te, TK_THETA)) > 1.0 * SIM_DEG);
  free(te);
  free(tt);
  free(tab);
  api_scenario_free(se);
  api_scenario_free(st);
  cJSON_Delete(doc);
}

/* Doubling CX in the table blows the aerostat further downwind of the receiver, by about
 * what the force balance at O predicts: the leash holds the air force and the net lift, so
 * its angle from the vertical goes from atan(Fx / Fz) to atan((Fx + dFx) / (Fz + dFz)) with
 * the extra axial force q S CX along -x body (nose-up theta: downwind and down). */
static void test_doubled_cx_blows_downwind(void **state) {
  (void)state;
  cJSON *doc = streamlined_doc(STREAMLINED, COEF_RUN_S, COEF_WIND);
  api_scenario *se = parse_doc(doc);
  double al[REPRO_NA], be[REPRO_NB], rho, u;
  repro_stations(al, be);
  sim_coef_table *tab = estimate_table(se, REPRO_NA, al, REPRO_NB, be, 530.0, &rho, &u);
  cJSON *body = aerostat_body(doc);
  cJSON_AddItemToObject(body, "coefficients", coef_json(tab, al, be, 1.0, 0));
  api_scenario *s1 = parse_doc(doc);
  cJSON_ReplaceItemInObject(body, "coefficients", coef_json(tab, al, be, 2.0, 0));
  api_scenario *s2 = parse_doc(doc);
  assert_rel(s2->coef_tables[aerostat_index(s2)]->c[SIM_COEF_CX][7 * REPRO_NA + 30],
             2.0 * tab->c[SIM_COEF_CX][7 * REPRO_NA + 30], 1e-15);
  track *t1 = run_tracked(s1), *t2 = run_tracked(s2);
  /* run 1: the leash (chord receiver -> O) and the loads it holds */
  const double dx1 = track_mean(t1, TK_X) - track_mean(t1, TK_RX);
  const double dz1 = track_mean(t1, TK_Z) - track_mean(t1, TK_RZ);
  const double chord = hypot(dx1, dz1), phi1 = atan2(dx1, dz1), ten = track_mean(t1, TK_T);
  const double fx = ten * sin(phi1), fz = ten * cos(phi1);
  const double theta = track_mean(t1, TK_THETA);
  double c[SIM_COEF_N];
  sim_coef_table_eval(tab, track_mean(t1, TK_ALPHA), track_mean(t1, TK_BETA), c);
  const double extra = 0.5 * rho * u * u * tab->ref_area_m2 * c[SIM_COEF_CX];
  const double phi2 = atan2(fx + extra * cos(theta), fz - extra * sin(theta));
  const double predicted = chord * (sin(phi2) - sin(phi1));
  const double measured = track_mean(t2, TK_X) - track_mean(t2, TK_RX) - dx1;
  print_message("    doubled CX (%.4f at alpha %.2f deg): the aerostat %.3f m further downwind of "
                "the receiver (force balance: %.3f m; leash %.1f m at %.2f deg, %.0f N; extra "
                "axial force %.0f N); absolute x %.3f -> %.3f m\n",
                c[SIM_COEF_CX], track_mean(t1, TK_ALPHA) / SIM_DEG, measured, predicted, chord,
                phi1 / SIM_DEG, ten, extra, track_mean(t1, TK_X), track_mean(t2, TK_X));
  assert_true(extra > 0.0);
  assert_true(measured > 0.0);
  assert_true(measured >= CX2_LO * predicted && measured <= CX2_HI * predicted);
  free(t1);
  free(t2);
  free(tab);
  api_scenario_free(se);
  api_scenario_free(s1);
  api_scenario_free(s2);
  cJSON_Delete(doc);
}

/* ---- in motion: the rate coefficients carry the estimate's damping ---- */

/* Wide stations, so that the table without rates, which swings far, stays on its grid:
 * alpha -90..90 deg (2 deg apart near 0), beta -90..90 deg. */
#define WIDE_NA 23
#define WIDE_NB 15
static const double wide_alpha[WIDE_NA] = {-90, -60, -45, -30, -20, -15, -10, -8, -6, -4, -2, 0,
                                           2,   4,   6,   8,   10,  15,  20,  30, 45, 60, 90};
static const double wide_beta[WIDE_NB] = {-90, -60, -40, -30, -20, -12, -6, 0,
                                          6,   12,  20,  30,  40,  60,  90};

/* Largest position (m) and heading (rad, wrapped) difference of run b from run a. */
static void track_diff(const track *a, const track *b, double *dpos, double *dpsi) {
  assert_int_equal(a->n, b->n);
  *dpos = *dpsi = 0.0;
  for (int i = 0; i < a->n; i++) {
    double d2 = 0.0;
    for (int k = TK_X; k <= TK_Z; k++)
      d2 += (b->v[i][k] - a->v[i][k]) * (b->v[i][k] - a->v[i][k]);
    *dpos = fmax(*dpos, sqrt(d2));
    const double d = b->v[i][TK_PSI] - a->v[i][TK_PSI];
    *dpsi = fmax(*dpsi, fabs(atan2(sin(d), cos(d))));
  }
}

/* Largest |psi - pi| (nose off the wind blowing toward +X, rad) from time t0 on (0.5 s apart). */
static double yaw_off_wind(const track *tr, double t0) {
  double m = 0.0;
  for (int i = (int)(t0 / 0.5); i < tr->n; i++) {
    const double d = tr->v[i][TK_PSI] - SIM_PI;
    m = fmax(m, fabs(atan2(sin(d), cos(d))));
  }
  return m;
}

/* The estimate's run and the runs on its table sampled at the wide stations without and with
 * the rate coefficients (JSON), for the scenario doc; *t0, *t1 the table runs. */
static track *three_runs(cJSON *doc, track **t0, track **t1) {
  api_scenario *se = parse_doc(doc);
  sim_coef_table *tab =
      estimate_table(se, WIDE_NA, wide_alpha, WIDE_NB, wide_beta, 530.0, NULL, NULL);
  cJSON *body = aerostat_body(doc);
  cJSON_AddItemToObject(body, "coefficients", coef_json(tab, wide_alpha, wide_beta, 1.0, 0));
  api_scenario *s0 = parse_doc(doc);
  cJSON_ReplaceItemInObject(body, "coefficients", coef_json(tab, wide_alpha, wide_beta, 1.0, 1));
  api_scenario *s1 = parse_doc(doc);
  assert_int_equal(s0->coef_tables[aerostat_index(s0)]->rate_mask, 0);
  assert_int_equal(s1->coef_tables[aerostat_index(s1)]->rate_mask, SIM_COEF_RATES_ALL);
  track *te = run_tracked(se);
  *t0 = run_tracked(s0);
  *t1 = run_tracked(s1);
  free(tab);
  api_scenario_free(se);
  api_scenario_free(s0);
  api_scenario_free(s1);
  return te;
}

#define GUST_WIND      10.0 /* mean wind at 500 m (m/s) */
#define GUST_RUN_S     120.0
#define GUST_PSI_RAD   (1.5 * SIM_DEG)  /* table with rates vs estimate: heading difference */
#define GUST_POS_M     0.5              /* and position difference */
#define GUST_FACTOR    20.0             /* table without rates / table with rates, both errors */
#define GUST_LATE_S    90.0             /* the swing is over from here (s) */
#define GUST_LATE_RAD  (3.0 * SIM_DEG)  /* estimate, table with rates: yaw off the wind after it */
#define GUST_SWING_RAD (10.0 * SIM_DEG) /* table without rates: still swinging at least this */

/* A lateral gust (one-minus-cosine, 4 m/s at 30 deg to the mean wind, 20 s, from t = 10 s) on
 * the lar-streamlined network in 10 m/s: the table with the sampled rate coefficients follows
 * the estimate's yaw swing and is back within 2 deg of the wind with it after 90 s; the table
 * without them swings far wider and is still swinging then (not damped in yaw). */
static void test_rate_table_follows_estimate_in_a_gust(void **state) {
  (void)state;
  cJSON *doc = streamlined_doc(STREAMLINED, GUST_RUN_S, GUST_WIND);
  cJSON *g = cJSON_CreateObject();
  cJSON_AddStringToObject(g, "type", "one_minus_cosine");
  cJSON_AddNumberToObject(g, "t_start_s", 10.0);
  cJSON_AddNumberToObject(g, "duration_s", 20.0);
  cJSON_AddNumberToObject(g, "speed_m_s", 4.0);
  cJSON_AddNumberToObject(g, "direction_deg", 30.0);
  cJSON *gusts = cJSON_CreateArray();
  cJSON_AddItemToArray(gusts, g);
  cJSON_AddItemToObject(cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "environment"), "wind"),
                        "gusts", gusts);
  track *t0, *t1, *te = three_runs(doc, &t0, &t1);
  double p0, a0, p1, a1;
  track_diff(te, t0, &p0, &a0);
  track_diff(te, t1, &p1, &a1);
  const double swing = yaw_off_wind(te, 0.0), le = yaw_off_wind(te, GUST_LATE_S);
  const double l0 = yaw_off_wind(t0, GUST_LATE_S), l1 = yaw_off_wind(t1, GUST_LATE_S);
  print_message("    gust 4 m/s at 30 deg in %g m/s: estimate yaws up to %.2f deg off the wind, "
                "%.3f deg after %g s; table without rates: %.2f deg, %.3f m from it, %.2f deg "
                "after; with rates: %.3f deg, %.3f m from it, %.3f deg after\n",
                GUST_WIND, swing / SIM_DEG, le / SIM_DEG, GUST_LATE_S, a0 / SIM_DEG, p0,
                l0 / SIM_DEG, a1 / SIM_DEG, p1, l1 / SIM_DEG);
  assert_true(swing > 10.0 * SIM_DEG); /* the gust swings the estimate's body */
  assert_true(a1 <= GUST_PSI_RAD);
  assert_true(p1 <= GUST_POS_M);
  assert_true(a0 >= GUST_FACTOR * a1);
  assert_true(p0 >= GUST_FACTOR * p1);
  assert_true(le <= GUST_LATE_RAD);
  assert_true(l1 <= GUST_LATE_RAD);
  assert_true(fabs(l1 - le) <= GUST_PSI_RAD);
  assert_true(l0 >= GUST_SWING_RAD);
  free(te);
  free(t0);
  free(t1);
  cJSON_Delete(doc);
}

#define REST_ANG_RAD (0.05 * SIM_DEG) /* from rest: table with rates vs estimate, attitude */
#define REST_POS_M   0.01             /* and position */
#define REST_FACTOR  20.0             /* table without rates / table with rates, both errors */

/* From rest (initial as_given) in 12 m/s for 60 s the body swings in pitch and surges (the
 * run the quasi-steady table could not follow, docs/model.md §16): with the rate coefficients
 * the table follows the estimate, without them it does not. */
static void test_rate_table_follows_estimate_from_rest(void **state) {
  (void)state;
  cJSON *doc = streamlined_doc(STREAMLINED, COEF_RUN_S, COEF_WIND);
  cJSON_ReplaceItemInObject(cJSON_GetObjectItem(doc, "simulation"), "initial",
                            cJSON_CreateString("as_given"));
  track *t0, *t1, *te = three_runs(doc, &t0, &t1);
  double p[2] = {0.0, 0.0}, a[2] = {0.0, 0.0}, lo = 1e9, hi = -1e9;
  for (int r = 0; r < 2; r++) {
    const track *tt = r ? t1 : t0;
    for (int i = 0; i < te->n; i++) {
      double d2 = 0.0;
      for (int k = TK_X; k <= TK_Z; k++)
        d2 += (tt->v[i][k] - te->v[i][k]) * (tt->v[i][k] - te->v[i][k]);
      p[r] = fmax(p[r], sqrt(d2));
      for (int k = TK_PSI; k <= TK_PHI; k++) {
        const double d = tt->v[i][k] - te->v[i][k];
        a[r] = fmax(a[r], fabs(atan2(sin(d), cos(d))));
      }
    }
  }
  for (int i = 0; i < te->n; i++) {
    lo = fmin(lo, te->v[i][TK_THETA]);
    hi = fmax(hi, te->v[i][TK_THETA]);
  }
  print_message("    from rest in %g m/s over %g s (the estimate's pitch swing %.2f deg): table "
                "without rates %.3f deg, %.3f m from the estimate; with rates %.4f deg, %.4f m\n",
                COEF_WIND, COEF_RUN_S, (hi - lo) / SIM_DEG, a[0] / SIM_DEG, p[0], a[1] / SIM_DEG,
                p[1]);
  assert_true(hi - lo > 1.0 * SIM_DEG); /* it does swing */
  assert_true(a[1] <= REST_ANG_RAD);
  assert_true(p[1] <= REST_POS_M);
  assert_true(a[0] >= REST_FACTOR * a[1]);
  assert_true(p[0] >= REST_FACTOR * p[1]);
  free(te);
  free(t0);
  free(t1);
  cJSON_Delete(doc);
}

/* The example's table is this project's estimate of the lar-streamlined body sampled at its
 * stations (what its description says), static and rate coefficients (tools/coef_example.c,
 * tm_coef_from_estimate), to the 6 digits printed. */
static void test_example_table_is_the_estimate(void **state) {
  (void)state;
  cJSON *doc = streamlined_doc(TABLE_EXAMPLE, 1.0, 0.0);
  api_scenario *sx = parse_doc(doc);
  const sim_coef_table *ex = sx->coef_tables[aerostat_index(sx)];
  assert_non_null(ex);
  double al[SIM_COEF_MAX_ALPHA], be[SIM_COEF_MAX_BETA];
  for (int i = 0; i < ex->n_alpha; i++)
    al[i] = ex->alpha_rad[i] / SIM_DEG;
  for (int i = 0; i < ex->n_beta; i++)
    be[i] = ex->beta_rad[i] / SIM_DEG;
  cJSON_DeleteItemFromObject(aerostat_body(doc), "coefficients");
  api_scenario *se = parse_doc(doc);
  sim_coef_table *est = estimate_table(se, ex->n_alpha, al, ex->n_beta, be, 530.0, NULL, NULL);
  double worst = 0.0;
  assert_rel(ex->ref_area_m2, est->ref_area_m2, EXAMPLE_REL);
  assert_rel(ex->ref_length_m, est->ref_length_m, EXAMPLE_REL);
  for (int k = 0; k < SIM_COEF_N; k++)
    for (int i = 0; i < ex->n_alpha * ex->n_beta; i++) {
      double d = fabs(ex->c[k][i] - est->c[k][i]);
      worst = fmax(worst, d);
      assert_true(d <= EXAMPLE_ABS + EXAMPLE_REL * fabs(est->c[k][i]));
    }
  /* and its rate coefficients, all seven, from the estimate's central differences */
  assert_int_equal(ex->rate_mask, SIM_COEF_RATES_ALL);
  assert_int_equal(est->rate_mask, SIM_COEF_RATES_ALL);
  double worst_rate = 0.0;
  for (int k = 0; k < SIM_COEF_NRATE; k++)
    for (int i = 0; i < ex->n_alpha * ex->n_beta; i++) {
      double d = fabs(ex->rate[k][i] - est->rate[k][i]);
      worst_rate = fmax(worst_rate, d);
      assert_true(d <= EXAMPLE_ABS + EXAMPLE_REL * fabs(est->rate[k][i]));
    }
  /* the damping it carries: Cm_q and Cn_r at alpha 0, beta 0 */
  const int k00 = (ex->n_beta / 2) * ex->n_alpha + ex->n_alpha / 2;
  assert_near(ex->alpha_rad[ex->n_alpha / 2], 0.0, 0.0);
  assert_near(ex->beta_rad[ex->n_beta / 2], 0.0, 0.0);
  assert_true(ex->rate[SIM_COEF_CM_Q][k00] < 0.0 && ex->rate[SIM_COEF_CN_R][k00] < 0.0);
  print_message("    %s: %d x %d stations, largest difference from the estimate %.1e (rate "
                "coefficients %.1e; Cm_q %.4f, Cn_r %.4f at alpha 0, beta 0)\n",
                TABLE_EXAMPLE, ex->n_alpha, ex->n_beta, worst, worst_rate,
                ex->rate[SIM_COEF_CM_Q][k00], ex->rate[SIM_COEF_CN_R][k00]);
  free(est);
  api_scenario_free(sx);
  api_scenario_free(se);
  cJSON_Delete(doc);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_summary_and_sink),
      cmocka_unit_test(test_static_start_is_at_rest),
      cmocka_unit_test(test_sink_cancels),
      cmocka_unit_test(test_statics_reports_attitude),
      cmocka_unit_test(test_coefficients_reproduce_estimate),
      cmocka_unit_test(test_doubled_cx_blows_downwind),
      cmocka_unit_test(test_rate_table_follows_estimate_in_a_gust),
      cmocka_unit_test(test_rate_table_follows_estimate_from_rest),
      cmocka_unit_test(test_example_table_is_the_estimate),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
