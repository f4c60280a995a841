/* tests/test_batch.c - batches (api/batch.c, api/batch_exec.c, render/chart.c): definitions and
 * their errors, sweeps equal to single runs bit for bit, reproducible Monte Carlo, the
 * Nelder-Mead search on a synthetic objective, tables, statistics and the heat map's pixels. */
#include <math.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include "api/batch.h"
#include "api/batch_exec.h"
#include "api/numtext.h"
#include "api/runner.h"
#include "render/chart.h"
#include "tests/support.h"

/* A balloon on one 100 m tether in a 5 m/s wind with von Karman turbulence: a second's
 * simulation is enough to differ between seeds. */
#define BALLOON                                                                                    \
  SUPPORT_BALLOON_HEAD                                                                             \
  "\"simulation\":{\"duration_s\":1,\"dt_s\":0.002,\"output_dt_s\":0.1,"                           \
  "\"initial\":\"as_given\"}}"

static api_batch *parse_ok(const char *text) {
  api_batch *b = NULL;
  api_errors *e = calloc(1, sizeof *e);
  int rc = api_batch_parse(text, strlen(text), "api/examples", 0, &b, e);
  for (int i = 0; rc && i < e->n; i++)
    fprintf(stderr, "  %s: %s\n", e->items[i].pointer, e->items[i].message);
  free(e);
  assert_int_equal(rc, 0);
  return b;
}

/* The errors of an invalid definition (caller frees). */
static api_errors *parse_bad(const char *text, int max_runs) {
  api_batch *b = NULL;
  api_errors *e = calloc(1, sizeof *e);
  int rc = api_batch_parse(text, strlen(text), "api/examples", max_runs, &b, e);
  if (rc == 0) fprintf(stderr, "valid, unexpectedly: %s\n", text);
  assert_int_equal(rc, -1);
  assert_null(b);
  assert_true(e->n >= 1);
  return e;
}

static int has_error(const api_errors *e, const char *pointer, const char *needle) {
  for (int i = 0; i < e->n; i++)
    if (strcmp(e->items[i].pointer, pointer) == 0 && strstr(e->items[i].message, needle)) return 1;
  for (int i = 0; i < e->n; i++)
    fprintf(stderr, "  got %s: %s\n", e->items[i].pointer, e->items[i].message);
  return 0;
}

static const char sweep_2x3[] =
    "{\"name\":\"s\",\"base\":{\"scenario\":" BALLOON "},"
    "\"sweep\":{\"axes\":[{\"name\":\"len\",\"pointer\":\"/lines/0/length_m\",\"values\":[90,110]},"
    "{\"name\":\"u\",\"pointer\":\"/environment/wind/speed_m_s\",\"from\":4,\"to\":8,"
    "\"count\":3}]},"
    "\"metrics\":[\"channels.balloon.x.max\",\"channels.balloon.z.std\",\"tension_max.tether\","
    "\"/channels/tether.tension_a/mean\"]}";

