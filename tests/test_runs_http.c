/* tests/test_runs_http.c - the run resource's metadata and listing over HTTP: labels and
 * note (at submission and by PATCH), the list filters and page tokens of GET /v1/runs,
 * and unknown query parameters refused on every route. The real server in-process on a
 * free port, libcurl on 127.0.0.1. */
#define _DEFAULT_SOURCE /* mkdtemp */
#include "tests/support.h"

#include <sqlite3.h>
#include <stdint.h>
#include <zlib.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "server/runs_meta.h"
#include "server/serve.h"
#include "server/store.h"
#include "tests/http_client.h"

static const char scenario_fmt[] =
    "{\"name\":\"%s\",\"points\":["
    "{\"name\":\"anchor\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
    "{\"name\":\"balloon\",\"kind\":\"free\",\"position_m\":[10,0,99],\"mass_kg\":20,"
    "\"body\":{\"diameter_m\":3,\"drag\":\"sphere_reynolds\",\"net_buoyancy_N\":800}}],"
    "\"lines\":[{\"name\":\"tether\",\"from\":\"anchor\",\"to\":\"balloon\",\"length_m\":100,"
    "\"elements\":5,\"material\":{\"diameter_m\":0.0185,\"youngs_modulus_Pa\":3.74e10,"
    "\"density_kg_m3\":840,\"cd_normal\":1.2,\"damping_ratio\":0.017}}],"
    "\"environment\":{\"wind\":{\"profile\":\"power\",\"speed_m_s\":5,\"reference_height_m\":100,"
    "\"exponent\":0.19,\"direction_deg\":0}},"
    "\"simulation\":{\"duration_s\":0.2,\"dt_s\":0.001,\"output_dt_s\":0.05,"
    "\"integrator\":\"rk4\",\"initial\":\"as_given\"}}";

static char *scenario(const char *name) {
  size_t n = sizeof scenario_fmt + 128;
  char *s = malloc(n);
  snprintf(s, n, scenario_fmt, name);
  return s;
}

typedef struct fixture {
  server *srv;
  char dir[64];
} fixture;

static int setup(void **state) {
  fixture *f = calloc(1, sizeof *f);
  snprintf(f->dir, sizeof f->dir, "/tmp/aerotether-runs-XXXXXX");
  assert_non_null(mkdtemp(f->dir));
  server_config cfg = server_default_config();
  cfg.port = 0;
  cfg.data_dir = f->dir;
  cfg.workers = 2;
  cfg.queue_max = 64;
  cfg.http_threads = 2;
  cfg.max_per_ip = 0;
  char err[256] = "";
  int rc = server_start(&cfg, &f->srv, err, sizeof err);
  if (rc) print_error("server_start: %s\n", err);
  assert_int_equal(rc, 0);
  port = server_port(f->srv);
  *state = f;
  return 0;
}

static int teardown(void **state) {
  fixture *f = *state;
  server_stop(f->srv);
  char cmd[128];
  snprintf(cmd, sizeof cmd, "rm -rf %s", f->dir);
  if (system(cmd) != 0) print_error("could not remove %s\n", f->dir);
  free(f);
  return 0;
}

/* Submits name with the query string q ("" or "label=a:b&..."); the run's JSON. */
static cJSON *submit_q(const char *name, const char *q) {
  char *body = scenario(name);
  char path[512];
  snprintf(path, sizeof path, "/v1/runs%s%s", *q ? "?" : "", q);
  resp r = post(path, body);
  free(body);
  if (r.code != 202) print_error("submit %s: %ld %s\n", path, r.code, r.body);
  assert_int_equal(r.code, 202);
  cJSON *o = json(&r);
  resp_free(&r);
  return o;
}

/* The first error's parameter (or pointer) of a problem response. */
static const char *first_error(const cJSON *o, const char *key) {
  const cJSON *e = cJSON_GetArrayItem(cJSON_GetObjectItem(o, "errors"), 0);
  return jstr(e, key);
}

static void assert_bad_param(const char *method, const char *path, const char *body,
                             const char *param) {
  resp r = http(method, path, body, body ? strlen(body) : 0, NULL, 30);
  if (r.code != 400) print_error("%s %s: %ld %s\n", method, path, r.code, r.body);
  assert_int_equal(r.code, 400);
  if (strcmp(method, "HEAD") == 0) {
    resp_free(&r);
    return;
  }
  char ct[96];
  assert_int_equal(resp_header(&r, "Content-Type", ct, sizeof ct), 0);
  assert_string_equal(ct, "application/problem+json");
  cJSON *o = json(&r);
  const char *got = first_error(o, "parameter");
  if (!got || strcmp(got, param) != 0) print_error("%s %s: %s\n", method, path, r.body);
  assert_non_null(got);
  assert_string_equal(got, param);
  cJSON_Delete(o);
  resp_free(&r);
}

static int list_count(const char *q, char *next, size_t nlen) {
  char path[512];
  snprintf(path, sizeof path, "/v1/runs?%s", q);
  resp r = get(path);
  if (r.code != 200) print_error("GET %s: %ld %s\n", path, r.code, r.body);
  assert_int_equal(r.code, 200);
  cJSON *o = json(&r);
  int n = cJSON_GetArraySize(cJSON_GetObjectItem(o, "runs"));
  const cJSON *t = cJSON_GetObjectItem(o, "next_page_token");
  if (next) snprintf(next, nlen, "%s", cJSON_IsString(t) ? t->valuestring : "");
  cJSON_Delete(o);
  resp_free(&r);
  return n;
}

