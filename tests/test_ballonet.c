/* tests/test_ballonet.c - the ballonet air as a moving mass (sim/ballonet.h): the geometry,
 * a pitch disturbance of a free body with and without it (period and damping), energy and
 * the centre of mass of the free coupled system, statics against the dynamic steady state of
 * a tethered body, the scenario keys, no change without a ballonet. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/runner.h"
#include "api/scenario.h"
#include "sim/ballonet.h"
#include "sim/consts.h"
#include "sim/integrate.h"
#include "sim/quat.h"
#include "sim/rigid.h"
#include "sim/run.h"
#include "sim/statics.h"
#include "tests/models.h"
#include "tests/support.h"

#define TOL_ENERGY_REL   1e-7 /* energy drift of the undamped free system, of its KE scale (-) */
#define TOL_MOMENTUM_REL 1e-9 /* the free system's momentum, of the air's largest (-) */
#define TOL_STEADY_DEG   0.02 /* dynamic steady pitch vs statics (deg) */
#define TOL_STEADY_S_REL 0.01 /* dynamic steady ballonet shift vs statics (-) */

static void test_geometry(void **state) {
  (void)state;
  sim_rigid_def rd;
  tm_lar_rigid(&rd, 9.80665);
  sim_hull h;
  sim_error err;
  assert_int_equal(sim_hull_build(&rd.hull, &h, &err), 0);
  sim_ballonet_geom g[3];
  const double ext[2] = {0.0, 0.0}, f[3] = {0.05, 0.15, 0.3};
  for (int i = 0; i < 3; i++) {
    assert_int_equal(sim_ballonet_geometry(&h, f[i], ext, &g[i]), 0);
    print_message("air fraction %.2f: V %.1f m^3 (%.1f), interface z %.3f m, centroid (%.3f, "
                  "%.3f) m, BM %.3f m\n",
                  f[i], g[i].volume_m3, f[i] * h.volume_m3, g[i].interface_z_m, g[i].centroid_m[0],
                  g[i].centroid_m[1], g[i].bm_m);
    assert_rel(g[i].volume_m3, f[i] * h.volume_m3, 1e-6);
    assert_true(g[i].centroid_m[1] < g[i].interface_z_m);    /* below its surface */
    assert_near(g[i].centroid_m[0], 0.0, 1e-3 * h.length_m); /* symmetric ellipsoid: at B */
  }
  /* more air: a higher interface, a higher centroid; the free surface widens, the layer
     deepens: BM = I / V falls */
  assert_true(g[1].interface_z_m > g[0].interface_z_m && g[2].interface_z_m > g[1].interface_z_m);
  assert_true(g[2].bm_m < g[0].bm_m);
  /* a box-like check: a thin layer in the ballonet's length l has BM ~ l^2 / (12 depth) */
  double l = 0.5 * h.length_m, depth = g[0].interface_z_m + h.max_radius_m;
  print_message("thin layer: BM %.2f m, l^2/(12 depth) %.2f m (flat-bottom bound)\n", g[0].bm_m,
                l * l / (12.0 * depth));
  assert_true(g[0].bm_m > 0.2 * l * l / (12.0 * depth) && g[0].bm_m < 3.0 * l * l / (12.0 * depth));
  const double bad[2] = {0.4 * h.length_m, 0.45 * h.length_m};
  assert_int_equal(sim_ballonet_geometry(&h, 0.3, bad, &g[0]), -1); /* does not fit */
}

/* A free streamlined body hovering (lift = weight) in still air, no aerodynamics, pitched by
 * theta0; a ballonet of fraction f (0: none) with damping zeta. */
typedef struct freebody {
  sim_system_def def;
  sim_point_def pt;
  sim_rigid_def rd;
} freebody;

