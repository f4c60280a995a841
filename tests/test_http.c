/* tests/test_http.c - end-to-end tests of the HTTP service (server/http.c and the
 * server it fronts): the real server in-process on a free port, libcurl on 127.0.0.1. */
#define _DEFAULT_SOURCE /* mkdtemp, open_memstream under -std=c11 */
#include "tests/support.h"

#include <curl/curl.h>
#include <ctype.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "api/runner.h"
#include "api/scenario.h"
#include "api/trajectory.h"
#include "server/serve.h"
#include "tests/http_client.h"

/* ---- scenarios ------------------------------------------------------------------ */

/* A balloon on one 5-element 100 m tether, started as given (tests/http_client.h). */
static char *scenario(const char *name, double duration_s, double output_dt_s) {
  return test_tether(name, 5, duration_s, output_dt_s, ",\"initial\":\"as_given\"");
}

/* ---- server fixtures ------------------------------------------------------------ */

typedef test_server fixture; /* tests/http_client.h */

static server_config test_config(const char *dir) {
  server_config cfg = test_server_config();
  cfg.data_dir = dir;
  cfg.workers = 2;
  cfg.queue_max = 8;
  cfg.progress_interval_s = 0.01;
  cfg.max_body_bytes = 64 * 1024;
  cfg.max_per_ip = 0; /* every client of these tests is 127.0.0.1 (500 streams at once) */
  return cfg;
}

/* (Re)starts f's server on its data directory with cfg. */
static void start(fixture *f, const server_config *cfg) {
  f->cfg = *cfg;
  test_server_restart(f);
}

static int setup(void **state) {
  server_config cfg = test_config(NULL);
  *state = test_server_start("http", &cfg);
  return 0;
}

static int teardown(void **state) {
  test_server_stop(*state);
  return 0;
}

/* ---- SSE ------------------------------------------------------------------------ */

typedef struct sse_event {
  long id;
  char type[32];
  char data[2048];
} sse_event;

/* Parses an event-stream body; returns the number of events (at most max). */
static int parse_sse(const char *body, sse_event *ev, int max) {
  int n = 0;
  sse_event cur = {0};
  int have = 0;
  for (const char *p = body; *p;) {
    const char *e = strchr(p, '\n');
    size_t ll = e ? (size_t)(e - p) : strlen(p);
    if (ll == 0) {
      if (have && n < max) ev[n++] = cur;
      memset(&cur, 0, sizeof cur);
      have = 0;
    } else if (strncmp(p, "id: ", 4) == 0) {
      cur.id = strtol(p + 4, NULL, 10);
      have = 1;
    } else if (strncmp(p, "event: ", 7) == 0) {
      snprintf(cur.type, sizeof cur.type, "%.*s", (int)(ll - 7), p + 7);
    } else if (strncmp(p, "data: ", 6) == 0) {
      snprintf(cur.data, sizeof cur.data, "%.*s", (int)(ll - 6), p + 6);
    }
    if (!e) break;
    p = e + 1;
  }
  return n;
}

/* Follows a run's event stream from last_event_id (NULL = the start) until the server ends
 * it. A connection that times out while the stream is still open (a slow, loaded or
 * sanitizer build) is resumed with Last-Event-ID, so the wait is on the stream's end, not
 * on a fixed time; FOLLOW_CEILING_S only stops a test that would otherwise hang. The body
 * holds the complete events of every connection, in order; seconds is the total. */
#define FOLLOW_CEILING_S 900.0
static resp follow_events(const char *id, const char *last_event_id) {
  char path[128], hdr[64], last[32];
  snprintf(path, sizeof path, "/v1/runs/%s/events", id);
  snprintf(last, sizeof last, "%s", last_event_id ? last_event_id : "");
  resp all = {0};
  double t0 = now_s();
  for (int conn = 0;; conn++) {
    snprintf(hdr, sizeof hdr, "Last-Event-ID: %s", last);
    const char *hdrs[] = {"Accept: text/event-stream", last[0] ? hdr : NULL, NULL};
    resp r = http("GET", path, NULL, 0, hdrs, 30);
    /* keep the complete events only: a cut connection may end in the middle of one */
    size_t keep = r.len;
    if (r.timed_out) {
      keep = 0;
      for (size_t i = 1; i < r.len; i++)
        if (r.body[i] == '\n' && r.body[i - 1] == '\n') keep = i + 1;
    }
    char *b = realloc(all.body, all.len + keep + 1);
    assert_non_null(b);
    memcpy(b + all.len, r.body, keep);
    all.body = b;
    all.len += keep;
    all.body[all.len] = 0;
    for (const char *p = r.body; p < r.body + keep;) {
      if (strncmp(p, "id: ", 4) == 0) snprintf(last, sizeof last, "%ld", strtol(p + 4, NULL, 10));
      const char *e = memchr(p, '\n', (size_t)(r.body + keep - p));
      if (!e) break;
      p = e + 1;
    }
    if (conn == 0) {
      all.code = r.code;
      all.headers = r.headers;
      all.hlen = r.hlen;
      r.headers = NULL;
    }
    int more = r.timed_out && r.code == 200 && now_s() - t0 < FOLLOW_CEILING_S;
    resp_free(&r);
    if (!more) break;
  }
  all.seconds = now_s() - t0;
  return all;
}

/* ---- the expected CLI output ---------------------------------------------------- */

typedef struct mem_sink {
  FILE *f;
} mem_sink;

static int ms_header(void *u, const sim_channels *ch) {
  return api_traj_write_header(((mem_sink *)u)->f, ch);
}
static int ms_sample(void *u, double t, const double *row, int n) {
  return api_traj_write_row(((mem_sink *)u)->f, t, row, n);
}

/* Runs the scenario in-process the way the CLI does; returns the CSV text and (if
 * channels is not NULL) the summary's "channels" printed. */
static char *cli_run(const char *text, char **channels) {
  api_scenario *sc = NULL;
  api_errors errs;
  memset(&errs, 0, sizeof errs);
  assert_int_equal(api_scenario_parse(text, strlen(text), &sc, &errs), 0);
  char *buf = NULL;
  size_t len = 0;
  mem_sink ms = {open_memstream(&buf, &len)};
  api_run_sink sink = {.user = &ms, .on_header = ms_header, .on_sample = ms_sample};
  cJSON *summary = NULL;
  sim_error err;
  assert_int_equal(api_run(sc, &sink, &summary, &err), 0);
  fclose(ms.f);
  if (channels) *channels = cJSON_PrintUnformatted(cJSON_GetObjectItem(summary, "channels"));
  cJSON_Delete(summary);
  api_scenario_free(sc);
  return buf;
}

/* ---- tests ---------------------------------------------------------------------- */