static void test_labels_at_submission_and_filters(void **state) {
  (void)state;
  cJSON *a = submit_q("alpha-storm", "label=site:chesapeake&label=case:storm&note=first%20try");
  cJSON *b = submit_q("alpha-calm", "label=site:chesapeake&label=case:calm");
  cJSON *c = submit_q("beta", "label=site:arizona");
  const cJSON *la = cJSON_GetObjectItem(a, "labels");
  assert_string_equal(jstr(la, "site"), "chesapeake");
  assert_string_equal(jstr(la, "case"), "storm");
  assert_string_equal(jstr(a, "note"), "first try");
  assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(c, "labels")), 1);
  assert_string_equal(jstr(cJSON_GetObjectItem(a, "links"), "scenario") + 41, "/scenario");

  /* GET returns the same labels and note */
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s", jstr(a, "id"));
  resp g = get(path);
  cJSON *go = json(&g);
  assert_string_equal(jstr(cJSON_GetObjectItem(go, "labels"), "case"), "storm");
  assert_string_equal(jstr(go, "note"), "first try");
  cJSON_Delete(go);
  resp_free(&g);

  assert_int_equal(list_count("label=site:chesapeake", NULL, 0), 2);
  assert_int_equal(list_count("label=site:chesapeake&label=case:calm", NULL, 0), 1);
  assert_int_equal(list_count("label=site", NULL, 0), 3); /* presence */
  assert_int_equal(list_count("label=case", NULL, 0), 2);
  assert_int_equal(list_count("label=site:nowhere", NULL, 0), 0);
  assert_int_equal(list_count("name=ALPHA", NULL, 0), 2); /* substring, any case */
  assert_int_equal(list_count("name=beta&label=site:arizona", NULL, 0), 1);
  assert_int_equal(list_count("created_after=2000-01-01", NULL, 0), 3);
  assert_int_equal(list_count("created_after=2999-01-01T00:00:00Z", NULL, 0), 0);
  assert_int_equal(list_count("status=failed&label=site", NULL, 0), 0);

  /* bad filters and labels name their parameter */
  assert_bad_param("GET", "/v1/runs?label=bad%20key:x", NULL, "label");
  assert_bad_param("GET", "/v1/runs?created_after=yesterday", NULL, "created_after");
  assert_bad_param("GET", "/v1/runs?status=done", NULL, "status");
  char *body = scenario("x");
  assert_bad_param("POST", "/v1/runs?label=novalue", body, "label");
  assert_bad_param("POST", "/v1/runs?label=-dash:x", body, "label");
  free(body);
  assert_int_equal(list_count("", NULL, 0), 3); /* the refused submissions stored nothing */
  cJSON_Delete(a);
  cJSON_Delete(b);
  cJSON_Delete(c);
}

static void test_page_tokens(void **state) {
  (void)state;
  char ids[7][40];
  for (int i = 0; i < 7; i++) {
    cJSON *o = submit_q(i % 2 ? "odd" : "even", i % 2 ? "label=parity:odd" : "label=parity:even");
    snprintf(ids[i], sizeof ids[i], "%s", jstr(o, "id"));
    cJSON_Delete(o);
  }
  /* the 4 even runs, 3 per page: 3 then 1, newest first, no run twice */
  char tok[64], q[256];
  assert_int_equal(list_count("label=parity:even&limit=3", tok, sizeof tok), 3);
  assert_true(strlen(tok) > 0);
  snprintf(q, sizeof q, "label=parity:even&limit=3&page_token=%s", tok);
  char tok2[64];
  assert_int_equal(list_count(q, tok2, sizeof tok2), 1);
  assert_string_equal(tok2, "");
  /* the token belongs to its filters */
  snprintf(q, sizeof q, "/v1/runs?label=parity:odd&limit=3&page_token=%s", tok);
  assert_bad_param("GET", q, NULL, "page_token");
  assert_bad_param("GET", "/v1/runs?page_token=12", NULL, "page_token");
  /* all 7, 2 per page: each id exactly once, in order newest first */
  char seen[8][40];
  int n = 0;
  tok[0] = 0;
  for (int page = 0; page < 10; page++) {
    snprintf(q, sizeof q, "/v1/runs?limit=2%s%s", tok[0] ? "&page_token=" : "", tok);
    resp r = get(q);
    assert_int_equal(r.code, 200);
    cJSON *o = json(&r);
    const cJSON *run;
    cJSON_ArrayForEach(run, cJSON_GetObjectItem(o, "runs")) {
      assert_true(n < 8);
      snprintf(seen[n++], sizeof seen[0], "%s", jstr(run, "id"));
    }
    const cJSON *t = cJSON_GetObjectItem(o, "next_page_token");
    snprintf(tok, sizeof tok, "%s", cJSON_IsString(t) ? t->valuestring : "");
    cJSON_Delete(o);
    resp_free(&r);
    if (!tok[0]) break;
  }
  assert_int_equal(n, 7);
  for (int i = 0; i < 7; i++)
    assert_string_equal(seen[i], ids[6 - i]);
}

static cJSON *patch(const char *id, const char *body, long want) {
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s", id);
  const char *hdrs[] = {"Content-Type: application/merge-patch+json", NULL};
  resp r = http("PATCH", path, body, strlen(body), hdrs, 30);
  if (r.code != want) print_error("PATCH %s: %ld %s\n", body, r.code, r.body);
  assert_int_equal(r.code, want);
  cJSON *o = json(&r);
  resp_free(&r);
  return o;
}

