/* tests/test_safety.c - the result's safety block (api/safety.h): factor of safety against the
 * recorded tensions, its warning and the fail-the-run option, ground clearance of tethers and
 * bodies against the recorded heights, winch saturation, the thresholds' validation. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/runner.h"
#include "api/scenario.h"
#include "tests/support.h"

/* A spherical aerostat (2 kN gross lift, 100 kg, 5 m) on 200 m of tether in a 6 m/s wind,
 * with the tether's breaking load and a safety section given (text). */
static char *balloon(double load_N, const char *safety) {
  char *t = malloc(4096);
  snprintf(t, 4096,
           "{\"name\": \"safety-balloon\", \"environment\": {\"wind\": {\"profile\": "
           "\"constant\", \"speed_m_s\": 6}},"
           " \"points\": [{\"name\": \"anchor\", \"kind\": \"fixed\", \"position_m\": [0, 0, 0]},"
           " {\"name\": \"aerostat\", \"kind\": \"free\", \"role\": \"aerostat\", \"position_m\": "
           "[0, 0, 200], \"mass_kg\": 100, \"body\": {\"diameter_m\": 5, \"drag\": \"constant\", "
           "\"cd\": 0.5, \"lift_N\": 2000}}],"
           " \"lines\": [{\"name\": \"tether\", \"from\": \"anchor\", \"to\": \"aerostat\", "
           "\"length_m\": 200, \"elements\": 10, \"breaking_load_N\": %.17g}],"
           " \"simulation\": {\"duration_s\": 30, \"dt_s\": 0.002, \"output_dt_s\": 0.1}%s%s}",
           load_N, safety ? ", \"safety\": " : "", safety ? safety : "");
  return t;
}

static int run_text(const char *text, cJSON **sum, sim_error *err) {
  api_scenario *sc = NULL;
  api_errors e;
  int rc = api_scenario_parse(text, strlen(text), &sc, &e);
  for (int i = 0; rc && i < e.n; i++)
    print_message("%s: %s\n", e.items[i].pointer, e.items[i].message);
  assert_int_equal(rc, 0);
  rc = api_run(sc, NULL, sum, err);
  api_scenario_free(sc);
  return rc;
}

static double num(const cJSON *o, const char *k) {
  const cJSON *v = cJSON_GetObjectItem(o, k);
  assert_true(cJSON_IsNumber(v));
  return v->valuedouble;
}

static const cJSON *find_warning(const cJSON *sum, const char *code) {
  const cJSON *w;
  cJSON_ArrayForEach(
      w,
      cJSON_GetObjectItem(sum, "warnings")) if (strcmp(cJSON_GetObjectItem(w, "code")->valuestring,
                                                       code) == 0) return w;
  return NULL;
}

/* The largest of the line's recorded tensions (end tensions and element tensions), from the
 * channel statistics (no turbulence: the statistics count from t = 0). */
static double line_max(const cJSON *sum, const char *line) {
  const cJSON *ch = cJSON_GetObjectItem(sum, "channels"), *c;
  double mx = 0.0;
  size_t n = strlen(line);
  cJSON_ArrayForEach(c, ch) {
    const char *k = c->string;
    if (strncmp(k, line, n) || k[n] != '.') continue;
    if (strstr(k, ".tension")) mx = fmax(mx, num(c, "max"));
  }
  return mx;
}

static void test_factor_of_safety(void **state) {
  (void)state;
  const double load = 6000.0;
  char *text = balloon(load, NULL);
  cJSON *sum = NULL;
  sim_error err;
  assert_int_equal(run_text(text, &sum, &err), 0);
  const cJSON *sf = cJSON_GetObjectItem(sum, "safety");
  assert_non_null(sf);
  const cJSON *tl = cJSON_GetObjectItem(cJSON_GetObjectItem(sf, "lines"), "tether");
  const double tmax = line_max(sum, "tether"), fos = num(tl, "min_factor_of_safety");
  print_message("tether: max tension %.2f N (channels %.2f N) at %.1f s, FoS %.4f = %.0f / %.2f\n",
                num(tl, "max_tension_N"), tmax, num(tl, "t_max_tension_s"), fos, load, tmax);
  assert_near(num(tl, "max_tension_N"), tmax, 1e-9 * tmax);
  assert_near(fos, load / tmax, 1e-12);
  assert_near(num(sf, "min_factor_of_safety"), fos, 0.0);
  assert_true(fos > 2.0); /* no warning at the default threshold */
  assert_null(find_warning(sum, "fos-low"));
  assert_string_equal(cJSON_GetObjectItem(sf, "status")->valuestring, "ok");
  cJSON_Delete(sum);
  free(text);

  /* a higher threshold warns, once, naming the line */
  char thr[64];
  snprintf(thr, sizeof thr, "{\"fos_warn\": %.6g}", fos * 1.5);
  text = balloon(load, thr);
  assert_int_equal(run_text(text, &sum, &err), 0);
  const cJSON *w = find_warning(sum, "fos-low");
  assert_non_null(w);
  assert_string_equal(cJSON_GetObjectItem(w, "line")->valuestring, "tether");
  assert_true(num(w, "count") >= 1);
  sf = cJSON_GetObjectItem(sum, "safety");
  assert_string_equal(cJSON_GetObjectItem(sf, "status")->valuestring, "warning");
  cJSON_Delete(sum);
  free(text);

  /* fos_fail above the run's FoS: the run fails at the first sample below it */
  snprintf(thr, sizeof thr, "{\"fos_fail\": %.6g}", fos * 1.2);
  text = balloon(load, thr);
  sum = NULL;
  int rc = run_text(text, &sum, &err);
  print_message("fos_fail %.4g: rc %d at t = %.2f s in %s: %s\n", fos * 1.2, rc, err.t_s, err.where,
                err.message);
  assert_true(rc < 0);
  assert_null(sum);
  assert_string_equal(err.where, "line 'tether'");
  assert_non_null(strstr(err.message, "factor of safety"));
  free(text);
}