static void make_free(freebody *b, double f, double zeta, double g, int added) {
  b->def = sim_default_system_def();
  b->def.gravity_m_s2 = g;
  b->def.wind.speed_m_s = 0.0;
  tm_lar_rigid(&b->rd, 9.80665);
  b->rd.cg_m[0] = 0.0;
  b->rd.cg_m[2] = -3.0; /* pendulum-stable: G 3 m below B */
  b->rd.attach_m[0] = b->rd.attach_m[2] = 0.0;
  b->rd.aerodynamics = 0;
  b->rd.added_mass = added;
  b->rd.yaw_into_wind = 0;
  b->rd.euler0_rad[0] = 0.0;
  b->rd.euler0_rad[1] = 5.0 * SIM_DEG;
  b->rd.ballonet.air_fraction = f;
  b->rd.ballonet.damping_ratio = zeta;
  if (g == 0.0 && f > 0.0) b->rd.ballonet.frequency_hz = 0.3;
  b->pt = sim_default_point_def();
  snprintf(b->pt.name, sizeof b->pt.name, "aerostat");
  b->pt.mass_kg = 4539.0;
  b->pt.lift_N = 4539.0 * g;
  b->pt.pos_m[2] = 500.0;
  b->pt.rigid = &b->rd;
  b->def.points = &b->pt;
  b->def.n_points = 1;
  b->def.n_lines = 0;
}

/* Pitch history: the period from the up-crossings of theta about its mean, and the decay
 * ratio of successive maxima (log decrement -> damping ratio). */
static void pitch_response(const freebody *b, double T, double *period, double *zeta,
                           double *smax) {
  sim_model *m;
  sim_data *d;
  support_build(&b->def, &m, &d);
  const sim_integrator_type *it = &sim_integrator_rk4;
  const double dt = 0.005;
  const int n = (int)(T / dt);
  double *th = malloc(sizeof(double) * (size_t)n);
  *smax = 0.0;
  for (int k = 0; k < n; k++) {
    it->step(m, d, dt);
    double psi, theta, phi;
    sim_quat_to_euler(d->y + m->rigids[0].y0, &psi, &theta, &phi);
    th[k] = theta;
    if (m->rigids[0].bal_on) *smax = fmax(*smax, fabs(d->y[m->rigids[0].bal_y]));
  }
  double mean = 0.0;
  for (int k = n / 2; k < n; k++)
    mean += th[k];
  mean /= n - n / 2;
  double tc[64];
  int nc = 0;
  for (int k = 1; k < n && nc < 64; k++)
    if (th[k - 1] < mean && th[k] >= mean)
      tc[nc++] = dt * (k - 1 + (mean - th[k - 1]) / (th[k] - th[k - 1]));
  assert_true(nc >= 3);
  *period = (tc[nc - 1] - tc[0]) / (nc - 1);
  /* maxima of each cycle */
  double a0 = -1.0, a1 = -1.0;
  for (int k = 0; k < n; k++) {
    double t = (k + 1) * dt;
    if (t >= tc[0] && t < tc[1]) a0 = fmax(a0, th[k] - mean);
    if (t >= tc[nc - 2] && t < tc[nc - 1]) a1 = fmax(a1, th[k] - mean);
  }
  double delta = log(a0 / a1) / (nc - 2);
  *zeta = delta / sqrt(4.0 * SIM_PI * SIM_PI + delta * delta);
  free(th);
  support_release(m, d);
}