static void test_patch_labels_and_note(void **state) {
  (void)state;
  cJSON *a = submit_q("patched", "label=keep:1&label=drop:2");
  char id[40];
  snprintf(id, sizeof id, "%s", jstr(a, "id"));
  cJSON_Delete(a);
  cJSON *o =
      patch(id, "{\"labels\":{\"drop\":null,\"new\":\"v a l\"},\"note\":\"looks right\"}", 200);
  const cJSON *l = cJSON_GetObjectItem(o, "labels");
  assert_int_equal(cJSON_GetArraySize(l), 2);
  assert_string_equal(jstr(l, "keep"), "1");
  assert_string_equal(jstr(l, "new"), "v a l");
  assert_null(cJSON_GetObjectItem(l, "drop"));
  assert_string_equal(jstr(o, "note"), "looks right");
  cJSON_Delete(o);
  /* a patch without note keeps it; note null clears it */
  o = patch(id, "{\"labels\":{\"keep\":\"2\"}}", 200);
  assert_string_equal(jstr(o, "note"), "looks right");
  assert_string_equal(jstr(cJSON_GetObjectItem(o, "labels"), "keep"), "2");
  cJSON_Delete(o);
  o = patch(id, "{\"note\":null}", 200);
  assert_string_equal(jstr(o, "note"), "");
  cJSON_Delete(o);
  assert_int_equal(list_count("label=new:v%20a%20l", NULL, 0), 1);
  assert_int_equal(list_count("label=drop", NULL, 0), 0);

  /* refusals name the member */
  o = patch(id, "{\"labels\":{\"bad key\":\"x\"}}", 400);
  assert_string_equal(first_error(o, "pointer"), "/labels/bad key");
  cJSON_Delete(o);
  o = patch(id, "{\"labels\":{\"n\":3}}", 400);
  assert_string_equal(first_error(o, "pointer"), "/labels/n");
  cJSON_Delete(o);
  o = patch(id, "{\"status\":\"succeeded\"}", 400);
  assert_string_equal(first_error(o, "pointer"), "/status");
  cJSON_Delete(o);
  char many[2048] = "{\"labels\":{";
  for (int i = 0; i < 20; i++)
    snprintf(many + strlen(many), sizeof many - strlen(many), "%s\"k%d\":\"v\"", i ? "," : "", i);
  strcat(many, "}}");
  o = patch(id, many, 400);
  assert_string_equal(first_error(o, "pointer"), "/labels");
  cJSON_Delete(o);
  o = patch(id, "[1]", 400);
  cJSON_Delete(o);
  /* unchanged after the refusals */
  o = patch(id, "{}", 200);
  assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(o, "labels")), 2);
  cJSON_Delete(o);
  /* no such run, wrong content type, PATCH where it is not allowed */
  cJSON_Delete(patch("0123456789abcdef0123456789abcdef", "{}", 404));
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s", id);
  const char *text[] = {"Content-Type: text/plain", NULL};
  resp r = http("PATCH", path, "{}", 2, text, 30);
  assert_int_equal(r.code, 415);
  resp_free(&r);
  r = http("PATCH", "/v1/runs", "{}", 2, NULL, 30);
  assert_int_equal(r.code, 405);
  char allow[96];
  assert_int_equal(resp_header(&r, "Allow", allow, sizeof allow), 0);
  assert_null(strstr(allow, "PATCH"));
  resp_free(&r);
  r = http("OPTIONS", path, NULL, 0, NULL, 30);
  assert_int_equal(resp_header(&r, "Allow", allow, sizeof allow), 0);
  assert_non_null(strstr(allow, "PATCH"));
  resp_free(&r);
}

/* tpl with "{id}" replaced by id. */
static void subst(char *out, size_t len, const char *tpl, const char *id) {
  const char *p = strstr(tpl, "{id}");
  if (p)
    snprintf(out, len, "%.*s%s%s", (int)(p - tpl), tpl, id, p + 4);
  else
    snprintf(out, len, "%s", tpl);
}

/* Every route refuses a query parameter it does not take, naming it. */
static void test_unknown_query_parameters(void **state) {
  (void)state;
  cJSON *a = submit_q("params", "");
  char id[40];
  snprintf(id, sizeof id, "%s", jstr(a, "id"));
  cJSON_Delete(a);
  wait_status(id, "succeeded", 120);
  char *body = scenario("p");
  static const char *const gets[] = {"/",
                                     "/index.html",
                                     "/static/vendor/uPlot.LICENSE",
                                     "/healthz",
                                     "/readyz",
                                     "/metrics",
                                     "/openapi.json",
                                     "/v1/openapi.json",
                                     "/v1/examples",
                                     "/v1/examples/lar-spherical",
                                     "/v1/runs",
                                     "/v1/runs/{id}",
                                     "/v1/runs/{id}/events",
                                     "/v1/runs/{id}/result",
                                     "/v1/runs/{id}/scenario",
                                     "/v1/runs/{id}/spectrum",
                                     "/v1/runs/{id}/trajectory",
                                     "/v1/runs/{id}/render/system.png",
                                     "/v1/runs/{id}/channels",
                                     "/v1/runs/{id}/report",
                                     "/v1/runs/{id}/bundle.zip",
                                     "/v1/batches"};
  for (size_t i = 0; i < sizeof gets / sizeof gets[0]; i++) {
    char p[256], q[300];
    subst(p, sizeof p, gets[i], id);
    snprintf(q, sizeof q, "%s?bogus=1", p);
    assert_bad_param("GET", q, NULL, "bogus");
    snprintf(q, sizeof q, "%s?zz", p); /* a parameter without a value */
    assert_bad_param("HEAD", q, NULL, "zz");
  }
  static const char *const posts[] = {"/v1/validate",  "/v1/design", "/v1/statics",
                                      "/v1/stability", "/v1/runs",   "/v1/runs/{id}:cancel"};
  for (size_t i = 0; i < sizeof posts / sizeof posts[0]; i++) {
    char p[256], q[300];
    subst(p, sizeof p, posts[i], id);
    snprintf(q, sizeof q, "%s?status=queued", p);
    assert_bad_param("POST", q, body, "status");
  }
  char q[300];
  snprintf(q, sizeof q, "/v1/runs/%s?force=1", id);
  assert_bad_param("DELETE", q, NULL, "force");
  snprintf(q, sizeof q, "/v1/runs/%s?x=1", id);
  assert_bad_param("PATCH", q, "{}", "x");
  /* the list's own parameters on POST, a render parameter on the trajectory */
  assert_bad_param("POST", "/v1/runs?page_token=abc", body, "page_token");
  snprintf(q, sizeof q, "/v1/runs/%s/trajectory?width=3", id);
  assert_bad_param("GET", q, NULL, "width");
  /* the message lists what the route takes */
  snprintf(q, sizeof q, "/v1/runs/%s/spectrum?nsegs=8", id);
  resp r = get(q);
  cJSON *o = json(&r);
  const char *msg = first_error(o, "message");
  assert_non_null(strstr(msg, "channels,nseg"));
  cJSON_Delete(o);
  resp_free(&r);
  /* known parameters still work */
  snprintf(q, sizeof q, "/v1/runs/%s/trajectory?format=csv&t0=0&t1=0.1&stride=1", id);
  r = get(q);
  assert_int_equal(r.code, 200);
  resp_free(&r);
  snprintf(q, sizeof q, "/v1/runs/%s/events?last_event_id=0", id);
  r = get(q);
  assert_int_equal(r.code, 200);
  resp_free(&r);
  free(body);
}

