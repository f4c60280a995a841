/* tests/test_drao.c - seed 001's DRAO flight examples (api/examples/drao-flight1..4.json)
 * with the streamlined 6-DOF aerostat: the body is 001 Table 1's Aeros 18 m lifting Table 2's
 * net lift; the files' tether lengths put the platform at its Table 2 position in the mean
 * wind; short turbulent runs stay finite with the nose into the wind; and the sway-yaw mode
 * decays after a lateral gust (the reason for the fins and attachment chosen in the files,
 * docs/model.md §16). The 001 numbers are typed in here, not read from the files. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/runner.h"
#include "api/scenario.h"
#include "sim/atmosphere.h"
#include "sim/consts.h"
#include "sim/hull.h"
#include "sim/rigid.h"
#include "tests/support.h"

#define NF 4
/* 001 Table 2 (platform zenith, azimuth, height; aerostat net lift) and Table 3's mean wind
 * direction (flight 2's "2.03" read as 203 deg, as the files do) */
static const double ZENITH_DEG[NF] = {2, 29, 29, 2};
static const double AZIMUTH_DEG[NF] = {-101, -40, -40, -101};
static const double HEIGHT_M[NF] = {175.4, 155.7, 150.2, 172.8};
static const double NET_LIFT_KG[NF] = {195, 175, 186, 237};
static const double WIND_DIR_DEG[NF] = {185, 203, 174, 185};
#define AEROS_L_M  18.0  /* 001 Table 1 */
#define AEROS_D_M  7.7   /* 001 Table 1 */
#define AEROS_V_M3 530.0 /* 001 Table 1 */
#define G          9.80665
#define LEASH_M    150.0

/* named tolerances */
#define TOL_VOLUME_REL 0.01  /* hull volume vs Table 1's 530 m^3 */
#define TOL_NET_N      0.5   /* net buoyancy vs Table 2 x g (the files round to 0.01 N) */
#define TOL_GROSS_REL  0.005 /* gross lift vs the displaced air's weight at z + 150 m */
#define TOL_PLATFORM_M 0.02  /* statics platform position vs Table 2 */
#define TOL_LENGTH_M   0.002 /* the files' lengths vs a fresh inverse statics */
#define TOL_PSI_MEAN   10.0  /* deg, mean heading vs the upwind direction */
#define TOL_PSI_MAX    30.0  /* deg, largest heading excursion from it in a short run */

static void table2_position(int f, double p[3]) {
  const double za = ZENITH_DEG[f] * SIM_PI / 180.0, az = AZIMUTH_DEG[f] * SIM_PI / 180.0;
  const double r = HEIGHT_M[f] * tan(za);
  p[0] = r * cos(az);
  p[1] = r * sin(az);
  p[2] = HEIGHT_M[f];
}

static cJSON *load_flight(int f) {
  char path[64];
  snprintf(path, sizeof path, "api/examples/drao-flight%d.json", f + 1);
  return support_load_json(path);
}

static api_scenario *parse_json(const cJSON *j) {
  return support_parse_doc(j);
}

static int point_index(const api_scenario *sc, const char *name) {
  for (int i = 0; i < sc->system.n_points; i++)
    if (strcmp(sc->points[i].name, name) == 0) return i;
  fail_msg("no point %s", name);
  return -1;
}

static double wrap_deg(double a) {
  while (a > 180.0)
    a -= 360.0;
  while (a <= -180.0)
    a += 360.0;
  return a;
}

/* The aerostat is a streamlined body with the Aeros hull, tail fins, Table 2's net lift, and
 * a real mass that makes the gross lift the weight of the air the hull displaces. */
static void test_body_is_the_aeros(void **state) {
  (void)state;
  sim_atmosphere_def atm = sim_default_atmosphere_def();
  for (int f = 0; f < NF; f++) {
    cJSON *j = load_flight(f);
    api_scenario *sc = parse_json(j);
    const int a = point_index(sc, "aerostat");
    const sim_point_def *p = &sc->points[a];
    assert_non_null(p->rigid);
    sim_hull h;
    sim_error err;
    assert_int_equal(sim_hull_build(&p->rigid->hull, &h, &err), 0);
    assert_near(h.length_m, AEROS_L_M, 1e-9);
    assert_near(2.0 * h.max_radius_m, AEROS_D_M, 1e-9);
    assert_rel(h.volume_m3, AEROS_V_M3, TOL_VOLUME_REL);
    assert_true(p->rigid->aero.n_fins >= 3);
    const double net = p->lift_N - p->mass_kg * G;
    assert_near(net, NET_LIFT_KG[f] * G, TOL_NET_N);
    const double rho = sim_atmosphere_density(&atm, HEIGHT_M[f] + LEASH_M);
    assert_rel(p->lift_N, rho * h.volume_m3 * G, TOL_GROSS_REL);
    if (f == 0)
      print_message("    flight 1: V %.1f m^3 (Table 1: 530), mass %.1f kg, gross lift %.0f N\n",
                    h.volume_m3, p->mass_kg, p->lift_N);
    api_scenario_free(sc);
    cJSON_Delete(j);
  }
}