static void test_expansion_and_pointers(void **state) {
  (void)state;
  api_batch *b = parse_ok(sweep_2x3);
  assert_int_equal(b->kind, API_BATCH_SWEEP);
  assert_int_equal(b->n_cells, 6);
  assert_int_equal(b->n_runs, 6);
  assert_int_equal(b->axes[1].n, 3);
  assert_near(cJSON_GetArrayItem(b->axes[1].values, 1)->valuedouble, 6.0, 0);
  api_batch_plan_info plan;
  api_batch_result res[6] = {0};
  assert_int_equal(api_batch_plan(b, res, 6, &plan), 0);
  assert_int_equal(plan.planned, 6);
  /* row-major, last axis fastest: run 4 = length 110, speed 6 */
  cJSON *doc = api_batch_scenario(b, &plan, 4, NULL);
  assert_near(api_json_pointer_get(doc, "/lines/0/length_m")->valuedouble, 110, 0);
  assert_near(api_json_pointer_get(doc, "/environment/wind/speed_m_s")->valuedouble, 6, 0);
  assert_near(api_json_pointer_get(doc, "/seed")->valuedouble, 3, 0); /* the base's seed */
  cJSON_Delete(doc);
  api_batch_plan_clear(&plan);
  api_batch_free(b);
  /* ranges with step include the end; zipped axes go in step */
  b = parse_ok("{\"base\":{\"scenario\":" BALLOON "},\"sweep\":{\"combine\":\"zip\",\"axes\":["
               "{\"pointer\":\"/environment/wind/direction_deg\",\"from\":0,\"to\":330,"
               "\"step\":30},{\"pointer\":\"/lines/0/length_m\",\"from\":50,\"to\":160,"
               "\"step\":10}]}}");
  assert_int_equal(b->axes[0].n, 12);
  assert_int_equal(b->n_cells, 12);
  assert_near(cJSON_GetArrayItem(b->axes[0].values, 11)->valuedouble, 330, 0);
  api_batch_free(b);
  /* ~1 and ~0 escapes: a member with a slash */
  cJSON *o = cJSON_Parse("{\"a/b\":{\"~c\":[1,2]}}");
  char why[256];
  assert_int_equal(api_json_pointer_set(o, "/a~1b/~0c/1", cJSON_CreateNumber(7), why, 256), 0);
  assert_near(api_json_pointer_get(o, "/a~1b/~0c/1")->valuedouble, 7, 0);
  assert_int_equal(api_json_pointer_set(o, "/a~1b/~0c/2", cJSON_CreateNumber(7), why, 256), -1);
  assert_non_null(strstr(why, "has 2 items"));
  cJSON_Delete(o);
}

static void test_invalid_axes_name_the_pointer(void **state) {
  (void)state;
  /* a pointer that does not resolve */
  api_errors *e = parse_bad("{\"base\":{\"scenario\":" BALLOON "},\"sweep\":{\"axes\":["
                            "{\"name\":\"w\",\"pointer\":\"/environment/wnd/speed_m_s\","
                            "\"values\":[1,2]}]}}",
                            0);
  assert_true(has_error(e, "/sweep/axes/0/pointer", "no member 'wnd'"));
  free(e);
  /* a value out of the scenario's bounds: the axis value and the scenario pointer */
  e = parse_bad("{\"base\":{\"scenario\":" BALLOON "},\"sweep\":{\"axes\":["
                "{\"name\":\"len\",\"pointer\":\"/lines/0/length_m\",\"values\":[10,-5]}]}}",
                0);
  assert_true(has_error(e, "/sweep/axes/0/values/1", "/lines/0/length_m"));
  assert_true(has_error(e, "/sweep/axes/0/values/1", "axis 'len'"));
  free(e);
  /* the product of the axes is checked against the limit first */
  e = parse_bad("{\"base\":{\"scenario\":" BALLOON "},\"sweep\":{\"axes\":["
                "{\"pointer\":\"/seed\",\"from\":0,\"to\":999,\"step\":1},"
                "{\"pointer\":\"/lines/0/length_m\",\"from\":1,\"to\":1000,\"count\":1000},"
                "{\"pointer\":\"/environment/wind/speed_m_s\",\"from\":1,\"to\":2,"
                "\"count\":1000}]}}",
                100000);
  assert_true(has_error(e, "/sweep/axes", "1000000000 cells"));
  free(e);
  e = parse_bad("{\"base\":{\"scenario\":" BALLOON "},\"sweep\":{\"axes\":["
                "{\"pointer\":\"/seed\",\"values\":[1,2,3]}]},\"monte_carlo\":"
                "{\"realisations\":40}}",
                100);
  assert_true(has_error(e, "/monte_carlo/realisations", "120 runs"));
  free(e);
  /* structure: unknown members, a bad step, an example that does not exist */
  e = parse_bad("{\"base\":{\"example\":\"nope\"},\"sweep\":{\"axes\":[{\"pointer\":\"/seed\","
                "\"from\":0,\"to\":5,\"step\":-1,\"bogus\":1}]}}",
                0);
  assert_true(has_error(e, "/base/example", "no example named 'nope'"));
  assert_true(has_error(e, "/sweep/axes/0/bogus", "unknown member"));
  assert_true(has_error(e, "/sweep/axes/0/step", "nonzero"));
  free(e);
  /* interactions of two valid axes are caught per cell */
  e = parse_bad("{\"base\":{\"scenario\":" BALLOON "},\"sweep\":{\"axes\":["
                "{\"name\":\"dt\",\"pointer\":\"/simulation/dt_s\",\"values\":[0.002,0.05]},"
                "{\"name\":\"out\",\"pointer\":\"/simulation/output_dt_s\",\"values\":[0.1,0.01]}"
                "]}}",
                0);
  assert_true(has_error(e, "/sweep", "cell 3 (dt = 0.05, out = 0.01): /simulation: output_dt_s"));
  free(e);
  /* a search's bounds are checked at the corners */
  e = parse_bad("{\"base\":{\"scenario\":" BALLOON "},\"search\":{\"objective\":"
                "{\"metric\":\"channels.balloon.x.max\"},\"budget_runs\":10,\"parameters\":["
                "{\"name\":\"L\",\"pointer\":\"/lines/0/length_m\",\"min\":-10,\"max\":100}]}}",
                0);
  assert_true(has_error(e, "/search/parameters/0", "L"));
  free(e);
  /* the text itself: strict JSON like a scenario's (no trailing data, no raw control bytes) */
  e = parse_bad("{\"base\":{\"example\":\"lar-spherical\"}} {}", 0);
  assert_true(has_error(e, "", "unexpected data after the JSON value"));
  free(e);
  e = parse_bad("{\"name\":\"a\x01\",\"base\":{\"example\":\"lar-spherical\"}}", 0);
  assert_true(has_error(e, "", "control character inside a string"));
  free(e);
}

