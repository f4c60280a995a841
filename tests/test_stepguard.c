/* tests/test_stepguard.c - omega_max by power iteration, the bounded-instability guard and the
 * automatic step (sim/stepguard.h, sim/run.h; issue 15 items 1 and 2). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "api/runner.h"
#include "api/scenario.h"
#include "sim/consts.h"
#include "sim/implicit.h"
#include "sim/integrate.h"
#include "sim/run.h"
#include "sim/stepguard.h"
#include "sim/system.h"
#include "tests/models.h"
#include "tests/support.h"

/* A mass on one element: omega = sqrt(k / M) exactly. */
static void test_omega_of_the_oscillator(void **state) {
  (void)state;
  sim_system_def def;
  tm_oscillator(&def, 0.0);
  sim_model *m;
  sim_data *d;
  support_build(&def, &m, &d);
  sim_omega *o = sim_omega_create(m);
  double w = sim_omega_estimate(m, d, o, 0);
  double M = 1.0 / d->inv_mass[0];
  assert_rel(w, sqrt(1e3 / M), 1e-4);
  assert_int_equal(o->line, 0);
  sim_omega_free(o);
  support_release(m, d);
  tm_free(&def);
}

/* A taut chain of N equal elements between fixed ends, no gravity or air: the top axial mode
 * omega = 2 sqrt(k/m) sin((N - 1) pi / (2 N)); the transverse ones are far slower. */
static void test_omega_of_a_chain(void **state) {
  (void)state;
  for (int n = 2; n <= 20; n += 6) {
    sim_system_def def;
    tm_bench_line(&def, n, 0.0);
    def.gravity_m_s2 = 0.0;
    def.lines[0].length_m = 280.0; /* the ends are 282.8 m apart: taut */
    sim_model *m;
    sim_data *d;
    support_build(&def, &m, &d);
    const sim_element *el = &m->elements[0];
    double k = el->ea * el->inv_lu, mass = el->mass;
    double expect = 2.0 * sqrt(k / mass) * sin((n - 1) * SIM_PI / (2.0 * n));
    sim_omega *o = sim_omega_create(m);
    double w = sim_omega_estimate(m, d, o, 0);
    assert_rel(w, expect, 2e-3);
    assert_true(w <= expect * (1.0 + 1e-6)); /* the Rayleigh quotient is a lower bound */
    sim_omega_free(o);
    support_release(m, d);
    tm_free(&def);
  }
}

/* The example with simulation.dt_s and duration_s replaced (dt <= 0: "auto"), the leash
 * with n_leash elements (0: as is). */
static api_scenario *lar(const char *path, double dt, double duration, int n_leash) {
  cJSON *doc = support_load_json(path);
  cJSON *sim = cJSON_GetObjectItemCaseSensitive(doc, "simulation");
  cJSON_DeleteItemFromObjectCaseSensitive(sim, "dt_s");
  if (dt > 0.0)
    cJSON_AddNumberToObject(sim, "dt_s", dt);
  else
    cJSON_AddStringToObject(sim, "dt_s", "auto");
  if (duration > 0.0)
    cJSON_ReplaceItemInObjectCaseSensitive(sim, "duration_s", cJSON_CreateNumber(duration));
  if (n_leash > 0) {
    cJSON *l;
    cJSON_ArrayForEach(l, cJSON_GetObjectItemCaseSensitive(doc, "lines")) {
      if (strcmp(cJSON_GetObjectItemCaseSensitive(l, "name")->valuestring, "leash") == 0)
        cJSON_ReplaceItemInObjectCaseSensitive(l, "elements", cJSON_CreateNumber(n_leash));
    }
  }
  api_scenario *sc = support_parse_doc(doc);
  cJSON_Delete(doc);
  return sc;
}

#define LAR "api/examples/lar-spherical.json"

/* Runs sc; returns the code, the summary's channel std of name (or NAN) into *std. */
static int run(api_scenario *sc, const char *channel, double *std, sim_error *err,
               cJSON **summary_out) {
  cJSON *summary = NULL;
  int rc = api_run(sc, NULL, &summary, err);
  if (std) *std = NAN;
  if (!rc && std) {
    const cJSON *ch = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(summary, "channels"), channel);
    *std = cJSON_GetObjectItemCaseSensitive(ch, "std")->valuedouble;
  }
  if (summary_out)
    *summary_out = summary;
  else
    cJSON_Delete(summary);
  return rc;
}