static void position_of(const cJSON *res, const char *point, double p[3]) {
  const cJSON *pos = cJSON_GetObjectItem(
      cJSON_GetObjectItem(cJSON_GetObjectItem(res, "points"), point), "position_m");
  assert_int_equal(cJSON_GetArraySize(pos), 3);
  for (int k = 0; k < 3; k++)
    p[k] = cJSON_GetArrayItem(pos, k)->valuedouble;
}

/* With the files' own tether lengths (no inverse statics) the mean-wind equilibrium puts
 * the platform at its Table 2 position; a fresh inverse statics gives the same lengths. */
static void test_statics_puts_platform_at_table2(void **state) {
  (void)state;
  for (int f = 0; f < NF; f++) {
    cJSON *j = load_flight(f);
    api_scenario *sc = parse_json(j);
    sc->control.lengths_from_target = 0; /* the lengths as written */
    cJSON *res = NULL;
    sim_error err;
    assert_int_equal(api_statics_network(sc, &res, &err), 0);
    double want[3], got[3], ae[3], d2 = 0.0;
    table2_position(f, want);
    position_of(res, "platform", got);
    for (int k = 0; k < 3; k++)
      d2 += (got[k] - want[k]) * (got[k] - want[k]);
    print_message("    flight %d: platform %.3f %.3f %.3f m, %.2g m from Table 2\n", f + 1, got[0],
                  got[1], got[2], sqrt(d2));
    assert_near(sqrt(d2), 0.0, TOL_PLATFORM_M);
    /* the aerostat floats above the platform, within the leash's reach */
    position_of(res, "aerostat", ae);
    assert_true(ae[2] > got[2] + 0.95 * LEASH_M && ae[2] < got[2] + LEASH_M + 1.0);
    cJSON_Delete(res);

    sc->control.lengths_from_target = 1; /* inverse statics: the lengths are the unknowns */
    assert_int_equal(api_statics_network(sc, &res, &err), 0);
    const cJSON *lines = cJSON_GetObjectItem(res, "lines");
    for (int l = 0; l < sc->system.n_lines; l++) {
      const cJSON *jl = cJSON_GetObjectItem(lines, sc->lines[l].name);
      assert_non_null(jl);
      assert_near(cJSON_GetObjectItem(jl, "length_m")->valuedouble, sc->lines[l].length_m,
                  TOL_LENGTH_M);
    }
    cJSON_Delete(res);
    api_scenario_free(sc);
    cJSON_Delete(j);
  }
}

static double leash_angle_deg(const cJSON *res, double *tension_N, double *airspeed) {
  double ae[3], pl[3];
  position_of(res, "aerostat", ae);
  position_of(res, "platform", pl);
  const cJSON *lines = cJSON_GetObjectItem(res, "lines");
  *tension_N = cJSON_GetObjectItem(cJSON_GetObjectItem(lines, "leash"), "tension_b_N")->valuedouble;
  *airspeed =
      cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(res, "points"), "aerostat"),
                          "airspeed_m_s")
          ->valuedouble;
  return atan2(hypot(ae[0] - pl[0], ae[1] - pl[1]), ae[2] - pl[2]) * 180.0 / SIM_PI;
}

/* Issue 16: 001 models the flying harness as one drag force; it blows the aerostat further
 * downwind: the leash angle grows by about C_d A q / T (q at the aerostat's airspeed, T the
 * leash tension) in every flight. And 001's numbering: in flight 2 tether 3 is the slack one
 * (001 §IV: "the mean tension in tether 3 was only 173 N"). */
