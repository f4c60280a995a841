/* tests/http_client.c - see tests/http_client.h. */
#define _DEFAULT_SOURCE /* strncasecmp, mkdtemp */
#include "tests/http_client.h"

#include <curl/curl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "tests/support.h"

/* ---- the server under test ------------------------------------------------------- */

server_config test_server_config(void) {
  server_config cfg = server_default_config();
  cfg.port = 0;
  cfg.workers = 1;
  cfg.http_threads = 2;
  cfg.heartbeat_s = 0.3;
  return cfg;
}

void test_server_restart(test_server *t) {
  t->cfg.data_dir = t->dir;
  char err[256] = "";
  int rc = server_start(&t->cfg, &t->srv, err, sizeof err);
  if (rc) print_error("server_start: %s\n", err);
  assert_int_equal(rc, 0);
  port = server_port(t->srv);
  assert_true(port > 0);
}

test_server *test_server_start(const char *tag, const server_config *cfg) {
  test_server *t = calloc(1, sizeof *t);
  assert_non_null(t);
  snprintf(t->dir, sizeof t->dir, "/tmp/aerotether-%s-XXXXXX", tag);
  assert_non_null(mkdtemp(t->dir));
  t->cfg = *cfg;
  test_server_restart(t);
  return t;
}

test_server *test_server_start_in(const char *dir, const server_config *cfg) {
  test_server *t = calloc(1, sizeof *t);
  assert_non_null(t);
  snprintf(t->dir, sizeof t->dir, "%s", dir);
  t->keep_dir = 1;
  t->cfg = *cfg;
  test_server_restart(t);
  return t;
}

void test_server_halt(test_server *t) {
  if (t->srv) server_stop(t->srv);
  t->srv = NULL;
}

void test_server_stop(test_server *t) {
  if (!t) return;
  test_server_halt(t);
  char cmd[160];
  snprintf(cmd, sizeof cmd, "rm -rf %s", t->dir);
  if (!t->keep_dir && system(cmd) != 0) print_error("could not remove %s\n", t->dir);
  free(t);
}

pid_t test_server_fork(const server_config *cfg) {
  int pfd[2];
  assert_int_equal(pipe(pfd), 0);
  pid_t pid = fork();
  assert_true(pid >= 0);
  if (pid == 0) { /* the server that will die */
    close(pfd[0]);
    server *s = NULL;
    char err[256];
    if (server_start(cfg, &s, err, sizeof err)) _exit(3);
    int p = server_port(s);
    if (write(pfd[1], &p, sizeof p) != (ssize_t)sizeof p) _exit(4);
    for (;;)
      pause();
  }
  close(pfd[1]);
  int p = 0;
  assert_int_equal(read(pfd[0], &p, sizeof p), (ssize_t)sizeof p);
  close(pfd[0]);
  port = p;
  return pid;
}

void test_browser(const char *script) {
  const char *bin = getenv("AEROTETHER_BIN");
  if (!bin) bin = "build/aerotether";
  if (system("command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null "
             "2>&1") != 0) {
    print_message("      SKIP: chromium is not installed (apt-get install chromium)\n");
    skip();
  }
  if (access(bin, X_OK) != 0) {
    print_message("      SKIP: %s is not built\n", bin);
    skip();
  }
  char cmd[512];
  if (script)
    snprintf(cmd, sizeof cmd, "BROWSER_SCRIPT=%s sh tests/browser/dashboard.sh %s", script, bin);
  else
    snprintf(cmd, sizeof cmd, "sh tests/browser/dashboard.sh %s", bin);
  int rc = system(cmd);
  int code = WIFEXITED(rc) ? WEXITSTATUS(rc) : 1;
  if (code == 77) {
    print_message("      SKIP: the browser test could not start chromium\n");
    skip();
  }
  assert_int_equal(code, 0);
}

