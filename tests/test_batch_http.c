/* tests/test_batch_http.c - batches in the service (server/batch.c, server/batch_http.c):
 * a sweep through the ordinary queue equals the same batch run locally, bit for bit; every
 * run is an ordinary run; SSE progress; problem+json with the axis pointers; cancel; a
 * single run is not starved by a batch; restart and kill -9 in the middle of a batch lose
 * and duplicate nothing; Monte Carlo statistics and a search through the service. */
#define _DEFAULT_SOURCE
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "api/batch.h"
#include "api/batch_exec.h"
#include "api/numtext.h"
#include "server/serve.h"
#include "server/store.h"
#include "tests/http_client.h"
#include "tests/support.h"

/* A balloon on a 4-element tether in turbulent wind; DURATION substituted. */
#define BALLOON_FMT                                                                                \
  SUPPORT_BALLOON_HEAD                                                                             \
  "\"simulation\":{\"duration_s\":%g,\"dt_s\":0.001,\"output_dt_s\":0.5,"                          \
  "\"initial\":\"as_given\"}}"

static const char sweep_fmt[] =
    "{\"name\":\"%s\",\"base\":{\"scenario\":" BALLOON_FMT "},"
    "\"sweep\":{\"axes\":[{\"name\":\"len\",\"pointer\":\"/lines/0/length_m\",\"values\":[90,110]},"
    "{\"name\":\"u\",\"pointer\":\"/environment/wind/"
    "speed_m_s\",\"from\":4,\"to\":8,\"count\":%d}]},"
    "\"metrics\":[\"channels.balloon.x.max\",\"channels.balloon.z.std\",\"tension_max.tether\"]}";

static char *sweep(const char *name, double duration, int n_speeds) {
  char *t = malloc(8192);
  snprintf(t, 8192, sweep_fmt, name, duration, n_speeds);
  return t;
}

/* The batch tests' server: 2 workers, 32 queued runs, progress every 0.05 s, one render
 * thread (the rest: test_server_config). */
static server_config batch_config(void) {
  server_config cfg = test_server_config();
  cfg.workers = 2;
  cfg.queue_max = 32;
  cfg.progress_interval_s = 0.05;
  cfg.render_threads = 1;
  return cfg;
}

static int setup(void **state) {
  server_config cfg = batch_config();
  *state = test_server_start("bhttp", &cfg);
  return 0;
}

static int teardown(void **state) {
  test_server_stop(*state);
  return 0;
}

/* Submits a batch, returns its id. */
static void submit_batch(const char *body, char id[64]) {
  resp r = post("/v1/batches", body);
  if (r.code != 202) print_error("POST /v1/batches: %ld %s\n", r.code, r.body);
  assert_int_equal(r.code, 202);
  char loc[128];
  assert_int_equal(resp_header(&r, "Location", loc, sizeof loc), 0);
  cJSON *o = json(&r);
  snprintf(id, 64, "%s", jstr(o, "id"));
  assert_non_null(strstr(loc, id));
  cJSON_Delete(o);
  resp_free(&r);
}

/* GET /v1/batches/{id}{sub} as JSON. */
static cJSON *get_json(const char *id, const char *sub) {
  char path[256];
  snprintf(path, sizeof path, "/v1/batches/%s%s", id, sub);
  resp r = get(path);
  if (r.code != 200) print_error("GET %s: %ld %s\n", path, r.code, r.body);
  assert_int_equal(r.code, 200);
  cJSON *o = json(&r);
  resp_free(&r);
  return o;
}

static double batch_wait(const char *id, const char *want, double timeout_s) {
  double t0 = now_s();
  while (now_s() - t0 < timeout_s) {
    cJSON *o = get_json(id, "");
    int ok = strcmp(jstr(o, "status"), want) == 0;
    cJSON_Delete(o);
    if (ok) return now_s() - t0;
    usleep(20000);
  }
  return -1;
}

static int runs_field(const cJSON *st, const char *k) {
  return (int)cJSON_GetObjectItem(cJSON_GetObjectItem(st, "runs"), k)->valuedouble;
}