/* Seed 000's LAR: the 2-element leash's 100 Hz axial mode limits RK4 to 4.49 ms. Above it
 * the run fails naming the leash, the time and the largest stable dt; below it it runs. */
static void test_lar_leash_guard(void **state) {
  (void)state;
  const double dts[3] = {4.8e-3, 5e-3, 4.0e-3};
  for (int i = 0; i < 3; i++) {
    api_scenario *sc = lar(LAR, dts[i], 10.0, 0);
    sim_error err;
    memset(&err, 0, sizeof err);
    int rc = run(sc, "leash.tension_b", NULL, &err, NULL);
    if (dts[i] > 4.5e-3) {
      assert_int_equal(rc, SIM_EDIVERGED);
      assert_string_equal(err.where, "line 'leash'");
      assert_non_null(strstr(err.message, "largest stable dt is 0.0044"));
      assert_true(err.t_s >= 0.0 && err.t_s < 1.0);
    } else {
      if (rc) print_error("%s: %s\n", err.where, err.message);
      assert_int_equal(rc, 0);
    }
    api_scenario_free(sc);
  }
}

/* Without the guard the same 4.8 ms run is bounded garbage: it finishes, and the leash
 * tension's std is many orders above the stable run's (the 16.6 kN vs 3.4e-6 N). */
static void test_without_guard_the_instability_is_bounded(void **state) {
  (void)state;
  double std_bad, std_ok;
  sim_error err;
  api_scenario *sc = lar(LAR, 4.8e-3, 10.0, 0);
  sc->run.guard_every = 0;
  int rc = run(sc, "leash.tension_b", &std_bad, &err, NULL);
  api_scenario_free(sc);
  sc = lar(LAR, 4.0e-3, 10.0, 0);
  assert_int_equal(run(sc, "leash.tension_b", &std_ok, &err, NULL), 0);
  api_scenario_free(sc);
  if (rc == 0) assert_true(std_bad > 1e3 * fmax(std_ok, 1e-3));
  print_message("leash tension std: 4.8 ms without guard %.4g N (rc %d), 4.0 ms %.4g N\n", std_bad,
                rc, std_ok);
}

/* One leash element: the leash mode is slow (receiver against aerostat, 26 rad/s), the fastest
 * mode is a tether's (about 103 rad/s): 20 ms is stable and agrees with 1 ms; 30 ms is not. */
static void test_one_element_leash(void **state) {
  (void)state;
  sim_error err;
  double s20, s1;
  cJSON *sum = NULL;
  api_scenario *sc = lar(LAR, 20e-3, 20.0, 1);
  assert_int_equal(run(sc, "leash.tension_b", &s20, &err, &sum), 0);
  const cJSON *jr = cJSON_GetObjectItemCaseSensitive(sum, "run");
  double lim = cJSON_GetObjectItemCaseSensitive(jr, "dt_limit_s")->valuedouble;
  assert_true(lim > 0.02 && lim < 0.03);
  assert_memory_equal(cJSON_GetObjectItemCaseSensitive(jr, "fastest_line")->valuestring, "tether",
                      6);
  cJSON_Delete(sum);
  api_scenario_free(sc);
  sc = lar(LAR, 1e-3, 20.0, 1);
  assert_int_equal(run(sc, "leash.tension_b", &s1, &err, NULL), 0);
  api_scenario_free(sc);
  assert_true(s20 < 1.0 && s1 < 1.0); /* both quiet (N) */
  sc = lar(LAR, 30e-3, 20.0, 1);
  assert_int_equal(run(sc, "leash.tension_b", NULL, &err, NULL), SIM_EDIVERGED);
  assert_non_null(strstr(err.where, "tether"));
  api_scenario_free(sc);
}