/* One row's metric values, from the table JSON. */
static double metric_of(const cJSON *table, int row, const char *m) {
  const cJSON *r = cJSON_GetArrayItem(cJSON_GetObjectItem(table, "rows"), row);
  const cJSON *v = cJSON_GetObjectItem(cJSON_GetObjectItem(r, "metrics"), m);
  assert_true(cJSON_IsNumber(v));
  return v->valuedouble;
}

static void test_sweep_equals_single_runs(void **state) {
  (void)state;
  api_batch *b = parse_ok(sweep_2x3);
  api_batch_outcome o;
  assert_int_equal(api_batch_exec(b, 2, api_batch_run_sim, NULL, NULL, &o), 0);
  assert_int_equal(o.n, 6);
  cJSON *table = api_batch_table(b, &o.plan, o.res, o.n);
  static const double len[2] = {90, 110}, speed[3] = {4, 6, 8};
  for (int i = 0; i < 6; i++) {
    assert_int_equal(o.res[i].state, API_BATCH_SUCCEEDED);
    /* the same scenario by hand, run singly */
    cJSON *doc = cJSON_Parse(BALLOON);
    cJSON *line = cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "lines"), 0);
    cJSON_ReplaceItemInObject(line, "length_m", cJSON_CreateNumber(len[i / 3]));
    cJSON *wind = cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "environment"), "wind");
    cJSON_ReplaceItemInObject(wind, "speed_m_s", cJSON_CreateNumber(speed[i % 3]));
    char *text = cJSON_PrintUnformatted(doc);
    cJSON_Delete(doc);
    api_scenario *sc = NULL;
    api_errors e;
    assert_int_equal(api_scenario_parse(text, strlen(text), &sc, &e), 0);
    free(text);
    cJSON *sum = NULL;
    sim_error err;
    assert_int_equal(api_run(sc, NULL, &sum, &err), 0);
    api_scenario_free(sc);
    for (int m = 0; m < b->n_metrics; m++) {
      double single;
      assert_int_equal(api_batch_metric(sum, b->metrics[m], &single), 0);
      double in_table = metric_of(table, i, b->metrics[m]);
      assert_memory_equal(&single, &in_table, sizeof single); /* bit for bit */
    }
    cJSON_Delete(sum);
  }
  /* the table survives JSON text exactly (cJSON alone may drop the last bit) */
  char *text = api_batch_print(table, 0);
  cJSON *back = cJSON_Parse(text);
  free(text);
  for (int i = 0; i < 6; i++)
    for (int m = 0; m < b->n_metrics; m++) {
      double x = metric_of(table, i, b->metrics[m]), y = metric_of(back, i, b->metrics[m]);
      assert_memory_equal(&x, &y, sizeof x);
    }
  cJSON_Delete(back);
  /* tension_max is the larger end's max */
  double a = 0, bb = 0, t = 0;
  assert_int_equal(api_batch_metric(o.summaries[0], "channels.tether.tension_a.max", &a), 0);
  assert_int_equal(api_batch_metric(o.summaries[0], "channels.tether.tension_b.max", &bb), 0);
  assert_int_equal(api_batch_metric(o.summaries[0], "tension_max.tether", &t), 0);
  assert_true(t == fmax(a, bb) && t > 0);
  /* the CSV has a header and 6 rows, numbers as their shortest round-trip text */
  char *csv = api_batch_table_csv(b, &o.plan, o.res, o.n);
  int lines = 0;
  for (const char *c = csv; *c; c++)
    lines += *c == '\n';
  assert_int_equal(lines, 7);
  assert_non_null(strstr(csv, "run,run_id,state,cell,realisation,len,u,seed,"));
  char want[64];
  api_numtext(metric_of(table, 5, "tension_max.tether"), want);
  assert_non_null(strstr(csv, want));
  free(csv);
  cJSON_Delete(table);
  api_batch_outcome_free(&o);
  api_batch_free(b);
}