/* A data directory from before labels: opened, it gains the columns and keeps its runs. */
static void test_store_adds_label_columns(void **state) {
  (void)state;
  char dir[64] = "/tmp/aerotether-oldstore-XXXXXX";
  assert_non_null(mkdtemp(dir));
  char path[128];
  snprintf(path, sizeof path, "%s/aerotether.db", dir);
  sqlite3 *db = NULL;
  assert_int_equal(sqlite3_open(path, &db), SQLITE_OK);
  const char *old =
      "CREATE TABLE runs(seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE,"
      " state TEXT NOT NULL, name TEXT NOT NULL DEFAULT '', hash TEXT NOT NULL DEFAULT '',"
      " idem_key TEXT UNIQUE, created REAL NOT NULL DEFAULT 0, started REAL NOT NULL DEFAULT 0,"
      " finished REAL NOT NULL DEFAULT 0, fraction REAL NOT NULL DEFAULT 0,"
      " sim_t REAL NOT NULL DEFAULT 0, attempts INTEGER NOT NULL DEFAULT 0,"
      " cancel_requested INTEGER NOT NULL DEFAULT 0, scenario TEXT NOT NULL, result TEXT,"
      " error TEXT);"
      "INSERT INTO runs(id, state, name, created, scenario) VALUES"
      " ('00000000000000000000000000000001', 'succeeded', 'old', 5, '{}');"
      "PRAGMA user_version = 1;";
  assert_int_equal(sqlite3_exec(db, old, NULL, NULL, NULL), SQLITE_OK);
  sqlite3_close(db);
  store *st = NULL;
  char err[256];
  assert_int_equal(store_open(&store_sqlite_type, dir, &st, err, sizeof err), STORE_OK);
  store_run r;
  assert_int_equal(store_get(st, "00000000000000000000000000000001", 0, &r), STORE_OK);
  assert_string_equal(r.name, "old");
  assert_null(r.labels);
  store_run_clear(&r);
  assert_int_equal(
      store_set_meta(st, "00000000000000000000000000000001", NULL, "{\"a\":\"b\"}", "n"), STORE_OK);
  /* compare-and-set: a stale view of the labels conflicts */
  assert_int_equal(store_set_meta(st, "00000000000000000000000000000001", NULL, "{}", NULL),
                   STORE_CONFLICT);
  assert_int_equal(store_set_meta(st, "00000000000000000000000000000002", NULL, "{}", NULL),
                   STORE_NOTFOUND);
  store_filter f = {
      .state_mask = 1u << RUN_SUCCEEDED, .nlabels = 1, .label_keys = {"a"}, .label_values = {"b"}};
  store_run out[2];
  int n = 0, more = 0;
  assert_int_equal(store_query(st, &f, 2, out, &n, &more), STORE_OK);
  assert_int_equal(n, 1);
  assert_string_equal(out[0].labels, "{\"a\":\"b\"}");
  assert_string_equal(out[0].note, "n");
  assert_true(store_filter_match(&f, &out[0]));
  store_run_clear(&out[0]);
  store_close(st);
  /* opened again: nothing to add, nothing lost */
  assert_int_equal(store_open(&store_sqlite_type, dir, &st, err, sizeof err), STORE_OK);
  assert_int_equal(store_get(st, "00000000000000000000000000000001", 0, &r), STORE_OK);
  assert_string_equal(r.labels, "{\"a\":\"b\"}");
  store_run_clear(&r);
  store_close(st);
  char cmd[128];
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  assert_int_equal(system(cmd), 0);
}

static void test_parse_time_and_tokens(void **state) {
  (void)state;
  double t = 0;
  assert_int_equal(runs_parse_time("1970-01-02", &t), 0);
  assert_true(t == 86400.0);
  assert_int_equal(runs_parse_time("1970-01-01T01:00:00.5Z", &t), 0);
  assert_true(t == 3600.5);
  assert_int_equal(runs_parse_time("1970-01-01T01:00:00+01:00", &t), 0);
  assert_true(t == 0.0);
  assert_int_equal(runs_parse_time("1970-01-01T01:00:00", &t), -1); /* no offset */
  assert_int_equal(runs_parse_time("1970-13-01", &t), -1);
  assert_int_equal(runs_parse_time("", &t), -1);
  store_filter a = {.state_mask = 31}, b = {.state_mask = 31, .name = "x"};
  char tok[RUNS_TOKEN_LEN];
  runs_page_token(&a, 42, tok);
  long long seq = 0;
  assert_int_equal(runs_page_token_parse(&a, tok, &seq), 0);
  assert_int_equal(seq, 42);
  assert_int_equal(runs_page_token_parse(&b, tok, &seq), -1);
  assert_int_not_equal(strncmp(tok, "000000000000002a", 16), 0); /* not the plain cursor */
}

/* A file's text (the example scenarios). */
static char *slurp(const char *path) {
  FILE *f = fopen(path, "rb");
  assert_non_null(f);
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *t = malloc((size_t)n + 1);
  assert_int_equal(fread(t, 1, (size_t)n, f), (size_t)n);
  t[n] = 0;
  fclose(f);
  return t;
}

static const cJSON *warning_of(const cJSON *o, const char *code) {
  const cJSON *w;
  cJSON_ArrayForEach(w, cJSON_GetObjectItem(o, "warnings")) {
    if (strcmp(jstr(w, "code"), code) == 0) return w;
  }
  return NULL;
}

/* /v1/validate and `aerotether validate` warn before a run: dt above the stable step
 * estimate, slack at the start, the output's size. */