static void test_pitch_period_and_damping(void **state) {
  (void)state;
  freebody b;
  double p0, z0, p1, z1, p2, z2, s0, s1, s2;
  make_free(&b, 0.0, 0.0, 9.80665, 1);
  pitch_response(&b, 300.0, &p0, &z0, &s0);
  make_free(&b, 0.08, 0.0, 9.80665, 1);
  pitch_response(&b, 300.0, &p1, &z1, &s1);
  make_free(&b, 0.08, 0.3, 9.80665, 1);
  pitch_response(&b, 300.0, &p2, &z2, &s2);
  print_message("pitch of a free hovering body, G 3 m below B: period %.3f s (no ballonet), "
                "%.3f s (air 8%%, undamped), %.3f s (air 8%%, zeta 0.3); damping ratio %.5f, "
                "%.5f, %.5f; ballonet shift up to %.3f / %.3f m\n",
                p0, p1, p2, z0, z1, z2, s1, s2);
  /* the free-surface effect: the air runs to the low end and takes from the pendulum's
     restoring moment: a longer period; its damper takes energy out */
  assert_true(p1 > 1.02 * p0);
  assert_true(fabs(z0) < 1e-3 && fabs(z1) < 1e-3); /* nothing dissipates without a damper */
  assert_true(z2 > 0.005);
  assert_true(s1 > 0.1);
}

/* The free coupled system conserves energy (no damping) and, with nothing outside (no
 * gravity, no air, no added mass), its momentum. */
static void test_conservation(void **state) {
  (void)state;
  freebody b;
  make_free(&b, 0.1, 0.0, 9.80665, 0); /* no added mass: its Kirchhoff terms are the air loads' */
  sim_model *m;
  sim_data *d;
  support_build(&b.def, &m, &d);
  const sim_rigid *r = &m->rigids[0];
  d->y[r->bal_y] += 2.0;  /* the air pushed 2 m forward of its equilibrium */
  d->y[r->y0 + 5] = 0.02; /* and a pitch rate */
  sim_update_outputs(m, d);
  const double e0 = sim_energy(m, d);
  double worst = 0.0, ke = 0.5 * r->bal_k * 4.0;
  for (int k = 0; k < 20000; k++) {
    sim_integrator_rk4.step(m, d, 0.002);
    if (k % 100 == 99) {
      sim_update_outputs(m, d);
      worst = fmax(worst, fabs(sim_energy(m, d) - e0));
    }
  }
  print_message("energy over 40 s: drift %.3g J of %.4g J stored in the spring (%.3g)\n", worst, ke,
                worst / ke);
  assert_true(worst <= TOL_ENERGY_REL * ke);
  support_release(m, d);

  make_free(&b, 0.1, 0.0, 0.0, 0);
  support_build(&b.def, &m, &d);
  r = &m->rigids[0];
  d->y[r->bal_y] = 2.0;
  d->y[r->y0 + 6] = 0.01; /* a yaw rate too: the Coriolis terms */
  d->y[r->y0 + 5] = 0.02;
  /* the momentum of the body and its air (inertial): R (m (u + w x r_G) + m_s s_dot e_x) */
  double p0[3] = {0, 0, 0}, worst_p = 0.0, moved = 0.0, pscale = 0.0;
  for (int k = 0; k <= 20000; k++) {
    if (k) sim_integrator_rk4.step(m, d, 0.002);
    double rot[9], u[3], wr[3], pb[3], p[3];
    const double *v = d->y + 3 * m->n_free + 3 * r->node, *w = d->y + r->y0 + 4;
    sim_quat_to_matrix(d->y + r->y0, rot);
    for (int j = 0; j < 3; j++)
      u[j] = rot[j] * v[0] + rot[3 + j] * v[1] + rot[6 + j] * v[2];
    sim_vec3_cross(w, r->r_g, wr);
    for (int j = 0; j < 3; j++)
      pb[j] = r->mass * (u[j] + wr[j]) + (j == 0 ? r->bal_m * d->y[r->bal_y + 1] : 0.0);
    for (int j = 0; j < 3; j++)
      p[j] = rot[3 * j] * pb[0] + rot[3 * j + 1] * pb[1] + rot[3 * j + 2] * pb[2];
    if (!k) memcpy(p0, p, sizeof p);
    for (int j = 0; j < 3; j++)
      worst_p = fmax(worst_p, fabs(p[j] - p0[j]));
    pscale = fmax(pscale, r->bal_m * fabs(d->y[r->bal_y + 1]));
    moved = fmax(moved, fabs(d->y[3 * r->node]));
  }
  print_message("no gravity, no air: momentum conserved to %.3g kg m/s over 40 s (the air's "
                "momentum up to %.4g kg m/s); O moved up to %.3g m\n",
                worst_p, pscale, moved);
  assert_true(worst_p <= TOL_MOMENTUM_REL * pscale);
  assert_true(moved > 1e-3); /* the body does recoil */
  support_release(m, d);
}