static void test_harness_drag_changes_leash_angle(void **state) {
  (void)state;
  for (int f = 0; f < NF; f++) {
    cJSON *j = load_flight(f);
    cJSON *body = NULL, *pts = cJSON_GetObjectItem(j, "points"), *p;
    cJSON_ArrayForEach(p, pts) {
      if (strcmp(cJSON_GetObjectItem(p, "name")->valuestring, "aerostat") == 0)
        body = cJSON_GetObjectItem(p, "body");
    }
    assert_non_null(body);
    cJSON *jc = cJSON_GetObjectItem(body, "harness_drag_area_m2");
    assert_true(cJSON_IsNumber(jc) && jc->valuedouble > 0.0);
    const double cda = jc->valuedouble;
    double ang[2], T = 0.0, V = 0.0;
    for (int k = 0; k < 2; k++) {
      cJSON_SetNumberValue(jc, k ? cda : 0.0);
      api_scenario *sc = parse_json(j);
      assert_near(sc->points[point_index(sc, "aerostat")].rigid->harness_cda_m2, k ? cda : 0.0,
                  0.0);
      cJSON *res = NULL;
      sim_error err;
      assert_int_equal(api_statics_network(sc, &res, &err), 0);
      ang[k] = leash_angle_deg(res, &T, &V);
      if (f == 1 && k == 1) {
        const cJSON *lines = cJSON_GetObjectItem(res, "lines");
        double t[3];
        for (int l = 0; l < 3; l++) {
          char name[16];
          snprintf(name, sizeof name, "tether%d", l + 1);
          t[l] = cJSON_GetObjectItem(cJSON_GetObjectItem(lines, name), "tension_b_N")->valuedouble;
        }
        print_message("    flight 2: tether tensions at the platform %.0f %.0f %.0f N (001: "
                      "tether 3 173 N)\n",
                      t[0], t[1], t[2]);
        assert_true(t[2] < t[0] && t[2] < t[1]); /* tether 3 is the weakest, as in 001 */
      }
      cJSON_Delete(res);
      api_scenario_free(sc);
    }
    const double rho = 1.19; /* ISA near the aerostat (site at 0 m, aerostat ~325 m) (kg/m^3) */
    const double est = 0.5 * rho * cda * V * V / T * 180.0 / SIM_PI;
    print_message("    flight %d: leash angle %.3f deg without harness drag, %.3f with C_d A "
                  "%.3f m^2 (+%.3f, estimate C_d A q / T = %.3f deg)\n",
                  f + 1, ang[0], ang[1], cda, ang[1] - ang[0], est);
    assert_true(ang[1] > ang[0]);
    assert_near(ang[1] - ang[0], est, 0.1 * est); /* the drag at O, small-angle balance */
    cJSON_Delete(j);
  }
}

static double chan(const cJSON *sum, const char *name, const char *stat) {
  const cJSON *x =
      cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(sum, "channels"), name), stat);
  assert_true(cJSON_IsNumber(x));
  assert_true(isfinite(x->valuedouble));
  return x->valuedouble;
}

static void set_duration(cJSON *j, double t) {
  cJSON *sim = cJSON_GetObjectItem(j, "simulation");
  cJSON_ReplaceItemInObject(sim, "duration_s", cJSON_CreateNumber(t));
}

/* 30 s of each flight in its turbulence: finite, the nose into the wind, pitched up, the
 * platform held to centimetres while the aerostat moves much more. */
static void test_short_turbulent_runs(void **state) {
  (void)state;
  for (int f = 0; f < NF; f++) {
    cJSON *j = load_flight(f);
    set_duration(j, 30.0);
    api_scenario *sc = parse_json(j);
    cJSON *sum = NULL;
    sim_error err;
    int rc = api_run(sc, NULL, &sum, &err);
    if (rc) print_error("flight %d: %s\n", f + 1, err.message);
    assert_int_equal(rc, 0);
    const double upwind = WIND_DIR_DEG[f] - 180.0;
    /* the summary's angle channels are in degrees (api_channel_out) */
    const double psi_mean = wrap_deg(chan(sum, "aerostat.psi_deg", "mean") - upwind);
    const double psi_dev = fmax(fabs(wrap_deg(chan(sum, "aerostat.psi_deg", "max") - upwind)),
                                fabs(wrap_deg(chan(sum, "aerostat.psi_deg", "min") - upwind)));
    const double theta = chan(sum, "aerostat.theta_deg", "mean");
    double sp = 0.0, sa = 0.0;
    for (int k = 0; k < 2; k++) {
      char pn[32], an[32];
      snprintf(pn, sizeof pn, "platform.%c", "xy"[k]);
      snprintf(an, sizeof an, "aerostat.%c", "xy"[k]);
      sp += pow(chan(sum, pn, "std"), 2);
      sa += pow(chan(sum, an, "std"), 2);
    }
    sp = sqrt(sp);
    sa = sqrt(sa);
    const double spz = chan(sum, "platform.z", "std");
    print_message("    flight %d, 30 s: psi - upwind mean %.2f max %.2f deg, theta %.2f deg, "
                  "horizontal std platform %.3f m aerostat %.2f m, platform z std %.3f m\n",
                  f + 1, psi_mean, psi_dev, theta, sp, sa, spz);
    assert_near(psi_mean, 0.0, TOL_PSI_MEAN);
    assert_true(psi_dev < TOL_PSI_MAX);
    assert_true(theta > 0.0 && theta < 10.0); /* nose up: trimmed 4 deg, ~4-5 deg in wind */
    assert_true(sp > 0.0 && sp < 0.5);        /* centimetres (decimetres for flight 2) */
    assert_true(spz < 0.5);
    assert_true(sa > 10.0 * sp); /* the tripod filters the aerostat's horizontal motion */
    cJSON_Delete(sum);
    api_scenario_free(sc);
    cJSON_Delete(j);
  }
}