static void test_ground_clearance(void **state) {
  (void)state;
  /* the tether sags below 150 m near the anchor (its nodes start on the straight line from
     the ground): a clearance limit of 150 m warns about the tether; the body's bottom is
     z - d/2 */
  char *text = balloon(1e6, "{\"clearance_m\": 150}");
  cJSON *sum = NULL;
  sim_error err;
  assert_int_equal(run_text(text, &sum, &err), 0);
  const cJSON *cl = cJSON_GetObjectItem(cJSON_GetObjectItem(sum, "safety"), "clearance");
  const cJSON *te = cJSON_GetObjectItem(cl, "tethers"), *bo = cJSON_GetObjectItem(cl, "bodies");
  const cJSON *ch = cJSON_GetObjectItem(sum, "channels");
  double zmin = INFINITY;
  for (int k = 1; k < 10; k++) {
    char name[32];
    snprintf(name, sizeof name, "tether.n%d.z", k);
    zmin = fmin(zmin, num(cJSON_GetObjectItem(ch, name), "min"));
  }
  const double zb = num(cJSON_GetObjectItem(ch, "aerostat.z"), "min") - 2.5;
  print_message("clearance: tethers %.3f m (%s; channels %.3f m), body %.3f m (channels - d/2: "
                "%.3f m)\n",
                num(te, "min_m"), cJSON_GetObjectItem(te, "where")->valuestring, zmin,
                num(bo, "min_m"), zb);
  assert_near(num(te, "min_m"), zmin, 0.0);
  assert_near(num(bo, "min_m"), zb, 1e-9);
  assert_near(num(cl, "min_m"), fmin(zmin, zb), 0.0);
  const cJSON *w = find_warning(sum, "ground-clearance");
  assert_non_null(w);
  assert_string_equal(cJSON_GetObjectItem(w, "line")->valuestring, "tether");
  cJSON_Delete(sum);
  free(text);
}

static void test_winch_saturation(void **state) {
  (void)state;
  cJSON *doc = support_load_json("api/examples/lar-spherical.json");
  cJSON *sim = cJSON_GetObjectItem(doc, "simulation");
  cJSON_ReplaceItemInObject(sim, "duration_s", cJSON_CreateNumber(20));
  cJSON_ReplaceItemInObject(sim, "dt_s", cJSON_CreateNumber(0.002));
  cJSON *ctl = cJSON_GetObjectItem(doc, "control");
  /* a target off the zenith and slow winches: they run at their speed limit */
  cJSON *tg = cJSON_GetObjectItem(ctl, "target");
  cJSON_ReplaceItemInObject(tg, "zenith_deg", cJSON_CreateNumber(20));
  cJSON_ReplaceItemInObject(ctl, "lengths_from_target", cJSON_CreateFalse());
  cJSON *w;
  cJSON_ArrayForEach(w, cJSON_GetObjectItem(ctl, "winches"))
      cJSON_ReplaceItemInObject(w, "max_speed_m_s", cJSON_CreateNumber(0.05));
  char *text = cJSON_PrintUnformatted(doc);
  cJSON *sum = NULL;
  sim_error err;
  assert_int_equal(run_text(text, &sum, &err), 0);
  const cJSON *jw = cJSON_GetObjectItem(cJSON_GetObjectItem(sum, "safety"), "winches");
  const cJSON *cw = cJSON_GetObjectItem(cJSON_GetObjectItem(sum, "control"), "winches");
  double worst = 0.0;
  const cJSON *x;
  cJSON_ArrayForEach(x, jw) {
    const double f = num(x, "saturation_fraction");
    const double upd = num(cJSON_GetObjectItem(sum, "control"), "control_updates");
    assert_near(f, num(cJSON_GetObjectItem(cw, x->string), "saturated_updates") / upd, 1e-15);
    worst = fmax(worst, f);
  }
  print_message("winch saturation: worst fraction %.3f\n", worst);
  assert_true(worst > 0.05);
  assert_non_null(find_warning(sum, "winch-saturation"));
  cJSON_Delete(sum);
  free(text);
  cJSON_Delete(doc);
}

static void test_thresholds_validated(void **state) {
  (void)state;
  const char *bad[][2] = {{"{\"fos_warn\": -1}", "/safety/fos_warn"},
                          {"{\"fos_fail\": 0}", "/safety/fos_fail"},
                          {"{\"saturation_fraction\": 2}", "/safety/saturation_fraction"},
                          {"{\"clearance\": 1}", "/safety/clearance"},
                          {"[]", "/safety"}};
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    char *text = balloon(1e5, bad[i][0]);
    api_scenario *sc = NULL;
    api_errors e;
    assert_int_equal(api_scenario_parse(text, strlen(text), &sc, &e), -1);
    assert_true(e.n >= 1);
    print_message("    %s: %s\n", e.items[0].pointer, e.items[0].message);
    assert_string_equal(e.items[0].pointer, bad[i][1]);
    free(text);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_factor_of_safety),
      cmocka_unit_test(test_ground_clearance),
      cmocka_unit_test(test_winch_saturation),
      cmocka_unit_test(test_thresholds_validated),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
