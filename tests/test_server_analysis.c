/* tests/test_server_analysis.c - server/analysis.c: POST /v1/statics, /v1/stability and
 * /v1/design run on the pool's analysis lane, never on libmicrohttpd's threads; the
 * wall-clock budget, the client's disconnect and shutdown stop them; a full lane answers
 * 503 + Retry-After; the request's statics iteration budget is bounded by the server's. */
#define _DEFAULT_SOURCE /* mkdtemp, usleep */
#include "tests/support.h"

#include <curl/curl.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "server/http.h"
#include "server/pool.h"
#include "server/serve.h"
#include "tests/http_client.h"

/* A balloon on one tether of elements elements (tests/http_client.h), started from the
 * static equilibrium; the statics of 500 elements takes minutes of CPU
 * (docs/operations.md). */
static char *tether(int elements, double duration_s, const char *extra) {
  char name[16];
  snprintf(name, sizeof name, "t%d", elements);
  return test_tether(name, elements, duration_s, 0.1, extra);
}

typedef test_server fixture; /* tests/http_client.h */

static server_config base_config(void) {
  server_config cfg = test_server_config();
  cfg.queue_max = 4;
  cfg.analysis_threads = 2;
  cfg.analysis_queue = 8;
  cfg.analysis_timeout_s = 2.0;
  return cfg;
}

static fixture *start_with(server_config *cfg) {
  return test_server_start("ana", cfg);
}

static void stop(fixture *f) {
  test_server_stop(f);
}

typedef struct call {
  const char *path;
  char *body;
  double timeout_s;
  double delay_s;
  resp r;
  pthread_t th;
} call;

static void *call_main(void *arg) {
  call *c = arg;
  if (c->delay_s > 0) usleep((useconds_t)(c->delay_s * 1e6));
  c->r = http("POST", c->path, c->body, strlen(c->body), NULL, c->timeout_s);
  return NULL;
}