static void test_validate_warnings(void **state) {
  (void)state;
  char *lar = slurp("api/examples/lar-spherical.json");
  resp r = post("/v1/validate", lar);
  assert_int_equal(r.code, 200);
  cJSON *o = json(&r);
  assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(o, "warnings")), 0);
  const cJSON *out = cJSON_GetObjectItem(o, "output");
  assert_true(cJSON_GetObjectItem(out, "rows")->valuedouble == 3001);
  assert_true(cJSON_GetObjectItem(out, "bytes_estimate")->valuedouble > 1e6);
  cJSON_Delete(o);
  resp_free(&r);
  /* dt 50 ms (the estimate is 2.8 ms) and as_given positions with a slack leash */
  cJSON *sc = cJSON_Parse(lar);
  cJSON *sim = cJSON_GetObjectItem(sc, "simulation");
  cJSON_ReplaceItemInObject(sim, "dt_s", cJSON_CreateNumber(0.05));
  cJSON_ReplaceItemInObject(sim, "initial", cJSON_CreateString("as_given"));
  char *bad = cJSON_PrintUnformatted(sc);
  cJSON_Delete(sc);
  r = post("/v1/validate", bad);
  assert_int_equal(r.code, 200);
  o = json(&r);
  const cJSON *dt = warning_of(o, "dt-above-estimate");
  assert_non_null(dt);
  assert_non_null(strstr(jstr(dt, "message"), "reduce dt_s below"));
  const cJSON *slack = warning_of(o, "slack-at-start");
  assert_non_null(slack);
  assert_string_equal(jstr(slack, "line"), "leash");
  assert_true(cJSON_GetObjectItem(slack, "count")->valuedouble >= 1);
  assert_null(warning_of(o, "output-large"));
  cJSON_Delete(o);
  resp_free(&r);
  /* a long run written densely: output-large */
  sc = cJSON_Parse(lar);
  sim = cJSON_GetObjectItem(sc, "simulation");
  cJSON_ReplaceItemInObject(sim, "duration_s", cJSON_CreateNumber(1000)); /* ~550 MB */
  cJSON_ReplaceItemInObject(sim, "output_dt_s", cJSON_CreateNumber(0.01));
  char *big = cJSON_PrintUnformatted(sc);
  cJSON_Delete(sc);
  r = post("/v1/validate", big);
  o = json(&r);
  if (r.code != 200) print_error("%s\n", r.body);
  assert_int_equal(r.code, 200);
  assert_non_null(warning_of(o, "output-large"));
  assert_null(warning_of(o, "control-period-steps"));
  cJSON_Delete(o);
  resp_free(&r);
  /* a control period that is not a whole number of steps (10 ms at 4 ms); none at 2 ms or auto */
  const double steps[3] = {0.004, 0.002, 0.0};
  for (int k = 0; k < 3; k++) {
    sc = cJSON_Parse(lar);
    sim = cJSON_GetObjectItem(sc, "simulation");
    if (steps[k] > 0.0)
      cJSON_ReplaceItemInObject(sim, "dt_s", cJSON_CreateNumber(steps[k]));
    else
      cJSON_ReplaceItemInObject(sim, "dt_s", cJSON_CreateString("auto"));
    cJSON *ctl = cJSON_GetObjectItem(sc, "control");
    cJSON_DeleteItemFromObject(ctl, "control_dt_s");
    cJSON_AddNumberToObject(ctl, "control_dt_s", 0.01);
    char *txt = cJSON_PrintUnformatted(sc);
    cJSON_Delete(sc);
    r = post("/v1/validate", txt);
    assert_int_equal(r.code, 200);
    o = json(&r);
    const cJSON *cw = warning_of(o, "control-period-steps");
    if (k == 0) {
      assert_non_null(cw);
      assert_non_null(strstr(jstr(cw, "message"), "updates every 0.012 s"));
    } else {
      assert_null(cw);
    }
    cJSON_Delete(o);
    resp_free(&r);
    free(txt);
  }
  /* the CLI prints the same warnings */
  FILE *f = fopen("/tmp/aerotether-validate-warn.json", "w");
  assert_non_null(f);
  fputs(bad, f);
  fclose(f);
  const char *bin = getenv("AEROTETHER_BIN");
  char cmd[512], line[1024], all[8192] = "";
  snprintf(cmd, sizeof cmd, "%s validate /tmp/aerotether-validate-warn.json",
           bin ? bin : "build/aerotether");
  FILE *p = popen(cmd, "r");
  assert_non_null(p);
  while (fgets(line, sizeof line, p))
    if (strlen(all) + strlen(line) < sizeof all) strcat(all, line);
  assert_int_equal(pclose(p), 0);
  assert_non_null(strstr(all, "warning: dt-above-estimate: dt_s = 0.05 s"));
  assert_non_null(strstr(all, "warning: slack-at-start:"));
  assert_non_null(strstr(all, "output: 3001 rows"));
  unlink("/tmp/aerotether-validate-warn.json");
  free(bad);
  free(big);
  free(lar);
}

/* GET /v1/runs/{id}/channels describes every trajectory column, in order, with the
 * summary's units; the angles are in degrees. */
static void test_channels_and_degrees(void **state) {
  (void)state;
  char *text = slurp("api/examples/drao-flight1.json");
  cJSON *sc = cJSON_Parse(text);
  free(text);
  cJSON *sim = cJSON_GetObjectItem(sc, "simulation");
  cJSON_ReplaceItemInObject(sim, "duration_s", cJSON_CreateNumber(10));
  char *body = cJSON_PrintUnformatted(sc);
  cJSON_Delete(sc);
  char id[64];
  submit(body, id);
  free(body);
  assert_true(wait_status(id, "succeeded", 300) >= 0);
  char path[160];
  snprintf(path, sizeof path, "/v1/runs/%s/channels", id);
  resp r = get(path);
  assert_int_equal(r.code, 200);
  cJSON *o = json(&r);
  resp_free(&r);
  const cJSON *list = cJSON_GetObjectItem(o, "channels");
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory?format=csv&t1=0", id);
  r = get(path);
  assert_int_equal(r.code, 200);
  char *nl = strchr(r.body, '\n');
  assert_non_null(nl);
  *nl = 0;
  snprintf(path, sizeof path, "/v1/runs/%s/result", id);
  resp rr = get(path);
  cJSON *res = json(&rr);
  resp_free(&rr);
  const cJSON *stats = cJSON_GetObjectItem(res, "channels");
  int k = 0, angles = 0;
  char *save = NULL;
  for (char *name = strtok_r(r.body, ",", &save); name; name = strtok_r(NULL, ",", &save), k++) {
    const cJSON *c = cJSON_GetArrayItem(list, k);
    assert_non_null(c);
    assert_string_equal(jstr(c, "name"), name);
    assert_true(strlen(jstr(c, "description")) > 5);
    const cJSON *st = cJSON_GetObjectItem(stats, name);
    if (st) assert_string_equal(jstr(c, "unit"), jstr(st, "unit"));
    if (strstr(name, "_deg")) {
      assert_string_equal(jstr(c, "unit"), "deg");
      assert_string_equal(jstr(c, "kind"), "attitude");
      angles++;
    }
    assert_null(strstr(jstr(c, "unit"), "rad")); /* no channel is in rad */
  }
  assert_int_equal(k, cJSON_GetArraySize(list)); /* the same columns, in order */
  assert_int_equal(angles, 5);                   /* psi theta phi alpha beta */
  resp_free(&r);
  /* DRAO's aerostat trims nose up by a few degrees (docs/model.md: 4-5 deg in wind) */
  const cJSON *th = cJSON_GetObjectItem(stats, "aerostat.theta_deg");
  double theta = cJSON_GetObjectItem(th, "mean")->valuedouble;
  assert_true(theta > 1.0 && theta < 10.0);
  assert_null(cJSON_GetObjectItem(stats, "aerostat.theta"));
  /* the extremes carry the same unit */
  const cJSON *ex = cJSON_GetObjectItem(th, "p50");
  assert_non_null(ex);
  assert_true(ex->valuedouble > 1.0 && ex->valuedouble < 10.0);
  /* the attitude view still reads the angles right: it renders */
  snprintf(path, sizeof path, "/v1/runs/%s/render/attitude.png?width=320&height=240", id);
  r = get(path);
  assert_true(r.code == 200 || r.code == 503); /* 503: no GL context on this machine */
  resp_free(&r);
  cJSON_Delete(res);
  cJSON_Delete(o);
  snprintf(path, sizeof path, "/v1/runs/%s/channels?x=1", id);
  assert_bad_param("GET", path, NULL, "x");
  r = get("/v1/runs/0123456789abcdef0123456789abcdef/channels");
  assert_int_equal(r.code, 404);
  resp_free(&r);
}