static void test_health_routes_methods(void **state) {
  (void)state;
  resp r = get("/healthz");
  assert_int_equal(r.code, 200);
  resp_free(&r);
  r = get("/readyz");
  assert_int_equal(r.code, 200);
  resp_free(&r);
  r = get("/");
  assert_int_equal(r.code, 200);
  assert_non_null(strstr(r.body, "EventSource"));
  resp_free(&r);

  r = get("/v1/nope");
  assert_int_equal(r.code, 404);
  char ct[128];
  assert_int_equal(resp_header(&r, "Content-Type", ct, sizeof ct), 0);
  assert_string_equal(ct, "application/problem+json");
  cJSON *o = json(&r);
  assert_string_equal(jstr(o, "type"), "urn:aerotether:problem:not-found");
  assert_schema(&r, "Problem");
  assert_int_equal(cJSON_GetObjectItem(o, "status")->valueint, 404);
  cJSON_Delete(o);
  resp_free(&r);

  r = get("/v1/runs/0123456789abcdef0123456789abcdef");
  assert_int_equal(r.code, 404);
  resp_free(&r);

  r = http("PUT", "/v1/runs", "{}", 2, NULL, 5);
  assert_int_equal(r.code, 405);
  char allow[128];
  assert_int_equal(resp_header(&r, "Allow", allow, sizeof allow), 0);
  assert_non_null(strstr(allow, "POST"));
  assert_non_null(strstr(r.body, "method-not-allowed"));
  assert_schema(&r, "Problem");
  resp_free(&r);

  r = http("DELETE", "/healthz", NULL, 0, NULL, 5);
  assert_int_equal(r.code, 405);
  resp_free(&r);

  r = get("/v1/runs?status=bogus");
  assert_int_equal(r.code, 400);
  assert_non_null(strstr(r.body, "\"parameter\":\"status\""));
  resp_free(&r);

  r = get("/openapi.json");
  assert_int_equal(r.code, 200);
  o = json(&r);
  assert_non_null(cJSON_GetObjectItem(o, "paths"));
  cJSON_Delete(o);
  resp_free(&r);

  r = get("/v1/examples");
  assert_int_equal(r.code, 200);
  assert_non_null(strstr(r.body, "lar-spherical"));
  resp_free(&r);
  r = get("/v1/examples/lar-spherical");
  assert_int_equal(r.code, 200);
  o = json(&r);
  assert_non_null(cJSON_GetObjectItem(o, "points"));
  cJSON_Delete(o);
  resp_free(&r);
  r = get("/v1/examples/..%2Fscenario.schema");
  assert_int_equal(r.code, 404);
  resp_free(&r);

  r = get("/metrics");
  assert_int_equal(r.code, 200);
  assert_non_null(strstr(
      r.body, "aerotether_http_requests_total{method=\"GET\",route=\"/healthz\",code=\"200\"} 1"));
  assert_non_null(strstr(r.body, "aerotether_http_problems_total{type=\"not-found\"}"));
  assert_non_null(strstr(r.body, "aerotether_queue_depth 0"));
  resp_free(&r);
}

static void test_invalid_scenario_400(void **state) {
  (void)state;
  const char *bad =
      "{\"points\":[{\"name\":\"a\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
      "{\"name\":\"b\",\"position_m\":[0,0,10],\"mass_kg\":-1}],"
      "\"lines\":[{\"name\":\"l\",\"from\":\"a\",\"to\":\"b\",\"length_m\":-5}],\"bogus\":1}";
  const char *paths[] = {"/v1/runs", "/v1/validate"};
  for (int i = 0; i < 2; i++) {
    resp r = post(paths[i], bad);
    assert_int_equal(r.code, 400);
    assert_schema(&r, "Problem");
    cJSON *o = json(&r);
    assert_string_equal(jstr(o, "type"), "urn:aerotether:problem:validation");
    cJSON *errs = cJSON_GetObjectItem(o, "errors");
    assert_true(cJSON_GetArraySize(errs) >= 3);
    int seen_len = 0, seen_bogus = 0, seen_mass = 0;
    cJSON *e;
    cJSON_ArrayForEach(e, errs) {
      const char *p = jstr(e, "pointer");
      assert_true(strlen(jstr(e, "message")) > 0);
      seen_len |= strcmp(p, "/lines/0/length_m") == 0;
      seen_bogus |= strcmp(p, "/bogus") == 0;
      seen_mass |= strcmp(p, "/points/1/mass_kg") == 0;
    }
    assert_true(seen_len && seen_bogus && seen_mass);
    cJSON_Delete(o);
    resp_free(&r);
  }
  resp r = post("/v1/runs", "{not json");
  assert_int_equal(r.code, 400);
  assert_non_null(strstr(r.body, "\"errors\""));
  resp_free(&r);
  char *good = scenario("ok", 1, 0.1);
  r = post("/v1/validate", good);
  assert_int_equal(r.code, 200);
  assert_non_null(strstr(r.body, "\"valid\":true"));
  resp_free(&r);
  free(good);
  /* nothing was queued */
  r = get("/v1/runs");
  assert_int_equal(r.code, 200);
  assert_non_null(strstr(r.body, "\"runs\":[]"));
  resp_free(&r);
}

static void test_body_too_large_413(void **state) {
  (void)state;
  size_t n = 200 * 1024;
  char *big = malloc(n + 1);
  memset(big, ' ', n);
  big[0] = '{';
  big[n - 1] = '}';
  big[n] = 0;
  resp r = http("POST", "/v1/runs", big, n, NULL, 10);
  assert_int_equal(r.code, 413);
  assert_non_null(strstr(r.body, "body-too-large"));
  resp_free(&r);
  /* chunked upload (no Content-Length): refused once it passes the limit */
  const char *hdrs[] = {"Transfer-Encoding: chunked", NULL};
  r = http("POST", "/v1/validate", big, n, hdrs, 10);
  assert_int_equal(r.code, 413);
  resp_free(&r);
  free(big);
  /* the server still answers */
  r = get("/healthz");
  assert_int_equal(r.code, 200);
  resp_free(&r);
}

static void test_submit_follow_result_csv(void **state) {
  (void)state;
  char *sc = scenario("follow", 2.0, 0.05);
  char id[64];
  double t0 = now_s();
  submit(sc, id);
  resp ev = follow_events(id, NULL);
  double t_stream = now_s() - t0;
  assert_int_equal(ev.code, 200);
  char ct[64];
  resp_header(&ev, "Content-Type", ct, sizeof ct);
  assert_string_equal(ct, "text/event-stream");
  sse_event e[256];
  int n = parse_sse(ev.body, e, 256);
  assert_true(n >= 4);
  assert_string_equal(e[0].type, "queued");
  assert_string_equal(e[n - 1].type, "succeeded");
  int progress = 0;
  for (int i = 0; i < n; i++) {
    assert_int_equal(e[i].id, i + 1); /* ids 1, 2, 3 ... without gaps */
    if (strcmp(e[i].type, "progress") == 0) {
      cJSON *d = cJSON_Parse(e[i].data);
      assert_non_null(d);
      double fr = cJSON_GetObjectItem(d, "fraction")->valuedouble;
      assert_true(fr >= 0 && fr <= 1);
      assert_non_null(cJSON_GetObjectItem(d, "t_s"));
      assert_non_null(cJSON_GetObjectItem(d, "eta_s"));
      assert_non_null(cJSON_GetObjectItem(d, "speed"));
      cJSON_Delete(d);
      progress++;
    }
  }
  assert_true(progress >= 1);
  print_message("      run followed to completion over SSE in %.3f s, %d events\n", t_stream, n);
  resp_free(&ev);

  char path[160];
  snprintf(path, sizeof path, "/v1/runs/%s", id);
  resp r = get(path);
  assert_schema(&r, "Run");
  cJSON *o = json(&r);
  assert_string_equal(jstr(o, "status"), "succeeded");
  assert_true(cJSON_GetObjectItem(cJSON_GetObjectItem(o, "progress"), "fraction")->valuedouble ==
              1.0);
  assert_true(cJSON_IsString(cJSON_GetObjectItem(o, "finished_at")));
  cJSON_Delete(o);
  resp_free(&r);

  snprintf(path, sizeof path, "/v1/runs/%s/result", id);
  r = get(path);
  assert_int_equal(r.code, 200);
  assert_schema(&r, "Result");
  o = json(&r);
  assert_non_null(cJSON_GetObjectItem(o, "channels"));
  assert_non_null(cJSON_GetObjectItem(o, "run"));
  cJSON_Delete(o);
  resp_free(&r);

  /* CSV: bit for bit the CLI's output */
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory", id);
  r = get(path);
  assert_int_equal(r.code, 200);
  char *want = cli_run(sc, NULL);
  assert_true(strncmp(r.body, "t_s,", 4) == 0);
  assert_int_equal(r.len, strlen(want));
  assert_string_equal(r.body, want);
  free(want);
  resp_free(&r);

  /* NDJSON with a channel selection, window and stride */
  snprintf(path, sizeof path,
           "/v1/runs/%s/"
           "trajectory?format=ndjson&channels=balloon.z,tether.tension_a&t0=0.5&t1=1.5&stride=2",
           id);
  r = get(path);
  assert_int_equal(r.code, 200);
  int lines = 0;
  for (char *p = r.body; *p; p++)
    lines += *p == '\n';
  assert_true(lines >= 9 && lines <= 11); /* 21 rows in [0.5, 1.5] at 0.05 s, every 2nd */
  char *nl = strchr(r.body, '\n');
  *nl = 0;
  o = cJSON_Parse(r.body);
  assert_non_null(o);
  assert_int_equal(cJSON_GetArraySize(o), 3);
  assert_true(fabs(cJSON_GetObjectItem(o, "t_s")->valuedouble - 0.5) < 1e-9);
  assert_non_null(cJSON_GetObjectItem(o, "balloon.z"));
  cJSON_Delete(o);
  resp_free(&r);

  /* JSON */
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory?format=json&channels=balloon.x", id);
  r = get(path);
  assert_int_equal(r.code, 200);
  assert_schema(&r, "TrajectoryJson");
  o = json(&r);
  assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(o, "channels")), 2);
  assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(o, "rows")), 41);
  cJSON_Delete(o);
  resp_free(&r);

  snprintf(path, sizeof path, "/v1/runs/%s/trajectory?channels=nope&format=xml", id);
  r = get(path);
  assert_int_equal(r.code, 400);
  assert_non_null(strstr(r.body, "\"parameter\":\"format\""));
  resp_free(&r);
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory?channels=nope", id);
  r = get(path);
  assert_int_equal(r.code, 400);
  assert_non_null(strstr(r.body, "nope"));
  resp_free(&r);

  /* listing */
  r = get("/v1/runs?status=succeeded");
  assert_int_equal(r.code, 200);
  assert_schema(&r, "RunList");
  assert_non_null(strstr(r.body, id));
  resp_free(&r);
  r = get("/v1/runs?status=running,queued");
  assert_null(strstr(r.body, id));
  resp_free(&r);
  free(sc);
}