static const char *problem_type(const resp *r, char *buf, size_t len) {
  cJSON *o = cJSON_ParseWithLengthOpts(r->body, r->len, NULL, 0);
  const cJSON *t = cJSON_GetObjectItemCaseSensitive(o, "type");
  snprintf(buf, len, "%s", cJSON_IsString(t) ? t->valuestring : "");
  cJSON_Delete(o);
  return buf;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

/* Eight 500-element statics 0.3 s apart (the attack): /healthz keeps answering
 * within 100 ms while they run, and each analysis ends after its budget (2 s here on the
 * pool thread, after its wait in the queue) as 503 analysis-timeout, or at once as 503
 * analysis-busy. Before the fix the analyses ran
 * on the HTTP threads: /healthz went unanswered for minutes. */
static void test_health_answers_during_analysis_flood(void **state) {
  (void)state;
  server_config cfg = base_config();
  fixture *f = start_with(&cfg);
  enum { N = 8 };
  call calls[N];
  for (int i = 0; i < N; i++) {
    calls[i] = (call){
        .path = "/v1/statics", .body = tether(500, 1, ""), .timeout_s = 30, .delay_s = 0.3 * i};
    pthread_create(&calls[i].th, NULL, call_main, &calls[i]);
  }
  enum { PROBES = 120 };
  double lat[PROBES];
  int answered = 0;
  double t0 = now_s();
  for (int i = 0; i < PROBES; i++) {
    resp h = http("GET", "/healthz", NULL, 0, NULL, 5);
    lat[i] = h.seconds;
    answered += h.code == 200;
    resp_free(&h);
    usleep(40000);
  }
  double span = now_s() - t0;
  for (int i = 0; i < N; i++)
    pthread_join(calls[i].th, NULL);
  qsort(lat, PROBES, sizeof lat[0], cmp_double);
  int within = 0;
  for (int i = 0; i < PROBES; i++)
    within += lat[i] <= 0.1;
  int timeouts = 0, busy = 0;
  double slowest = 0;
  for (int i = 0; i < N; i++) {
    char t[96];
    problem_type(&calls[i].r, t, sizeof t);
    assert_int_equal(calls[i].r.code, 503);
    timeouts += strcmp(t, "urn:aerotether:problem:analysis-timeout") == 0;
    busy += strcmp(t, "urn:aerotether:problem:analysis-busy") == 0;
    if (calls[i].r.seconds > slowest) slowest = calls[i].r.seconds;
    free(calls[i].body);
    resp_free(&calls[i].r);
  }
  print_message("      %d /healthz probes over %.1f s during 8 statics of 500 elements: %d "
                "answered, %d within 100 ms, p50 %.1f ms, p99 %.1f ms, max %.1f ms; analyses: %d "
                "timed out (budget 2 s), %d refused busy, slowest reply %.2f s; load %s\n",
                PROBES, span, answered, within, 1e3 * lat[PROBES / 2], 1e3 * lat[PROBES * 99 / 100],
                1e3 * lat[PROBES - 1], timeouts, busy, slowest, support_loadavg());
  assert_int_equal(answered, PROBES);
  assert_true(within >= PROBES * 95 / 100);
  assert_int_equal(timeouts + busy, N);
  assert_true(timeouts >= 2);
  /* each ran at most its 2 s budget on one of the 2 threads: the last waited for 3 rounds */
  assert_true(slowest < (N / 2) * 2.0 + 4.0);
  stop(f);
}

/* One analysis thread, a queue of one: of three slow statics at once, at least one is
 * refused at once with 503 analysis-busy and a Retry-After. */
static void test_full_analysis_lane_503(void **state) {
  (void)state;
  server_config cfg = base_config();
  cfg.analysis_threads = 1;
  cfg.analysis_queue = 1;
  cfg.analysis_timeout_s = 1.5;
  fixture *f = start_with(&cfg);
  call calls[3];
  for (int i = 0; i < 3; i++) {
    calls[i] = (call){
        .path = "/v1/stability", .body = tether(150, 1, ""), .timeout_s = 30, .delay_s = 0.1 * i};
    pthread_create(&calls[i].th, NULL, call_main, &calls[i]);
  }
  int busy = 0;
  for (int i = 0; i < 3; i++) {
    pthread_join(calls[i].th, NULL);
    char t[96], ra[16] = "";
    problem_type(&calls[i].r, t, sizeof t);
    if (strcmp(t, "urn:aerotether:problem:analysis-busy") == 0) {
      busy++;
      assert_int_equal(calls[i].r.code, 503);
      assert_int_equal(resp_header(&calls[i].r, "Retry-After", ra, sizeof ra), 0);
      assert_true(atoi(ra) >= 1);
      assert_true(calls[i].r.seconds < 1.0);
      assert_schema(&calls[i].r, "Problem");
    }
    free(calls[i].body);
    resp_free(&calls[i].r);
  }
  assert_true(busy >= 1);
  stop(f);
}

/* A client that gives up (closes its connection) frees the analysis thread: with one
 * analysis thread (and one HTTP thread) and a 60 s budget, a small statics right after
 * answers within seconds. */
static void test_client_disconnect_stops_analysis(void **state) {
  (void)state;
  server_config cfg = base_config();
  cfg.http_threads = 1;
  cfg.analysis_threads = 1;
  cfg.analysis_timeout_s = 60;
  fixture *f = start_with(&cfg);
  char *slow = tether(500, 1, "");
  resp r = http("POST", "/v1/statics", slow, strlen(slow), NULL, 0.5); /* gives up at 0.5 s */
  assert_true(r.code == 0);
  resp_free(&r);
  free(slow);
  char *small = tether(5, 1, "");
  double t0 = now_s();
  r = http("POST", "/v1/statics", small, strlen(small), NULL, 20);
  double dt = now_s() - t0;
  print_message("      a small statics after a client gave up on a large one: %ld in %.2f s\n",
                r.code, dt);
  assert_int_equal(r.code, 200);
  assert_true(dt < 3.0);
  resp_free(&r);
  free(small);
  stop(f);
}

/* server_stop during an analysis: it stops at once, and the client gets 503 shutting-down. */
static void test_shutdown_stops_analysis(void **state) {
  (void)state;
  server_config cfg = base_config();
  cfg.analysis_timeout_s = 60;
  fixture *f = start_with(&cfg);
  call c = {.path = "/v1/statics", .body = tether(500, 1, ""), .timeout_s = 30};
  pthread_create(&c.th, NULL, call_main, &c);
  /* until the statics runs on the analysis lane (not a fixed time: a sanitizer build
   * takes seconds to get there) */
  pool_lane_stats ls = {0};
  for (double t1 = now_s(); ls.running == 0 && now_s() - t1 < 30; usleep(20000))
    pool_stats(f->srv->pool, POOL_LANE_ANALYSIS, &ls);
  assert_int_equal(ls.running, 1);
  usleep(200000);
  double t0 = now_s();
  server_stop(f->srv);
  f->srv = NULL;
  double dt = now_s() - t0;
  pthread_join(c.th, NULL);
  char t[96];
  print_message("      server_stop during a statics: %.2f s; the client got %ld %s\n", dt, c.r.code,
                problem_type(&c.r, t, sizeof t));
  assert_true(dt < 3.0);
  assert_int_equal(c.r.code, 503);
  assert_string_equal(t, "urn:aerotether:problem:shutting-down");
  free(c.body);
  resp_free(&c.r);
  stop(f);
}

/* The request's simulation.statics_max_iterations is bounded by the server's maximum:
 * 400 naming the field, on the analyses, /v1/validate and /v1/runs alike. */
static void test_statics_iterations_bounded(void **state) {
  (void)state;
  server_config cfg = base_config();
  cfg.max_statics_iterations = 100000;
  fixture *f = start_with(&cfg);
  char *big = tether(5, 1, ",\"statics_max_iterations\":100000000");
  const char *paths[] = {"/v1/statics", "/v1/stability", "/v1/validate", "/v1/runs"};
  for (int i = 0; i < 4; i++) {
    resp r = post(paths[i], big);
    if (r.code != 400) print_error("%s: %ld %s\n", paths[i], r.code, r.body);
    assert_int_equal(r.code, 400);
    assert_non_null(strstr(r.body, "\"pointer\":\"/simulation/statics_max_iterations\""));
    assert_non_null(strstr(r.body, "at most 100000"));
    resp_free(&r);
  }
  free(big);
  char *ok = tether(5, 1, ",\"statics_max_iterations\":100000");
  resp r = post("/v1/statics", ok);
  assert_int_equal(r.code, 200);
  resp_free(&r);
  free(ok);
  stop(f);
}

int main(void) {
  curl_global_init(CURL_GLOBAL_DEFAULT);
  openapi = support_load_json("api/openapi.json");
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_health_answers_during_analysis_flood),
      cmocka_unit_test(test_full_analysis_lane_503),
      cmocka_unit_test(test_client_disconnect_stops_analysis),
      cmocka_unit_test(test_shutdown_stops_analysis),
      cmocka_unit_test(test_statics_iterations_bounded),
  };
  int rc = cmocka_run_group_tests(tests, NULL, NULL);
  curl_global_cleanup();
  cJSON_Delete(openapi);
  return rc;
}
