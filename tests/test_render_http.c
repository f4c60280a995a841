/* tests/test_render_http.c - end-to-end tests of GET /v1/runs/{id}/render/{view}.png
 * (server/render_http.c and its glue in server/http.c): the real server in-process on a
 * free port, libcurl on 127.0.0.1; PNGs decoded down to their IHDR; problems and the
 * route's documented responses checked against api/openapi.json. Also runs the
 * dashboard's browser test (tests/browser/dashboard.sh) when Chromium is installed. */
#define _DEFAULT_SOURCE /* mkdtemp, usleep under -std=c11 */
#include "tests/support.h"

#include <curl/curl.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "server/serve.h"
#include "tests/http_client.h"

/* Mesa keeps its screen/driver state until exit (see tests/test_render.c). */
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) {
  return "leak:libOSMesa.so\n";
}

/* A balloon on one 5-element 100 m tether (as tests/test_http.c). */
static const char scenario_fmt[] =
    "{\"name\":\"%s\",\"points\":["
    "{\"name\":\"anchor\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
    "{\"name\":\"balloon\",\"kind\":\"free\",\"role\":\"aerostat\",\"position_m\":[10,0,99],"
    "\"mass_kg\":20,"
    "\"body\":{\"diameter_m\":3,\"drag\":\"sphere_reynolds\",\"net_buoyancy_N\":800}}],"
    "\"lines\":[{\"name\":\"tether\",\"from\":\"anchor\",\"to\":\"balloon\",\"length_m\":100,"
    "\"elements\":5,\"material\":{\"diameter_m\":0.0185,\"youngs_modulus_Pa\":3.74e10,"
    "\"density_kg_m3\":840,\"cd_normal\":1.2,\"damping_ratio\":0.017}}],"
    "\"environment\":{\"wind\":{\"profile\":\"power\",\"speed_m_s\":5,\"reference_height_m\":100,"
    "\"exponent\":0.19,\"direction_deg\":0}},"
    "\"simulation\":{\"duration_s\":%g,\"dt_s\":0.001,\"output_dt_s\":%g,\"integrator\":\"rk4\","
    "\"initial\":\"as_given\"}}";

static char *scenario(const char *name, double duration_s, double output_dt_s) {
  size_t n = sizeof scenario_fmt + 256;
  char *s = malloc(n);
  snprintf(s, n, scenario_fmt, name, duration_s, output_dt_s);
  return s;
}

/* ---- PNG and route checks ------------------------------------------------------------ */

static unsigned be32(const unsigned char *p) {
  return (unsigned)p[0] << 24 | (unsigned)p[1] << 16 | (unsigned)p[2] << 8 | (unsigned)p[3];
}

/* Asserts r is a PNG of w x h: signature, then the IHDR chunk first. */
static void assert_png(const resp *r, int w, int h) {
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  char ct[64] = "";
  if (r->code != 200) print_error("render: %ld %s\n", r->code, r->body);
  assert_int_equal(r->code, 200);
  assert_int_equal(resp_header(r, "Content-Type", ct, sizeof ct), 0);
  assert_string_equal(ct, "image/png");
  assert_true(r->len > 33);
  assert_memory_equal(r->body, sig, 8);
  const unsigned char *p = (const unsigned char *)r->body + 8;
  assert_int_equal(be32(p), 13);
  assert_memory_equal(p + 4, "IHDR", 4);
  assert_int_equal(be32(p + 8), (unsigned)w);
  assert_int_equal(be32(p + 12), (unsigned)h);
}

#define ROUTE "/v1/runs/{id}/render/{view}.png"

/* The route's GET operation in openapi.json. */
static const cJSON *route_op(void) {
  const cJSON *paths = cJSON_GetObjectItemCaseSensitive(openapi, "paths");
  const cJSON *get_op =
      cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(paths, ROUTE), "get");
  assert_non_null(get_op);
  return get_op;
}

/* Asserts the response's status and Content-Type are documented for the route, and
 * that a JSON body validates against the documented schema. */