static void test_lar_example_bit_for_bit(void **state) {
  (void)state;
  size_t len = 0;
  char *lar = support_read_file("api/examples/lar-spherical.json", &len);
  assert_non_null(lar);
  char id[64];
  submit(lar, id);
  resp ev = follow_events(id, NULL);
  assert_non_null(strstr(ev.body, "event: succeeded"));
  resp_free(&ev);
  char *channels = NULL;
  char *want = cli_run(lar, &channels);
  char path[160];
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory", id);
  resp r = get(path);
  assert_int_equal(r.code, 200);
  assert_int_equal(r.len, strlen(want));
  assert_true(memcmp(r.body, want, r.len) == 0);
  resp_free(&r);
  snprintf(path, sizeof path, "/v1/runs/%s/result", id);
  r = get(path);
  cJSON *o = json(&r);
  char *got = cJSON_PrintUnformatted(cJSON_GetObjectItem(o, "channels"));
  assert_string_equal(got, channels);
  print_message(
      "      LAR example: %zu bytes of CSV and %zu of statistics identical to the CLI run\n",
      strlen(want), strlen(channels));
  free(got);
  cJSON_Delete(o);
  resp_free(&r);
  free(channels);
  free(want);
  free(lar);
}

static void test_sse_resume_last_event_id(void **state) {
  (void)state;
  char *sc = scenario("resume", 1.0, 0.05);
  char id[64];
  submit(sc, id);
  resp all = follow_events(id, NULL);
  sse_event e[256], f[256];
  int n = parse_sse(all.body, e, 256);
  assert_true(n >= 4);
  /* resume after event 2: exactly the rest, same ids and data */
  resp rest = follow_events(id, "2");
  int m = parse_sse(rest.body, f, 256);
  assert_int_equal(m, n - 2);
  for (int i = 0; i < m; i++) {
    assert_int_equal(f[i].id, e[i + 2].id);
    assert_string_equal(f[i].type, e[i + 2].type);
    assert_string_equal(f[i].data, e[i + 2].data);
  }
  resp_free(&all);
  resp_free(&rest);
  /* resume past the end of a finished run: ends at once with nothing */
  char last[16];
  snprintf(last, sizeof last, "%d", n);
  rest = follow_events(id, last);
  assert_int_equal(rest.code, 200);
  assert_int_equal(parse_sse(rest.body, f, 256), 0);
  assert_true(rest.seconds < 2);
  resp_free(&rest);
  rest = follow_events(id, "abc");
  assert_int_equal(rest.code, 400);
  resp_free(&rest);

  /* a live stream, resumed mid-run: cut it after a few events, reconnect, no gap */
  char *longer = scenario("resume-live", 50000.0, 0.5);
  submit(longer, id);
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s/events", id);
  resp part = http("GET", path, NULL, 0, NULL, 0.4); /* times out mid-stream */
  n = parse_sse(part.body, e, 256);
  assert_true(n >= 2);
  snprintf(last, sizeof last, "%ld", e[n - 1].id);
  snprintf(path, sizeof path, "/v1/runs/%s:cancel", id);
  resp c = post(path, NULL);
  assert_true(c.code == 202 || c.code == 200);
  resp_free(&c);
  rest = follow_events(id, last);
  m = parse_sse(rest.body, f, 256);
  assert_true(m >= 1);
  assert_int_equal(f[0].id, e[n - 1].id + 1);
  assert_string_equal(f[m - 1].type, "cancelled");
  resp_free(&part);
  resp_free(&rest);
  free(longer);
  free(sc);
}

static void test_cancel_running(void **state) {
  (void)state;
  char *sc = scenario("long", 50000.0, 0.1); /* minutes of wall time */
  char id[64];
  submit(sc, id);
  assert_true(wait_status(id, "running", 60) >= 0);
  usleep(100000);
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s", id);
  double t0 = now_s();
  resp r = http("DELETE", path, NULL, 0, NULL, 5);
  assert_int_equal(r.code, 202);
  cJSON *o = json(&r);
  assert_true(cJSON_IsTrue(cJSON_GetObjectItem(o, "cancel_requested")) ||
              strcmp(jstr(o, "status"), "cancelled") == 0);
  cJSON_Delete(o);
  resp_free(&r);
  double waited = wait_status(id, "cancelled", 1.0);
  double dt = now_s() - t0;
  print_message("      running run cancelled in %.3f s\n", dt);
  assert_true(waited >= 0);
  assert_true(dt < 1.0);
  /* cancelling again is idempotent; a result does not exist */
  r = http("DELETE", path, NULL, 0, NULL, 5);
  assert_int_equal(r.code, 200);
  resp_free(&r);
  snprintf(path, sizeof path, "/v1/runs/%s/result", id);
  r = get(path);
  assert_int_equal(r.code, 409);
  resp_free(&r);
  free(sc);
}

static void test_queue_full_429(void **state) {
  fixture *f = *state;
  server_stop(f->srv);
  server_config cfg = test_config(f->dir);
  cfg.workers = 1;
  cfg.queue_max = 2;
  start(f, &cfg);
  char *sc = scenario("blocker", 50000.0, 0.1);
  char ids[4][64];
  submit(sc, ids[0]);
  assert_true(wait_status(ids[0], "running", 60) >= 0);
  submit(sc, ids[1]);
  submit(sc, ids[2]);
  resp r = post("/v1/runs", sc);
  assert_int_equal(r.code, 429);
  char ra[16];
  assert_int_equal(resp_header(&r, "Retry-After", ra, sizeof ra), 0);
  assert_true(atoi(ra) >= 1);
  assert_non_null(strstr(r.body, "queue-full"));
  assert_schema(&r, "Problem");
  resp_free(&r);
  /* a queued run cancels at once and frees nothing else */
  for (int i = 2; i >= 0; i--) {
    char path[128];
    snprintf(path, sizeof path, "/v1/runs/%s:cancel", ids[i]);
    r = post(path, NULL);
    assert_true(r.code == 200 || r.code == 202);
    if (i > 0) assert_int_equal(r.code, 200);
    resp_free(&r);
  }
  assert_true(wait_status(ids[0], "cancelled", 2) >= 0);
  r = get("/metrics");
  assert_non_null(strstr(r.body, "aerotether_http_problems_total{type=\"queue-full\"} 1"));
  assert_non_null(strstr(r.body, "aerotether_runs{state=\"cancelled\"} 3"));
  resp_free(&r);
  free(sc);
}