static const char mc_def[] = "{\"name\":\"mc\",\"base\":{\"scenario\":" BALLOON "},"
                             "\"monte_carlo\":{\"realisations\":6,\"base_seed\":%d},"
                             "\"metrics\":[\"channels.balloon.x.max\",\"tension_max.tether\"]}";

static cJSON *run_mc(int base_seed, int jobs, cJSON **stats) {
  char text[4096];
  snprintf(text, sizeof text, mc_def, base_seed);
  api_batch *b = parse_ok(text);
  api_batch_outcome o;
  assert_int_equal(api_batch_exec(b, jobs, api_batch_run_sim, NULL, NULL, &o), 0);
  cJSON *t = api_batch_table(b, &o.plan, o.res, o.n);
  if (stats) *stats = api_batch_stats(b, &o.plan, o.res, o.n);
  api_batch_outcome_free(&o);
  api_batch_free(b);
  return t;
}

static void test_monte_carlo_reproduces(void **state) {
  (void)state;
  cJSON *st = NULL;
  cJSON *t1 = run_mc(7, 2, &st), *t2 = run_mc(7, 1, NULL), *t3 = run_mc(8, 2, NULL);
  int differ_seed = 0;
  double seen[6];
  for (int i = 0; i < 6; i++) {
    double a = metric_of(t1, i, "channels.balloon.x.max");
    double b = metric_of(t2, i, "channels.balloon.x.max");
    assert_memory_equal(&a, &b, sizeof a); /* same base seed, other thread count: identical */
    if (a != metric_of(t3, i, "channels.balloon.x.max")) differ_seed++;
    seen[i] = a;
    const cJSON *r = cJSON_GetArrayItem(cJSON_GetObjectItem(t1, "rows"), i);
    assert_true(cJSON_GetObjectItem(r, "seed")->valuedouble == (double)api_batch_seed(7, i));
  }
  assert_int_equal(differ_seed, 6);
  /* realisations differ from each other */
  for (int i = 1; i < 6; i++)
    assert_true(seen[i] != seen[0]);
  /* the statistics: mean, percentiles, the CDF of the realisations */
  const cJSON *m = cJSON_GetObjectItem(
      cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(st, "cells"), 0), "metrics"),
      "channels.balloon.x.max");
  double mean = 0;
  for (int i = 0; i < 6; i++)
    mean += seen[i] / 6;
  assert_near(cJSON_GetObjectItem(m, "mean")->valuedouble, mean, 1e-12 * fabs(mean));
  assert_int_equal((int)cJSON_GetObjectItem(m, "n")->valuedouble, 6);
  const cJSON *cdf = cJSON_GetObjectItem(m, "cdf");
  assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(cdf, "x")), 6);
  assert_near(cJSON_GetArrayItem(cJSON_GetObjectItem(cdf, "p"), 5)->valuedouble, 1.0, 0);
  double p50 = cJSON_GetObjectItem(m, "p50")->valuedouble;
  assert_true(p50 >= cJSON_GetObjectItem(m, "min")->valuedouble &&
              p50 <= cJSON_GetObjectItem(m, "max")->valuedouble);
  cJSON_Delete(st);
  cJSON_Delete(t1);
  cJSON_Delete(t2);
  cJSON_Delete(t3);
  /* percentiles: type 7 */
  double v[5] = {1, 2, 3, 4, 5};
  assert_near(api_batch_percentile(v, 5, 50), 3, 1e-15);
  assert_near(api_batch_percentile(v, 5, 95), 4.8, 1e-12);
  assert_near(api_batch_percentile(v, 5, 5), 1.2, 1e-12);
  /* seeds: 53 bits, distinct, fixed (a stored batch replays the same seeds) */
  assert_true(api_batch_seed(0, 0) != api_batch_seed(0, 1));
  assert_true(api_batch_seed(0, 0) < (1ULL << 49));
  assert_true(api_batch_seed(7, 3) == api_batch_seed(7, 3));
}