/* The LAR streamlined body on one tether in a steady wind: the statics with the ballonet's
 * static shift, against the dynamic steady state from a start with the air at rest in its
 * level position (s = 0). */
static void test_statics_vs_dynamic(void **state) {
  (void)state;
  sim_system_def def;
  sim_point_def pts[2];
  sim_line_def line;
  sim_rigid_def rd;
  tm_lar_tethered(&def, pts, &line, &rd, 8.0);
  rd.ballonet.air_fraction = 0.1;
  rd.ballonet.damping_ratio = 0.3;
  sim_model *m;
  sim_data *d;
  support_build(&def, &m, &d);
  sim_statics_config scfg = sim_default_statics_config();
  sim_statics_report srep;
  sim_error err;
  assert_int_equal(sim_statics_solve(m, d, &scfg, &srep, &err), 0);
  const sim_rigid *r = &m->rigids[0];
  double psi, th_s, phi;
  sim_quat_to_euler(d->y + r->y0, &psi, &th_s, &phi);
  const double s_s = d->y[r->bal_y];
  /* the same without the ballonet */
  sim_system_def def2;
  sim_point_def pts2[2];
  sim_line_def line2;
  sim_rigid_def rd2;
  tm_lar_tethered(&def2, pts2, &line2, &rd2, 8.0);
  sim_model *m2;
  sim_data *d2;
  support_build(&def2, &m2, &d2);
  assert_int_equal(sim_statics_solve(m2, d2, &scfg, &srep, &err), 0);
  double th_0;
  sim_quat_to_euler(d2->y + m2->rigids[0].y0, &psi, &th_0, &phi);
  /* dynamic: from the statics with the air put back level, let it settle */
  d->y[r->bal_y] = 0.0;
  d->y[r->bal_y + 1] = 0.0;
  sim_channels *ch = sim_channels_create(m);
  int kb = -1;
  for (int k = 0; k < ch->n; k++)
    if (strcmp(ch->ch[k].name, "aerostat.ballonet_x") == 0) kb = k;
  assert_true(kb >= 0);
  sim_run_config cfg = sim_default_run_config();
  cfg.duration_s = 400.0;
  cfg.dt_s = 0.002;
  cfg.output_dt_s = 1.0;
  double *row = calloc((size_t)ch->n, sizeof(double));
  sim_stats *st = calloc((size_t)ch->n, sizeof(sim_stats));
  sim_run_report rep;
  int rc = sim_run(m, d, ch, &cfg, NULL, row, st, &rep, &err);
  if (rc) print_message("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  double th_d;
  sim_quat_to_euler(d->y + r->y0, &psi, &th_d, &phi);
  const double s_d = d->y[r->bal_y];
  print_message("tethered body in 8 m/s: statics pitch %.4f deg with the ballonet (%.4f deg "
                "without), shift %.4f m; dynamic steady state after 400 s %.4f deg, %.4f m "
                "(channel %.4f m)\n",
                th_s / SIM_DEG, th_0 / SIM_DEG, s_s, th_d / SIM_DEG, s_d, row[kb]);
  assert_near(th_d / SIM_DEG, th_s / SIM_DEG, TOL_STEADY_DEG);
  assert_rel(s_d, s_s, TOL_STEADY_S_REL);
  assert_true(th_s > th_0); /* the air's static shift aft lifts the nose */
  assert_true(s_s < 0.0);
  free(row);
  free(st);
  sim_channels_free(ch);
  support_release(m2, d2);
  support_release(m, d);
}

/* No ballonet: no state, no channel (the models and runs of before). */
static void test_off_unchanged(void **state) {
  (void)state;
  freebody b;
  make_free(&b, 0.0, 0.1, 9.80665, 1);
  sim_model *m;
  sim_data *d;
  support_build(&b.def, &m, &d);
  assert_int_equal(m->n_state, 6 * m->n_free + 7 * m->n_rigid);
  assert_int_equal(m->rigids[0].bal_on, 0);
  sim_channels *ch = sim_channels_create(m);
  for (int k = 0; k < ch->n; k++)
    assert_null(strstr(ch->ch[k].name, "ballonet"));
  sim_channels_free(ch);
  support_release(m, d);
}

static void test_scenario_keys(void **state) {
  (void)state;
  static const struct {
    const char *ballonet, *pointer, *fragment;
  } bad[] = {
      {"{}", "/points/1/body/ballonet", "exactly one of air_fraction"},
      {"{\"air_fraction\": 0.2, \"air_mass_kg\": 100}", "/points/1/body/ballonet", "both"},
      {"{\"air_fraction\": 0.95}", "/points/1/body/ballonet/air_fraction", "<= 0.9"},
      {"{\"air_fraction\": 0.2, \"frequency_hz\": 0.1, \"spring_N_m\": 5}",
       "/points/1/body/ballonet", "at most one"},
      {"{\"air_fraction\": 0.2, \"extent_m\": [10]}", "/points/1/body/ballonet/extent_m",
       "2 numbers"},
      {"{\"air_fraction\": 0.2, \"slosh\": 1}", "/points/1/body/ballonet/slosh", "unknown key"},
  };
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
    support_expect_body_error("api/examples/tcom365-ballonet.json", 1, "ballonet", bad[i].ballonet,
                              bad[i].pointer, bad[i].fragment);
}

/* The example: its statics, a short run, the channel and the pressure height margin. */
static void test_example(void **state) {
  (void)state;
  cJSON *doc = support_load_json("api/examples/tcom365-ballonet.json");
  cJSON_ReplaceItemInObject(cJSON_GetObjectItem(doc, "simulation"), "duration_s",
                            cJSON_CreateNumber(60));
  api_scenario *sc = support_parse_doc(doc);
  cJSON *sum = NULL;
  sim_error err;
  int rc = api_run(sc, NULL, &sum, &err);
  if (rc) print_message("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  const cJSON *ch = cJSON_GetObjectItem(sum, "channels");
  const cJSON *bx = cJSON_GetObjectItem(ch, "aerostat.ballonet_x");
  assert_non_null(bx);
  const cJSON *ph = cJSON_GetObjectItem(cJSON_GetObjectItem(sum, "safety"), "pressure_height");
  assert_non_null(ph);
  print_message("tcom365-ballonet (60 s): ballonet_x %.3f..%.3f m; pressure height %.0f m, "
                "highest %.0f m, margin %.0f m\n",
                cJSON_GetObjectItem(bx, "min")->valuedouble,
                cJSON_GetObjectItem(bx, "max")->valuedouble,
                cJSON_GetObjectItem(ph, "pressure_height_m")->valuedouble,
                cJSON_GetObjectItem(ph, "max_altitude_m")->valuedouble,
                cJSON_GetObjectItem(ph, "margin_m")->valuedouble);
  assert_true(cJSON_GetObjectItem(ph, "margin_m")->valuedouble > 1000.0);
  cJSON_Delete(sum);
  api_scenario_free(sc);
  cJSON_Delete(doc);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_geometry),      cmocka_unit_test(test_pitch_period_and_damping),
      cmocka_unit_test(test_conservation),  cmocka_unit_test(test_statics_vs_dynamic),
      cmocka_unit_test(test_off_unchanged), cmocka_unit_test(test_scenario_keys),
      cmocka_unit_test(test_example),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