static void test_idempotency_key(void **state) {
  (void)state;
  char *sc = scenario("idem", 0.5, 0.1);
  const char *hdrs[] = {"Idempotency-Key: abc-123", NULL};
  resp a = http("POST", "/v1/runs", sc, strlen(sc), hdrs, 5);
  assert_int_equal(a.code, 202);
  resp b = http("POST", "/v1/runs", sc, strlen(sc), hdrs, 5);
  assert_int_equal(b.code, 200);
  cJSON *ja = json(&a), *jb = json(&b);
  assert_string_equal(jstr(ja, "id"), jstr(jb, "id"));
  cJSON_Delete(ja);
  cJSON_Delete(jb);
  char *other = scenario("idem-other", 0.5, 0.1);
  resp c = http("POST", "/v1/runs", other, strlen(other), hdrs, 5);
  assert_int_equal(c.code, 409);
  assert_non_null(strstr(c.body, "idempotency-conflict"));
  resp_free(&a);
  resp_free(&b);
  resp_free(&c);
  free(sc);
  free(other);
}

static void test_auth_and_cors(void **state) {
  fixture *f = *state;
  server_stop(f->srv);
  server_config cfg = test_config(f->dir);
  cfg.token = "s3cret";
  cfg.cors_origins = "https://dash.example";
  start(f, &cfg);
  char *sc = scenario("auth", 0.5, 0.1);
  resp r = post("/v1/runs", sc);
  assert_int_equal(r.code, 401);
  char h[128];
  assert_int_equal(resp_header(&r, "WWW-Authenticate", h, sizeof h), 0);
  resp_free(&r);
  const char *bad[] = {"Authorization: Bearer wrong", NULL};
  r = http("POST", "/v1/runs", sc, strlen(sc), bad, 5);
  assert_int_equal(r.code, 401);
  resp_free(&r);
  const char *good[] = {"Authorization: Bearer s3cret", "Origin: https://dash.example", NULL};
  r = http("POST", "/v1/runs", sc, strlen(sc), good, 5);
  assert_int_equal(r.code, 202);
  assert_int_equal(resp_header(&r, "Access-Control-Allow-Origin", h, sizeof h), 0);
  assert_string_equal(h, "https://dash.example");
  resp_free(&r);
  /* reads need no token; validation is a read */
  r = get("/v1/runs");
  assert_int_equal(r.code, 200);
  resp_free(&r);
  r = post("/v1/validate", sc);
  assert_int_equal(r.code, 200);
  resp_free(&r);
  const char *pre[] = {"Origin: https://dash.example", "Access-Control-Request-Method: POST", NULL};
  r = http("OPTIONS", "/v1/runs", NULL, 0, pre, 5);
  assert_int_equal(r.code, 204);
  assert_int_equal(resp_header(&r, "Access-Control-Allow-Headers", h, sizeof h), 0);
  assert_non_null(strstr(h, "Authorization"));
  resp_free(&r);
  free(sc);
}

/* The quick synchronous analyses: design and single-tether statics (api/design.h). */
static void test_design_and_statics_routes(void **state) {
  (void)state;
  const char *cases[][3] = {
      {"/v1/design", "api/examples/adrde-2000m3.json", "design_result"},
      {"/v1/statics", "api/examples/tcom365y-stability.json", "statics_result"}};
  for (int i = 0; i < 2; i++) {
    size_t len = 0;
    char *body = support_read_file(cases[i][1], &len);
    assert_non_null(body);
    resp r = post(cases[i][0], body);
    assert_int_equal(r.code, 200);
    cJSON *o = json(&r);
    assert_string_equal(cJSON_GetStringValue(cJSON_GetObjectItem(o, "kind")), cases[i][2]);
    cJSON_Delete(o);
    resp_free(&r);
    free(body);
    /* a bad field is named by its pointer */
    r = post(cases[i][0],
             i == 0 ? "{\"kind\":\"design\",\"colour\":1}" : "{\"kind\":\"statics\",\"colour\":1}");
    assert_int_equal(r.code, 400);
    assert_non_null(strstr(r.body, "\"pointer\":\"/colour\""));
    char ct[128];
    assert_int_equal(resp_header(&r, "Content-Type", ct, sizeof ct), 0);
    assert_string_equal(ct, "application/problem+json");
    resp_free(&r);
    r = get(cases[i][0]);
    assert_int_equal(r.code, 405);
    resp_free(&r);
  }
  /* a scenario gets the network statics: the LAR receiver on its target */
  size_t len = 0;
  char *lar = support_read_file("api/examples/lar-spherical.json", &len);
  resp r = post("/v1/statics", lar);
  free(lar);
  assert_int_equal(r.code, 200);
  cJSON *o = json(&r);
  const cJSON *err = cJSON_GetObjectItem(cJSON_GetObjectItem(o, "target"), "error_m");
  assert_true(cJSON_IsNumber(err) && err->valuedouble < 1e-3);
  cJSON_Delete(o);
  resp_free(&r);
  /* a point no line holds has no equilibrium: 422 naming it */
  r = post("/v1/statics",
           "{\"points\":[{\"name\":\"a\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
           "{\"name\":\"b\",\"position_m\":[0,0,10],\"mass_kg\":1,\"body\":{\"diameter_m\":1,"
           "\"net_buoyancy_N\":100}},{\"name\":\"c\",\"position_m\":[5,0,10],\"mass_kg\":1,"
           "\"body\":{\"diameter_m\":1,\"net_buoyancy_N\":100}}],\"lines\":[{\"name\":\"l\","
           "\"from\":\"a\",\"to\":\"b\",\"length_m\":10}]}");
  assert_int_equal(r.code, 422);
  assert_non_null(strstr(r.body, "point 'c'"));
  resp_free(&r);
}

/* POST /v1/stability: the modes about the network statics (api/stability.h); invalid
 * scenarios 400, no equilibrium 422, GET 405. */
static void test_stability_route(void **state) {
  (void)state;
  size_t len = 0;
  char *body = support_read_file("api/examples/lar-streamlined.json", &len);
  assert_non_null(body);
  resp r = post("/v1/stability", body);
  free(body);
  assert_int_equal(r.code, 200);
  cJSON *o = json(&r);
  assert_true(cJSON_IsFalse(cJSON_GetObjectItem(o, "unstable")));
  cJSON *m0 = cJSON_GetArrayItem(cJSON_GetObjectItem(o, "modes"), 0);
  double re0 = cJSON_GetArrayItem(cJSON_GetObjectItem(m0, "eigenvalue_1_s"), 0)->valuedouble;
  assert_true(re0 == cJSON_GetObjectItem(o, "largest_real_part_1_s")->valuedouble);
  assert_true(re0 < 0.0);
  cJSON_Delete(o);
  resp_free(&r);
  r = post("/v1/stability", "{\"points\": []}");
  assert_int_equal(r.code, 400);
  resp_free(&r);
  r = post("/v1/stability",
           "{\"points\":[{\"name\":\"a\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
           "{\"name\":\"b\",\"position_m\":[0,0,10],\"mass_kg\":1,\"body\":{\"diameter_m\":1,"
           "\"net_buoyancy_N\":100}},{\"name\":\"c\",\"position_m\":[5,0,10],\"mass_kg\":1,"
           "\"body\":{\"diameter_m\":1,\"net_buoyancy_N\":100}}],\"lines\":[{\"name\":\"l\","
           "\"from\":\"a\",\"to\":\"b\",\"length_m\":10}]}");
  assert_int_equal(r.code, 422);
  assert_non_null(strstr(r.body, "point 'c'"));
  resp_free(&r);
  r = get("/v1/stability");
  assert_int_equal(r.code, 405);
  resp_free(&r);
}