/* A synthetic objective through the gains of a scenario: f = (kp - 3)^2 + 2 (kd - 1.5)^2 +
 * 0.5 (kp - 3)(kd - 1.5) + 1, plus seed-dependent noise of +-0.01 (the common random numbers
 * make it the same for every candidate). */
static int synthetic(void *user, int run, const cJSON *sc, cJSON **summary, char *err, size_t n) {
  (void)run;
  (void)err;
  (void)n;
  int *calls = user;
  if (calls) (*calls)++;
  double kp = api_json_pointer_get(sc, "/control/gains/kp")->valuedouble;
  double kd = api_json_pointer_get(sc, "/control/gains/kd_s")->valuedouble;
  double seed = api_json_pointer_get(sc, "/seed")->valuedouble;
  double noise = 0.01 * sin(seed);
  double f = (kp - 3) * (kp - 3) + 2 * (kd - 1.5) * (kd - 1.5) + 0.5 * (kp - 3) * (kd - 1.5) + 1;
  *summary = cJSON_CreateObject();
  cJSON *c = cJSON_AddObjectToObject(*summary, "control");
  cJSON_AddNumberToObject(c, "E_max_m", f + noise);
  cJSON_AddNumberToObject(c, "P_max_W", 1000 * kp);
  return 0;
}

static const char search_def[] =
    "{\"name\":\"gains\",\"base\":{\"example\":\"lar-spherical\"},\"search\":{"
    "\"objective\":{\"metric\":\"control.E_max_m\",\"goal\":\"minimise\"},%s"
    "\"parameters\":[{\"name\":\"kp\",\"pointer\":\"/control/gains/kp\",\"min\":0.5,\"max\":10,"
    "\"initial\":6},{\"name\":\"kd\",\"pointer\":\"/control/gains/kd_s\",\"min\":0,\"max\":6}],"
    "\"budget_runs\":%d,\"seeds\":2,\"tolerance\":1e-4}}";