static void test_sweep_through_the_queue(void **state) {
  (void)state;
  char *body = sweep("svc", 2.0, 3);
  char id[64];
  submit_batch(body, id);
  /* the event stream: progress events, then finished */
  char path[160];
  snprintf(path, sizeof path, "/v1/batches/%s/events", id);
  const char *hdrs[] = {"Accept: text/event-stream", NULL};
  resp ev = http("GET", path, NULL, 0, hdrs, 60);
  assert_int_equal(ev.code, 200);
  assert_non_null(strstr(ev.body, "event: finished"));
  assert_non_null(strstr(ev.body, "\"done\":6"));
  resp_free(&ev);
  cJSON *st = get_json(id, "");
  assert_string_equal(jstr(st, "status"), "succeeded");
  assert_int_equal(runs_field(st, "succeeded"), 6);
  assert_int_equal(runs_field(st, "total"), 6);
  assert_near(cJSON_GetObjectItem(st, "progress")->valuedouble, 1.0, 0);
  cJSON_Delete(st);
  /* the same batch locally, and the same scenarios submitted singly */
  api_batch *b = NULL;
  api_errors *e = calloc(1, sizeof *e);
  assert_int_equal(api_batch_parse(body, strlen(body), NULL, 0, &b, e), 0);
  free(e);
  api_batch_outcome o;
  assert_int_equal(api_batch_exec(b, 1, api_batch_run_sim, NULL, NULL, &o), 0);
  cJSON *table = get_json(id, "/table");
  const cJSON *rows = cJSON_GetObjectItem(table, "rows");
  assert_int_equal(cJSON_GetArraySize(rows), 6);
  static const double len[2] = {90, 110}, speed[3] = {4, 6, 8};
  for (int i = 0; i < 6; i++) {
    const cJSON *row = cJSON_GetArrayItem(rows, i);
    assert_string_equal(jstr(row, "state"), "succeeded");
    char single[4096];
    snprintf(single, sizeof single, BALLOON_FMT, 2.0);
    cJSON *doc = cJSON_Parse(single);
    cJSON_ReplaceItemInObject(cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "lines"), 0), "length_m",
                              cJSON_CreateNumber(len[i / 3]));
    cJSON_ReplaceItemInObject(cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "environment"), "wind"),
                              "speed_m_s", cJSON_CreateNumber(speed[i % 3]));
    char *stext = cJSON_PrintUnformatted(doc);
    cJSON_Delete(doc);
    char sid[64];
    submit(stext, sid);
    free(stext);
    assert_true(wait_status(sid, "succeeded", 60) >= 0);
    snprintf(path, sizeof path, "/v1/runs/%s/result", sid);
    resp res = get(path);
    cJSON *sum = json(&res);
    resp_free(&res);
    for (int m = 0; m < b->n_metrics; m++) {
      double local, singly;
      assert_int_equal(api_batch_metric(o.summaries[i], b->metrics[m], &local), 0);
      assert_int_equal(api_batch_metric(sum, b->metrics[m], &singly), 0);
      const cJSON *v = cJSON_GetObjectItem(cJSON_GetObjectItem(row, "metrics"), b->metrics[m]);
      assert_true(cJSON_IsNumber(v));
      /* bit for bit with the single run through the service */
      assert_memory_equal(&singly, &v->valuedouble, sizeof singly);
      /* and with the local run to the last bit the service's JSON result keeps */
      assert_near(v->valuedouble, local, 4.5e-16 * fabs(local));
    }
    cJSON_Delete(sum);
    /* every run is an ordinary run, fetchable by id, with the generated scenario */
    const char *rid = jstr(row, "run_id");
    assert_int_equal(strncmp(rid, id, 24), 0);
    char *s = status_of(rid);
    assert_string_equal(s, "succeeded");
    free(s);
    snprintf(path, sizeof path, "/v1/runs/%s/scenario", rid);
    resp sc = get(path);
    assert_int_equal(sc.code, 200);
    doc = json(&sc);
    assert_near(api_json_pointer_get(doc, "/lines/0/length_m")->valuedouble, i < 3 ? 90 : 110, 0);
    cJSON_Delete(doc);
    resp_free(&sc);
  }
  /* CSV: a header and 6 rows with the same numbers as the table (the service's: the local
     run's may differ in the last bit, above) */
  const double t5 = cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetArrayItem(rows, 5), "metrics"),
                                        "tension_max.tether")
                        ->valuedouble;
  cJSON_Delete(table);
  snprintf(path, sizeof path, "/v1/batches/%s/table.csv", id);
  resp csv = get(path);
  assert_int_equal(csv.code, 200);
  char want[64] = ",";
  api_numtext(t5, want + 1);
  strcat(want, ",");
  assert_non_null(strstr(csv.body, want));
  resp_free(&csv);
  /* the heat map and the line plot */
  snprintf(path, sizeof path, "/v1/batches/%s/heatmap.png?metric=tension_max.tether&x=u&y=len", id);
  resp png = get(path);
  assert_int_equal(png.code, 200);
  assert_true(png.len > 1000 && memcmp(png.body, "\x89PNG", 4) == 0);
  resp_free(&png);
  snprintf(path, sizeof path, "/v1/batches/%s/line.png?axis=u", id);
  png = get(path);
  assert_int_equal(png.code, 200);
  resp_free(&png);
  snprintf(path, sizeof path, "/v1/batches/%s/heatmap.png?metric=nope", id);
  png = get(path);
  assert_int_equal(png.code, 400);
  resp_free(&png);
  /* listed */
  resp l = get("/v1/batches");
  assert_non_null(strstr(l.body, id));
  resp_free(&l);
  api_batch_outcome_free(&o);
  api_batch_free(b);
  free(body);
}