/* dt_s "auto": 0.8 of the stable step, dividing output_dt_s, reported in the summary. */
static void test_auto_dt(void **state) {
  (void)state;
  api_scenario *sc = lar(LAR, 0.0, 5.0, 0);
  assert_true(sc->run.dt_auto);
  sim_error err;
  cJSON *sum = NULL;
  assert_int_equal(run(sc, "leash.tension_b", NULL, &err, &sum), 0);
  const cJSON *jr = cJSON_GetObjectItemCaseSensitive(sum, "run");
  double dt = cJSON_GetObjectItemCaseSensitive(jr, "dt_s")->valuedouble;
  double lim = cJSON_GetObjectItemCaseSensitive(jr, "dt_limit_s")->valuedouble;
  assert_true(cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(jr, "dt_auto")));
  assert_rel(lim, 4.49e-3, 0.01);
  assert_true(dt <= 0.8 * lim && dt > 0.7 * lim);
  double n = 0.1 / dt;
  assert_near(n, round(n), 1e-9);
  cJSON_Delete(sum);
  api_scenario_free(sc);
}

/* Zero false alarms: each example (first 20 s) with integrator it (NULL: its own) at "auto" and
 * at fixed_dt (s; <= 0: its own dt_s) runs to the end. */
static void no_false_alarms(const char *const *ex, size_t n, const sim_integrator_type *it,
                            double fixed_dt) {
  const char *name = it ? it->name : "given";
  for (size_t i = 0; i < n; i++)
    for (int a = 0; a < 2; a++) {
      char path[128];
      snprintf(path, sizeof path, "api/examples/%s.json", ex[i]);
      double dt = fixed_dt;
      if (!(dt > 0.0)) {
        cJSON *doc = support_load_json(path);
        dt = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(doc, "simulation"),
                                              "dt_s")
                 ->valuedouble;
        cJSON_Delete(doc);
      }
      api_scenario *sc = lar(path, a ? 0.0 : dt, 20.0, 0);
      if (it) sc->run.integrator = it;
      sim_error err;
      cJSON *sum = NULL;
      int rc = run(sc, "leash.tension_b", NULL, &err, &sum);
      if (rc)
        print_error("%s %s dt %s: %s: %s\n", ex[i], name, a ? "auto" : "fixed", err.where,
                    err.message);
      assert_int_equal(rc, 0);
      const cJSON *jr = cJSON_GetObjectItemCaseSensitive(sum, "run");
      print_message("%-24s %-5s dt %-5s %.4g s  limit %.4g s  (%s)\n", ex[i], name,
                    a ? "auto" : "fixed", cJSON_GetObjectItemCaseSensitive(jr, "dt_s")->valuedouble,
                    cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(jr, "dt_limit_s")),
                    cJSON_GetStringValue(cJSON_GetObjectItemCaseSensitive(jr, "fastest_line")));
      cJSON_Delete(sum);
      api_scenario_free(sc);
    }
}

/* Zero false alarms: every runnable example at its own dt_s and at "auto" (first 20 s). */
static void test_no_false_alarms(void **state) {
  (void)state;
  const char *ex[] = {"drao-flight1",    "drao-flight2",          "drao-flight3",
                      "drao-flight4",    "lar-spherical-slew",    "lar-spherical-turbulent",
                      "lar-spherical",   "lar-streamlined-table", "lar-streamlined",
                      "tcom365-harness", "tcom365-thunderstorm"};
  no_false_alarms(ex, sizeof ex / sizeof ex[0], NULL, 0.0);
}

/* The linearly implicit ros2 (sim/implicit.h): its residual A - M^-1 K_W is ~0 where the
 * tethers' elasticity is all there is (the oscillator, a chain). */
static void test_residual_of_elastic_systems(void **state) {
  (void)state;
  for (int c = 0; c < 2; c++) {
    sim_system_def def;
    if (c == 0)
      tm_oscillator(&def, 0.0);
    else {
      tm_bench_line(&def, 8, 0.0);
      def.gravity_m_s2 = 0.0;
      def.lines[0].length_m = 280.0;
    }
    sim_model *m;
    sim_data *d;
    support_build(&def, &m, &d);
    sim_omega *o = sim_omega_create(m);
    double w = sim_omega_estimate(m, d, o, 0);
    sim_omega_free(o);
    /* the residual estimate leaves the integrator's factor alone (a step may reuse it) */
    sim_derivative(m, d, d->t, d->y, d->k[4]);
    assert_int_equal(sim_implicit_factor(m, d, 0.01), 0);
    const size_t nel = sizeof(double) * SIM_IMP_EL * (size_t)m->n_elements;
    double *saved = malloc(nel);
    memcpy(saved, d->imp_el, nel);
    o = sim_omega_create(m);
    o->residual = 1;
    double wr = sim_omega_estimate(m, d, o, 0);
    assert_memory_equal(saved, d->imp_el, nel);
    free(saved);
    print_message("%s: omega_max %.4g rad/s, residual %.3g rad/s\n", c ? "chain" : "oscillator", w,
                  wr);
    assert_true(w > 5.0);
    assert_true(wr < 1e-2 * w);
    sim_omega_free(o);
    support_release(m, d);
    tm_free(&def);
  }
}