static void assert_documented(const resp *r) {
  const cJSON *responses = cJSON_GetObjectItemCaseSensitive(route_op(), "responses");
  char code[8], ct[64] = "";
  snprintf(code, sizeof code, "%ld", r->code);
  const cJSON *doc = cJSON_GetObjectItemCaseSensitive(responses, code);
  if (!doc) print_error("openapi: status %s of the render route is not documented\n", code);
  assert_non_null(doc);
  const cJSON *ref = cJSON_GetObjectItemCaseSensitive(doc, "$ref");
  if (cJSON_IsString(ref))
    doc = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(openapi, "components"),
                                         "responses"),
        strrchr(ref->valuestring, '/') + 1);
  assert_non_null(doc);
  if (r->code == 304) return;
  assert_int_equal(resp_header(r, "Content-Type", ct, sizeof ct), 0);
  const cJSON *media =
      cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(doc, "content"), ct);
  if (!media) print_error("openapi: %s %s is not documented for the render route\n", code, ct);
  assert_non_null(media);
  if (strstr(ct, "json")) {
    cJSON *o = json(r);
    int bad = check_schema(cJSON_GetObjectItemCaseSensitive(media, "schema"), o, "");
    cJSON_Delete(o);
    if (bad) print_error("response %ld: %s\n", r->code, r->body);
    assert_int_equal(bad, 0);
  }
}

/* Asserts a 400 problem naming parameter param. */
static void assert_bad_param(const char *path, const char *param) {
  resp r = get(path);
  if (r.code != 400) print_error("%s: %ld %s\n", path, r.code, r.body);
  assert_int_equal(r.code, 400);
  assert_documented(&r);
  assert_schema(&r, "Problem");
  char want[96];
  snprintf(want, sizeof want, "\"parameter\":\"%s\"", param);
  if (!strstr(r.body, want)) print_error("%s: expected %s in %s\n", path, want, r.body);
  assert_non_null(strstr(r.body, want));
  assert_non_null(strstr(r.body, "urn:aerotether:problem:bad-parameter"));
  resp_free(&r);
}

/* The value of a metric line that starts with prefix, or -1. */
static double metric(const char *prefix) {
  resp r = get("/metrics");
  assert_int_equal(r.code, 200);
  double v = -1;
  for (const char *p = r.body; p && *p;) {
    if (strncmp(p, prefix, strlen(prefix)) == 0) {
      v = strtod(p + strlen(prefix), NULL);
      break;
    }
    p = strchr(p, '\n');
    if (p) p++;
  }
  resp_free(&r);
  return v;
}

/* ---- server fixtures --------------------------------------------------------------- */

typedef test_server fixture; /* tests/http_client.h */

static int setup_n(void **state, int workers) {
  server_config cfg = test_server_config();
  cfg.workers = workers;
  cfg.queue_max = 8;
  cfg.progress_interval_s = 0.01;
  cfg.render_threads = 2;
  *state = test_server_start("rhttp", &cfg);
  return 0;
}

static int setup(void **state) {
  return setup_n(state, 2);
}

static int setup_one_worker(void **state) {
  return setup_n(state, 1);
}

static int teardown(void **state) {
  test_server_stop(*state);
  return 0;
}

/* Submits a short run and waits for it to succeed (the 120 s is a ceiling for a
 * sanitizer build on a loaded machine, not a wait). */
static void finished_run(char id[64]) {
  char *sc = scenario("short", 2.0, 0.05);
  submit(sc, id);
  free(sc);
  assert_true(wait_status(id, "succeeded", 120) >= 0);
}

/* ---- tests ------------------------------------------------------------------------ */