static void test_search_finds_the_optimum(void **state) {
  (void)state;
  char text[4096];
  snprintf(text, sizeof text, search_def, "", 400);
  api_batch *b = parse_ok(text);
  int calls = 0;
  api_batch_outcome o;
  assert_int_equal(api_batch_exec(b, 2, synthetic, NULL, &calls, &o), 0);
  assert_int_equal(calls, o.n);
  assert_true(o.n <= 400 && o.n % 2 == 0);
  assert_true(o.plan.finished);
  assert_true(o.plan.best >= 0);
  const double *x = o.plan.x + o.plan.best * 2;
  fprintf(stderr, "search: %d runs, %d restarts, converged %d, best kp %.6f kd %.6f f %.9f\n", o.n,
          o.plan.restarts, o.plan.converged, x[0], x[1], o.plan.best_f);
  assert_near(x[0], 3.0, 0.01);
  assert_near(x[1], 1.5, 0.01);
  assert_near(o.plan.best_f,
              1.0 + 0.005 * (sin((double)api_batch_seed(0, 0)) + sin((double)api_batch_seed(0, 1))),
              1e-4);
  cJSON *st = api_batch_stats(b, &o.plan, o.res, o.n);
  const cJSON *best = cJSON_GetObjectItem(cJSON_GetObjectItem(st, "search"), "best");
  assert_near(cJSON_GetObjectItem(cJSON_GetObjectItem(best, "x"), "kp")->valuedouble, x[0], 0);
  assert_int_equal(
      cJSON_GetArraySize(cJSON_GetObjectItem(cJSON_GetObjectItem(st, "search"), "history")),
      o.n / 2);
  cJSON_Delete(st);
  /* the replay is deterministic: planning again from the same results gives the same points */
  api_batch_plan_info again;
  assert_int_equal(api_batch_plan(b, o.res, o.n, &again), 0);
  assert_int_equal(again.n_candidates, o.plan.n_candidates);
  assert_memory_equal(again.x, o.plan.x, sizeof(double) * 2 * again.n_candidates);
  api_batch_plan_clear(&again);
  api_batch_outcome_free(&o);
  api_batch_free(b);
  /* a constraint P_max <= 2000 W (kp <= 2) moves the optimum to the boundary kp = 2, where
   * d/dkd = 0 gives kd = 1.5 + 0.125 = 1.625 */
  snprintf(text, sizeof text, search_def,
           "\"constraints\":[{\"metric\":\"control.P_max_W\",\"max\":2000}],", 400);
  b = parse_ok(text);
  assert_int_equal(api_batch_exec(b, 1, synthetic, NULL, NULL, &o), 0);
  assert_true(o.plan.best >= 0);
  x = o.plan.x + o.plan.best * 2;
  fprintf(stderr, "constrained: %d runs, best kp %.6f kd %.6f\n", o.n, x[0], x[1]);
  assert_true(x[0] <= 2.0 + 1e-12);
  assert_near(x[0], 2.0, 0.02);
  assert_near(x[1], 1.625, 0.03);
  api_batch_outcome_free(&o);
  api_batch_free(b);
  /* the budget is a hard limit */
  snprintf(text, sizeof text, search_def, "", 12);
  b = parse_ok(text);
  assert_int_equal(api_batch_exec(b, 2, synthetic, NULL, NULL, &o), 0);
  assert_true(o.n <= 12);
  assert_true(o.plan.finished);
  api_batch_outcome_free(&o);
  api_batch_free(b);
}

/* Decodes a PNG into RGB. */
static unsigned char *decode(const unsigned char *png, size_t len, int *w, int *h) {
  png_image img;
  memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  assert_true(png_image_begin_read_from_memory(&img, png, len));
  img.format = PNG_FORMAT_RGB;
  unsigned char *rgb = malloc(PNG_IMAGE_SIZE(img));
  assert_true(png_image_finish_read(&img, NULL, rgb, 0, NULL));
  *w = (int)img.width;
  *h = (int)img.height;
  return rgb;
}