static void test_invalid_batch_problem(void **state) {
  (void)state;
  char body[4096];
  snprintf(body, sizeof body,
           "{\"base\":{\"scenario\":" BALLOON_FMT "},\"sweep\":{\"axes\":["
           "{\"name\":\"w\",\"pointer\":\"/environment/wnd/speed_m_s\",\"values\":[1]},"
           "{\"name\":\"len\",\"pointer\":\"/lines/0/length_m\",\"values\":[100,-4]}]}}",
           1.0);
  resp r = post("/v1/batches", body);
  assert_int_equal(r.code, 400);
  char ct[64];
  assert_int_equal(resp_header(&r, "Content-Type", ct, sizeof ct), 0);
  assert_string_equal(ct, "application/problem+json");
  cJSON *o = json(&r);
  const cJSON *errs = cJSON_GetObjectItem(o, "errors");
  int found_ptr = 0, found_val = 0;
  const cJSON *e;
  cJSON_ArrayForEach(e, errs) {
    if (strcmp(jstr(e, "pointer"), "/sweep/axes/0/pointer") == 0 &&
        strstr(jstr(e, "message"), "/environment/wnd/speed_m_s"))
      found_ptr = 1;
    if (strcmp(jstr(e, "pointer"), "/sweep/axes/1/values/1") == 0 &&
        strstr(jstr(e, "message"), "/lines/0/length_m"))
      found_val = 1;
  }
  assert_true(found_ptr);
  assert_true(found_val);
  cJSON_Delete(o);
  resp_free(&r);
  r = post("/v1/batches", "{\"base\":{\"example\":\"lar-spherical\"}}");
  assert_int_equal(r.code, 400);
  assert_non_null(strstr(r.body, "needs sweep, monte_carlo or search"));
  resp_free(&r);
  r = get("/v1/batches/0123456789abcdef0123456789abcdef");
  assert_int_equal(r.code, 404);
  resp_free(&r);
}