static void test_png_size_and_cache(void **state) {
  (void)state;
  char id[64], path[256];
  finished_run(id);
  snprintf(path, sizeof path, "/v1/runs/%s/render/system.png?width=320&height=200", id);
  resp a = get(path);
  assert_png(&a, 320, 200);
  assert_documented(&a);
  char etag[64], cc[96], xc[16], tt[32];
  assert_int_equal(resp_header(&a, "ETag", etag, sizeof etag), 0);
  assert_int_equal(resp_header(&a, "Cache-Control", cc, sizeof cc), 0);
  assert_non_null(strstr(cc, "immutable"));
  assert_int_equal(resp_header(&a, "X-Cache", xc, sizeof xc), 0);
  assert_string_equal(xc, "miss");
  assert_int_equal(resp_header(&a, "X-Render-T-S", tt, sizeof tt), 0);
  assert_near(strtod(tt, NULL), 2.0, 1e-6); /* t omitted: the end */
  double hits0 = metric("aerotether_render_requests_total{result=\"hit\"} ");
  resp b = get(path);
  assert_png(&b, 320, 200);
  assert_int_equal(b.len, a.len);
  assert_memory_equal(a.body, b.body, a.len);
  assert_int_equal(resp_header(&b, "X-Cache", xc, sizeof xc), 0);
  assert_string_equal(xc, "hit");
  char etag2[64];
  assert_int_equal(resp_header(&b, "ETag", etag2, sizeof etag2), 0);
  assert_string_equal(etag, etag2);
  assert_true(metric("aerotether_render_requests_total{result=\"hit\"} ") >= hits0 + 1);
  print_message("      cold %.1f ms, cached %.2f ms (%zu bytes)\n", 1e3 * a.seconds,
                1e3 * b.seconds, a.len);
  assert_true(b.seconds < 0.5 * a.seconds + 0.005);
  /* revalidation */
  char inm[96];
  snprintf(inm, sizeof inm, "If-None-Match: %s", etag);
  const char *hdrs[] = {inm, NULL};
  resp c = http("GET", path, NULL, 0, hdrs, 10);
  assert_int_equal(c.code, 304);
  assert_int_equal(c.len, 0);
  assert_documented(&c);
  resp_free(&c);
  /* the same t given explicitly, another size: a different image */
  snprintf(path, sizeof path, "/v1/runs/%s/render/system.png?width=200&height=320&t=1", id);
  c = get(path);
  assert_png(&c, 200, 320);
  assert_int_equal(resp_header(&c, "X-Render-T-S", tt, sizeof tt), 0);
  assert_near(strtod(tt, NULL), 1.0, 1e-6);
  resp_free(&c);
  resp_free(&a);
  resp_free(&b);
}

static void test_every_view_and_camera(void **state) {
  (void)state;
  char id[64], path[320];
  finished_run(id);
  static const char *const q[] = {
      "system.png",
      "system.png?azimuth_deg=30&elevation_deg=45&distance_m=400&fov_deg=40",
      "profile.png?frames=0,0.5,1&profile_azimuth_deg=10",
      "track.png?t=1.5",
      "attitude.png?azimuth_deg=-120&tension_max_N=2000",
  };
  for (size_t i = 0; i < sizeof q / sizeof q[0]; i++) {
    snprintf(path, sizeof path, "/v1/runs/%s/render/%s%swidth=256&height=160", id, q[i],
             strchr(q[i], '?') ? "&" : "?");
    resp r = get(path);
    assert_png(&r, 256, 160);
    assert_documented(&r);
    resp_free(&r);
  }
  /* default size */
  snprintf(path, sizeof path, "/v1/runs/%s/render/track.png", id);
  resp r = get(path);
  assert_png(&r, 1280, 720);
  resp_free(&r);
}

static void test_not_found_404(void **state) {
  (void)state;
  char id[64], path[256];
  finished_run(id);
  snprintf(path, sizeof path, "/v1/runs/%s/render/side.png", id);
  resp r = get(path);
  assert_int_equal(r.code, 404);
  assert_documented(&r);
  assert_schema(&r, "Problem");
  assert_non_null(strstr(r.body, "urn:aerotether:problem:not-found"));
  assert_non_null(strstr(r.body, "system, profile, track, attitude"));
  resp_free(&r);
  r = get("/v1/runs/0123456789abcdef0123456789abcdef/render/system.png");
  assert_int_equal(r.code, 404);
  assert_documented(&r);
  resp_free(&r);
  snprintf(path, sizeof path, "/v1/runs/%s/render/system.jpg", id);
  r = get(path);
  assert_int_equal(r.code, 404);
  resp_free(&r);
  snprintf(path, sizeof path, "/v1/runs/%s/render/system.png", id);
  r = http("POST", path, "{}", 2, NULL, 5);
  assert_int_equal(r.code, 405);
  resp_free(&r);
}