/* ---- zip archives, read back with zlib (the central directory, each entry inflated) ---- */

static unsigned rd16(const unsigned char *p) {
  return (unsigned)p[0] | (unsigned)p[1] << 8;
}
static unsigned long rd32(const unsigned char *p) {
  return (unsigned long)rd16(p) | (unsigned long)rd16(p + 2) << 16;
}

typedef struct zentry {
  char name[64];
  unsigned char *data;
  size_t len;
} zentry;

/* Every entry of the archive z (n bytes), checked: CRC and sizes as the central directory
 * says. Returns the count. */
static int unzip_all(const unsigned char *z, size_t n, zentry *out, int max) {
  assert_true(n >= 22);
  const unsigned char *e = z + n - 22;
  assert_int_equal(rd32(e), 0x06054b50);
  int count = (int)rd16(e + 10);
  const unsigned char *c = z + rd32(e + 16);
  assert_true(count <= max);
  for (int i = 0; i < count; i++) {
    assert_int_equal(rd32(c), 0x02014b50);
    unsigned long crc = rd32(c + 16), csize = rd32(c + 20), usize = rd32(c + 24);
    unsigned nl = rd16(c + 28), xl = rd16(c + 30), cl = rd16(c + 32);
    unsigned long off = rd32(c + 42);
    snprintf(out[i].name, sizeof out[i].name, "%.*s", (int)nl, (const char *)c + 46);
    const unsigned char *l = z + off;
    assert_int_equal(rd32(l), 0x04034b50);
    assert_int_equal(rd16(l + 8), 8); /* deflate */
    const unsigned char *data = l + 30 + rd16(l + 26) + rd16(l + 28);
    out[i].data = malloc(usize + 1);
    out[i].len = usize;
    z_stream zs = {0};
    assert_int_equal(inflateInit2(&zs, -15), Z_OK);
    zs.next_in = (unsigned char *)(uintptr_t)data;
    zs.avail_in = (uInt)csize;
    zs.next_out = out[i].data;
    zs.avail_out = (uInt)usize + 1;
    assert_int_equal(inflate(&zs, Z_FINISH), Z_STREAM_END);
    assert_int_equal(zs.total_out, usize);
    inflateEnd(&zs);
    assert_int_equal(crc32(0, out[i].data, (uInt)usize), crc);
    /* the data descriptor after the data repeats them */
    const unsigned char *d = data + csize;
    assert_int_equal(rd32(d), 0x08074b50);
    assert_int_equal(rd32(d + 4), crc);
    assert_int_equal(rd32(d + 12), usize);
    c += 46 + nl + xl + cl;
  }
  return count;
}

static const zentry *zfind(const zentry *z, int n, const char *name) {
  for (int i = 0; i < n; i++)
    if (strcmp(z[i].name, name) == 0) return &z[i];
  return NULL;
}

/* The PNG data URIs of a report, in order (pointers into html, NUL-cut). */
static int report_images(char *html, char **img, int max) {
  int n = 0;
  for (char *p = html; n < max && (p = strstr(p, "src=\"data:image/png;base64,"));) {
    p += 27;
    img[n++] = p;
    char *q = strchr(p, '"');
    assert_non_null(q);
    *q = 0;
    p = q + 1;
  }
  return n;
}

/* The report page and the bundle: self-contained, the run's figures and pictures; the
 * bundle's files are the run's (the trajectory byte for byte); `run --report` writes the
 * same pictures. Then /metrics' process metrics, build_info and request durations. */