static const char tether_fmt[] =
    "{\"name\":\"%s\",\"points\":["
    "{\"name\":\"anchor\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
    "{\"name\":\"balloon\",\"kind\":\"free\",\"position_m\":[10,0,99],\"mass_kg\":20,"
    "\"body\":{\"diameter_m\":3,\"drag\":\"sphere_reynolds\",\"net_buoyancy_N\":800}}],"
    "\"lines\":[{\"name\":\"tether\",\"from\":\"anchor\",\"to\":\"balloon\",\"length_m\":100,"
    "\"elements\":%d,\"material\":{\"diameter_m\":0.0185,\"youngs_modulus_Pa\":3.74e10,"
    "\"density_kg_m3\":840,\"cd_normal\":1.2,\"damping_ratio\":0.017}}],"
    "\"environment\":{\"wind\":{\"profile\":\"power\",\"speed_m_s\":5,\"reference_height_m\":100,"
    "\"exponent\":0.19,\"direction_deg\":0}},"
    "\"simulation\":{\"duration_s\":%g,\"dt_s\":0.001,\"output_dt_s\":%g,\"integrator\":\"rk4\""
    "%s}}";

char *test_tether(const char *name, int elements, double duration_s, double output_dt_s,
                  const char *sim_extra) {
  size_t n = sizeof tether_fmt + strlen(name) + strlen(sim_extra) + 128;
  char *s = malloc(n);
  assert_non_null(s);
  snprintf(s, n, tether_fmt, name, elements, duration_s, output_dt_s, sim_extra);
  return s;
}

/* ---- HTTP client ---------------------------------------------------------------- */

static size_t grow(char **buf, size_t *len, const char *p, size_t n) {
  char *b = realloc(*buf, *len + n + 1);
  if (!b) return 0;
  memcpy(b + *len, p, n);
  *len += n;
  b[*len] = 0;
  *buf = b;
  return n;
}

static size_t on_body(char *p, size_t sz, size_t nm, void *u) {
  resp *r = u;
  return grow(&r->body, &r->len, p, sz * nm);
}

static size_t on_header(char *p, size_t sz, size_t nm, void *u) {
  resp *r = u;
  return grow(&r->headers, &r->hlen, p, sz * nm);
}

void resp_free(resp *r) {
  free(r->body);
  free(r->headers);
  memset(r, 0, sizeof *r);
}

/* Value of response header name (case-insensitive), copied into out; 0 if found. */
int resp_header(const resp *r, const char *name, char *out, size_t len) {
  size_t nl = strlen(name);
  for (const char *p = r->headers; p && *p;) {
    const char *e = strstr(p, "\r\n");
    size_t ll = e ? (size_t)(e - p) : strlen(p);
    if (ll > nl && strncasecmp(p, name, nl) == 0 && p[nl] == ':') {
      const char *v = p + nl + 1;
      while (*v == ' ')
        v++;
      size_t vl = ll - (size_t)(v - p);
      snprintf(out, len, "%.*s", (int)vl, v);
      return 0;
    }
    if (!e) break;
    p = e + 2;
  }
  return -1;
}

int port; /* the server under test */

double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One request. hdrs: NULL-terminated "Name: value" strings. */
resp http(const char *method, const char *path, const char *body, size_t blen,
          const char *const *hdrs, double timeout_s) {
  resp r = {0};
  CURL *c = curl_easy_init();
  char url[512];
  snprintf(url, sizeof url, "http://127.0.0.1:%d%s", port, path);
  curl_easy_setopt(c, CURLOPT_URL, url);
  curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, method);
  if (strcmp(method, "HEAD") == 0) curl_easy_setopt(c, CURLOPT_NOBODY, 1L);
  if (body) {
    curl_easy_setopt(c, CURLOPT_POSTFIELDS, body);
    curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)blen);
  }
  struct curl_slist *h = NULL;
  h = curl_slist_append(h, "Expect:");
  int typed = 0;
  for (int i = 0; hdrs && hdrs[i]; i++) {
    h = curl_slist_append(h, hdrs[i]);
    typed |= strncasecmp(hdrs[i], "Content-Type:", 13) == 0;
  }
  if (body && !typed) h = curl_slist_append(h, "Content-Type: application/json");
  curl_easy_setopt(c, CURLOPT_HTTPHEADER, h);
  curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, on_body);
  curl_easy_setopt(c, CURLOPT_WRITEDATA, &r);
  curl_easy_setopt(c, CURLOPT_HEADERFUNCTION, on_header);
  curl_easy_setopt(c, CURLOPT_HEADERDATA, &r);
  curl_easy_setopt(c, CURLOPT_TIMEOUT_MS, (long)(timeout_s * 1000));
  curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
  double t0 = now_s();
  CURLcode rc = curl_easy_perform(c);
  r.seconds = now_s() - t0;
  r.timed_out = rc == CURLE_OPERATION_TIMEDOUT;
  if (rc == CURLE_OK || rc == CURLE_OPERATION_TIMEDOUT || rc == CURLE_SEND_ERROR ||
      rc == CURLE_RECV_ERROR)
    curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &r.code);
  curl_slist_free_all(h);
  curl_easy_cleanup(c);
  if (!r.body) r.body = calloc(1, 1);
  return r;
}