static void test_bad_parameters_400(void **state) {
  (void)state;
  char id[64], path[320];
  finished_run(id);
  static const struct {
    const char *query, *param;
  } cases[] = {
      {"system.png?t=-1", "t"},
      {"system.png?t=abc", "t"},
      {"system.png?t=nan", "t"},
      {"system.png?t=99", "t"}, /* beyond the run's duration (2 s) */
      {"system.png?width=10", "width"},
      {"system.png?width=300.5", "width"},
      {"system.png?height=5000", "height"},
      {"system.png?elevation_deg=90", "elevation_deg"},
      {"system.png?distance_m=0", "distance_m"},
      {"system.png?fov_deg=1", "fov_deg"},
      {"system.png?frames=0,1", "frames"}, /* profile only */
      {"track.png?azimuth_deg=10", "azimuth_deg"},
      {"profile.png?frames=0,x", "frames"},
      {"profile.png?t=1&frames=0,1.5", "frames"},
      {"profile.png?frames=0,1,", "frames"},
      {"system.png?tension_max_N=-3", "tension_max_N"},
      {"system.png?widht=300", "widht"},
      {"error.png", "view"}, /* the scenario has no control target */
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    snprintf(path, sizeof path, "/v1/runs/%s/render/%s", id, cases[i].query);
    assert_bad_param(path, cases[i].param);
  }
  /* several at once: each named */
  snprintf(path, sizeof path, "/v1/runs/%s/render/system.png?t=-1&width=1&height=1", id);
  resp r = get(path);
  assert_int_equal(r.code, 400);
  assert_non_null(strstr(r.body, "\"parameter\":\"t\""));
  assert_non_null(strstr(r.body, "\"parameter\":\"width\""));
  assert_non_null(strstr(r.body, "\"parameter\":\"height\""));
  assert_non_null(strstr(r.body, "(pixels)"));
  resp_free(&r);
}

static void test_running_and_queued_runs(void **state) {
  (void)state;
  char *sc = scenario("long", 20000.0, 0.05); /* minutes of wall time */
  char id[64], queued[64], path[256];
  submit(sc, id);
  submit(sc, queued); /* one worker: this one waits */
  free(sc);
  assert_true(wait_status(id, "running", 60) >= 0);
  /* queued: no state to draw */
  snprintf(path, sizeof path, "/v1/runs/%s/render/system.png", queued);
  resp r = get(path);
  assert_int_equal(r.code, 409);
  assert_documented(&r);
  assert_schema(&r, "Problem");
  char ra[16];
  assert_int_equal(resp_header(&r, "Retry-After", ra, sizeof ra), 0);
  assert_non_null(strstr(r.body, "no-sample"));
  resp_free(&r);
  /* running: the latest sample, and it moves on */
  snprintf(path, sizeof path, "/v1/runs/%s/render/track.png?width=300&height=200", id);
  double t_first = -1;
  for (int tries = 0; tries < 200; tries++) {
    r = get(path);
    if (r.code == 200) break;
    assert_int_equal(r.code, 409); /* before the first row */
    resp_free(&r);
    usleep(20000);
  }
  assert_png(&r, 300, 200);
  assert_documented(&r);
  char cc[64], tt[32];
  assert_int_equal(resp_header(&r, "Cache-Control", cc, sizeof cc), 0);
  assert_string_equal(cc, "no-cache");
  assert_int_equal(resp_header(&r, "X-Render-T-S", tt, sizeof tt), 0);
  t_first = strtod(tt, NULL);
  assert_true(t_first >= 0 && t_first < 50000.0);
  resp_free(&r);
  /* until the run has written a later row (not a fixed wait: a loaded machine simulates
   * slower; 20 s is a ceiling) */
  double t0 = now_s();
  do {
    usleep(100000);
    r = get(path);
    assert_png(&r, 300, 200);
    assert_int_equal(resp_header(&r, "X-Render-T-S", tt, sizeof tt), 0);
    if (strtod(tt, NULL) > t_first) break;
    resp_free(&r);
  } while (now_s() - t0 < 20);
  print_message("      running run drawn at t = %g s, then %s s\n", t_first, tt);
  assert_true(strtod(tt, NULL) > t_first);
  resp_free(&r);
  /* an explicit t already sampled is final: cached as such */
  char p2[256];
  snprintf(p2, sizeof p2, "/v1/runs/%s/render/system.png?width=200&height=200&t=%g", id,
           t_first * 0.5);
  r = get(p2);
  assert_png(&r, 200, 200);
  resp_free(&r);
  r = get(p2);
  assert_png(&r, 200, 200);
  char xc[16];
  assert_int_equal(resp_header(&r, "X-Cache", xc, sizeof xc), 0);
  assert_string_equal(xc, "hit");
  resp_free(&r);
  /* cancel both */
  snprintf(p2, sizeof p2, "/v1/runs/%s", queued);
  r = http("DELETE", p2, NULL, 0, NULL, 5);
  resp_free(&r);
  snprintf(p2, sizeof p2, "/v1/runs/%s", id);
  r = http("DELETE", p2, NULL, 0, NULL, 5);
  resp_free(&r);
  assert_true(wait_status(id, "cancelled", 60) >= 0);
  /* a cancelled run still renders its last sample */
  r = get(path);
  assert_png(&r, 300, 200);
  resp_free(&r);
}