/* psi samples of one run */
typedef struct psi_rec {
  int i_psi, n;
  double t[2000], psi[2000];
} psi_rec;

static int rec_header(void *u, const sim_channels *ch) {
  psi_rec *r = u;
  r->i_psi = -1;
  for (int i = 0; i < ch->n; i++)
    if (strcmp(ch->ch[i].name, "aerostat.psi_deg") == 0) r->i_psi = i;
  return r->i_psi < 0;
}

static int rec_sample(void *u, double t, const double *row, int n) {
  psi_rec *r = u;
  (void)n;
  if (r->n < 2000) {
    r->t[r->n] = t;
    r->psi[r->n] = row[r->i_psi];
    r->n++;
  }
  return 0;
}

static double psi_amplitude_deg(const psi_rec *r, double t0, double t1) {
  double lo = INFINITY, hi = -INFINITY;
  for (int i = 0; i < r->n; i++)
    if (r->t[i] >= t0 && r->t[i] <= t1) {
      lo = fmin(lo, r->psi[i]);
      hi = fmax(hi, r->psi[i]);
    }
  return 0.5 * (hi - lo); /* the channel is in degrees */
}

/* Mean wind only, then a 1 m/s lateral 1-cosine gust over 6 s: the sway-yaw oscillation it
 * starts decays. Flight 4 (3.75 m/s, the heaviest lift) has the smallest margin of the four
 * in our scan; with the LAR test body's fins scaled down (3 x 22 m^2, 4.3 m span) and the
 * attachment 5.2 m ahead of B it grows instead to a +-70 deg limit cycle. */
static void test_lateral_gust_decays(void **state) {
  (void)state;
  cJSON *j = load_flight(3);
  set_duration(j, 150.0);
  cJSON *wind = cJSON_GetObjectItem(cJSON_GetObjectItem(j, "environment"), "wind");
  cJSON_DeleteItemFromObject(wind, "turbulence");
  cJSON *gusts = cJSON_AddArrayToObject(wind, "gusts");
  cJSON *g = cJSON_CreateObject();
  cJSON_AddStringToObject(g, "type", "one_minus_cosine");
  cJSON_AddNumberToObject(g, "t_start_s", 5);
  cJSON_AddNumberToObject(g, "duration_s", 6);
  cJSON_AddNumberToObject(g, "speed_m_s", 1.0);
  cJSON_AddNumberToObject(g, "direction_deg", 90);
  cJSON_AddNumberToObject(g, "convection_m_s", 0);
  cJSON_AddItemToArray(gusts, g);
  api_scenario *sc = parse_json(j);
  psi_rec *r = calloc(1, sizeof *r);
  assert_non_null(r);
  api_run_sink sink = {r, rec_header, rec_sample, NULL};
  cJSON *sum = NULL;
  sim_error err;
  assert_int_equal(api_run(sc, &sink, &sum, &err), 0);
  const double early = psi_amplitude_deg(r, 15, 60), late = psi_amplitude_deg(r, 110, 150);
  print_message("    flight 4, 1 m/s lateral gust: psi amplitude %.2f deg (15-60 s), %.3f deg "
                "(110-150 s)\n",
                early, late);
  assert_true(early > 0.5);        /* the gust did yaw it */
  assert_true(late < 0.3 * early); /* and the swing dies out */
  free(r);
  cJSON_Delete(sum);
  api_scenario_free(sc);
  cJSON_Delete(j);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_body_is_the_aeros),
      cmocka_unit_test(test_statics_puts_platform_at_table2),
      cmocka_unit_test(test_harness_drag_changes_leash_angle),
      cmocka_unit_test(test_short_turbulent_runs),
      cmocka_unit_test(test_lateral_gust_decays),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