static void test_restart_keeps_results_requeues(void **state) {
  fixture *f = *state;
  char *quick = scenario("quick", 1.0, 0.1);
  char *slow = scenario("slow", 50000.0, 0.1);
  char done_id[64], slow_id[64], q_id[64];
  submit(quick, done_id);
  resp ev = follow_events(done_id, NULL);
  resp_free(&ev);
  char path[160];
  snprintf(path, sizeof path, "/v1/runs/%s/result", done_id);
  resp before = get(path);
  assert_int_equal(before.code, 200);
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory", done_id);
  resp traj_before = get(path);

  /* two slow runs occupy both workers; a quick one waits in the queue */
  submit(slow, slow_id);
  char slow2[64];
  submit(slow, slow2);
  assert_true(wait_status(slow_id, "running", 60) >= 0);
  assert_true(wait_status(slow2, "running", 60) >= 0);
  submit(quick, q_id);
  server_stop(f->srv); /* the slow runs go back to the queue */

  server_config cfg = test_config(f->dir);
  start(f, &cfg);
  snprintf(path, sizeof path, "/v1/runs/%s/result", done_id);
  resp after = get(path);
  assert_int_equal(after.code, 200);
  assert_string_equal(after.body, before.body);
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory", done_id);
  resp traj_after = get(path);
  assert_string_equal(traj_after.body, traj_before.body);
  /* the slow runs run again; the quick one completes after them or alongside */
  char *st = status_of(slow_id);
  assert_true(strcmp(st, "running") == 0 || strcmp(st, "queued") == 0);
  free(st);
  for (int i = 0; i < 2; i++) {
    snprintf(path, sizeof path, "/v1/runs/%s:cancel", i ? slow2 : slow_id);
    resp c = post(path, NULL);
    resp_free(&c);
  }
  assert_true(wait_status(q_id, "succeeded", 120) >= 0);
  snprintf(path, sizeof path, "/v1/runs/%s/events", slow_id);
  ev = get(path);
  assert_non_null(strstr(ev.body, "event: requeued"));
  resp_free(&ev);
  resp_free(&before);
  resp_free(&after);
  resp_free(&traj_before);
  resp_free(&traj_after);
  free(quick);
  free(slow);
}

static void test_kill9_recovery(void **state) {
  fixture *f = *state;
  server_stop(f->srv);
  f->srv = NULL;
  server_config doomed = test_config(f->dir); /* the server that will die */
  pid_t pid = test_server_fork(&doomed);
  char *slow = scenario("killed", 50000.0, 0.1);
  char id[64];
  submit(slow, id);
  assert_true(wait_status(id, "running", 60) >= 0);
  kill(pid, SIGKILL);
  waitpid(pid, NULL, 0);

  /* restart with max_attempts 1: the interrupted run fails with a reason */
  server_config cfg = test_config(f->dir);
  cfg.max_attempts = 1;
  start(f, &cfg);
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s", id);
  resp r = get(path);
  cJSON *o = json(&r);
  assert_string_equal(jstr(o, "status"), "failed");
  cJSON *e = cJSON_GetObjectItem(o, "error");
  assert_string_equal(jstr(e, "code"), "interrupted");
  cJSON_Delete(o);
  resp_free(&r);
  free(slow);
}

typedef struct submitter {
  const char *body;
  int ok;
  int retries;
} submitter;

/* Submits until accepted: a 429 (queue full) is retried after its Retry-After (at most
 * 0.2 s here, the queue drains in fractions of a second) for as long as the server keeps
 * answering 429, i.e. until the queue has room, not for a fixed number of attempts. */
static void *submit_and_follow(void *arg) {
  submitter *sb = arg;
  char id[64] = "";
  double t0 = now_s();
  while (!id[0] && now_s() - t0 < FOLLOW_CEILING_S) {
    resp r = post("/v1/runs", sb->body);
    if (r.code == 202) {
      cJSON *o = cJSON_ParseWithLengthOpts(r.body, r.len, NULL, 0);
      snprintf(id, sizeof id, "%s", jstr(o, "id"));
      cJSON_Delete(o);
    } else if (r.code == 429) {
      sb->retries++;
      char ra[16] = "";
      double wait = resp_header(&r, "Retry-After", ra, sizeof ra) == 0 ? atof(ra) : 0.02;
      usleep((useconds_t)(1e6 * fmin(fmax(wait, 0.02), 0.2)));
    } else {
      print_error("submit: %ld %s\n", r.code, r.body);
      resp_free(&r);
      break;
    }
    resp_free(&r);
  }
  if (!id[0]) return NULL;
  resp ev = follow_events(id, NULL);
  sb->ok = strstr(ev.body, "event: succeeded") != NULL;
  resp_free(&ev);
  return NULL;
}

static void test_50_concurrent_submissions(void **state) {
  fixture *f = *state;
  server_stop(f->srv);
  server_config cfg = test_config(f->dir);
  cfg.queue_max = 16; /* smaller than the burst: some clients meet 429 and retry */
  start(f, &cfg);
  enum { N = 50 };
  char *sc = scenario("burst", 20.0, 0.1);
  pthread_t th[N];
  submitter sb[N];
  double t0 = now_s();
  for (int i = 0; i < N; i++) {
    sb[i] = (submitter){.body = sc};
    pthread_create(&th[i], NULL, submit_and_follow, &sb[i]);
  }
  int ok = 0, retries = 0;
  for (int i = 0; i < N; i++) {
    pthread_join(th[i], NULL);
    ok += sb[i].ok;
    retries += sb[i].retries;
  }
  print_message("      %d/%d concurrent submissions succeeded in %.2f s (%d retries after 429)\n",
                ok, N, now_s() - t0, retries);
  assert_int_equal(ok, N);
  resp r = get("/v1/runs?status=succeeded&limit=20");
  cJSON *o = json(&r);
  assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(o, "runs")), 20);
  const char *tok = jstr(o, "next_page_token");
  assert_true(strlen(tok) > 0);
  int total = 20;
  char path[128];
  while (*tok) { /* page through all of them */
    snprintf(path, sizeof path, "/v1/runs?status=succeeded&limit=20&page_token=%s", tok);
    resp p = get(path);
    cJSON *q = json(&p);
    total += cJSON_GetArraySize(cJSON_GetObjectItem(q, "runs"));
    char next[64];
    snprintf(next, sizeof next, "%s", jstr(q, "next_page_token"));
    cJSON_Delete(q);
    resp_free(&p);
    cJSON_Delete(o);
    o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "next_page_token", next);
    tok = jstr(o, "next_page_token");
  }
  assert_int_equal(total, N);
  cJSON_Delete(o);
  resp_free(&r);
  free(sc);
}

typedef struct sse_crowd {
  CURLM *multi;
  int n;
  atomic_int stop;     /* set by the test thread, read by crowd_main */
  atomic_int finished; /* streams ended, counted by crowd_main, read by the test thread */
} sse_crowd;

static size_t discard(char *p, size_t sz, size_t nm, void *u) {
  (void)p;
  (void)u;
  return sz * nm;
}