/* Runs of the batch in the store (the run ids share its first 24 digits). */
static int runs_of(const char *id, int *succeeded) {
  resp r = get("/v1/runs?limit=500");
  cJSON *o = json(&r);
  int n = 0;
  *succeeded = 0;
  const cJSON *it;
  cJSON_ArrayForEach(it, cJSON_GetObjectItem(o, "runs")) {
    if (strncmp(jstr(it, "id"), id, 24) == 0) {
      n++;
      *succeeded += strcmp(jstr(it, "status"), "succeeded") == 0;
    }
  }
  cJSON_Delete(o);
  resp_free(&r);
  return n;
}

static void test_cancel_and_fairness(void **state) {
  (void)state;
  char *body = sweep("long", 400.0, 8); /* 16 runs of a few tenths of a second each */
  char id[64];
  submit_batch(body, id);
  /* a single run submitted now waits behind at most the in-flight batch runs */
  char *single = malloc(4096);
  snprintf(single, 4096, BALLOON_FMT, 1.0);
  char rid[64];
  assert_true(batch_wait(id, "running", 5) >= 0);
  usleep(300000);
  submit(single, rid);
  assert_true(wait_status(rid, "succeeded", 60) >= 0);
  cJSON *st = get_json(id, "");
  int done_when_single_done = runs_field(st, "done");
  cJSON_Delete(st);
  assert_true(done_when_single_done < 16);
  /* cancel: nothing more is submitted, the queued and running runs are cancelled */
  char path[128];
  snprintf(path, sizeof path, "/v1/batches/%s:cancel", id);
  resp r = post(path, "");
  assert_int_equal(r.code, 200);
  resp_free(&r);
  assert_true(batch_wait(id, "cancelled", 5) >= 0);
  usleep(500000);
  int ok = 0, n = runs_of(id, &ok);
  st = get_json(id, "");
  fprintf(stderr,
          "cancel: %d of 16 runs created, %d succeeded (%d done when the single run "
          "ended); cancelled %d\n",
          n, ok, done_when_single_done, runs_field(st, "cancelled"));
  assert_true(n < 16);
  assert_int_equal(
      runs_field(st, "succeeded") + runs_field(st, "cancelled") + runs_field(st, "failed"), 16);
  cJSON_Delete(st);
  r = post(path, "");
  assert_int_equal(r.code, 409);
  resp_free(&r);
  free(single);
  free(body);
}

/* kill -9 and a clean restart, each in the middle of a batch: afterwards the batch ends with
 * every run succeeded exactly once. */
static void test_restart_and_kill9(void **state) {
  test_server *f = *state;
  test_server_halt(f);
  for (int mode = 0; mode < 2; mode++) {
    char id[64];
    char *body = sweep(mode ? "kill9" : "restart", 300.0, 4); /* 8 runs */
    if (mode == 0) {
      test_server_restart(f);
      submit_batch(body, id);
      double t0 = now_s();
      cJSON *st = NULL;
      for (;;) {
        st = get_json(id, "");
        if (runs_field(st, "done") >= 1 || now_s() - t0 > 60) break;
        cJSON_Delete(st);
        usleep(20000);
      }
      cJSON_Delete(st);
      test_server_halt(f); /* the running runs go back to the queue */
    } else {
      pid_t pid = test_server_fork(&f->cfg);
      submit_batch(body, id);
      double t0 = now_s();
      for (;;) {
        cJSON *st = get_json(id, "");
        int done = runs_field(st, "done"), running = runs_field(st, "running");
        cJSON_Delete(st);
        if ((done >= 1 && running >= 1) || now_s() - t0 > 60) break;
        usleep(10000);
      }
      kill(pid, SIGKILL);
      waitpid(pid, NULL, 0);
    }
    test_server_restart(f);
    assert_true(batch_wait(id, "succeeded", 120) >= 0);
    cJSON *st = get_json(id, "");
    assert_int_equal(runs_field(st, "succeeded"), 8);
    cJSON_Delete(st);
    int ok = 0, n = runs_of(id, &ok);
    fprintf(stderr, "%s: %d runs in the store, %d succeeded\n", mode ? "kill -9" : "restart", n,
            ok);
    assert_int_equal(n, 8); /* none lost, none twice */
    assert_int_equal(ok, 8);
    cJSON *table = get_json(id, "/table");
    const cJSON *row;
    int i = 0;
    cJSON_ArrayForEach(row, cJSON_GetObjectItem(table, "rows")) {
      char want[STORE_ID_LEN];
      snprintf(want, sizeof want, "%.24s%08x", id, (unsigned)i++);
      assert_string_equal(jstr(row, "run_id"), want);
      assert_true(cJSON_IsNumber(
          cJSON_GetObjectItem(cJSON_GetObjectItem(row, "metrics"), "tension_max.tether")));
    }
    assert_int_equal(i, 8);
    cJSON_Delete(table);
    if (mode == 0) test_server_halt(f);
    free(body);
  }
}