typedef struct par {
  char path[256];
  resp r;
} par;

static void *par_main(void *arg) {
  par *p = arg;
  p->r = get(p->path);
  return NULL;
}

/* Renders run on their own threads: while eight cold renders are in flight, a status
 * request is answered at once (the polling threads are not blocked). */
static void test_concurrent_renders_do_not_block(void **state) {
  (void)state;
  char id[64];
  finished_run(id);
  enum { N = 8 };
  par ps[N];
  pthread_t th[N];
  for (int i = 0; i < N; i++) {
    snprintf(ps[i].path, sizeof ps[i].path,
             "/v1/runs/%s/render/system.png?width=1024&height=640&azimuth_deg=%d", id, 10 * i);
    pthread_create(&th[i], NULL, par_main, &ps[i]);
  }
  usleep(20000);
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s", id);
  double worst = 0;
  for (int k = 0; k < 5; k++) {
    resp r = get(path);
    assert_int_equal(r.code, 200);
    if (r.seconds > worst) worst = r.seconds;
    resp_free(&r);
  }
  for (int i = 0; i < N; i++) {
    pthread_join(th[i], NULL);
    assert_png(&ps[i].r, 1024, 640);
    resp_free(&ps[i].r);
  }
  print_message("      slowest status GET during %d renders: %.1f ms\n", N, 1e3 * worst);
  /* a starvation check, not a latency figure: a status GET queued behind renders on an
   * HTTP thread would wait for them (a cold render is 0.3-0.7 s, 8 of them on 2 threads);
   * 0.5 s leaves room for a loaded machine (load 10-12 gave 120 ms once) */
  assert_true(worst < 0.5);
}

/* The route in openapi.json: every parameter the server accepts is documented. */
static void test_openapi_documents_route(void **state) {
  (void)state;
  const cJSON *op = route_op();
  const cJSON *params = cJSON_GetObjectItemCaseSensitive(op, "parameters");
  static const char *const want[] = {
      "t",          "width",   "height", "azimuth_deg",         "elevation_deg",
      "distance_m", "fov_deg", "frames", "profile_azimuth_deg", "tension_max_N"};
  for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
    int found = 0;
    const cJSON *p;
    cJSON_ArrayForEach(p, params) {
      const cJSON *n = cJSON_GetObjectItemCaseSensitive(p, "name");
      found |= cJSON_IsString(n) && strcmp(n->valuestring, want[i]) == 0;
    }
    if (!found) print_error("openapi: parameter %s of the render route is missing\n", want[i]);
    assert_true(found);
  }
  const cJSON *ok = cJSON_GetObjectItemCaseSensitive(
      cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(op, "responses"), "200"),
      "content");
  assert_non_null(cJSON_GetObjectItemCaseSensitive(ok, "image/png"));
}

/* tests/browser/dashboard.sh drives the dashboard in headless Chromium. Skipped (not
 * passed) when Chromium is not installed. */
static void test_dashboard_in_browser(void **state) {
  (void)state;
  test_browser(NULL);
}

int main(void) {
  curl_global_init(CURL_GLOBAL_DEFAULT);
  if (load_openapi("test_render_http")) return 1;
  signal(SIGPIPE, SIG_IGN);
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_openapi_documents_route),
      cmocka_unit_test_setup_teardown(test_png_size_and_cache, setup, teardown),
      cmocka_unit_test_setup_teardown(test_every_view_and_camera, setup, teardown),
      cmocka_unit_test_setup_teardown(test_not_found_404, setup, teardown),
      cmocka_unit_test_setup_teardown(test_bad_parameters_400, setup, teardown),
      cmocka_unit_test_setup_teardown(test_running_and_queued_runs, setup_one_worker, teardown),
      cmocka_unit_test_setup_teardown(test_concurrent_renders_do_not_block, setup, teardown),
      cmocka_unit_test(test_dashboard_in_browser),
  };
  int rc = cmocka_run_group_tests(tests, NULL, NULL);
  curl_global_cleanup();
  cJSON_Delete(openapi);
  return rc;
}