/* The 60 s timeouts are ceilings against a hung server, not expectations. */
resp get(const char *path) {
  return http("GET", path, NULL, 0, NULL, 60);
}

resp post(const char *path, const char *body) {
  return http("POST", path, body, body ? strlen(body) : 0, NULL, 60);
}

cJSON *json(const resp *r) {
  cJSON *o = cJSON_ParseWithLengthOpts(r->body, r->len, NULL, 0);
  if (!o) print_error("not JSON (%ld): %s\n", r->code, r->body);
  assert_non_null(o);
  return o;
}

const char *jstr(const cJSON *o, const char *key) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
  return cJSON_IsString(v) ? v->valuestring : "";
}

/* Submits a scenario; returns 202 and the run id in id. */
void submit(const char *body, char id[64]) {
  resp r = post("/v1/runs", body);
  if (r.code != 202) print_error("submit: %ld %s\n", r.code, r.body);
  assert_int_equal(r.code, 202);
  assert_schema(&r, "Run");
  char loc[128];
  assert_int_equal(resp_header(&r, "Location", loc, sizeof loc), 0);
  cJSON *o = json(&r);
  snprintf(id, 64, "%s", jstr(o, "id"));
  char want[128];
  snprintf(want, sizeof want, "/v1/runs/%s", id);
  assert_string_equal(loc, want);
  assert_string_equal(jstr(o, "status"), "queued");
  cJSON_Delete(o);
  resp_free(&r);
}

char *status_of(const char *id) {
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s", id);
  resp r = get(path);
  assert_int_equal(r.code, 200);
  cJSON *o = json(&r);
  char *s = strdup(jstr(o, "status"));
  cJSON_Delete(o);
  resp_free(&r);
  return s;
}

/* Polls until the run's status is want (or timeout); returns seconds waited, < 0 on timeout. */
double wait_status(const char *id, const char *want, double timeout_s) {
  double t0 = now_s();
  while (now_s() - t0 < timeout_s) {
    char *s = status_of(id);
    int ok = strcmp(s, want) == 0;
    free(s);
    if (ok) return now_s() - t0;
    usleep(5000);
  }
  return -1;
}

double wait_batch(const char *id, double timeout_s) {
  char path[128];
  snprintf(path, sizeof path, "/v1/batches/%s", id);
  double t0 = now_s();
  while (now_s() - t0 < timeout_s) {
    resp r = get(path);
    cJSON *o = json(&r);
    int done = strcmp(jstr(o, "status"), "running") != 0;
    cJSON_Delete(o);
    resp_free(&r);
    if (done) return now_s() - t0;
    usleep(20000);
  }
  return -1;
}

/* ---- responses against api/openapi.json ------------------------------------------ */

cJSON *openapi;

int load_openapi(const char *test) {
  size_t olen = 0;
  char *otext = support_read_file("api/openapi.json", &olen);
  openapi = otext ? cJSON_ParseWithLengthOpts(otext, olen, NULL, 0) : NULL;
  free(otext);
  if (openapi) return 0;
  fprintf(stderr, "%s: api/openapi.json missing or not JSON\n", test);
  return -1;
}

static const cJSON *resolve(const cJSON *schema) {
  const cJSON *r = cJSON_GetObjectItemCaseSensitive(schema, "$ref");
  if (!cJSON_IsString(r)) return schema;
  const char *name = strrchr(r->valuestring, '/') + 1;
  return cJSON_GetObjectItemCaseSensitive(
      cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(openapi, "components"),
                                       "schemas"),
      name);
}