static void test_monte_carlo_and_search(void **state) {
  (void)state;
  char body[8192];
  snprintf(body, sizeof body,
           "{\"name\":\"mc\",\"base\":{\"scenario\":" BALLOON_FMT "},"
           "\"monte_carlo\":{\"realisations\":5,\"base_seed\":11},"
           "\"metrics\":[\"channels.balloon.x.max\",\"tension_max.tether\"]}",
           2.0);
  char id[64];
  submit_batch(body, id);
  assert_true(batch_wait(id, "succeeded", 60) >= 0);
  cJSON *st = get_json(id, "/stats");
  const cJSON *m = cJSON_GetObjectItem(
      cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(st, "cells"), 0), "metrics"),
      "tension_max.tether");
  assert_int_equal((int)cJSON_GetObjectItem(m, "n")->valuedouble, 5);
  assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(cJSON_GetObjectItem(m, "cdf"), "x")), 5);
  assert_true(cJSON_GetObjectItem(m, "p95")->valuedouble >=
              cJSON_GetObjectItem(m, "p50")->valuedouble);
  cJSON_Delete(st);
  /* a search: the balloon follows its anchor downwind: minimising its mean x puts the
   * anchor at the lower bound */
  snprintf(body, sizeof body,
           "{\"name\":\"s\",\"base\":{\"scenario\":" BALLOON_FMT "},\"search\":{"
           "\"objective\":{\"metric\":\"channels.balloon.x.mean\",\"goal\":\"minimise\"},"
           "\"parameters\":[{\"name\":\"L\",\"pointer\":\"/points/0/position_m/0\","
           "\"min\":-50,\"max\":50,\"initial\":0}],\"budget_runs\":16,\"seeds\":1,"
           "\"tolerance\":0.01}}",
           1.0);
  submit_batch(body, id);
  assert_true(batch_wait(id, "succeeded", 60) >= 0);
  st = get_json(id, "/stats");
  const cJSON *s = cJSON_GetObjectItem(st, "search");
  const cJSON *best = cJSON_GetObjectItem(s, "best");
  double L = cJSON_GetObjectItem(cJSON_GetObjectItem(best, "x"), "L")->valuedouble;
  fprintf(stderr, "search via the service: best anchor x = %g m after %d candidates\n", L,
          cJSON_GetArraySize(cJSON_GetObjectItem(s, "history")));
  assert_true(L < -45);
  cJSON_Delete(st);
}

/* tests/browser/batch.py drives the batch page in headless Chromium (through
 * tests/browser/dashboard.sh's server). Skipped when Chromium is not installed. */
static void test_batch_page_in_browser(void **state) {
  (void)state;
  test_browser("batch.py");
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup_teardown(test_sweep_through_the_queue, setup, teardown),
      cmocka_unit_test_setup_teardown(test_invalid_batch_problem, setup, teardown),
      cmocka_unit_test_setup_teardown(test_cancel_and_fairness, setup, teardown),
      cmocka_unit_test_setup_teardown(test_monte_carlo_and_search, setup, teardown),
      cmocka_unit_test_setup_teardown(test_restart_and_kill9, setup, teardown),
      cmocka_unit_test(test_batch_page_in_browser),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