static void test_report_bundle_metrics(void **state) {
  (void)state;
  char *text = slurp("api/examples/drao-flight1.json");
  cJSON *sc = cJSON_Parse(text);
  free(text);
  cJSON_ReplaceItemInObject(cJSON_GetObjectItem(sc, "simulation"), "duration_s",
                            cJSON_CreateNumber(10));
  char *body = cJSON_PrintUnformatted(sc);
  cJSON_Delete(sc);
  resp r = post("/v1/runs?label=review:design-1&note=for%20the%20report", body);
  assert_int_equal(r.code, 202);
  cJSON *o = json(&r);
  char id[40];
  snprintf(id, sizeof id, "%s", jstr(o, "id"));
  cJSON_Delete(o);
  resp_free(&r);
  assert_true(wait_status(id, "succeeded", 300) >= 0);
  char path[200];
  snprintf(path, sizeof path, "/v1/runs/%s/render/system.png?width=320&height=180", id);
  r = get(path);
  int gl = r.code == 200;
  resp_free(&r);
  snprintf(path, sizeof path, "/v1/runs/%s/report", id);
  r = get(path);
  assert_int_equal(r.code, 200);
  char ct[96], disp[200];
  assert_int_equal(resp_header(&r, "Content-Type", ct, sizeof ct), 0);
  assert_string_equal(ct, "text/html; charset=utf-8");
  assert_int_equal(resp_header(&r, "Content-Disposition", disp, sizeof disp), 0);
  assert_non_null(strstr(disp, "drao-flight1-"));
  snprintf(path, sizeof path, "/v1/runs/%s/result", id);
  resp rr = get(path);
  cJSON *res = json(&rr);
  resp_free(&rr);
  const char *hash = jstr(cJSON_GetObjectItem(res, "provenance"), "scenario_hash");
  assert_non_null(strstr(r.body, hash));
  assert_non_null(strstr(r.body, id));
  assert_non_null(strstr(r.body, "design-1"));
  assert_non_null(strstr(r.body, "for the report"));
  assert_non_null(strstr(r.body, "Key figures"));
  assert_non_null(strstr(r.body, "leash max tension"));
  assert_non_null(strstr(r.body, "Scenario (as submitted)"));
  assert_null(strstr(r.body, "<script"));    /* nothing to run */
  assert_null(strstr(r.body, "src=\"http")); /* nothing fetched */
  char *img[16];
  char *page = strdup(r.body);
  int ni = report_images(page, img, 16);
  print_message("    report: %zu bytes, %d images (GL %s)\n", r.len, ni, gl ? "yes" : "no");
  assert_true(ni >= (gl ? 4 : 0) + 4); /* the views, then 4 lines + the height */
  resp_free(&r);

  /* the bundle */
  snprintf(path, sizeof path, "/v1/runs/%s/bundle.zip", id);
  r = get(path);
  assert_int_equal(r.code, 200);
  assert_int_equal(resp_header(&r, "Content-Type", ct, sizeof ct), 0);
  assert_string_equal(ct, "application/zip");
  zentry z[16];
  int nz = unzip_all((const unsigned char *)r.body, r.len, z, 16);
  const zentry *traj = zfind(z, nz, "trajectory.csv");
  assert_non_null(traj);
  /* the run's trajectory as CSV: what GET .../trajectory sends (the file is binary) */
  char csv[200];
  snprintf(csv, sizeof csv, "/v1/runs/%s/trajectory", id);
  resp tc = get(csv);
  assert_int_equal(tc.code, 200);
  assert_memory_equal(tc.body, "t_s,", 4);
  assert_int_equal(traj->len, tc.len);
  assert_memory_equal(traj->data, tc.body, traj->len);
  resp_free(&tc);
  const zentry *scz = zfind(z, nz, "scenario.json");
  assert_non_null(scz);
  assert_int_equal(scz->len, strlen(body));
  assert_memory_equal(scz->data, body, scz->len);
  assert_non_null(zfind(z, nz, "result.json"));
  assert_non_null(zfind(z, nz, "run.json"));
  assert_non_null(zfind(z, nz, "report.html"));
  if (gl) {
    const zentry *png = zfind(z, nz, "attitude.png");
    assert_non_null(png);
    assert_memory_equal(png->data, "\x89PNG", 4);
  }
  for (int i = 0; i < nz; i++)
    free(z[i].data);
  resp_free(&r);

  /* `aerotether run --report` draws the same pictures */
  const char *bin = getenv("AEROTETHER_BIN");
  char dir[64] = "/tmp/aerotether-rep-XXXXXX";
  assert_non_null(mkdtemp(dir));
  char scp[128], cmd[600];
  snprintf(scp, sizeof scp, "%s/in.json", dir);
  FILE *sf = fopen(scp, "w");
  fputs(body, sf);
  fclose(sf);
  snprintf(cmd, sizeof cmd, "%s run %s --out %s/out --report %s/r.html --quiet",
           bin ? bin : "build/aerotether", scp, dir, dir);
  assert_int_equal(system(cmd), 0);
  char rp[128];
  snprintf(rp, sizeof rp, "%s/r.html", dir);
  char *cli = slurp(rp);
  char *cimg[16];
  int nc = report_images(cli, cimg, 16);
  assert_int_equal(nc, ni);
  for (int i = 0; i < nc; i++)
    assert_string_equal(cimg[i], img[i]);
  free(cli);
  free(page);
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  assert_int_equal(system(cmd), 0);

  /* /metrics: process, build and request-duration series */
  r = get("/metrics");
  assert_int_equal(r.code, 200);
  const char *want[] = {"process_resident_memory_bytes ",
                        "process_cpu_seconds_total ",
                        "process_open_fds ",
                        "process_max_fds ",
                        "process_start_time_seconds ",
                        "aerotether_build_info{version=\"",
                        "aerotether_http_request_duration_seconds_bucket{route=\"/v1/runs/{id}/"
                        "report\",le=\"+Inf\"} 1",
                        "aerotether_http_request_duration_seconds_count{route=\"/v1/runs\"} 1"};
  for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
    if (!strstr(r.body, want[i])) print_error("missing: %s\n", want[i]);
    assert_non_null(strstr(r.body, want[i]));
  }
  const char *rss = strstr(r.body, "\nprocess_resident_memory_bytes ");
  assert_true(strtod(rss + 31, NULL) > 1e6);
  resp_free(&r);
  cJSON_Delete(res);
  free(body);
}

/* Restarts the fixture's server on its data directory, writing text CSV trajectories (the
 * format of earlier versions) or binary ones. */
static void restart(fixture *f, int traj_text) {
  server_stop(f->srv);
  server_config cfg = server_default_config();
  cfg.port = 0;
  cfg.data_dir = f->dir;
  cfg.workers = 2;
  cfg.http_threads = 2;
  cfg.max_per_ip = 0;
  cfg.traj_text = traj_text;
  char err[256] = "";
  assert_int_equal(server_start(&cfg, &f->srv, err, sizeof err), 0);
  port = server_port(f->srv);
}

/* A run of the given name to its end; its id into id. */
static void run_named(const char *name, char *id, size_t len) {
  cJSON *o = submit_q(name, "");
  snprintf(id, len, "%s", jstr(o, "id"));
  cJSON_Delete(o);
  assert_true(wait_status(id, "succeeded", 120) >= 0);
}

static char *traj_of(const char *id, const char *q) {
  char path[300];
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory%s", id, q);
  resp r = get(path);
  assert_int_equal(r.code, 200);
  char *body = strdup(r.body);
  resp_free(&r);
  return body;
}

/* An old data directory: a run whose file is text CSV (written by an earlier version) is
 * served after an upgrade exactly like a new run of the same scenario stored binary, in
 * every format and window; the files are told apart by their first bytes. */