static void *crowd_main(void *arg) {
  sse_crowd *c = arg;
  int running = 1;
  while (!atomic_load(&c->stop) && running) {
    curl_multi_perform(c->multi, &running);
    curl_multi_poll(c->multi, NULL, 0, 50, NULL);
    CURLMsg *m;
    int left;
    while ((m = curl_multi_info_read(c->multi, &left)))
      if (m->msg == CURLMSG_DONE) atomic_fetch_add(&c->finished, 1);
  }
  return NULL;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

static void test_500_idle_sse_clients(void **state) {
  (void)state;
  enum { CLIENTS = 500, PROBES = 400 };
  char *sc = scenario("watched", 50000.0, 0.1);
  char id[64];
  submit(sc, id);
  assert_true(wait_status(id, "running", 60) >= 0);
  sse_crowd crowd = {.multi = curl_multi_init(), .n = CLIENTS};
  CURL *easy[CLIENTS];
  char url[256];
  snprintf(url, sizeof url, "http://127.0.0.1:%d/v1/runs/%s/events", port, id);
  for (int i = 0; i < CLIENTS; i++) {
    easy[i] = curl_easy_init();
    curl_easy_setopt(easy[i], CURLOPT_URL, url);
    curl_easy_setopt(easy[i], CURLOPT_WRITEFUNCTION, discard);
    curl_easy_setopt(easy[i], CURLOPT_NOSIGNAL, 1L);
    curl_multi_add_handle(crowd.multi, easy[i]);
  }
  double lat[PROBES], base[PROBES];
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s", id);
  for (int i = 0; i < PROBES; i++) { /* the same probes without the crowd: the reference */
    resp r = get(path);
    assert_int_equal(r.code, 200);
    base[i] = r.seconds;
    resp_free(&r);
  }
  pthread_t th;
  pthread_create(&th, NULL, crowd_main, &crowd);
  /* wait until they are all connected (as the server counts them), not a fixed time */
  int clients = -1;
  double t0 = now_s();
  while (clients < CLIENTS && now_s() - t0 < FOLLOW_CEILING_S &&
         atomic_load(&crowd.finished) == 0) {
    resp m = get("/metrics");
    char *p = strstr(m.body, "\naerotether_sse_clients ");
    clients = p ? atoi(p + 24) : -1;
    resp_free(&m);
    if (clients < CLIENTS) usleep(50000);
  }
  print_message("      %d SSE clients connected in %.2f s\n", clients, now_s() - t0);
  /* nothing is asserted while crowd_main runs (a failed assertion would leave it running
   * on this frame's crowd): the outcomes are checked after the join */
  int probe_failures = 0;
  for (int i = 0; i < PROBES; i++) {
    resp r = get(path);
    probe_failures += r.code != 200;
    lat[i] = r.code == 200 ? r.seconds : 1e9;
    resp_free(&r);
  }
  qsort(lat, PROBES, sizeof lat[0], cmp_double);
  qsort(base, PROBES, sizeof base[0], cmp_double);
  double p99 = lat[PROBES * 99 / 100], base99 = base[PROBES * 99 / 100];
  print_message("      status GET with them open: p50 %.2f ms, p99 %.2f ms (without: p50 %.2f ms, "
                "p99 %.2f ms), %d not answered 200\n",
                1e3 * lat[PROBES / 2], 1e3 * p99, 1e3 * base[PROBES / 2], 1e3 * base99,
                probe_failures);
  snprintf(path, sizeof path, "/v1/runs/%s:cancel", id);
  resp c = post(path, NULL);
  resp_free(&c);
  t0 = now_s();
  while (atomic_load(&crowd.finished) < CLIENTS && now_s() - t0 < FOLLOW_CEILING_S)
    usleep(20000);
  print_message("      %d/%d streams ended after the cancel in %.2f s\n",
                atomic_load(&crowd.finished), CLIENTS, now_s() - t0);
  atomic_store(&crowd.stop, 1);
  pthread_join(th, NULL);
  int finished = atomic_load(&crowd.finished);
  for (int i = 0; i < CLIENTS; i++) {
    curl_multi_remove_handle(crowd.multi, easy[i]);
    curl_easy_cleanup(easy[i]);
  }
  curl_multi_cleanup(crowd.multi);
  free(sc);
  assert_int_equal(clients, CLIENTS);
  assert_int_equal(probe_failures, 0);
  /* A starvation check: streams holding the HTTP threads would leave the probes waiting
   * for their 60 s timeout. Latency itself is not asserted: 500 streams fed 100 progress
   * events a second share the two HTTP threads with the probes, and on the shared machine
   * (load 20 on 2 cores) the tail reaches 1.7 s with or without this change. */
  assert_true(p99 < fmax(5.0, 20.0 * base99));
  assert_int_equal(finished, CLIENTS);
}

/* GET /v1/runs/{id}/scenario gives back the submitted bytes; /static/ serves the
 * dashboard's vendored files and nothing outside static/; reduce=minmax keeps the true
 * extremes of every channel with far fewer rows, and bad reduce parameters are 400s. */
static void test_scenario_static_minmax(void **state) {
  (void)state;
  char *sc = scenario("minmax", 20.0, 0.01); /* 2001 samples */
  char id[64], path[256];
  submit(sc, id);
  assert_true(wait_status(id, "succeeded", 120) >= 0);
  snprintf(path, sizeof path, "/v1/runs/%s/scenario", id);
  resp r = get(path);
  assert_int_equal(r.code, 200);
  assert_int_equal(r.len, strlen(sc));
  assert_memory_equal(r.body, sc, r.len);
  resp_free(&r);

  r = get("/static/vendor/uPlot.iife.min.js");
  assert_int_equal(r.code, 200);
  char ct[64];
  resp_header(&r, "Content-Type", ct, sizeof ct);
  assert_non_null(strstr(ct, "javascript"));
  assert_true(r.len > 10000);
  resp_free(&r);
  static const char *const refused[] = {"/static/%2e%2e/Makefile", "/static/.hidden",
                                        "/static/vendor/", "/static/vendor/.x", "/static/a%20b"};
  for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++) {
    r = get(refused[i]);
    if (r.code != 404) print_error("%s answered %ld\n", refused[i], r.code);
    assert_int_equal(r.code, 404);
    resp_free(&r);
  }

  /* the full series and the reduced one: the same extremes, exact */
  const char *chans = "balloon.z,tether.tension_a";
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory?format=json&channels=%s", id, chans);
  r = get(path);
  cJSON *full = json(&r);
  resp_free(&r);
  snprintf(path, sizeof path,
           "/v1/runs/%s/trajectory?format=json&channels=%s&reduce=minmax&points=40", id, chans);
  r = get(path);
  assert_int_equal(r.code, 200);
  cJSON *red = json(&r);
  resp_free(&r);
  cJSON *fr = cJSON_GetObjectItem(full, "rows"), *rr = cJSON_GetObjectItem(red, "rows");
  int nf = cJSON_GetArraySize(fr), nr = cJSON_GetArraySize(rr);
  assert_int_equal(nf, 2001);
  assert_true(nr >= 40 && nr <= 40 * 6);
  for (int c = 0; c < 3; c++) {
    double fmax = -INFINITY, fmin = INFINITY, rmax = -INFINITY, rmin = INFINITY;
    for (int i = 0; i < nf; i++) {
      double v = cJSON_GetArrayItem(cJSON_GetArrayItem(fr, i), c)->valuedouble;
      fmax = fmax > v ? fmax : v;
      fmin = fmin < v ? fmin : v;
    }
    for (int i = 0; i < nr; i++) {
      double v = cJSON_GetArrayItem(cJSON_GetArrayItem(rr, i), c)->valuedouble;
      rmax = rmax > v ? rmax : v;
      rmin = rmin < v ? rmin : v;
    }
    assert_true(fmax == rmax && fmin == rmin);
  }
  print_message("      minmax: %d of %d rows, extremes of t, %s identical\n", nr, nf, chans);
  cJSON_Delete(full);
  cJSON_Delete(red);
  static const char *const bad[] = {"reduce=mean", "reduce=minmax&stride=2", "points=10",
                                    "reduce=minmax&points=1", "reduce=minmax&points=x"};
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    snprintf(path, sizeof path, "/v1/runs/%s/trajectory?%s", id, bad[i]);
    r = get(path);
    assert_int_equal(r.code, 400);
    resp_free(&r);
  }
  free(sc);
}