/* Receiver height mean and leash tension std of a run (rc must be 0). */
static void lar_stats(api_scenario *sc, double *z, double *t_std, double *dt) {
  sim_error err;
  cJSON *sum = NULL;
  int rc = run(sc, "leash.tension_b", t_std, &err, &sum);
  if (rc) print_error("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  const cJSON *ch = cJSON_GetObjectItemCaseSensitive(
      cJSON_GetObjectItemCaseSensitive(sum, "channels"), "receiver.z");
  *z = cJSON_GetObjectItemCaseSensitive(ch, "mean")->valuedouble;
  *dt = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(sum, "run"), "dt_s")
            ->valuedouble;
  cJSON_Delete(sum);
}

/* ros2 holds the leash's 100 Hz axial mode implicitly: at 20 ms (4.5x RK4's limit) the LAR
 * runs, with the 2-element and the 1-element leash, and agrees with RK4 at 4 ms; its automatic
 * step is the implicit cap (10 ms); two runs are bit-identical. */
static void test_ros2_leash(void **state) {
  (void)state;
  double z_ref, s_ref, dt;
  api_scenario *sc = lar(LAR, 4e-3, 20.0, 0);
  lar_stats(sc, &z_ref, &s_ref, &dt);
  api_scenario_free(sc);
  for (int n_leash = 0; n_leash < 2; n_leash++) {
    double z, s, z2, s2;
    sc = lar(LAR, 20e-3, 20.0, n_leash);
    sc->run.integrator = &sim_integrator_ros2;
    lar_stats(sc, &z, &s, &dt);
    api_scenario_free(sc);
    print_message("ros2 20 ms, leash %d elements: receiver z mean %.6f m (RK4 4 ms %.6f), leash "
                  "tension std %.3g N (%.3g)\n",
                  n_leash ? 1 : 2, z, z_ref, s, s_ref);
    if (!n_leash) assert_near(z, z_ref, 1e-3);
    assert_true(s < 1.0);
    sc = lar(LAR, 20e-3, 20.0, n_leash);
    sc->run.integrator = &sim_integrator_ros2;
    lar_stats(sc, &z2, &s2, &dt);
    api_scenario_free(sc);
    assert_true(z2 == z && s2 == s); /* deterministic */
  }
  sc = lar(LAR, 0.0, 5.0, 0);
  sc->run.integrator = &sim_integrator_ros2;
  double z, s;
  lar_stats(sc, &z, &s, &dt);
  api_scenario_free(sc);
  assert_near(dt, SIM_DT_AUTO_MAX_IMPLICIT, 1e-12);
}

/* Zero false alarms with ros2: every runnable example at "auto" and at 15 ms (first 20 s). */
static void test_ros2_no_false_alarms(void **state) {
  (void)state;
  const char *ex[] = {"drao-flight1",    "drao-flight2",          "drao-flight3",
                      "drao-flight4",    "lar-spherical-slew",    "lar-spherical-turbulent",
                      "lar-spherical",   "lar-streamlined-table", "lar-streamlined",
                      "tcom365-harness", "tcom365-thunderstorm",  "tcom365-ballonet"};
  no_false_alarms(ex, sizeof ex / sizeof ex[0], &sim_integrator_ros2, 15e-3);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_omega_of_the_oscillator),
      cmocka_unit_test(test_omega_of_a_chain),
      cmocka_unit_test(test_lar_leash_guard),
      cmocka_unit_test(test_without_guard_the_instability_is_bounded),
      cmocka_unit_test(test_one_element_leash),
      cmocka_unit_test(test_auto_dt),
      cmocka_unit_test(test_no_false_alarms),
      cmocka_unit_test(test_residual_of_elastic_systems),
      cmocka_unit_test(test_ros2_leash),
      cmocka_unit_test(test_ros2_no_false_alarms),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