/* The value whose colour is nearest to rgb on the map between vmin and vmax. */
static double value_of_colour(const unsigned char *rgb, double vmin, double vmax) {
  double best = HUGE_VAL, bt = 0;
  for (int i = 0; i <= 1000; i++) {
    unsigned char c[3];
    chart_colour(i / 1000.0, c);
    double d = 0;
    for (int k = 0; k < 3; k++)
      d += (c[k] - rgb[k]) * (double)(c[k] - rgb[k]);
    if (d < best) best = d, bt = i / 1000.0;
  }
  return vmin + bt * (vmax - vmin);
}

static void test_heatmap_cells_are_where_the_table_says(void **state) {
  (void)state;
  api_batch *b = parse_ok(sweep_2x3);
  api_batch_outcome o;
  assert_int_equal(api_batch_exec(b, 2, api_batch_run_sim, NULL, NULL, &o), 0);
  cJSON *table = api_batch_table(b, &o.plan, o.res, o.n);
  unsigned char *png = NULL;
  size_t len = 0;
  char err[256];
  chart_layout lay;
  const char *metric = "channels.balloon.x.max";
  /* columns: axis u (3 speeds), rows: axis len (2 lengths) */
  assert_int_equal(chart_batch_heatmap(b, o.res, o.n, metric, 1, 0, &png, &len, &lay, err, 256), 0);
  assert_int_equal(lay.nx, 3);
  assert_int_equal(lay.ny, 2);
  int w, h;
  unsigned char *rgb = decode(png, len, &w, &h);
  assert_int_equal(w, lay.width);
  assert_int_equal(h, lay.height);
  double vmin = HUGE_VAL, vmax = -HUGE_VAL;
  for (int i = 0; i < 6; i++) {
    vmin = fmin(vmin, metric_of(table, i, metric));
    vmax = fmax(vmax, metric_of(table, i, metric));
  }
  assert_true(vmax > vmin);
  assert_near(lay.vmin, vmin, 0);
  assert_near(lay.vmax, vmax, 0);
  for (int i = 0; i < 6; i++) {
    const cJSON *row = cJSON_GetArrayItem(cJSON_GetObjectItem(table, "rows"), i);
    const cJSON *ax = cJSON_GetObjectItem(row, "axes");
    double L = cJSON_GetObjectItem(ax, "len")->valuedouble;
    double u = cJSON_GetObjectItem(ax, "u")->valuedouble;
    int r = L == 90 ? 0 : 1, c = u == 4 ? 0 : (u == 6 ? 1 : 2);
    /* a corner of the cell (away from its number) */
    int px = lay.x0 + c * lay.cell_w + 4, py = lay.y0 + r * lay.cell_h + 4;
    const unsigned char *p = rgb + ((size_t)py * w + px) * 3;
    double v = value_of_colour(p, vmin, vmax);
    assert_near(v, metric_of(table, i, metric), 0.01 * (vmax - vmin));
  }
  /* the colour bar: top = vmax colour, bottom = vmin colour */
  int bx = lay.x0 + 3 * lay.cell_w + 30 + 10;
  unsigned char top[3], bot[3];
  chart_colour(1, top);
  chart_colour(0, bot);
  assert_memory_equal(rgb + ((size_t)lay.y0 * w + bx) * 3, top, 3);
  free(rgb);
  free(png);
  /* the line plot against one axis draws too */
  assert_int_equal(chart_batch_line(b, o.res, o.n, metric, 1, &png, &len, err, 256), 0);
  assert_true(len > 1000);
  free(png);
  cJSON_Delete(table);
  api_batch_outcome_free(&o);
  api_batch_free(b);
  (void)bot;
}