static void test_old_text_trajectories_served(void **state) {
  fixture *f = *state;
  char bin_id[40], text_id[40];
  run_named("stored-binary", bin_id, sizeof bin_id);
  restart(f, 1);
  run_named("stored-text", text_id, sizeof text_id);
  restart(f, 0);
  char p[200];
  snprintf(p, sizeof p, "%s/runs/%s.csv", f->dir, text_id);
  char *file = slurp(p);
  assert_memory_equal(file, "t_s,", 4);
  free(file);
  snprintf(p, sizeof p, "%s/runs/%s.csv", f->dir, bin_id);
  FILE *b = fopen(p, "rb");
  unsigned char magic[4] = {0};
  assert_int_equal(fread(magic, 1, 4, b), 4);
  fclose(b);
  assert_memory_equal(magic,
                      "\x89"
                      "ATR",
                      4);
  const char *qs[] = {"", "?format=ndjson&channels=tether.tension_a,balloon.z&t0=0.06&t1=0.16",
                      "?format=json&reduce=minmax&points=3", "?stride=2&t0=0.1"};
  for (size_t k = 0; k < sizeof qs / sizeof qs[0]; k++) {
    char *x = traj_of(bin_id, qs[k]), *y = traj_of(text_id, qs[k]);
    if (strcmp(x, y) != 0) print_error("%s differs:\n%s\n---\n%s\n", qs[k], x, y);
    assert_string_equal(x, y);
    if (k == 0) assert_memory_equal(x, "t_s,", 4);
    free(x);
    free(y);
  }
}

/* simulation.trajectory false (issue 15: batch runs keep only their metrics): the run
 * succeeds with its whole summary, stores no trajectory file (nor an earlier one), and the
 * trajectory and spectrum routes answer 409 no-trajectory; a batch gets it through its
 * overrides and its table holds every run's metrics. */
static void test_runs_without_trajectory(void **state) {
  fixture *f = *state;
  char *body = scenario("summary-only");
  cJSON *sc = cJSON_Parse(body);
  free(body);
  cJSON_AddFalseToObject(cJSON_GetObjectItem(sc, "simulation"), "trajectory");
  body = cJSON_PrintUnformatted(sc);
  resp r = post("/v1/runs", body);
  assert_int_equal(r.code, 202);
  cJSON *o = json(&r);
  char id[40], path[300];
  snprintf(id, sizeof id, "%s", jstr(o, "id"));
  cJSON_Delete(o);
  resp_free(&r);
  assert_true(wait_status(id, "succeeded", 120) >= 0);
  snprintf(path, sizeof path, "/v1/runs/%s/result", id);
  r = get(path);
  o = json(&r);
  const cJSON *z = cJSON_GetObjectItem(cJSON_GetObjectItem(o, "channels"), "balloon.z");
  assert_true(cJSON_IsNumber(cJSON_GetObjectItem(z, "std")));
  assert_true(cJSON_GetObjectItem(cJSON_GetObjectItem(o, "run"), "samples")->valuedouble > 0);
  cJSON_Delete(o);
  resp_free(&r);
  snprintf(path, sizeof path, "%s/runs/%s.csv", f->dir, id);
  assert_int_equal(access(path, F_OK), -1);
  const char *routes[] = {"trajectory", "spectrum?channels=balloon.z"};
  for (int i = 0; i < 2; i++) {
    snprintf(path, sizeof path, "/v1/runs/%s/%s", id, routes[i]);
    r = get(path);
    if (r.code != 409) print_error("%s: %ld %s\n", path, r.code, r.body);
    assert_int_equal(r.code, 409);
    assert_non_null(strstr(r.body, "no-trajectory"));
    resp_free(&r);
  }
  /* a batch: the override on every run, the metrics in the table */
  cJSON_DeleteItemFromObject(cJSON_GetObjectItem(sc, "simulation"), "trajectory");
  cJSON *def = cJSON_CreateObject();
  cJSON_AddStringToObject(def, "name", "summary-only-grid");
  cJSON_AddItemToObject(cJSON_AddObjectToObject(def, "base"), "scenario", sc);
  cJSON_AddFalseToObject(cJSON_AddObjectToObject(def, "overrides"), "/simulation/trajectory");
  cJSON *ax = cJSON_CreateObject();
  cJSON_AddStringToObject(ax, "pointer", "/environment/wind/speed_m_s");
  cJSON_AddItemToObject(ax, "values", cJSON_CreateDoubleArray((const double[]){4, 6}, 2));
  cJSON *axes = cJSON_AddArrayToObject(cJSON_AddObjectToObject(def, "sweep"), "axes");
  cJSON_AddItemToArray(axes, ax);
  cJSON_AddItemToArray(cJSON_AddArrayToObject(def, "metrics"),
                       cJSON_CreateString("tension_max.tether"));
  free(body);
  body = cJSON_PrintUnformatted(def);
  cJSON_Delete(def);
  r = post("/v1/batches", body);
  free(body);
  if (r.code != 202) print_error("batch: %ld %s\n", r.code, r.body);
  assert_int_equal(r.code, 202);
  o = json(&r);
  char bid[64];
  snprintf(bid, sizeof bid, "%s", jstr(o, "id"));
  cJSON_Delete(o);
  resp_free(&r);
  assert_true(wait_batch(bid, 120) >= 0);
  snprintf(path, sizeof path, "/v1/batches/%s/table", bid);
  r = get(path);
  o = json(&r);
  int n = 0;
  const cJSON *row;
  cJSON_ArrayForEach(row, cJSON_GetObjectItem(o, "rows")) {
    const cJSON *t = cJSON_GetObjectItem(cJSON_GetObjectItem(row, "metrics"), "tension_max.tether");
    assert_true(cJSON_IsNumber(t) && t->valuedouble > 0);
    char file[300];
    snprintf(file, sizeof file, "%s/runs/%s.csv", f->dir, jstr(row, "run_id"));
    assert_int_equal(access(file, F_OK), -1);
    n++;
  }
  assert_int_equal(n, 2);
  cJSON_Delete(o);
  resp_free(&r);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup_teardown(test_labels_at_submission_and_filters, setup, teardown),
      cmocka_unit_test_setup_teardown(test_page_tokens, setup, teardown),
      cmocka_unit_test_setup_teardown(test_patch_labels_and_note, setup, teardown),
      cmocka_unit_test_setup_teardown(test_unknown_query_parameters, setup, teardown),
      cmocka_unit_test_setup_teardown(test_validate_warnings, setup, teardown),
      cmocka_unit_test_setup_teardown(test_channels_and_degrees, setup, teardown),
      cmocka_unit_test_setup_teardown(test_report_bundle_metrics, setup, teardown),
      cmocka_unit_test_setup_teardown(test_old_text_trajectories_served, setup, teardown),
      cmocka_unit_test_setup_teardown(test_runs_without_trajectory, setup, teardown),
      cmocka_unit_test(test_store_adds_label_columns),
      cmocka_unit_test(test_parse_time_and_tokens),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