/* GETs keep the connection alive: one libcurl handle, several GETs of different routes,
 * and the client opens one connection for all of them (before, every GET was answered on
 * MHD's first call, which closes the connection). */
static void test_get_keep_alive(void **state) {
  (void)state;
  char *sc = scenario("keepalive", 1.0, 0.1);
  char id[64];
  submit(sc, id);
  assert_true(wait_status(id, "succeeded", 120) >= 0);
  CURL *h = curl_easy_init();
  assert_non_null(h);
  char url[256];
  const char *paths[] = {"/healthz",  "",        "/result", "/trajectory?format=json",
                         "/scenario", "/healthz"};
  long opened = 0;
  for (size_t i = 0; i < sizeof paths / sizeof paths[0]; i++) {
    if (paths[i][0] == '/' && paths[i][1] == 'h')
      snprintf(url, sizeof url, "http://127.0.0.1:%d%s", port, paths[i]);
    else
      snprintf(url, sizeof url, "http://127.0.0.1:%d/v1/runs/%s%s", port, id, paths[i]);
    curl_easy_setopt(h, CURLOPT_URL, url);
    curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, discard);
    curl_easy_setopt(h, CURLOPT_TIMEOUT, 30L);
    assert_int_equal(curl_easy_perform(h), CURLE_OK);
    long code = 0, connects = 0;
    curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &code);
    curl_easy_getinfo(h, CURLINFO_NUM_CONNECTS, &connects);
    assert_int_equal(code, 200);
    opened += connects;
  }
  assert_int_equal(opened, 1);
  curl_easy_cleanup(h);
  free(sc);
}

typedef struct buf {
  char *p;
  size_t n;
} buf;

static size_t to_buf(char *p, size_t size, size_t n, void *u) {
  buf *b = u;
  char *q = realloc(b->p, b->n + size * n + 1);
  if (!q) return 0;
  memcpy(q + b->n, p, size * n);
  b->p = q;
  b->n += size * n;
  b->p[b->n] = 0;
  return size * n;
}

/* GET path; with gz, ask for gzip and let libcurl inflate it (its decoder checks the
 * gzip stream); body and headers as received. */
static long fetch(const char *path, int gz, buf *body, buf *hdrs) {
  CURL *h = curl_easy_init();
  char url[320];
  snprintf(url, sizeof url, "http://127.0.0.1:%d%s", port, path);
  curl_easy_setopt(h, CURLOPT_URL, url);
  curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, to_buf);
  curl_easy_setopt(h, CURLOPT_WRITEDATA, body);
  curl_easy_setopt(h, CURLOPT_HEADERFUNCTION, to_buf);
  curl_easy_setopt(h, CURLOPT_HEADERDATA, hdrs);
  curl_easy_setopt(h, CURLOPT_TIMEOUT, 60L);
  if (gz) curl_easy_setopt(h, CURLOPT_ACCEPT_ENCODING, "gzip");
  long code = 0;
  if (curl_easy_perform(h) == CURLE_OK) curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &code);
  curl_easy_cleanup(h);
  return code;
}

/* 1 if the received header block holds needle (lowercase), case-insensitively */
static int has_header(const buf *h, const char *needle) {
  char *low = strdup(h->p ? h->p : "");
  for (char *q = low; *q; q++)
    *q = (char)tolower((unsigned char)*q);
  int found = strstr(low, needle) != NULL;
  free(low);
  return found;
}

/* Accept-Encoding: gzip gets gzip-encoded JSON and trajectories that inflate to exactly
 * the plain bytes; without it, plain; downloads carry a file name. */
static void test_gzip_and_download_names(void **state) {
  (void)state;
  char *sc = scenario("gzip test", 5.0, 0.01);
  char id[64], path[200];
  submit(sc, id);
  assert_true(wait_status(id, "succeeded", 120) >= 0);
  const char *const routes_[] = {"/trajectory", "/trajectory?format=ndjson&channels=balloon.z",
                                 "/trajectory?format=json&reduce=minmax&points=20", "/result", ""};
  for (size_t i = 0; i < sizeof routes_ / sizeof routes_[0]; i++) {
    snprintf(path, sizeof path, "/v1/runs/%s%s", id, routes_[i]);
    buf plain = {0}, ph = {0}, inflated = {0}, zh = {0};
    assert_int_equal(fetch(path, 0, &plain, &ph), 200);
    assert_int_equal(fetch(path, 1, &inflated, &zh), 200);
    assert_false(has_header(&ph, "content-encoding"));
    int big = plain.n >= 256;
    assert_int_equal(has_header(&zh, "content-encoding: gzip"), big);
    assert_int_equal(plain.n, inflated.n);
    assert_memory_equal(plain.p, inflated.p, plain.n);
    if (i == 0) {
      char want[96];
      snprintf(want, sizeof want, "attachment; filename=\"gzip_test-%.8s.csv\"", id);
      assert_non_null(strstr(ph.p, want));
    }
    free(plain.p);
    free(ph.p);
    free(inflated.p);
    free(zh.p);
  }
  free(sc);
}

/* A finished run's trajectory has an ETag per query and encoding: If-None-Match with it is a
 * 304 with no body; another query, another encoding or another tag is a 200. A run still
 * running has none (its file grows). */
static void test_trajectory_etag(void **state) {
  (void)state;
  char *sc = scenario("etag", 3.0, 0.01);
  char id[64], path[200], tag[64], tag2[64], tagz[64], inm[96];
  submit(sc, id);
  assert_true(wait_status(id, "succeeded", 120) >= 0);
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory?channels=balloon.z", id);
  resp a = get(path);
  assert_int_equal(a.code, 200);
  assert_int_equal(resp_header(&a, "ETag", tag, sizeof tag), 0);
  assert_true(strncmp(tag, "\"t-", 3) == 0 && strlen(tag) == 24);
  char cc[64];
  assert_int_equal(resp_header(&a, "Cache-Control", cc, sizeof cc), 0);
  assert_string_equal(cc, "no-cache");
  snprintf(inm, sizeof inm, "If-None-Match: %s", tag);
  const char *const h1[] = {inm, NULL};
  resp b = http("GET", path, NULL, 0, h1, 30);
  assert_int_equal(b.code, 304);
  assert_int_equal(b.len, 0);
  assert_int_equal(resp_header(&b, "ETag", tag2, sizeof tag2), 0);
  assert_string_equal(tag2, tag);
  resp_free(&b);
  /* the same tag on another query: a 200 with its own tag */
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory?channels=balloon.x", id);
  b = http("GET", path, NULL, 0, h1, 30);
  assert_int_equal(b.code, 200);
  assert_int_equal(resp_header(&b, "ETag", tag2, sizeof tag2), 0);
  assert_string_not_equal(tag2, tag);
  resp_free(&b);
  /* the gzip encoding is another representation */
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory?channels=balloon.z", id);
  const char *const hz[] = {inm, "Accept-Encoding: gzip", NULL};
  b = http("GET", path, NULL, 0, hz, 30);
  assert_int_equal(b.code, 200);
  assert_int_equal(resp_header(&b, "ETag", tagz, sizeof tagz), 0);
  assert_string_not_equal(tagz, tag);
  resp_free(&b);
  /* a stale tag */
  const char *const hs[] = {"If-None-Match: \"t-00000000000000000000\"", NULL};
  b = http("GET", path, NULL, 0, hs, 30);
  assert_int_equal(b.code, 200);
  assert_int_equal(b.len, a.len);
  resp_free(&b);
  resp_free(&a);
  /* running: no tag */
  char *slow = scenario("etag-slow", 600.0, 0.01);
  char id2[64];
  submit(slow, id2);
  assert_true(wait_status(id2, "running", 60) >= 0);
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory?channels=balloon.z&t1=0", id2);
  double t0 = now_s();
  do { /* the first rows may take a moment */
    b = get(path);
    if (b.code == 200) break;
    resp_free(&b);
    usleep(20000);
  } while (now_s() - t0 < 30);
  assert_int_equal(b.code, 200);
  assert_int_not_equal(resp_header(&b, "ETag", tag2, sizeof tag2), 0);
  resp_free(&b);
  snprintf(path, sizeof path, "/v1/runs/%s:cancel", id2);
  resp c = post(path, "");
  resp_free(&c);
  free(slow);
  free(sc);
}