/* The example batches are valid: every scenario they generate validates. */
static void test_examples_parse(void **state) {
  (void)state;
  static const struct {
    const char *file;
    api_batch_kind kind;
    int runs;
  } ex[] = {{"lar-table-grid", API_BATCH_SWEEP, 60},
            {"lar-streamlined-table-grid", API_BATCH_SWEEP, 60},
            {"tcom365-storm-monte-carlo", API_BATCH_MONTE_CARLO, 20},
            {"lar-gain-search", API_BATCH_SEARCH, 80}};
  for (int i = 0; i < (int)(sizeof ex / sizeof ex[0]); i++) {
    char path[256];
    snprintf(path, sizeof path, "api/examples/batches/%s.json", ex[i].file);
    size_t len = 0;
    char *text = support_read_file(path, &len);
    assert_non_null(text);
    api_batch *b = parse_ok(text);
    free(text);
    assert_int_equal(b->kind, ex[i].kind);
    assert_int_equal(b->n_runs, ex[i].runs);
    api_batch_free(b);
  }
}

/* `aerotether batch`: the files it writes, and an invalid batch's exit code and errors. */
static void test_cli(void **state) {
  (void)state;
  const char *bin = getenv("AEROTETHER_BIN");
  if (!bin) bin = "build/aerotether";
  char dir[] = "/tmp/aerotether-batch-XXXXXX";
  assert_non_null(mkdtemp(dir));
  char path[512], cmd[2048];
  snprintf(path, sizeof path, "%s/b.json", dir);
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  fputs(sweep_2x3, f);
  fclose(f);
  snprintf(cmd, sizeof cmd, "%s batch %s --out %s/out --jobs 2 --quiet", bin, path, dir);
  assert_int_equal(system(cmd), 0);
  static const char *const files[] = {"table.csv",
                                      "table.json",
                                      "stats.json",
                                      "heatmap.png",
                                      "batch.json",
                                      "runs/0005.summary.json",
                                      "runs/0005.scenario.json"};
  for (int i = 0; i < 7; i++) {
    snprintf(path, sizeof path, "%s/out/%s", dir, files[i]);
    size_t len = 0;
    char *t = support_read_file(path, &len);
    assert_non_null(t);
    assert_true(len > 10);
    free(t);
  }
  /* the scenario file of run 4 is the cell (110 m, 6 m/s) */
  snprintf(path, sizeof path, "%s/out/runs/0004.scenario.json", dir);
  cJSON *doc = support_load_json(path);
  assert_near(api_json_pointer_get(doc, "/lines/0/length_m")->valuedouble, 110, 0);
  assert_near(api_json_pointer_get(doc, "/environment/wind/speed_m_s")->valuedouble, 6, 0);
  cJSON_Delete(doc);
  /* invalid: exit 3 and the pointer on stderr */
  snprintf(path, sizeof path, "%s/bad.json", dir);
  f = fopen(path, "w");
  fputs("{\"base\":{\"scenario\":" BALLOON "},\"sweep\":{\"axes\":[{\"pointer\":"
        "\"/lines/0/length_m\",\"values\":[-1]}]}}",
        f);
  fclose(f);
  snprintf(cmd, sizeof cmd, "%s batch %s --out %s/o2 2>%s/err.txt", bin, path, dir, dir);
  int rc = system(cmd);
  assert_true(WIFEXITED(rc) && WEXITSTATUS(rc) == 3);
  snprintf(path, sizeof path, "%s/err.txt", dir);
  size_t len = 0;
  char *err = support_read_file(path, &len);
  assert_non_null(strstr(err, "/sweep/axes/0/values/0: axis '/lines/0/length_m'"));
  free(err);
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  assert_int_equal(system(cmd), 0);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_expansion_and_pointers),
      cmocka_unit_test(test_examples_parse),
      cmocka_unit_test(test_cli),
      cmocka_unit_test(test_invalid_axes_name_the_pointer),
      cmocka_unit_test(test_sweep_equals_single_runs),
      cmocka_unit_test(test_monte_carlo_reproduces),
      cmocka_unit_test(test_search_finds_the_optimum),
      cmocka_unit_test(test_heatmap_cells_are_where_the_table_says),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