static int type_ok(const char *t, const cJSON *v) {
  if (strcmp(t, "object") == 0) return cJSON_IsObject(v);
  if (strcmp(t, "array") == 0) return cJSON_IsArray(v);
  if (strcmp(t, "string") == 0) return cJSON_IsString(v);
  if (strcmp(t, "number") == 0) return cJSON_IsNumber(v);
  if (strcmp(t, "integer") == 0)
    return cJSON_IsNumber(v) && v->valuedouble == floor(v->valuedouble);
  if (strcmp(t, "boolean") == 0) return cJSON_IsBool(v);
  if (strcmp(t, "null") == 0) return cJSON_IsNull(v);
  return 1;
}

/* A small JSON Schema subset: $ref, type (or list), required, properties, items, enum,
 * const, oneOf. Returns the number of violations (printed). */
int check_schema(const cJSON *schema, const cJSON *v, const char *path) {
  schema = resolve(schema);
  if (!schema) return 0;
  int bad = 0;
  const cJSON *one = cJSON_GetObjectItemCaseSensitive(schema, "oneOf");
  if (one) {
    int ok = 0;
    const cJSON *alt;
    cJSON_ArrayForEach(alt, one) {
      const cJSON *a = resolve(alt);
      const cJSON *t = cJSON_GetObjectItemCaseSensitive(a, "type");
      if (cJSON_IsString(t) && !type_ok(t->valuestring, v)) continue;
      if (check_schema(a, v, path) == 0) ok = 1;
    }
    if (!ok) {
      print_error("openapi: %s matches no oneOf alternative\n", path);
      return 1;
    }
  }
  const cJSON *t = cJSON_GetObjectItemCaseSensitive(schema, "type");
  if (cJSON_IsString(t) && !type_ok(t->valuestring, v)) {
    print_error("openapi: %s is not %s\n", path, t->valuestring);
    return 1;
  }
  if (cJSON_IsArray(t)) {
    int ok = 0;
    const cJSON *x;
    cJSON_ArrayForEach(x, t) ok |= type_ok(x->valuestring, v);
    if (!ok) {
      print_error("openapi: %s has the wrong type\n", path);
      return 1;
    }
  }
  const cJSON *en = cJSON_GetObjectItemCaseSensitive(schema, "enum");
  if (en && cJSON_IsString(v)) {
    int ok = 0;
    const cJSON *x;
    cJSON_ArrayForEach(x, en) ok |=
        cJSON_IsString(x) && strcmp(x->valuestring, v->valuestring) == 0;
    if (!ok) {
      print_error("openapi: %s = \"%s\" is not in the enum\n", path, v->valuestring);
      bad++;
    }
  }
  const cJSON *req = cJSON_GetObjectItemCaseSensitive(schema, "required");
  const cJSON *x;
  if (cJSON_IsObject(v)) {
    cJSON_ArrayForEach(x, req) if (!cJSON_GetObjectItemCaseSensitive(v, x->valuestring)) {
      print_error("openapi: %s lacks required \"%s\"\n", path, x->valuestring);
      bad++;
    }
    const cJSON *props = cJSON_GetObjectItemCaseSensitive(schema, "properties");
    cJSON_ArrayForEach(x, props) {
      const cJSON *m = cJSON_GetObjectItemCaseSensitive(v, x->string);
      char sub[256];
      snprintf(sub, sizeof sub, "%s/%s", path, x->string);
      if (m) bad += check_schema(x, m, sub);
    }
  }
  const cJSON *items = cJSON_GetObjectItemCaseSensitive(schema, "items");
  if (items && cJSON_IsArray(v)) {
    int i = 0;
    cJSON_ArrayForEach(x, v) {
      char sub[256];
      snprintf(sub, sizeof sub, "%s/%d", path, i++);
      bad += check_schema(items, x, sub);
    }
  }
  return bad;
}

/* Checks a response body against the named component schema. */
void assert_schema(const resp *r, const char *name) {
  cJSON *o = json(r);
  char refs[96];
  snprintf(refs, sizeof refs, "#/components/schemas/%s", name);
  cJSON *sch = cJSON_CreateObject();
  cJSON_AddStringToObject(sch, "$ref", refs);
  int bad = check_schema(sch, o, "");
  cJSON_Delete(sch);
  cJSON_Delete(o);
  if (bad) print_error("response %ld: %s\n", r->code, r->body);
  assert_int_equal(bad, 0);
}