/* GET /spectrum: bins at k fs / nseg, the default nseg rule, a channel's coherence with
 * itself 1 at every bin, densities that integrate to about the variance; bad parameters
 * are 400s naming the parameter; and the result's percentile fields and extremes. */
static void test_spectrum_and_extremes(void **state) {
  (void)state;
  char *sc = scenario("spectrum", 30.0, 0.01); /* 3001 samples at 100 Hz */
  char id[64], path[256];
  submit(sc, id);
  assert_true(wait_status(id, "succeeded", 120) >= 0);
  snprintf(path, sizeof path, "/v1/runs/%s/spectrum?channels=balloon.x,balloon.x,tether.tension_a",
           id);
  resp r = get(path);
  assert_int_equal(r.code, 200);
  cJSON *o = json(&r);
  resp_free(&r);
  int nseg = cJSON_GetObjectItem(o, "nseg")->valueint;
  assert_int_equal(nseg, 256); /* the largest power of two <= 3001 / 8 */
  double fs = cJSON_GetObjectItem(o, "fs_hz")->valuedouble;
  assert_true(fabs(fs - 100.0) < 1e-9);
  cJSON *f = cJSON_GetObjectItem(o, "f_hz");
  assert_int_equal(cJSON_GetArraySize(f), nseg / 2 + 1);
  for (int k = 0; k <= nseg / 2; k++)
    assert_true(fabs(cJSON_GetArrayItem(f, k)->valuedouble - k * fs / nseg) < 1e-9);
  cJSON *self = cJSON_GetObjectItem(cJSON_GetObjectItem(o, "coherence"), "balloon.x~balloon.x");
  assert_non_null(self);
  for (int k = 1; k < nseg / 2; k++)
    assert_true(fabs(cJSON_GetArrayItem(self, k)->valuedouble - 1.0) < 1e-9);
  /* every requested channel has one density per bin */
  assert_int_equal(
      cJSON_GetArraySize(cJSON_GetObjectItem(cJSON_GetObjectItem(o, "psd"), "balloon.x")),
      nseg / 2 + 1);
  cJSON *pt = cJSON_GetObjectItem(cJSON_GetObjectItem(o, "psd"), "tether.tension_a");
  double var = 0, df = cJSON_GetObjectItem(o, "df_hz")->valuedouble;
  for (int k = 0; k <= nseg / 2; k++)
    var += cJSON_GetArrayItem(pt, k)->valuedouble * df;
  cJSON_Delete(o);
  snprintf(path, sizeof path, "/v1/runs/%s/result", id);
  r = get(path);
  o = json(&r);
  resp_free(&r);
  cJSON *tc = cJSON_GetObjectItem(cJSON_GetObjectItem(o, "channels"), "tether.tension_a");
  double sd = cJSON_GetObjectItem(tc, "std_detrended")->valuedouble;
  print_message(
      "      spectrum: tension variance from the PSD %.4g N^2, detrended std^2 %.4g N^2\n", var,
      sd * sd);
  assert_true(var > 0.05 * sd * sd && var < 2.0 * sd * sd);
  /* percentiles ordered inside [min, max]; times of the extremes inside the run */
  double prev = cJSON_GetObjectItem(tc, "min")->valuedouble;
  static const char *const pk[] = {"p1", "p5", "p50", "p95", "p99", "max"};
  for (int k = 0; k < 6; k++) {
    double v = cJSON_GetObjectItem(tc, pk[k])->valuedouble;
    assert_true(v >= prev);
    prev = v;
  }
  double tmax = cJSON_GetObjectItem(tc, "t_max_s")->valuedouble;
  assert_true(tmax >= 0 && tmax <= 30.0);
  cJSON *line = cJSON_GetObjectItem(
      cJSON_GetObjectItem(cJSON_GetObjectItem(o, "extremes"), "lines"), "tether");
  assert_non_null(line);
  double lmax = cJSON_GetObjectItem(line, "max_N")->valuedouble;
  double amax = cJSON_GetObjectItem(tc, "max")->valuedouble;
  double bmax =
      cJSON_GetObjectItem(
          cJSON_GetObjectItem(cJSON_GetObjectItem(o, "channels"), "tether.tension_b"), "max")
          ->valuedouble;
  assert_true(lmax == (amax > bmax ? amax : bmax));
  cJSON_Delete(o);
  static const char *const bad[][2] = {{"", "channels"},
                                       {"channels=nope", "channels"},
                                       {"channels=balloon.x&nseg=100", "nseg"},
                                       {"channels=balloon.x&nseg=8192", "nseg"}};
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    snprintf(path, sizeof path, "/v1/runs/%s/spectrum?%s", id, bad[i][0]);
    r = get(path);
    assert_int_equal(r.code, 400);
    assert_non_null(strstr(r.body, bad[i][1]));
    resp_free(&r);
  }
  free(sc);
}

int main(void) {
  curl_global_init(CURL_GLOBAL_DEFAULT);
  if (load_openapi("test_http")) return 1;
  signal(SIGPIPE, SIG_IGN);
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup_teardown(test_health_routes_methods, setup, teardown),
      cmocka_unit_test_setup_teardown(test_invalid_scenario_400, setup, teardown),
      cmocka_unit_test_setup_teardown(test_body_too_large_413, setup, teardown),
      cmocka_unit_test_setup_teardown(test_submit_follow_result_csv, setup, teardown),
      cmocka_unit_test_setup_teardown(test_lar_example_bit_for_bit, setup, teardown),
      cmocka_unit_test_setup_teardown(test_sse_resume_last_event_id, setup, teardown),
      cmocka_unit_test_setup_teardown(test_cancel_running, setup, teardown),
      cmocka_unit_test_setup_teardown(test_queue_full_429, setup, teardown),
      cmocka_unit_test_setup_teardown(test_idempotency_key, setup, teardown),
      cmocka_unit_test_setup_teardown(test_auth_and_cors, setup, teardown),
      cmocka_unit_test_setup_teardown(test_50_concurrent_submissions, setup, teardown),
      cmocka_unit_test_setup_teardown(test_500_idle_sse_clients, setup, teardown),
      cmocka_unit_test_setup_teardown(test_design_and_statics_routes, setup, teardown),
      cmocka_unit_test_setup_teardown(test_stability_route, setup, teardown),
      cmocka_unit_test_setup_teardown(test_restart_keeps_results_requeues, setup, teardown),
      cmocka_unit_test_setup_teardown(test_kill9_recovery, setup, teardown),
      cmocka_unit_test_setup_teardown(test_scenario_static_minmax, setup, teardown),
      cmocka_unit_test_setup_teardown(test_get_keep_alive, setup, teardown),
      cmocka_unit_test_setup_teardown(test_gzip_and_download_names, setup, teardown),
      cmocka_unit_test_setup_teardown(test_trajectory_etag, setup, teardown),
      cmocka_unit_test_setup_teardown(test_spectrum_and_extremes, setup, teardown),
  };
  int rc = cmocka_run_group_tests(tests, NULL, NULL);
  curl_global_cleanup();
  cJSON_Delete(openapi);
  return rc;
}
