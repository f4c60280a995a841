/* server/http.c - routes, limits, auth, CORS and the one error path.
 *
 * DESIGN
 * libmicrohttpd runs its own polling threads (a small pool, epoll). A request gets a
 * req context on the access handler's first call: the route is matched at once, so
 * 404, 405, 401 and 413 (from Content-Length) are answered before any body is read.
 * Bodies are accumulated up to max_body_bytes (413 as soon as they pass it). Handlers
 * only parse, validate, touch the store and enqueue: simulation happens in jobs.c, analyses
 * in analysis.c, renders in render_http.c, all on the pool of server/pool.h.
 * Every reply goes through reply(), which adds CORS headers and counts the response
 * for /metrics; every error goes through problem(), which writes
 * application/problem+json (RFC 9457) with an "errors" list of {pointer|parameter,
 * message} for validation failures.
 */
#include "server/http.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>

#include <cjson/cJSON.h>

#include "api/channels.h"
#include "api/checks.h"
#include "api/provenance.h"
#include "api/design.h"
#include "api/runner.h"
#include "api/stability.h"
#include "api/scenario.h"
#include "api/spectrum.h"
#include "render/render.h"
#include "server/analysis.h"
#include "server/batch_http.h"
#include "server/limits.h"
#include "server/log.h"
#include "server/query.h"
#include "server/traj_db.h"
#include "server/gzip.h"
#include "server/report_http.h"
#include "server/retention.h"
#include "server/runs_meta.h"
#include "server/traj.h"
#include "server/utf8.h"

/* ---- routes --------------------------------------------------------------------- */

typedef enum {
  R_NONE,
  R_ROOT,
  R_STATIC,
  R_HEALTH,
  R_READY,
  R_METRICS,
  R_OPENAPI,
  R_VALIDATE,
  R_DESIGN,
  R_STATICS,
  R_STABILITY,
  R_EXAMPLES,
  R_EXAMPLE,
  R_RUNS,
  R_RUN,
  R_CANCEL,
  R_EVENTS,
  R_RESULT,
  R_SCENARIO,
  R_SPECTRUM,
  R_TRAJ,
  R_RENDER,
  R_CHANNELS,
  R_REPORT,
  R_BUNDLE,
  R_SCHEMA_SCENARIO,
  R_SCHEMA_DESIGN,
  R_SCHEMA_BATCH,
  R_BATCH,
  R_COUNT
} route_kind;

enum {
  M_GET = 1,
  M_POST = 2,
  M_DELETE = 4,
  M_HEAD = 8,
  M_OPTIONS = 16,
  M_OTHER = 32,
  M_PATCH = 64
};

typedef struct req req;
typedef enum MHD_Result (*handler_fn)(server *s, struct MHD_Connection *c, req *r);

/* The handlers of the route table (defined below). */
static enum MHD_Result h_root(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_static(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_health(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_ready(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_metrics(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_openapi(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_validate(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_design(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_statics(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_stability(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_examples(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_example(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_list(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_submit(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_get(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_cancel(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_patch(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_events(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_result(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_scenario(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_spectrum(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_trajectory(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_render(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_channels(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_report(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_bundle(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_schema(server *s, struct MHD_Connection *c, req *r);
static enum MHD_Result h_batch(server *s, struct MHD_Connection *c, req *r);

/* THE route table: dispatch, the Allow header, 405, the token rule and the metrics label
 * all come from here; a new route is a row (and an enum value).
 * path: the template matched against the URL (and the metrics label): literal text and
 *   {id} a run id (32 lower-case hex), {name} an example name ([A-Za-z0-9._-], not first
 *   '.'; ".json" dropped), {file} a static path (segments of [A-Za-z0-9._-], none starting
 *   with '.'), {view} a render view name; a trailing "..." matches the prefix.
 * alias: another path for the same route. get/post/del: the handler of each method (NULL =
 *   405; HEAD is GET without the body, OPTIONS is answered for every route).
 * writes: the methods that need the bearer token.
 * qget/qpost: the query parameters GET (and HEAD) / POST accept, comma-separated ("" =
 *   none; "*render" = render_http.h's list); any other is a 400 naming it, on every route.
 *   NULL = the handler checks its own. DELETE and PATCH take none.
 * patch: the PATCH handler (NULL = 405). */
typedef struct route_def {
  const char *path, *alias;
  handler_fn get, post, del;
  unsigned writes;
  const char *qget, *qpost;
  handler_fn patch;
} route_def;

#define Q_LIST "status,limit,page_token,name,label,created_after"
#define Q_TRAJ "format,channels,t0,t1,stride,reduce,points"

static const route_def routes[R_COUNT] = {
    [R_NONE] = {"unmatched", NULL, NULL, NULL, NULL, 0},
    [R_ROOT] = {"/", "/index.html", h_root, NULL, NULL, 0, "", ""},
    [R_STATIC] = {"/static/{file}", NULL, h_static, NULL, NULL, 0, "", ""},
    [R_HEALTH] = {"/healthz", NULL, h_health, NULL, NULL, 0, "", ""},
    [R_READY] = {"/readyz", NULL, h_ready, NULL, NULL, 0, "", ""},
    [R_METRICS] = {"/metrics", NULL, h_metrics, NULL, NULL, 0, "", ""},
    [R_OPENAPI] = {"/openapi.json", "/v1/openapi.json", h_openapi, NULL, NULL, 0, "", ""},
    [R_VALIDATE] = {"/v1/validate", NULL, NULL, h_validate, NULL, 0, "", ""},
    [R_DESIGN] = {"/v1/design", NULL, NULL, h_design, NULL, 0, "", ""},
    [R_STATICS] = {"/v1/statics", NULL, NULL, h_statics, NULL, 0, "", ""},
    [R_STABILITY] = {"/v1/stability", NULL, NULL, h_stability, NULL, 0, "", ""},
    [R_EXAMPLES] = {"/v1/examples", NULL, h_examples, NULL, NULL, 0, "", ""},
    [R_EXAMPLE] = {"/v1/examples/{name}", NULL, h_example, NULL, NULL, 0, "", ""},
    [R_RUNS] = {"/v1/runs", NULL, h_list, h_submit, NULL, M_POST, Q_LIST, "label,note"},
    [R_RUN] = {"/v1/runs/{id}", NULL, h_get, NULL, h_cancel, M_DELETE | M_PATCH, "", "", h_patch},
    [R_CANCEL] = {"/v1/runs/{id}:cancel", NULL, NULL, h_cancel, NULL, M_POST, "", ""},
    [R_EVENTS] = {"/v1/runs/{id}/events", NULL, h_events, NULL, NULL, 0, "last_event_id", ""},
    [R_RESULT] = {"/v1/runs/{id}/result", NULL, h_result, NULL, NULL, 0, "", ""},
    [R_SCENARIO] = {"/v1/runs/{id}/scenario", NULL, h_scenario, NULL, NULL, 0, "", ""},
    [R_SPECTRUM] = {"/v1/runs/{id}/spectrum", NULL, h_spectrum, NULL, NULL, 0, "channels,nseg", ""},
    [R_TRAJ] = {"/v1/runs/{id}/trajectory", NULL, h_trajectory, NULL, NULL, 0, Q_TRAJ, ""},
    [R_RENDER] = {"/v1/runs/{id}/render/{view}.png", NULL, h_render, NULL, NULL, 0, "*render", ""},
    [R_CHANNELS] = {"/v1/runs/{id}/channels", NULL, h_channels, NULL, NULL, 0, "", ""},
    [R_REPORT] = {"/v1/runs/{id}/report", NULL, h_report, NULL, NULL, 0, "", ""},
    [R_BUNDLE] = {"/v1/runs/{id}/bundle.zip", NULL, h_bundle, NULL, NULL, 0, "", ""},
    /* the JSON Schemas openapi.json refers to (relative refs: beside /v1/openapi.json) */
    [R_SCHEMA_SCENARIO] = {"/v1/scenario.schema.json", "/scenario.schema.json", h_schema, NULL,
                           NULL, 0, "", ""},
    [R_SCHEMA_DESIGN] = {"/v1/design.schema.json", "/design.schema.json", h_schema, NULL, NULL, 0,
                         "", ""},
    [R_SCHEMA_BATCH] = {"/v1/batch.schema.json", "/batch.schema.json", h_schema, NULL, NULL, 0, "",
                        ""},
    /* the union of the batch routes' parameters (server/batch_http.c) */
    [R_BATCH] = {"/v1/batches...", NULL, h_batch, h_batch, NULL, M_POST,
                 "limit,before,metric,x,y,axis,format", ""},
};

static unsigned route_methods(const route_def *rd) {
  return (rd->get ? M_GET : 0u) | (rd->post ? M_POST : 0u) | (rd->del ? M_DELETE : 0u) |
         (rd->patch ? M_PATCH : 0u);
}

static unsigned method_bit(const char *m) {
  if (strcmp(m, "GET") == 0) return M_GET;
  if (strcmp(m, "POST") == 0) return M_POST;
  if (strcmp(m, "DELETE") == 0) return M_DELETE;
  if (strcmp(m, "HEAD") == 0) return M_HEAD;
  if (strcmp(m, "OPTIONS") == 0) return M_OPTIONS;
  if (strcmp(m, "PATCH") == 0) return M_PATCH;
  return M_OTHER;
}

static const char *method_label(unsigned bit) {
  switch (bit) {
  case M_GET:
    return "GET";
  case M_POST:
    return "POST";
  case M_DELETE:
    return "DELETE";
  case M_HEAD:
    return "HEAD";
  case M_OPTIONS:
    return "OPTIONS";
  case M_PATCH:
    return "PATCH";
  default:
    return "OTHER";
  }
}

static int is_run_id(const char *s, size_t n) {
  if (n != STORE_ID_LEN - 1) return 0;
  for (size_t i = 0; i < n; i++)
    if (!isxdigit((unsigned char)s[i]) || isupper((unsigned char)s[i])) return 0;
  return 1;
}

/* Checks a matched {kind} value; copies it to param (or finds the view). */
static int param_ok(const char *kind, size_t kl, const char *v, size_t n, char *param, size_t plen,
                    int *view) {
  if (n == 0 || n >= plen) return 0;
  if (kl == 2 && strncmp(kind, "id", 2) == 0) {
    if (!is_run_id(v, n)) return 0;
  } else if (kl == 4 && strncmp(kind, "name", 4) == 0) {
    if (v[0] == '.') return 0;
    for (size_t i = 0; i < n; i++)
      if (!isalnum((unsigned char)v[i]) && !strchr("-_.", v[i])) return 0;
  } else if (kl == 4 && strncmp(kind, "file", 4) == 0) {
    if (v[n - 1] == '/') return 0;
    for (size_t i = 0; i < n; i++) {
      int first = i == 0 || v[i - 1] == '/';
      if (first && (v[i] == '.' || v[i] == '/')) return 0;
      if (!isalnum((unsigned char)v[i]) && !strchr("._-/", v[i])) return 0;
    }
  } else if (kl == 4 && strncmp(kind, "view", 4) == 0) {
    if (n > 36) return 0;
    char name[48];
    snprintf(name, sizeof name, "%.*s", (int)n, v);
    *view = render_view_find(name); /* -1: the route, with an unknown view (404 there) */
    return 1;
  } else {
    return 0;
  }
  memcpy(param, v, n);
  param[n] = 0;
  if (kl == 4 && strncmp(kind, "name", 4) == 0 && n > 5 && strcmp(param + n - 5, ".json") == 0)
    param[n - 5] = 0;
  return 1;
}

/* 1 if url matches the template tpl (see the route table). A {kind} ends at the first
 * occurrence of the next literal character when another {kind} follows, else where the
 * rest of the template matches the end of the URL. */
static int match_template(const char *tpl, const char *url, char *param, size_t plen, int *view) {
  while (*tpl) {
    if (strcmp(tpl, "...") == 0) return 1;
    if (*tpl != '{') {
      if (*tpl++ != *url++) return 0;
      continue;
    }
    const char *close = strchr(tpl, '}');
    const char *kind = tpl + 1, *rest = close + 1;
    size_t kl = (size_t)(close - kind), n;
    if (strchr(rest, '{')) {
      const char *e = strchr(url, *rest);
      if (!e) return 0;
      n = (size_t)(e - url);
    } else {
      size_t ul = strlen(url), rl = strlen(rest);
      if (ul < rl || strcmp(url + ul - rl, rest) != 0) return 0;
      n = ul - rl;
    }
    if (!param_ok(kind, kl, url, n, param, plen, view)) return 0;
    url += n;
    tpl = rest;
  }
  return *url == 0;
}

/* The route of url, with param (run id, example name, static path) and *view (render
 * route: the view's index, -1 when the name is unknown) filled. */
static route_kind match(const char *url, char *param, size_t plen, int *view) {
  for (int k = R_NONE + 1; k < R_COUNT; k++) {
    param[0] = 0;
    *view = -1;
    if (match_template(routes[k].path, url, param, plen, view) ||
        (routes[k].alias && match_template(routes[k].alias, url, param, plen, view)))
      return (route_kind)k;
  }
  param[0] = 0;
  *view = -1;
  return R_NONE;
}

/* ---- request context ------------------------------------------------------------ */

struct req {
  route_kind route;
  unsigned method;
  char param[128];
  int view;           /* render route: render_view, -1 = unknown */
  rhttp_job *job;     /* render route: the job while (and after) a render thread has it */
  analysis_job *ajob; /* analysis routes: the job while (and after) the pool has it */
  report_job *rep;    /* report, bundle: its views on the render lane, then the page */
  int held;           /* counted in server.held: suspended for a pool task */
  const char *url;
  char *body;
  size_t len, cap;
  int answered;     /* a response has been queued (or written: raw) */
  int body_coming;  /* a POST whose body has not been read yet (see write_refusal) */
  int raw;          /* the answer was written on the socket by write_refusal */
  size_t discarded; /* body bytes dropped after the answer (see write_refusal) */
  double refused_s; /* when write_refusal wrote the answer (monotonic s) */
  /* the body is checked as it arrives (scan_body), not in one pass at its end */
  size_t utf8_ok; /* bytes known to be valid UTF-8 */
  size_t scanned; /* bytes counted for values */
  size_t values;  /* JSON values so far (json_values) */
  int in_str;     /* the scan is inside a string */
  int esc;        /* ... right after a backslash */
  int prechecked; /* route, method, auth and size checks done */
  int gzip;       /* the client accepts gzip (Accept-Encoding) */
  double t0;      /* when the request's headers were handled (s, monotonic) */
};

static void *socket_ctx(struct MHD_Connection *c) {
  const union MHD_ConnectionInfo *ci =
      MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
  return ci ? ci->socket_context : NULL;
}

static void completed(void *cls, struct MHD_Connection *c, void **con_cls,
                      enum MHD_RequestTerminationCode toe) {
  server *s = cls;
  (void)toe;
  guard_set_phase(s->guard, socket_ctx(c), GUARD_HEADERS); /* the next request's headers */
  req *r = *con_cls;
  if (!r) return;
  if (r->held) atomic_fetch_sub(&s->held, 1);
  rhttp_job_free(r->job);
  analysis_job_free(r->ajob);
  report_job_free(r->rep);
  free(r->body);
  free(r);
  *con_cls = NULL;
}

/* ---- replies -------------------------------------------------------------------- */

static const char *header(struct MHD_Connection *c, const char *name) {
  return MHD_lookup_connection_value(c, MHD_HEADER_KIND, name);
}

static const char *query(struct MHD_Connection *c, const char *name) {
  return MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, name);
}

static void add_cors(server *s, struct MHD_Connection *c, struct MHD_Response *resp) {
  if (!s->cors_origins || !*s->cors_origins) return;
  const char *origin = header(c, "Origin");
  if (strcmp(s->cors_origins, "*") == 0) {
    MHD_add_response_header(resp, "Access-Control-Allow-Origin", "*");
  } else if (origin) {
    size_t on = strlen(origin);
    for (const char *p = s->cors_origins; *p;) {
      size_t n = strcspn(p, ",");
      while (n && p[n - 1] == ' ')
        n--;
      if (n == on && strncmp(p, origin, n) == 0) {
        MHD_add_response_header(resp, "Access-Control-Allow-Origin", origin);
        break;
      }
      p += strcspn(p, ",");
      while (*p == ',' || *p == ' ')
        p++;
    }
    MHD_add_response_header(resp, "Vary", "Origin");
  }
  MHD_add_response_header(
      resp, "Access-Control-Expose-Headers",
      "Location, Retry-After, Idempotent-Replayed, ETag, X-Cache, X-Render-T-S, "
      "X-Aerotether-Version");
}

static double mono_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static enum MHD_Result reply(server *s, struct MHD_Connection *c, req *r, unsigned code,
                             struct MHD_Response *resp) {
  if (!resp) {
    metrics_http(s->m, method_label(r->method), routes[r->route].path, 500);
    return MHD_NO;
  }
  add_cors(s, c, resp);
  MHD_add_response_header(resp, "X-Aerotether-Version", api_version()); /* provenance */
  metrics_http(s->m, method_label(r->method), routes[r->route].path, (int)code);
  metrics_http_duration(s->m, routes[r->route].path, mono_now() - r->t0);
  enum MHD_Result rc = MHD_queue_response(c, code, resp);
  MHD_destroy_response(resp);
  r->answered = 1;
  return rc;
}

/* A response holding a copy of data; gzip-encoded when the client accepts it and it is
 * text of some size (Vary tells caches that the encoding depends on Accept-Encoding). */
static struct MHD_Response *buffer_response(const req *r, const char *data, size_t len,
                                            const char *ctype) {
  struct MHD_Response *resp = NULL;
  int compressible = gz_compressible(ctype);
  if (r->gzip && compressible && len >= 256) {
    size_t zlen = 0;
    char *z = gz_compress(data, len, &zlen);
    if (z) resp = MHD_create_response_from_buffer(zlen, z, MHD_RESPMEM_MUST_FREE);
    if (resp) MHD_add_response_header(resp, "Content-Encoding", "gzip");
    if (z && !resp) free(z);
  }
  if (!resp)
    resp = MHD_create_response_from_buffer(len, (void *)(uintptr_t)data, MHD_RESPMEM_MUST_COPY);
  if (resp && ctype) MHD_add_response_header(resp, "Content-Type", ctype);
  if (resp && compressible) MHD_add_response_header(resp, "Vary", "Accept-Encoding");
  return resp;
}

static enum MHD_Result reply_text(server *s, struct MHD_Connection *c, req *r, unsigned code,
                                  const char *ctype, const char *text, size_t len) {
  return reply(s, c, r, code, buffer_response(r, text, len, ctype));
}

/* Replies with o (deleted here); extra headers as name/value pairs, NULL-terminated. */
static enum MHD_Result reply_json_h(server *s, struct MHD_Connection *c, req *r, unsigned code,
                                    cJSON *o, const char *const *hdrs) {
  char *t = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  if (!t) return MHD_NO;
  struct MHD_Response *resp = buffer_response(r, t, strlen(t), "application/json");
  free(t);
  for (int i = 0; resp && hdrs && hdrs[i]; i += 2)
    MHD_add_response_header(resp, hdrs[i], hdrs[i + 1]);
  return reply(s, c, r, code, resp);
}

static enum MHD_Result reply_json(server *s, struct MHD_Connection *c, req *r, unsigned code,
                                  cJSON *o) {
  return reply_json_h(s, c, r, code, o, NULL);
}

/* ---- refusing a request whose body is still coming --------------------------------
 * libmicrohttpd 0.9.75 cannot queue a response while it receives a body, and a response
 * queued before the body makes it stop reading and close with the body unread: the kernel
 * then resets the connection, which can destroy the answer before the client reads it
 * (curl reports a send error instead of the 413). So an error for a POST whose body is
 * still coming is written on the socket here, complete (status line, headers, Content-
 * Length, Connection: close), and the write side is shut (FIN). What the client still
 * sends is read and dropped (a lingering close, so that the client can read the answer
 * before a reset: for LINGER_S or up to LINGER_MAX_BYTES, within the body deadline), then
 * the connection is closed. Clients that read while they send (curl, browsers) stop at
 * the answer (curl after 1-4 MB on loopback). */
#define LINGER_S         2.0
#define LINGER_MAX_BYTES ((size_t)8 << 20)

static double mono_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static enum MHD_Result add_raw_header(void *cls, enum MHD_ValueKind kind, const char *key,
                                      const char *value) {
  (void)kind;
  if (strcasecmp(key, "Connection") != 0 && strcasecmp(key, "Content-Length") != 0)
    fprintf(cls, "%s: %s\r\n", key, value ? value : "");
  return MHD_YES;
}

/* Writes resp (its headers; body: the len bytes of body) on r's socket and shuts the write
 * side; 0 if it all went out. resp is destroyed. */
static int write_refusal(server *s, struct MHD_Connection *c, req *r, unsigned code,
                         struct MHD_Response *resp, const char *body, size_t len) {
  add_cors(s, c, resp);
  MHD_add_response_header(resp, "X-Aerotether-Version", api_version());
  char *raw = NULL;
  size_t raw_len = 0;
  FILE *f = open_memstream(&raw, &raw_len);
  if (f) {
    const char *phrase = MHD_get_reason_phrase_for(code);
    char date[64];
    time_t now = time(NULL);
    struct tm tm;
    strftime(date, sizeof date, "%a, %d %b %Y %H:%M:%S GMT", gmtime_r(&now, &tm));
    fprintf(f, "HTTP/1.1 %u %s\r\nDate: %s\r\n", code, phrase && *phrase ? phrase : "Error", date);
    MHD_get_response_headers(resp, add_raw_header, f);
    fprintf(f, "Content-Length: %zu\r\nConnection: close\r\n\r\n", len);
    fwrite(body, 1, len, f);
    if (fclose(f) != 0) {
      free(raw);
      raw = NULL;
    }
  }
  MHD_destroy_response(resp);
  metrics_http(s->m, method_label(r->method), routes[r->route].path, (int)code);
  r->answered = r->raw = 1;
  r->refused_s = mono_s();
  const union MHD_ConnectionInfo *ci =
      MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
  int rc = -1;
  if (ci && raw) {
    size_t off = 0;
    struct pollfd pfd = {.fd = ci->connect_fd, .events = POLLOUT};
    /* a few hundred bytes into an empty send buffer: at most a short wait */
    for (int tries = 0; off < raw_len && tries < 20; tries++) {
      ssize_t w = send(ci->connect_fd, raw + off, raw_len - off, MSG_NOSIGNAL);
      if (w > 0) {
        off += (size_t)w;
      } else if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
        poll(&pfd, 1, 50);
      } else {
        break;
      }
    }
    if (off == raw_len) rc = 0;
    shutdown(ci->connect_fd, SHUT_WR);
  }
  free(raw);
  return rc;
}

/* THE error path: every error response is built here and counted by slug. errs (may be
 * NULL) become "errors": [{<key>: ..., "message": ...}], key "pointer" for body fields,
 * "parameter" for query parameters. hdrs: extra name/value pairs, NULL-terminated. */
static enum MHD_Result problem(server *s, struct MHD_Connection *c, req *r, unsigned code,
                               const char *slug, const char *title, const char *detail,
                               const api_errors *errs, const char *key, const char *const *hdrs) {
  cJSON *o = cJSON_CreateObject();
  char type[128];
  snprintf(type, sizeof type, "urn:aerotether:problem:%s", slug);
  cJSON_AddStringToObject(o, "type", type);
  cJSON_AddStringToObject(o, "title", title);
  cJSON_AddNumberToObject(o, "status", code);
  if (detail) {
    char d[1024];
    utf8_copy(d, sizeof d, detail);
    cJSON_AddStringToObject(o, "detail", d);
  }
  if (r->url) cJSON_AddStringToObject(o, "instance", r->url);
  if (errs) {
    cJSON *a = cJSON_AddArrayToObject(o, "errors");
    for (int i = 0; i < errs->n; i++) {
      cJSON *e = cJSON_CreateObject();
      char pointer[sizeof errs->items[i].pointer], message[sizeof errs->items[i].message];
      utf8_copy(pointer, sizeof pointer, errs->items[i].pointer); /* never half a char */
      utf8_copy(message, sizeof message, errs->items[i].message);
      cJSON_AddStringToObject(e, key ? key : "pointer", pointer);
      cJSON_AddStringToObject(e, "message", message);
      cJSON_AddItemToArray(a, e);
    }
    if (errs->truncated) cJSON_AddTrueToObject(o, "errors_truncated");
  }
  char *t = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  metrics_problem(s->m, slug);
  SRV_LOG(DEBUG, "%s %s -> %u %s%s%s", method_label(r->method), r->url ? r->url : "", code, slug,
          detail ? ": " : "", detail ? detail : "");
  if (r->body_coming) r->gzip = 0; /* written as is by write_refusal */
  struct MHD_Response *resp =
      t ? buffer_response(r, t, strlen(t), "application/problem+json") : NULL;
  for (int i = 0; resp && hdrs && hdrs[i]; i += 2)
    MHD_add_response_header(resp, hdrs[i], hdrs[i + 1]);
  if (resp && r->body_coming) {
    int rc = write_refusal(s, c, r, code, resp, t, strlen(t));
    free(t);
    return rc == 0 ? MHD_YES : MHD_NO;
  }
  free(t);
  return reply(s, c, r, code, resp);
}

static enum MHD_Result not_found(server *s, struct MHD_Connection *c, req *r, const char *what) {
  return problem(s, c, r, MHD_HTTP_NOT_FOUND, "not-found", "Not found", what, NULL, NULL, NULL);
}

static enum MHD_Result internal_error(server *s, struct MHD_Connection *c, req *r,
                                      const char *what) {
  SRV_LOG(ERROR, "%s %s: %s", method_label(r->method), r->url, what);
  return problem(s, c, r, MHD_HTTP_INTERNAL_SERVER_ERROR, "internal", "Internal server error", what,
                 NULL, NULL, NULL);
}

/* ---- helpers -------------------------------------------------------------------- */

void http_hash(const char *data, size_t len, char out[API_HASH_LEN]) {
  api_scenario_hash(data, len, out);
}

static int new_run_id(char id[STORE_ID_LEN]) {
  unsigned char b[16];
  FILE *f = fopen("/dev/urandom", "rb");
  if (!f) return -1;
  size_t n = fread(b, 1, sizeof b, f);
  fclose(f);
  if (n != sizeof b) return -1;
  for (int i = 0; i < 16; i++)
    snprintf(id + 2 * i, 3, "%02x", b[i]);
  return 0;
}

static void iso_time(double t, char *buf, size_t len) {
  time_t sec = (time_t)floor(t);
  struct tm tm;
  gmtime_r(&sec, &tm);
  char base[32];
  strftime(base, sizeof base, "%Y-%m-%dT%H:%M:%S", &tm);
  snprintf(buf, len, "%s.%03dZ", base, (int)((t - floor(t)) * 1000.0));
}

static void add_time(cJSON *o, const char *key, double t) {
  if (t <= 0) {
    cJSON_AddNullToObject(o, key);
    return;
  }
  char b[48];
  iso_time(t, b, sizeof b);
  cJSON_AddStringToObject(o, key, b);
}

static cJSON *parse_json(const char *text) {
  if (!text) return NULL;
  return cJSON_ParseWithLengthOpts(text, strlen(text), NULL, 0);
}

static cJSON *run_json(const store_run *r) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "id", r->id);
  cJSON_AddStringToObject(o, "status", run_state_names[r->state]);
  cJSON_AddStringToObject(o, "name", r->name);
  cJSON_AddStringToObject(o, "scenario_hash", r->hash);
  add_time(o, "created_at", r->created_s);
  add_time(o, "started_at", r->started_s);
  add_time(o, "finished_at", r->finished_s);
  cJSON_AddNumberToObject(o, "attempts", r->attempts);
  cJSON_AddBoolToObject(o, "cancel_requested", r->cancel_requested);
  cJSON *p = cJSON_AddObjectToObject(o, "progress");
  cJSON_AddNumberToObject(p, "fraction", r->fraction);
  cJSON_AddNumberToObject(p, "t_s", r->sim_t_s);
  cJSON *e = parse_json(r->error);
  if (e)
    cJSON_AddItemToObject(o, "error", e);
  else
    cJSON_AddNullToObject(o, "error");
  if (r->idem_key[0]) cJSON_AddStringToObject(o, "idempotency_key", r->idem_key);
  cJSON *labels = parse_json(r->labels);
  cJSON_AddItemToObject(o, "labels", cJSON_IsObject(labels) ? labels : cJSON_CreateObject());
  if (!cJSON_IsObject(labels)) cJSON_Delete(labels);
  cJSON_AddStringToObject(o, "note", r->note ? r->note : "");
  if (r->replica[0]) cJSON_AddStringToObject(o, "replica", r->replica);
  cJSON *l = cJSON_AddObjectToObject(o, "links");
  char b[160];
  snprintf(b, sizeof b, "/v1/runs/%s", r->id);
  cJSON_AddStringToObject(l, "self", b);
  snprintf(b, sizeof b, "/v1/runs/%s/events", r->id);
  cJSON_AddStringToObject(l, "events", b);
  snprintf(b, sizeof b, "/v1/runs/%s/result", r->id);
  cJSON_AddStringToObject(l, "result", b);
  snprintf(b, sizeof b, "/v1/runs/%s/trajectory", r->id);
  cJSON_AddStringToObject(l, "trajectory", b);
  snprintf(b, sizeof b, "/v1/runs/%s/scenario", r->id);
  cJSON_AddStringToObject(l, "scenario", b);
  return o;
}

static char *read_file(const char *path, size_t *len) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  char *buf = NULL;
  size_t cap = 0, n = 0;
  for (;;) {
    if (n + 65536 > cap) {
      cap = cap ? 2 * cap : 65536;
      char *b = realloc(buf, cap + 1);
      if (!b) {
        free(buf);
        fclose(f);
        return NULL;
      }
      buf = b;
    }
    size_t k = fread(buf + n, 1, cap - n, f);
    n += k;
    if (k == 0) break;
  }
  fclose(f);
  buf[n] = 0;
  *len = n;
  return buf;
}

static enum MHD_Result reply_file(server *s, struct MHD_Connection *c, req *r, const char *path,
                                  const char *ctype) {
  size_t len = 0;
  char *t = read_file(path, &len);
  if (!t) return not_found(s, c, r, "no such file");
  enum MHD_Result rc = reply_text(s, c, r, MHD_HTTP_OK, ctype, t, len);
  free(t);
  return rc;
}

static int parse_double(const char *t, double *out) {
  if (!t || !*t) return -1;
  char *end;
  double v = strtod(t, &end);
  if (*end || !isfinite(v)) return -1;
  *out = v;
  return 0;
}

/* ---- handlers ------------------------------------------------------------------- */

static enum MHD_Result validation_problem(server *s, struct MHD_Connection *c, req *r,
                                          const api_errors *errs) {
  char detail[96];
  snprintf(detail, sizeof detail, "the scenario has %d error%s%s", errs->n, errs->n == 1 ? "" : "s",
           errs->truncated ? " (list truncated)" : "");
  return problem(s, c, r, MHD_HTTP_BAD_REQUEST, "validation", "Invalid scenario", detail, errs,
                 "pointer", NULL);
}

/* Parses the body and applies this server's limits. Returns the scenario or NULL with
 * errs filled. */
static api_scenario *parse_scenario(server *s, req *r, api_errors *errs) {
  memset(errs, 0, sizeof *errs);
  api_scenario *sc = NULL;
  if (api_scenario_parse(r->body ? r->body : "", r->len, &sc, errs) != 0) {
    if (errs->n == 0) api_errors_add(errs, "", "the scenario is not valid");
    return NULL;
  }
  if (server_limits_check(&s->limits, sc, errs)) {
    api_scenario_free(sc);
    return NULL;
  }
  return sc;
}

static enum MHD_Result h_validate(server *s, struct MHD_Connection *c, req *r) {
  api_errors errs;
  api_scenario *sc = parse_scenario(s, r, &errs);
  if (!sc) return validation_problem(s, c, r, &errs);
  cJSON *o = cJSON_CreateObject();
  cJSON_AddTrueToObject(o, "valid");
  cJSON_AddStringToObject(o, "name", sc->name);
  cJSON_AddNumberToObject(o, "nodes", (double)sc->total_nodes);
  cJSON_AddNumberToObject(o, "steps", sc->total_steps);
  double rows, per_row;
  server_output_size(sc, &rows, &per_row);
  cJSON *out = cJSON_AddObjectToObject(o, "output");
  cJSON_AddNumberToObject(out, "rows", rows);
  cJSON_AddNumberToObject(out, "values_per_row", per_row);
  cJSON_AddNumberToObject(out, "bytes_estimate", rows * per_row * SERVER_BYTES_PER_VALUE);
  cJSON *w = cJSON_AddArrayToObject(o, "warnings"); /* api/checks.h */
  int wrc = api_scenario_warnings(sc, rows, per_row, SERVER_BYTES_PER_VALUE, w);
  api_scenario_free(sc);
  if (wrc) {
    cJSON_Delete(o);
    return internal_error(s, c, r, "the model could not be built");
  }
  return reply_json(s, c, r, MHD_HTTP_OK, o);
}

/* ---- requests that wait on the pool (server/outcome.h) --------------------------- */

/* r waits on a pool task with its connection suspended: counted until its answer has
 * gone (completed), so that server_stop lets the answers of the tasks it stopped out
 * before it closes the connections. */
static void hold(server *s, req *r) {
  if (!r->held) atomic_fetch_add(&s->held, 1);
  r->held = 1;
}

static void resume_request(void *arg) {
  MHD_resume_connection(arg);
}

/* o's task, once done, resumes c (which the caller suspends before it submits the task:
 * the pool thread may finish, and resume, before the submitter returns). */
static void await_outcome(struct MHD_Connection *c, task_outcome *o) {
  o->done = resume_request;
  o->done_arg = c;
}

/* The problem a task left (errs: its validation errors, keyed by key; may be NULL). */
static enum MHD_Result outcome_reply(server *s, struct MHD_Connection *c, req *r,
                                     const task_outcome *o, const api_errors *errs,
                                     const char *key) {
  char ra[16];
  snprintf(ra, sizeof ra, "%d", o->retry_after_s);
  const char *hdrs[] = {o->retry_after_s > 0 ? "Retry-After" : NULL, ra, NULL};
  return problem(s, c, r, (unsigned)o->status, o->slug, o->title, o->detail[0] ? o->detail : NULL,
                 errs, key, hdrs);
}

/* POST /v1/design, /v1/statics, /v1/stability: on the pool's analysis lane (server/analysis.h),
 * never on this thread. The connection is suspended until the job is done. */
static enum MHD_Result analysis_reply(server *s, struct MHD_Connection *c, req *r) {
  const analysis_job *j = r->ajob;
  if (j->out.status == MHD_HTTP_OK)
    return reply_text(s, c, r, MHD_HTTP_OK, "application/json", j->json, strlen(j->json));
  return outcome_reply(s, c, r, &j->out, j->errs && j->errs->n ? j->errs : NULL, "pointer");
}

static enum MHD_Result h_analysis(server *s, struct MHD_Connection *c, req *r, analysis_kind kind) {
  if (r->ajob) return analysis_reply(s, c, r); /* resumed: the pool thread is done */
  const union MHD_ConnectionInfo *ci =
      MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
  r->ajob = analysis_job_new(kind, r->body ? r->body : "", r->len, &s->limits,
                             s->cfg.analysis_timeout_s, ci ? ci->connect_fd : -1);
  if (!r->ajob) return internal_error(s, c, r, "out of memory");
  await_outcome(c, &r->ajob->out);
  hold(s, r);
  MHD_suspend_connection(c);
  analysis_submit(s->pool, r->ajob);
  return MHD_YES;
}

static enum MHD_Result reply_run(server *s, struct MHD_Connection *c, req *r, unsigned code,
                                 const store_run *run, int replayed) {
  char loc[96];
  snprintf(loc, sizeof loc, "/v1/runs/%s", run->id);
  const char *hdrs[] = {"Location", loc, replayed ? "Idempotent-Replayed" : NULL, "true", NULL};
  return reply_json_h(s, c, r, code, run_json(run), hdrs);
}

static enum MHD_Result idem_replay(server *s, struct MHD_Connection *c, req *r, const char *key,
                                   const char *hash) {
  store_run old;
  int rc = store_find_idem(s->st, key, &old);
  if (rc != STORE_OK) return internal_error(s, c, r, "idempotency lookup failed");
  enum MHD_Result out;
  if (strcmp(old.hash, hash) != 0)
    out = problem(s, c, r, MHD_HTTP_CONFLICT, "idempotency-conflict", "Idempotency key reused",
                  "this Idempotency-Key was used for a different scenario", NULL, NULL, NULL);
  else
    out = reply_run(s, c, r, MHD_HTTP_OK, &old, 1);
  store_run_clear(&old);
  return out;
}

/* 503 storage: the data directory cannot take writes (jobs_storage_fault). */
static enum MHD_Result storage_problem(server *s, struct MHD_Connection *c, req *r) {
  char why[320], detail[400];
  jobs_storage_fault(s->jobs, why, sizeof why);
  snprintf(detail, sizeof detail, "the server cannot store runs now: %s", why);
  const char *hdrs[] = {"Retry-After", "30", NULL};
  return problem(s, c, r, MHD_HTTP_SERVICE_UNAVAILABLE, "storage", "Storage unavailable", detail,
                 NULL, NULL, hdrs);
}

/* 429 queue-full, with Retry-After from the run lane's measured drain rate. */
static enum MHD_Result queue_full(server *s, struct MHD_Connection *c, req *r) {
  char ra[16], detail[160];
  snprintf(ra, sizeof ra, "%d", jobs_retry_after_s(s->jobs));
  snprintf(detail, sizeof detail,
           "%d runs are waiting (the limit); a slot frees about every %s s (measured)",
           jobs_capacity(s->jobs), ra);
  const char *hdrs[] = {"Retry-After", ra, NULL};
  return problem(s, c, r, MHD_HTTP_TOO_MANY_REQUESTS, "queue-full", "Queue full", detail, NULL,
                 NULL, hdrs);
}

/* A submission meets a full queue: refuse it before its body is read or parsed, unless it
 * replays a known Idempotency-Key (that one answers its run). */
static int refuse_early(server *s, struct MHD_Connection *c) {
  if (!jobs_full(s->jobs, POOL_PRIO_NORMAL)) return 0;
  const char *key = header(c, "Idempotency-Key");
  if (key && *key && strlen(key) < sizeof((store_run *)0)->idem_key) {
    store_run old;
    if (store_find_idem(s->st, key, &old) == STORE_OK) {
      store_run_clear(&old);
      return 0;
    }
  }
  return 1;
}

/* Every value of the query parameter `name`, in order. */
typedef struct arg_values {
  const char *name;
  const char *v[RUNS_MAX_LABELS + 1];
  int n, more;
} arg_values;

static enum MHD_Result collect_arg(void *cls, enum MHD_ValueKind kind, const char *key,
                                   const char *value) {
  (void)kind;
  arg_values *a = cls;
  if (!key || strcmp(key, a->name) != 0) return MHD_YES;
  if (a->n < (int)(sizeof a->v / sizeof a->v[0]))
    a->v[a->n++] = value ? value : "";
  else
    a->more = 1;
  return MHD_YES;
}

static void args_named(struct MHD_Connection *c, const char *name, arg_values *a) {
  memset(a, 0, sizeof *a);
  a->name = name;
  MHD_get_connection_values(c, MHD_GET_ARGUMENT_KIND, collect_arg, a);
}

/* POST /v1/runs?label=k:v&note=...: the new run's labels (JSON text into *labels, NULL if
 * none) and its note, checked. 0, or -1 with errs filled. */
static int submit_meta(struct MHD_Connection *c, char **labels, api_errors *errs) {
  memset(errs, 0, sizeof *errs);
  *labels = NULL;
  arg_values a;
  args_named(c, "label", &a);
  if (a.more) api_errors_add(errs, "label", "a run has at most %d labels", RUNS_MAX_LABELS);
  cJSON *o = cJSON_CreateObject();
  for (int i = 0; i < a.n && !errs->n; i++)
    runs_label_arg(o, a.v[i], "label", errs);
  const char *note = query(c, "note");
  if (note) runs_note_check(note, "note", errs);
  if (!errs->n && o->child) *labels = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  return errs->n ? -1 : 0;
}

static enum MHD_Result h_submit(server *s, struct MHD_Connection *c, req *r) {
  const char *key = header(c, "Idempotency-Key");
  if (key && (strlen(key) == 0 || strlen(key) >= sizeof((store_run *)0)->idem_key)) {
    api_errors e = {0};
    api_errors_add(&e, "Idempotency-Key", "must be 1 to 127 characters");
    return problem(s, c, r, MHD_HTTP_BAD_REQUEST, "bad-header", "Invalid header", NULL, &e,
                   "header", NULL);
  }
  api_errors errs;
  char *labels = NULL;
  if (submit_meta(c, &labels, &errs)) {
    free(labels);
    return problem(s, c, r, MHD_HTTP_BAD_REQUEST, "bad-parameter", "Invalid query parameter", NULL,
                   &errs, "parameter", NULL);
  }
  api_scenario *sc = parse_scenario(s, r, &errs);
  if (!sc) {
    free(labels);
    return validation_problem(s, c, r, &errs);
  }
  double rows, per_row, used;
  server_output_size(sc, &rows, &per_row);
  double need = rows * per_row * SERVER_STORED_BYTES_PER_VALUE;
  if (server_quota_room(s, need, &used) != 0) {
    api_scenario_free(sc);
    free(labels);
    api_errors e = {0};
    api_errors_add(&e, "/simulation/output_dt_s",
                   "this run needs about %.1f MB; the data directory holds %.1f MB of its %.1f "
                   "MB quota (--data-quota-mb): raise output_dt_s, or delete finished runs",
                   need / 1048576.0, used / 1048576.0, s->cfg.data_quota_mb);
    return problem(s, c, r, MHD_HTTP_INSUFFICIENT_STORAGE, "quota", "Data quota reached",
                   "the run would not fit in this server's data quota", &e, "pointer", NULL);
  }
  store_run run;
  memset(&run, 0, sizeof run);
  http_hash(r->body, r->len, run.hash);
  utf8_copy(run.name, sizeof run.name, sc->name); /* cut on a character boundary */
  api_scenario_free(sc);
  if (key) {
    snprintf(run.idem_key, sizeof run.idem_key, "%s", key);
    store_run old;
    if (store_find_idem(s->st, key, &old) == STORE_OK) {
      store_run_clear(&old);
      free(labels);
      return idem_replay(s, c, r, key, run.hash);
    }
  }
  if (new_run_id(run.id)) {
    free(labels);
    return internal_error(s, c, r, "cannot generate a run id");
  }
  run.state = RUN_QUEUED;
  run.created_s = jobs_now();
  run.scenario = r->body;
  run.labels = labels;
  run.note = (char *)(uintptr_t)query(c, "note");
  int rc = jobs_submit(s->jobs, &run);
  run.note = NULL;
  if (rc != STORE_OK) {
    free(labels);
    run.labels = NULL;
  }
  if (rc == JOBS_FULL) return queue_full(s, c, r);
  if (rc == STORE_CONFLICT && key) return idem_replay(s, c, r, key, run.hash);
  if (rc == JOBS_STORAGE) return storage_problem(s, c, r);
  if (rc == JOBS_STOPPING) {
    const char *hdrs[] = {"Retry-After", "5", NULL};
    return problem(s, c, r, MHD_HTTP_SERVICE_UNAVAILABLE, "shutting-down", "Shutting down",
                   "the server is stopping", NULL, NULL, hdrs);
  }
  if (rc != STORE_OK) return internal_error(s, c, r, "could not store the run");
  server_purge(s);
  run.scenario = NULL;
  run.note = (char *)(uintptr_t)query(c, "note");
  enum MHD_Result out = reply_run(s, c, r, MHD_HTTP_ACCEPTED, &run, 0);
  run.note = NULL;
  store_run_clear(&run);
  return out;
}

/* GET /v1/runs?status=&name=&label=&created_after=&limit=&page_token= (newest first). */
static enum MHD_Result h_list(server *s, struct MHD_Connection *c, req *r) {
  api_errors errs = {0};
  store_filter f = {.state_mask = 0};
  const char *st = query(c, "status");
  if (st && *st) {
    char buf[128];
    snprintf(buf, sizeof buf, "%s", st);
    char *save = NULL;
    for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
      int k = run_state_from_name(t);
      if (k < 0)
        api_errors_add(&errs, "status",
                       "unknown state '%s' (queued, running, succeeded, failed, cancelled)", t);
      else
        f.state_mask |= 1u << k;
    }
  } else {
    f.state_mask = (1u << RUN_STATE_COUNT) - 1;
  }
  long limit = 50;
  const char *lt = query(c, "limit");
  if (lt && query_long(lt, 1, 500, &limit))
    api_errors_add(&errs, "limit", "must be an integer 1..500");
  f.name = query(c, "name");
  if (f.name && strlen(f.name) >= sizeof((store_run *)0)->name)
    api_errors_add(&errs, "name", "is longer than a run name (95 bytes)");
  const char *ca = query(c, "created_after");
  if (ca && runs_parse_time(ca, &f.created_after_s))
    api_errors_add(&errs, "created_after",
                   "must be an RFC 3339 date-time (2026-12-17T18:00:00Z) or a date (2026-12-17)");
  arg_values la;
  args_named(c, "label", &la);
  for (int i = 0; i < la.n; i++)
    runs_filter_label(&f, la.v[i], &errs);
  const char *pt = query(c, "page_token");
  if (pt && runs_page_token_parse(&f, pt, &f.before))
    api_errors_add(&errs, "page_token",
                   "not a token of this listing (a token holds its filters: repeat them "
                   "unchanged, or start again without page_token)");
  if (errs.n) {
    runs_filter_free(&f);
    return problem(s, c, r, MHD_HTTP_BAD_REQUEST, "bad-parameter", "Invalid query parameter", NULL,
                   &errs, "parameter", NULL);
  }
  store_run *runs = calloc((size_t)limit, sizeof *runs);
  int n = 0, more = 0;
  if (!runs || store_query(s->st, &f, (int)limit, runs, &n, &more) != STORE_OK) {
    runs_filter_free(&f);
    free(runs);
    return internal_error(s, c, r, "listing runs failed");
  }
  cJSON *o = cJSON_CreateObject();
  cJSON *a = cJSON_AddArrayToObject(o, "runs");
  for (int i = 0; i < n; i++) {
    cJSON_AddItemToArray(a, run_json(&runs[i]));
    store_run_clear(&runs[i]);
  }
  if (more && n > 0) {
    char tok[RUNS_TOKEN_LEN];
    runs_page_token(&f, runs[n - 1].seq, tok);
    cJSON_AddStringToObject(o, "next_page_token", tok);
  } else {
    cJSON_AddNullToObject(o, "next_page_token");
  }
  runs_filter_free(&f);
  free(runs);
  return reply_json(s, c, r, MHD_HTTP_OK, o);
}

/* PATCH /v1/runs/{id}: a JSON merge patch (RFC 7396) of the run's labels and note. The
 * labels are written compare-and-set, so two patches at once both apply. */
static enum MHD_Result h_patch(server *s, struct MHD_Connection *c, req *r) {
  for (int attempt = 0; attempt < 8; attempt++) {
    store_run run;
    int rc = store_get(s->st, r->param, 0, &run);
    if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
    if (rc != STORE_OK) return internal_error(s, c, r, "reading the run failed");
    cJSON *labels = parse_json(run.labels);
    if (!cJSON_IsObject(labels)) {
      cJSON_Delete(labels);
      labels = cJSON_CreateObject();
    }
    api_errors errs = {0};
    char *note = NULL;
    int note_set = 0;
    if (runs_meta_patch(r->body, r->len, labels, &note, &note_set, &errs)) {
      cJSON_Delete(labels);
      store_run_clear(&run);
      return problem(s, c, r, MHD_HTTP_BAD_REQUEST, "validation", "Invalid patch",
                     "the body is a JSON merge patch of {labels, note}", &errs, "pointer", NULL);
    }
    char *text = cJSON_PrintUnformatted(labels);
    cJSON_Delete(labels);
    rc = text ? store_set_meta(s->st, r->param, run.labels, text, note_set ? note : NULL)
              : STORE_EIO;
    free(text);
    free(note);
    store_run_clear(&run);
    if (rc == STORE_CONFLICT) continue; /* labels changed since read: apply to the new ones */
    if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
    if (rc != STORE_OK) return internal_error(s, c, r, "storing the labels failed");
    if (store_get(s->st, r->param, 0, &run) != STORE_OK)
      return internal_error(s, c, r, "reading the run failed");
    enum MHD_Result out = reply_json(s, c, r, MHD_HTTP_OK, run_json(&run));
    store_run_clear(&run);
    return out;
  }
  const char *hdrs[] = {"Retry-After", "1", NULL};
  return problem(s, c, r, MHD_HTTP_CONFLICT, "busy", "Concurrent edits",
                 "the run's labels kept changing; retry", NULL, NULL, hdrs);
}

static enum MHD_Result h_get(server *s, struct MHD_Connection *c, req *r) {
  store_run run;
  int rc = store_get(s->st, r->param, 0, &run);
  if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
  if (rc != STORE_OK) return internal_error(s, c, r, "reading the run failed");
  enum MHD_Result out = reply_json(s, c, r, MHD_HTTP_OK, run_json(&run));
  store_run_clear(&run);
  return out;
}

static enum MHD_Result h_cancel(server *s, struct MHD_Connection *c, req *r) {
  run_state st;
  int rc = jobs_cancel(s->jobs, r->param, &st);
  if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
  if (rc == STORE_CONFLICT && st != RUN_CANCELLED) {
    char detail[96];
    snprintf(detail, sizeof detail, "the run has already %s", run_state_names[st]);
    return problem(s, c, r, MHD_HTTP_CONFLICT, "run-finished", "Run already finished", detail, NULL,
                   NULL, NULL);
  }
  if (rc != STORE_OK && rc != STORE_CONFLICT) return internal_error(s, c, r, "cancel failed");
  store_run run;
  if (store_get(s->st, r->param, 0, &run) != STORE_OK)
    return internal_error(s, c, r, "reading the run failed");
  unsigned code = run.state == RUN_CANCELLED ? MHD_HTTP_OK : MHD_HTTP_ACCEPTED;
  enum MHD_Result out = reply_json(s, c, r, code, run_json(&run));
  store_run_clear(&run);
  return out;
}

static enum MHD_Result h_events(server *s, struct MHD_Connection *c, req *r) {
  store_run run;
  int rc = store_get(s->st, r->param, 0, &run);
  if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
  if (rc != STORE_OK) return internal_error(s, c, r, "reading the run failed");
  store_run_clear(&run);
  const char *last = header(c, "Last-Event-ID");
  if (!last) last = query(c, "last_event_id");
  long last_id = 0;
  if (last && *last && query_long(last, 0, 0x7fffffffL, &last_id)) {
    api_errors e = {0};
    api_errors_add(&e, "Last-Event-ID", "must be a non-negative integer event id");
    return problem(s, c, r, MHD_HTTP_BAD_REQUEST, "bad-header", "Invalid header", NULL, &e,
                   "header", NULL);
  }
  struct MHD_Response *resp = sse_response(s->hub, c, r->param, last_id);
  if (!resp) return internal_error(s, c, r, "out of memory");
  return reply(s, c, r, MHD_HTTP_OK, resp);
}

static enum MHD_Result h_result(server *s, struct MHD_Connection *c, req *r) {
  store_run run;
  int rc = store_get(s->st, r->param, 1, &run);
  if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
  if (rc != STORE_OK) return internal_error(s, c, r, "reading the run failed");
  enum MHD_Result out;
  if (run.state == RUN_SUCCEEDED && run.result) {
    out = reply_text(s, c, r, MHD_HTTP_OK, "application/json", run.result, strlen(run.result));
  } else {
    char detail[512];
    cJSON *e = parse_json(run.error);
    cJSON *m = cJSON_GetObjectItemCaseSensitive(e, "message");
    snprintf(detail, sizeof detail, "the run is %s%s%s", run_state_names[run.state],
             cJSON_IsString(m) ? ": " : "", cJSON_IsString(m) ? m->valuestring : "");
    cJSON_Delete(e);
    out = problem(s, c, r, MHD_HTTP_CONFLICT, "no-result", "No result", detail, NULL, NULL, NULL);
  }
  store_run_clear(&run);
  return out;
}

/* GET /v1/runs/{id}/scenario: the exact bytes that were submitted */
static enum MHD_Result h_scenario(server *s, struct MHD_Connection *c, req *r) {
  store_run run;
  int rc = store_get(s->st, r->param, 1, &run);
  if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
  if (rc != STORE_OK || !run.scenario) {
    store_run_clear(&run);
    return internal_error(s, c, r, "reading the run failed");
  }
  enum MHD_Result out =
      reply_text(s, c, r, MHD_HTTP_OK, "application/json", run.scenario, strlen(run.scenario));
  store_run_clear(&run);
  return out;
}

/* GET /v1/runs/{id}/report and /bundle.zip (server/report_http.h): the views on the render
 * lane with the connection suspended, then the page (and the archive). */
static void download_name(const char *name, const char *id, const char *ext, char *out, size_t len);

static ssize_t zip_cb(void *cls, uint64_t pos, char *buf, size_t max) {
  (void)pos;
  ssize_t n = zipw_read(cls, buf, max);
  if (n > 0) return n;
  return n == 0 ? MHD_CONTENT_READER_END_OF_STREAM : MHD_CONTENT_READER_END_WITH_ERROR;
}

static void zip_free_cb(void *cls) {
  zipw_free(cls);
}

static enum MHD_Result report_reply(server *s, struct MHD_Connection *c, req *r, int bundle) {
  size_t len = 0;
  const char *html = report_job_html(r->rep, &len);
  if (!html) return internal_error(s, c, r, "out of memory");
  char fname[200], disp[260];
  store_run run;
  if (store_get(s->st, r->param, 0, &run) != STORE_OK)
    return internal_error(s, c, r, "reading the run failed");
  download_name(run.name, r->param, bundle ? "zip" : "report.html", fname, sizeof fname);
  store_run_clear(&run);
  snprintf(disp, sizeof disp, "%s; filename=\"%s\"", bundle ? "attachment" : "inline", fname);
  struct MHD_Response *resp = NULL;
  if (bundle) {
    zipw *z = report_job_take_zip(r->rep);
    if (!z) return internal_error(s, c, r, "out of memory");
    resp = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 64 * 1024, zip_cb, z, zip_free_cb);
    if (!resp) {
      zipw_free(z);
      return internal_error(s, c, r, "out of memory");
    }
    MHD_add_response_header(resp, "Content-Type", "application/zip");
  } else {
    resp = buffer_response(r, html, len, "text/html; charset=utf-8");
    if (!resp) return internal_error(s, c, r, "out of memory");
  }
  MHD_add_response_header(resp, "Content-Disposition", disp);
  return reply(s, c, r, MHD_HTTP_OK, resp);
}

static enum MHD_Result report_start(server *s, struct MHD_Connection *c, req *r, int bundle) {
  if (r->rep) return report_reply(s, c, r, bundle); /* resumed: the views are drawn */
  store_run run;
  int rc = store_get(s->st, r->param, 1, &run);
  if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
  if (rc != STORE_OK) return internal_error(s, c, r, "reading the run failed");
  cJSON *rj = run_json(&run);
  char *rjt = cJSON_Print(rj);
  cJSON_Delete(rj);
  char created[48] = "", finished[48] = "", csv[4200];
  if (run.created_s > 0) iso_time(run.created_s, created, sizeof created);
  if (run.finished_s > 0) iso_time(run.finished_s, finished, sizeof finished);
  snprintf(csv, sizeof csv, "%s/runs/%s.csv", s->data_dir, r->param);
  if (run_state_terminal(run.state)) traj_db_fetch(s->st, run.id, csv); /* another replica's */
  report_run_info info = {.run = &run,
                          .run_json = rjt,
                          .created = created[0] ? created : NULL,
                          .finished = finished[0] ? finished : NULL,
                          .csv_path = csv};
  int ready = 0;
  r->rep = report_job_start(s->render, &info, bundle, resume_request, c, &ready);
  free(rjt);
  store_run_clear(&run);
  if (!r->rep) return internal_error(s, c, r, "out of memory");
  if (ready) return report_reply(s, c, r, bundle);
  /* Suspend first: a render thread may finish (and resume) before we return. */
  hold(s, r);
  MHD_suspend_connection(c);
  report_job_submit(r->rep);
  return MHD_YES;
}

static enum MHD_Result h_report(server *s, struct MHD_Connection *c, req *r) {
  return report_start(s, c, r, 0);
}

static enum MHD_Result h_bundle(server *s, struct MHD_Connection *c, req *r) {
  return report_start(s, c, r, 1);
}

/* GET /v1/runs/{id}/channels: name, unit, description of every channel (api/channels.h) */
static enum MHD_Result h_channels(server *s, struct MHD_Connection *c, req *r) {
  store_run run;
  int rc = store_get(s->st, r->param, 1, &run);
  if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
  if (rc != STORE_OK || !run.scenario) {
    store_run_clear(&run);
    return internal_error(s, c, r, "reading the run failed");
  }
  api_errors *errs = calloc(1, sizeof *errs);
  api_scenario *sc = NULL;
  int prc = errs ? api_scenario_parse(run.scenario, strlen(run.scenario), &sc, errs) : -1;
  free(errs);
  store_run_clear(&run);
  if (prc) return internal_error(s, c, r, "the stored scenario no longer validates");
  cJSON *o = NULL;
  sim_error err;
  rc = api_channels_describe(sc, &o, &err);
  api_scenario_free(sc);
  if (rc) return internal_error(s, c, r, err.message);
  return reply_json(s, c, r, MHD_HTTP_OK, o);
}

/* GET /v1/runs/{id}/spectrum?channels=a,b&nseg=N: Welch PSD and coherence (api/spectrum.h) */
static enum MHD_Result h_spectrum(server *s, struct MHD_Connection *c, req *r) {
  api_errors errs = {0};
  const char *list = query(c, "channels"), *ns = query(c, "nseg");
  long nseg = 0;
  if (ns && query_long(ns, 16, 1L << 24, &nseg))
    api_errors_add(&errs, "nseg", "must be a power of two from 16 (samples per segment)");
  char buf[2048];
  const char *names[API_SPECTRUM_MAX_CHANNELS];
  int n = 0;
  if (!list || !*list) {
    api_errors_add(&errs, "channels", "is required: 1 to %d comma-separated channel names",
                   API_SPECTRUM_MAX_CHANNELS);
  } else if (strlen(list) >= sizeof buf) {
    api_errors_add(&errs, "channels", "is longer than %zu characters", sizeof buf - 1);
  } else {
    snprintf(buf, sizeof buf, "%s", list);
    char *save = NULL;
    for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
      if (n == API_SPECTRUM_MAX_CHANNELS) {
        api_errors_add(&errs, "channels", "at most %d channels", API_SPECTRUM_MAX_CHANNELS);
        break;
      }
      names[n++] = t;
    }
  }
  if (errs.n)
    return problem(s, c, r, MHD_HTTP_BAD_REQUEST, "bad-parameter", "Invalid query parameter", NULL,
                   &errs, "parameter", NULL);
  store_run run;
  int rc = store_get(s->st, r->param, 0, &run);
  if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
  if (rc != STORE_OK) return internal_error(s, c, r, "reading the run failed");
  run_state st = run.state;
  store_run_clear(&run);
  char path[4200], msg[300];
  snprintf(path, sizeof path, "%s/runs/%s.csv", s->data_dir, r->param);
  if (run_state_terminal(st)) traj_db_fetch(s->st, r->param, path); /* ran on another replica */
  cJSON *o = NULL;
  rc = st == RUN_QUEUED ? API_SPECTRUM_ENOFILE
                        : api_spectrum(path, names, n, (int)nseg, &o, msg, sizeof msg);
  if (rc == API_SPECTRUM_ENOFILE) {
    char detail[96];
    snprintf(detail, sizeof detail, "the run is %s and has no trajectory yet", run_state_names[st]);
    return problem(s, c, r, MHD_HTTP_CONFLICT, "no-trajectory", "No trajectory", detail, NULL, NULL,
                   NULL);
  }
  if (rc == API_SPECTRUM_ECHANNEL || rc == API_SPECTRUM_EINVAL) {
    api_errors_add(&errs, rc == API_SPECTRUM_ECHANNEL ? "channels" : "nseg", "%s", msg);
    return problem(s, c, r, MHD_HTTP_BAD_REQUEST, "bad-parameter", "Invalid query parameter", NULL,
                   &errs, "parameter", NULL);
  }
  if (rc != API_SPECTRUM_OK) return internal_error(s, c, r, "out of memory");
  return reply_json(s, c, r, MHD_HTTP_OK, o);
}

static const char *static_type(const char *name) {
  static const char *const types[][2] = {{".js", "text/javascript; charset=utf-8"},
                                         {".css", "text/css; charset=utf-8"},
                                         {".html", "text/html; charset=utf-8"},
                                         {".png", "image/png"},
                                         {".svg", "image/svg+xml"},
                                         {".json", "application/json"}};
  size_t n = strlen(name);
  for (size_t i = 0; i < sizeof types / sizeof types[0]; i++) {
    size_t k = strlen(types[i][0]);
    if (n > k && strcmp(name + n - k, types[i][0]) == 0) return types[i][1];
  }
  return "text/plain; charset=utf-8";
}

static ssize_t traj_cb(void *cls, uint64_t pos, char *buf, size_t max) {
  (void)pos;
  ssize_t n = traj_read(cls, buf, max);
  if (n > 0) return n;
  return n == 0 ? MHD_CONTENT_READER_END_OF_STREAM : MHD_CONTENT_READER_END_WITH_ERROR;
}

static void traj_free_cb(void *cls) {
  traj_close(cls);
}

static ssize_t traj_source(void *cls, char *buf, size_t max) {
  return traj_read(cls, buf, max);
}

static void traj_source_free(void *cls) {
  traj_close(cls);
}

static ssize_t traj_gz_cb(void *cls, uint64_t pos, char *buf, size_t max) {
  (void)pos;
  ssize_t n = gz_stream_read(cls, buf, max);
  if (n > 0) return n;
  return n == 0 ? MHD_CONTENT_READER_END_OF_STREAM : MHD_CONTENT_READER_END_WITH_ERROR;
}

static void traj_gz_free_cb(void *cls) {
  gz_stream_free(cls);
}

/* A download's file name: the run's name (letters, digits, '.', '-', '_' kept, others
 * '_'), the id's first 8 digits, the format's extension. */
static void download_name(const char *name, const char *id, const char *ext, char *out,
                          size_t len) {
  char safe[100];
  size_t k = 0;
  for (const char *p = name; *p && k < sizeof safe - 1; p++)
    safe[k++] = (isalnum((unsigned char)*p) || strchr(".-_", *p)) ? *p : '_';
  safe[k] = 0;
  snprintf(out, len, "%s%s%.8s.%s", safe, k ? "-" : "", id, ext);
}

static enum MHD_Result h_trajectory(server *s, struct MHD_Connection *c, req *r) {
  api_errors errs = {0};
  traj_query q = {.format = TRAJ_CSV, .t0_s = -INFINITY, .t1_s = INFINITY, .stride = 1};
  const char *f = query(c, "format");
  if (f) {
    int k = traj_format_from_name(f);
    if (k < 0)
      api_errors_add(&errs, "format", "must be csv, ndjson or json");
    else
      q.format = (traj_format)k;
  }
  const char *t0 = query(c, "t0"), *t1 = query(c, "t1"), *stride = query(c, "stride");
  if (t0 && parse_double(t0, &q.t0_s)) api_errors_add(&errs, "t0", "must be a finite number (s)");
  if (t1 && parse_double(t1, &q.t1_s)) api_errors_add(&errs, "t1", "must be a finite number (s)");
  if (t0 && t1 && q.t1_s < q.t0_s) api_errors_add(&errs, "t1", "must be >= t0");
  if (stride && query_long(stride, 1, 1000000000L, &q.stride))
    api_errors_add(&errs, "stride", "must be an integer >= 1");
  /* reduce=minmax&points=N: peaks kept at any zoom (server/traj.h) */
  const char *reduce = query(c, "reduce"), *points = query(c, "points");
  if (reduce && strcmp(reduce, "minmax") != 0) api_errors_add(&errs, "reduce", "must be minmax");
  if (reduce && stride) api_errors_add(&errs, "stride", "cannot be combined with reduce");
  if (points && !reduce) api_errors_add(&errs, "points", "needs reduce=minmax");
  if (reduce) {
    q.points = 1000;
    if (points && query_long(points, 2, 100000L, &q.points))
      api_errors_add(&errs, "points", "must be an integer from 2 to 100000 (time buckets)");
  }
  q.channels = query(c, "channels");
  if (errs.n)
    return problem(s, c, r, MHD_HTTP_BAD_REQUEST, "bad-parameter", "Invalid query parameter", NULL,
                   &errs, "parameter", NULL);
  store_run run;
  int rc = store_get(s->st, r->param, 0, &run);
  if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
  if (rc != STORE_OK) return internal_error(s, c, r, "reading the run failed");
  run_state st = run.state;
  static const char *const ext[TRAJ_FORMAT_COUNT] = {"csv", "ndjson", "json"};
  char fname[160], disp[200];
  download_name(run.name, r->param, ext[q.format], fname, sizeof fname);
  snprintf(disp, sizeof disp, "%s; filename=\"%s\"",
           q.format == TRAJ_JSON ? "inline" : "attachment", fname);
  store_run_clear(&run);
  char path[4200];
  snprintf(path, sizeof path, "%s/runs/%s.csv", s->data_dir, r->param);
  if (run_state_terminal(st)) traj_db_fetch(s->st, r->param, path); /* ran on another replica */
  traj_reader *tr = NULL;
  char msg[300];
  rc = st == RUN_QUEUED ? TRAJ_ENOFILE : traj_open(path, &q, &tr, msg, sizeof msg);
  if (rc == TRAJ_ENOFILE) {
    char detail[96];
    snprintf(detail, sizeof detail, "the run is %s and has no trajectory yet", run_state_names[st]);
    return problem(s, c, r, MHD_HTTP_CONFLICT, "no-trajectory", "No trajectory", detail, NULL, NULL,
                   NULL);
  }
  if (rc == TRAJ_ECHANNEL) {
    api_errors_add(&errs, "channels", "unknown channel(s): %s", msg);
    return problem(s, c, r, MHD_HTTP_BAD_REQUEST, "bad-parameter", "Invalid query parameter", NULL,
                   &errs, "parameter", NULL);
  }
  if (rc != TRAJ_OK) return internal_error(s, c, r, "cannot read the trajectory");
  /* a finished run's file no longer changes: its ETag, and 304 for a client that has it */
  char etag[40] = "";
  if (run_state_terminal(st) && traj_etag(path, r->param, &q, r->gzip, etag, sizeof etag) == 0) {
    const char *inm = header(c, "If-None-Match");
    if (inm && (strstr(inm, etag) || strcmp(inm, "*") == 0)) {
      traj_close(tr);
      struct MHD_Response *nm = MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
      if (!nm) return internal_error(s, c, r, "out of memory");
      MHD_add_response_header(nm, "ETag", etag);
      MHD_add_response_header(nm, "Vary", "Accept-Encoding");
      return reply(s, c, r, MHD_HTTP_NOT_MODIFIED, nm);
    }
  }
  struct MHD_Response *resp = NULL;
  if (r->gzip) {
    gz_stream *g = gz_stream_new(traj_source, tr, traj_source_free);
    if (!g) {
      traj_close(tr);
      return internal_error(s, c, r, "out of memory");
    }
    resp = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 64 * 1024, traj_gz_cb, g,
                                             traj_gz_free_cb);
    if (!resp) gz_stream_free(g);
    if (resp) MHD_add_response_header(resp, "Content-Encoding", "gzip");
  } else {
    resp =
        MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 64 * 1024, traj_cb, tr, traj_free_cb);
    if (!resp) traj_close(tr);
  }
  if (!resp) return internal_error(s, c, r, "out of memory");
  MHD_add_response_header(resp, "Content-Type", traj_format_types[q.format]);
  MHD_add_response_header(resp, "Content-Disposition", disp);
  MHD_add_response_header(resp, "Vary", "Accept-Encoding");
  if (etag[0]) {
    MHD_add_response_header(resp, "ETag", etag);
    MHD_add_response_header(resp, "Cache-Control", "no-cache"); /* revalidate: 304 */
  }
  return reply(s, c, r, MHD_HTTP_OK, resp);
}

/* ---- GET /v1/runs/{id}/render/{view}.png (server/render_http.h has the design) ------ */

static const char *get_arg(void *u, const char *name) {
  return query(u, name);
}

/* Replies from a finished job: the PNG (200), 304, or its problem. */
static enum MHD_Result render_reply(server *s, struct MHD_Connection *c, req *r) {
  rhttp_job *j = r->job;
  if (j->out.status != 200 && j->out.status != 304) {
    api_errors e = {0};
    if (j->param[0]) api_errors_add(&e, j->param, "%s", j->message);
    return outcome_reply(s, c, r, &j->out, j->param[0] ? &e : NULL, "parameter");
  }
  struct MHD_Response *resp = j->out.status == 304
                                  ? MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT)
                                  : buffer_response(r, (const char *)j->png, j->len, "image/png");
  if (!resp) return internal_error(s, c, r, "out of memory");
  char etag[24], t[40];
  snprintf(etag, sizeof etag, "\"%s\"", j->key_hash);
  MHD_add_response_header(resp, "ETag", etag);
  MHD_add_response_header(resp, "Cache-Control",
                          j->terminal ? "public, max-age=31536000, immutable" : "no-cache");
  MHD_add_response_header(resp, "X-Cache", j->cache_hit ? "hit" : "miss");
  if (j->t_used_s >= 0) {
    snprintf(t, sizeof t, "%.6g", j->t_used_s);
    MHD_add_response_header(resp, "X-Render-T-S", t);
  }
  return reply(s, c, r, (unsigned)j->out.status, resp);
}

static enum MHD_Result h_render(server *s, struct MHD_Connection *c, req *r) {
  if (r->job) return render_reply(s, c, r); /* resumed: the render thread is done */
  if (r->view < 0)
    return not_found(s, c, r, "no such view; the views are system, profile, track, attitude");
  api_errors *errs = calloc(1, sizeof *errs);
  if (!errs) return internal_error(s, c, r, "out of memory");
  rhttp_params p;
  rhttp_parse_params(r->view, get_arg, c, &p, errs);
  if (errs->n) {
    enum MHD_Result rc = problem(s, c, r, MHD_HTTP_BAD_REQUEST, "bad-parameter",
                                 "Invalid query parameter", NULL, errs, "parameter", NULL);
    free(errs);
    return rc;
  }
  free(errs);
  store_run run;
  int rc = store_get(s->st, r->param, 1, &run);
  if (rc == STORE_NOTFOUND) return not_found(s, c, r, "no run with this id");
  if (rc != STORE_OK) return internal_error(s, c, r, "reading the run failed");
  if (run.state == RUN_QUEUED) {
    store_run_clear(&run);
    const char *hdrs[] = {"Retry-After", "1", NULL};
    return problem(s, c, r, MHD_HTTP_CONFLICT, "no-sample", "No sample yet",
                   "the run is queued and has no sampled state yet", NULL, NULL, hdrs);
  }
  if (run_state_terminal(run.state)) { /* it may have run on another replica */
    char path[4200];
    snprintf(path, sizeof path, "%s/runs/%s.csv", s->data_dir, run.id);
    traj_db_fetch(s->st, run.id, path);
  }
  r->job = rhttp_job_new(run.id, run.scenario, run_state_terminal(run.state), &p);
  store_run_clear(&run);
  if (!r->job) return internal_error(s, c, r, "out of memory");
  await_outcome(c, &r->job->out);
  if (rhttp_prepare(s->render, r->job, header(c, "If-None-Match")) == RHTTP_DONE)
    return render_reply(s, c, r);
  hold(s, r);
  MHD_suspend_connection(c);
  rhttp_submit(s->render, r->job);
  return MHD_YES;
}

static int cmp_str(const void *a, const void *b) {
  return strcmp(*(char *const *)a, *(char *const *)b);
}

static enum MHD_Result h_examples(server *s, struct MHD_Connection *c, req *r) {
  char dir[4200];
  snprintf(dir, sizeof dir, "%s/examples", s->api_dir);
  cJSON *o = cJSON_CreateObject();
  cJSON *a = cJSON_AddArrayToObject(o, "examples");
  DIR *d = opendir(dir);
  char *names[512];
  int n = 0;
  if (d) {
    struct dirent *e;
    while ((e = readdir(d)) && n < 512) {
      size_t len = strlen(e->d_name);
      if (e->d_name[0] == '.' || len <= 5 || strcmp(e->d_name + len - 5, ".json") != 0) continue;
      names[n] = strndup(e->d_name, len - 5);
      if (names[n]) n++;
    }
    closedir(d);
  }
  qsort(names, (size_t)n, sizeof names[0], cmp_str);
  for (int i = 0; i < n; i++) {
    cJSON *e = cJSON_CreateObject();
    cJSON_AddStringToObject(e, "name", names[i]);
    char href[600];
    snprintf(href, sizeof href, "/v1/examples/%s", names[i]);
    cJSON_AddStringToObject(e, "href", href);
    cJSON_AddItemToArray(a, e);
    free(names[i]);
  }
  return reply_json(s, c, r, MHD_HTTP_OK, o);
}

static enum MHD_Result h_example(server *s, struct MHD_Connection *c, req *r) {
  char path[4400];
  snprintf(path, sizeof path, "%s/examples/%s.json", s->api_dir, r->param);
  size_t len = 0;
  char *t = read_file(path, &len);
  if (!t) return not_found(s, c, r, "no example with this name (see /v1/examples)");
  enum MHD_Result rc = reply_text(s, c, r, MHD_HTTP_OK, "application/json", t, len);
  free(t);
  return rc;
}

static enum MHD_Result h_ready(server *s, struct MHD_Connection *c, req *r) {
  long counts[RUN_STATE_COUNT];
  if (s->stopping || store_count(s->st, counts) != STORE_OK)
    return problem(s, c, r, MHD_HTTP_SERVICE_UNAVAILABLE, "not-ready", "Not ready",
                   s->stopping ? "the server is stopping" : "the store does not answer", NULL, NULL,
                   NULL);
  char why[320];
  if (jobs_storage_fault(s->jobs, why, sizeof why) || jobs_db_down(s->jobs, why, sizeof why)) {
    char detail[400];
    snprintf(detail, sizeof detail, "storage: %s", why);
    return problem(s, c, r, MHD_HTTP_SERVICE_UNAVAILABLE, "not-ready", "Not ready", detail, NULL,
                   NULL, NULL);
  }
  if (jobs_full(s->jobs, POOL_PRIO_NORMAL)) {
    char detail[96];
    snprintf(detail, sizeof detail, "the run queue is full (%d waiting): submissions get 429",
             jobs_capacity(s->jobs));
    const char *hdrs[] = {"Retry-After", NULL, NULL};
    char ra[16];
    snprintf(ra, sizeof ra, "%d", jobs_retry_after_s(s->jobs));
    hdrs[1] = ra;
    return problem(s, c, r, MHD_HTTP_SERVICE_UNAVAILABLE, "not-ready", "Not ready", detail, NULL,
                   NULL, hdrs);
  }
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "status", "ready");
  cJSON_AddNumberToObject(o, "queue_depth", jobs_depth(s->jobs));
  cJSON_AddNumberToObject(o, "queue_capacity", jobs_capacity(s->jobs));
  cJSON_AddNumberToObject(o, "workers", jobs_workers(s->jobs));
  cJSON_AddNumberToObject(o, "workers_busy", jobs_busy(s->jobs));
  cJSON_AddStringToObject(o, "replica", jobs_replica(s->jobs));
  cJSON_AddStringToObject(o, "store", s->st->type->name);
  return reply_json(s, c, r, MHD_HTTP_OK, o);
}

static enum MHD_Result h_metrics(server *s, struct MHD_Connection *c, req *r) {
  metrics_gauges g;
  memset(&g, 0, sizeof g);
  store_count(s->st, g.runs);
  g.queue_depth = jobs_depth(s->jobs);
  g.queue_capacity = jobs_capacity(s->jobs);
  g.workers = jobs_workers(s->jobs);
  g.workers_busy = jobs_busy(s->jobs);
  g.sse_clients = sse_hub_clients(s->hub);
  g.replica = jobs_replica(s->jobs);
  g.store = s->st->type->name;
  rhttp_stats rs;
  rhttp_get_stats(s->render, &rs);
  g.render_threads = rs.threads_ready;
  g.render_queue_depth = rs.queue_depth;
  g.render_cache_bytes = (double)rs.cache_bytes;
  guard_stats gs;
  guard_get_stats(s->guard, &gs);
  g.http_connections = gs.open;
  for (int i = 0; i < 3; i++)
    g.http_dropped[i] = gs.dropped[i];
  size_t len = 0;
  char *t = metrics_render(s->m, &g, &len);
  if (!t) return internal_error(s, c, r, "out of memory");
  enum MHD_Result rc = reply_text(s, c, r, MHD_HTTP_OK, "text/plain; version=0.0.4", t, len);
  free(t);
  return rc;
}

static enum MHD_Result h_root(server *s, struct MHD_Connection *c, req *r) {
  char path[4200];
  snprintf(path, sizeof path, "%s/index.html", s->static_dir);
  return reply_file(s, c, r, path, "text/html; charset=utf-8");
}

static enum MHD_Result h_static(server *s, struct MHD_Connection *c, req *r) {
  char path[4200];
  snprintf(path, sizeof path, "%s/%s", s->static_dir, r->param);
  return reply_file(s, c, r, path, static_type(r->param));
}

static enum MHD_Result h_health(server *s, struct MHD_Connection *c, req *r) {
  char ok[160];
  int n = snprintf(ok, sizeof ok, "{\"status\":\"ok\",\"version\":\"%s\"}", api_version());
  return reply_text(s, c, r, MHD_HTTP_OK, "application/json", ok, (size_t)n);
}

/* GET /v1/{scenario,design,batch}.schema.json: api/'s JSON Schemas */
static enum MHD_Result h_schema(server *s, struct MHD_Connection *c, req *r) {
  const char *name = r->route == R_SCHEMA_SCENARIO ? "scenario"
                     : r->route == R_SCHEMA_DESIGN ? "design"
                                                   : "batch";
  char path[4200];
  snprintf(path, sizeof path, "%s/%s.schema.json", s->api_dir, name);
  return reply_file(s, c, r, path, "application/schema+json");
}

static enum MHD_Result h_openapi(server *s, struct MHD_Connection *c, req *r) {
  char path[4200];
  snprintf(path, sizeof path, "%s/openapi.json", s->api_dir);
  return reply_file(s, c, r, path, "application/json");
}

/* The synchronous analyses run on the pool's analysis lane (server/analysis.h). */
static enum MHD_Result h_design(server *s, struct MHD_Connection *c, req *r) {
  return h_analysis(s, c, r, ANALYSIS_DESIGN);
}

static enum MHD_Result h_statics(server *s, struct MHD_Connection *c, req *r) {
  return h_analysis(s, c, r, ANALYSIS_STATICS);
}

static enum MHD_Result h_stability(server *s, struct MHD_Connection *c, req *r) {
  return h_analysis(s, c, r, ANALYSIS_STABILITY);
}

/* /v1/batches...: server/batch_http.c answers; errors go through problem() here. */
static enum MHD_Result h_batch(server *s, struct MHD_Connection *c, req *r) {
  bhttp_out o;
  bhttp_handle(s->batches, c, r->method == M_POST, r->url, r->body, r->len, &o);
  if (!o.slug) return reply(s, c, r, o.code, o.resp);
  enum MHD_Result rc = problem(s, c, r, o.code, o.slug, o.title, o.detail[0] ? o.detail : NULL,
                               o.errs, o.err_key, NULL);
  free(o.errs);
  return rc;
}

/* The handler of the request's method (precheck has answered 404 and 405). */
static enum MHD_Result dispatch(server *s, struct MHD_Connection *c, req *r) {
  const route_def *rd = &routes[r->route];
  handler_fn h = r->method == M_POST     ? rd->post
                 : r->method == M_DELETE ? rd->del
                 : r->method == M_PATCH  ? rd->patch
                                         : rd->get;
  return h ? h(s, c, r) : not_found(s, c, r, "no such route");
}

static void allow_header(unsigned methods, char *buf, size_t len) {
  buf[0] = 0;
  size_t n = 0;
  static const unsigned order[] = {M_GET, M_HEAD, M_POST, M_PATCH, M_DELETE, M_OPTIONS};
  unsigned m = methods | M_OPTIONS | ((methods & M_GET) ? M_HEAD : 0);
  for (size_t i = 0; i < sizeof order / sizeof order[0]; i++)
    if (m & order[i])
      n += (size_t)snprintf(buf + n, len - n, "%s%s", n ? ", " : "", method_label(order[i]));
}

/* 1 if the address text is in 127.0.0.0/8. */
static int is_loopback_ipv4(const char *a) {
  struct in_addr in;
  return inet_pton(AF_INET, a, &in) == 1 && (ntohl(in.s_addr) >> 24) == 127;
}

/* Host names that reach this server without DNS: loopback names and IP literals. A
 * rebinding attack needs a name the attacker controls, so these are always safe. */
static int host_needs_no_dns(const char *h, size_t n) {
  char b[256];
  if (n >= sizeof b) return 0;
  memcpy(b, h, n);
  b[n] = 0;
  struct in_addr in;
  struct in6_addr in6;
  if (strcasecmp(b, "localhost") == 0 || inet_pton(AF_INET, b, &in) == 1) return 1;
  if (n > 2 && b[0] == '[' && b[n - 1] == ']') {
    b[n - 1] = 0;
    return inet_pton(AF_INET6, b + 1, &in6) == 1;
  }
  return 0;
}

/* 1 if item (host or host:port) is in the comma-separated list (an entry without a port
 * matches any port). */
static int in_list(const char *list, const char *item, size_t host_len) {
  size_t n = strlen(item);
  for (const char *p = list; p && *p;) {
    while (*p == ' ' || *p == ',')
      p++;
    size_t k = strcspn(p, ",");
    size_t e = k;
    while (e && p[e - 1] == ' ')
      e--;
    if (e && ((e == n && strncasecmp(p, item, n) == 0) ||
              (e == host_len && strncasecmp(p, item, host_len) == 0)))
      return 1;
    p += k;
  }
  return 0;
}

/* DNS rebinding: a page of evil.example, re-resolved to this server, sends
 * "Host: evil.example". Served: names that need no DNS, the --allowed-hosts names, and on
 * a non-loopback bind without --allowed-hosts any name (the token guards the writes). */
static int host_ok(server *s, struct MHD_Connection *c) {
  const char *h = header(c, "Host");
  if (!h) return 1; /* HTTP/1.0 without Host: not a browser */
  size_t hl = h[0] == '[' ? strcspn(h, "]") + (h[strcspn(h, "]")] == ']') : strcspn(h, ":");
  if (host_needs_no_dns(h, hl)) return 1;
  if (s->allowed_hosts && *s->allowed_hosts) return in_list(s->allowed_hosts, h, hl);
  return !is_loopback_ipv4(s->bind);
}

/* CSRF: a browser tells where a request comes from in Origin. Writes are accepted from no
 * Origin (curl, scripts), the same origin as Host, or a --cors origin. */
static int origin_ok(server *s, struct MHD_Connection *c) {
  const char *o = header(c, "Origin");
  if (!o) return 1;
  const char *h = header(c, "Host");
  const char *rest = strncmp(o, "http://", 7) == 0    ? o + 7
                     : strncmp(o, "https://", 8) == 0 ? o + 8
                                                      : NULL;
  if (h && rest && strcasecmp(rest, h) == 0) return 1;
  if (s->cors_origins &&
      (strcmp(s->cors_origins, "*") == 0 || in_list(s->cors_origins, o, strlen(o))))
    return 1;
  return 0;
}

/* A body must say it is JSON: text/plain, form and multipart bodies are what a
 * cross-site form or a "simple" fetch can send without a CORS preflight. */
static int has_body(struct MHD_Connection *c) {
  const char *cl = header(c, "Content-Length");
  return header(c, "Transfer-Encoding") || (cl && strtoull(cl, NULL, 10) > 0);
}

static int json_content_type(struct MHD_Connection *c, int merge_patch) {
  const char *t = header(c, "Content-Type");
  if (!t) return 0;
  while (*t == ' ')
    t++;
  size_t n = strcspn(t, "; ");
  return (n == 16 && strncasecmp(t, "application/json", 16) == 0) ||
         (merge_patch && n == 28 && strncasecmp(t, "application/merge-patch+json", 28) == 0);
}

static int authorized(server *s, struct MHD_Connection *c) {
  if (!s->token || !*s->token) return 1;
  const char *h = header(c, "Authorization");
  if (!h || strncasecmp(h, "Bearer ", 7) != 0) return 0;
  const char *t = h + 7;
  size_t a = strlen(t), b = strlen(s->token);
  unsigned char diff = (unsigned char)(a != b);
  for (size_t i = 0; i < a && i < b; i++)
    diff |= (unsigned char)(t[i] ^ s->token[i]);
  return diff == 0;
}

/* The body limit of the request's route: the synchronous routes parse, validate and answer
 * at once, so they get the smaller --max-sync-body. */
static size_t body_limit(const server *s, const req *r) {
  int sync = r->route == R_VALIDATE || r->route == R_DESIGN || r->route == R_STATICS ||
             r->route == R_STABILITY;
  size_t lim = s->cfg.max_body_bytes;
  if (sync && s->cfg.max_sync_body_bytes && s->cfg.max_sync_body_bytes < lim)
    lim = s->cfg.max_sync_body_bytes;
  return lim;
}

/* Request line and header limits, checked here so that the answer is problem+json:
 * libmicrohttpd answers HTML itself (414, 431) only past its per-connection buffer
 * (MHD_MEMORY_LIMIT, four times these). */
#define MAX_TARGET_BYTES 8192
#define MAX_HEADER_BYTES 16384
#define MHD_MEMORY_LIMIT ((size_t)64 * 1024)

static enum MHD_Result add_len(void *cls, enum MHD_ValueKind kind, const char *key,
                               const char *value) {
  (void)kind;
  *(size_t *)cls += strlen(key) + (value ? strlen(value) : 0) + 4;
  return MHD_YES;
}

/* Query parameters against a route row's list (route_def.qget/qpost). */
typedef struct arg_check {
  const char *allowed;
  api_errors errs;
} arg_check;

static int arg_in_list(const char *list, const char *key) {
  if (strcmp(list, "*render") == 0) return rhttp_param_known(key);
  size_t n = strlen(key);
  for (const char *p = list; *p;) {
    size_t k = strcspn(p, ",");
    if (k == n && strncmp(p, key, n) == 0) return 1;
    p += k + (p[k] == ',');
  }
  return 0;
}

static enum MHD_Result check_arg(void *cls, enum MHD_ValueKind kind, const char *key,
                                 const char *value) {
  (void)kind;
  (void)value;
  arg_check *a = cls;
  if (!key || arg_in_list(a->allowed, key)) return MHD_YES;
  const char *list = strcmp(a->allowed, "*render") == 0 ? rhttp_param_names : a->allowed;
  if (*list)
    api_errors_add(&a->errs, key, "unknown query parameter; this route takes: %s", list);
  else
    api_errors_add(&a->errs, key, "unknown query parameter; this route takes none");
  return MHD_YES;
}

/* 1 if the request has a query parameter its route does not take (answered 400). */
static int unknown_args(server *s, struct MHD_Connection *c, req *r, const char *allowed,
                        enum MHD_Result *res) {
  arg_check *a = calloc(1, sizeof *a);
  if (!a) {
    *res = internal_error(s, c, r, "out of memory");
    return 1;
  }
  a->allowed = allowed;
  MHD_get_connection_values(c, MHD_GET_ARGUMENT_KIND, check_arg, a);
  int bad = a->errs.n > 0;
  if (bad)
    *res = problem(s, c, r, MHD_HTTP_BAD_REQUEST, "bad-parameter", "Invalid query parameter", NULL,
                   &a->errs, "parameter", NULL);
  free(a);
  return bad;
}

/* The first call of a request: route, method, auth and size checks. Returns 1 if it
 * answered. */
static int precheck(server *s, struct MHD_Connection *c, req *r, enum MHD_Result *res) {
  const route_def *rd = &routes[r->route];
  char allow[96];
  size_t target = strlen(r->url), head = 0;
  MHD_get_connection_values(c, MHD_GET_ARGUMENT_KIND, add_len, &target);
  MHD_get_connection_values(c, MHD_HEADER_KIND, add_len, &head);
  if (target > MAX_TARGET_BYTES || head > MAX_HEADER_BYTES) {
    char detail[128];
    int uri = target > MAX_TARGET_BYTES;
    snprintf(detail, sizeof detail, "the %s is about %zu bytes; the limit is %d",
             uri ? "request target" : "header section", uri ? target : head,
             uri ? MAX_TARGET_BYTES : MAX_HEADER_BYTES);
    r->url = NULL; /* not echoed as "instance" */
    *res = problem(s, c, r, uri ? MHD_HTTP_URI_TOO_LONG : MHD_HTTP_REQUEST_HEADER_FIELDS_TOO_LARGE,
                   uri ? "uri-too-long" : "headers-too-large",
                   uri ? "Request target too long" : "Header section too large", detail, NULL, NULL,
                   NULL);
    return 1;
  }
  if (r->route == R_NONE) {
    *res = not_found(s, c, r, "no such route");
    return 1;
  }
  allow_header(route_methods(rd), allow, sizeof allow);
  if (r->method == M_OPTIONS) {
    struct MHD_Response *resp = MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
    if (resp) {
      MHD_add_response_header(resp, "Allow", allow);
      if (s->cors_origins && *s->cors_origins) {
        MHD_add_response_header(resp, "Access-Control-Allow-Methods", allow);
        MHD_add_response_header(resp, "Access-Control-Allow-Headers",
                                "Authorization, Content-Type, Idempotency-Key, Last-Event-ID");
        MHD_add_response_header(resp, "Access-Control-Max-Age", "600");
      }
    }
    *res = reply(s, c, r, MHD_HTTP_NO_CONTENT, resp);
    return 1;
  }
  unsigned eff = r->method == M_HEAD ? M_GET : r->method;
  if (!(route_methods(rd) & eff)) {
    char detail[160];
    snprintf(detail, sizeof detail, "%s is not allowed here; allowed: %s", method_label(r->method),
             allow);
    const char *hdrs[] = {"Allow", allow, NULL};
    *res = problem(s, c, r, MHD_HTTP_METHOD_NOT_ALLOWED, "method-not-allowed", "Method not allowed",
                   detail, NULL, NULL, hdrs);
    return 1;
  }
  if (!host_ok(s, c)) {
    *res = problem(s, c, r, MHD_HTTP_MISDIRECTED_REQUEST, "bad-host", "Host not served",
                   "this server does not answer for this Host name (see serve --allowed-hosts)",
                   NULL, NULL, NULL);
    return 1;
  }
  int protected_read = s->cfg.auth_reads && r->route != R_HEALTH && r->route != R_READY &&
                       r->route != R_ROOT && r->route != R_STATIC;
  if (((rd->writes & eff) || protected_read) && !authorized(s, c)) {
    const char *hdrs[] = {"WWW-Authenticate", "Bearer realm=\"aerotether\"", NULL};
    *res =
        problem(s, c, r, MHD_HTTP_UNAUTHORIZED, "unauthorized", "Unauthorized",
                protected_read ? "this server requires 'Authorization: Bearer <token>'"
                               : "this server requires 'Authorization: Bearer <token>' for writes",
                NULL, NULL, hdrs);
    return 1;
  }
  const char *allowed = eff == M_GET ? rd->qget : eff == M_POST ? rd->qpost : "";
  if (allowed && unknown_args(s, c, r, allowed, res)) return 1;
  if ((eff == M_POST || eff == M_DELETE || eff == M_PATCH) && !origin_ok(s, c)) {
    *res = problem(s, c, r, MHD_HTTP_FORBIDDEN, "cross-origin", "Cross-origin request refused",
                   "this Origin may not send POST or DELETE here (see serve --cors)", NULL, NULL,
                   NULL);
    return 1;
  }
  if ((eff == M_POST || eff == M_PATCH) && has_body(c) && !json_content_type(c, eff == M_PATCH)) {
    *res = problem(s, c, r, MHD_HTTP_UNSUPPORTED_MEDIA_TYPE, "unsupported-media-type",
                   "Content-Type must be application/json",
                   "send 'Content-Type: application/json' (curl: -H 'Content-Type: "
                   "application/json')",
                   NULL, NULL, NULL);
    return 1;
  }
  const char *cl = header(c, "Content-Length");
  if (cl) {
    char *end;
    unsigned long long n = strtoull(cl, &end, 10);
    if (*end == 0 && n > body_limit(s, r)) {
      char detail[128];
      snprintf(detail, sizeof detail, "the body is %llu bytes; the limit is %zu bytes", n,
               body_limit(s, r));
      *res = problem(s, c, r, MHD_HTTP_CONTENT_TOO_LARGE, "body-too-large",
                     "Request body too large", detail, NULL, NULL, NULL);
      return 1;
    }
  }
  return 0;
}

static enum MHD_Result dispatch_body(server *s, struct MHD_Connection *c, req *r);
static void scan_body(req *r);
static enum MHD_Result too_many_values(server *s, struct MHD_Connection *c, req *r);

/* A body follows the headers and the client sends it without waiting for a 100 Continue
 * (with Expect: 100-continue it waits, so an answer queued now is read before any body). */
static int body_coming(struct MHD_Connection *c) {
  const char *expect = header(c, "Expect");
  if (expect && strcasecmp(expect, "100-continue") == 0) return 0;
  const char *te = header(c, "Transfer-Encoding"), *cl = header(c, "Content-Length");
  for (const char *p = te; p && *p; p++) /* "chunked" in any case, e.g. "gzip, chunked" */
    if (strncasecmp(p, "chunked", 7) == 0) return 1;
  return cl && strtoull(cl, NULL, 10) > 0;
}

static enum MHD_Result access_handler(void *cls, struct MHD_Connection *c, const char *url,
                                      const char *method, const char *version,
                                      const char *upload_data, size_t *upload_data_size,
                                      void **con_cls) {
  (void)version;
  server *s = cls;
  req *r = *con_cls;
  if (!r) {
    r = calloc(1, sizeof *r);
    if (!r) return MHD_NO;
    *con_cls = r;
    r->url = url;
    r->t0 = mono_now();
    r->method = method_bit(method);
    r->route = match(url, r->param, sizeof r->param, &r->view);
    r->gzip = gz_accepts(header(c, "Accept-Encoding"));
    guard_set_phase(s->guard, socket_ctx(c), r->method == M_POST ? GUARD_BODY : GUARD_RESPONSE);
    /* A POST is checked at once (an early 413/401 saves reading its body); any other
     * method is answered once MHD has read the whole request: a reply queued on this
     * first call makes MHD close the connection, so GETs would never be kept alive. */
    if (r->method == M_POST) {
      enum MHD_Result res;
      r->prechecked = 1;
      r->body_coming = body_coming(c);
      if (precheck(s, c, r, &res)) return res;
      /* a full queue answers 429 before the body is read or parsed */
      if (r->route == R_RUNS && refuse_early(s, c)) return queue_full(s, c, r);
    }
    return MHD_YES;
  }
  if (r->answered) { /* refused early: drop the rest of the body (write_refusal) */
    size_t n = *upload_data_size;
    *upload_data_size = 0;
    r->discarded += n;
    if (r->raw && n == 0) return MHD_NO; /* the body has ended: close */
    if (r->discarded <= LINGER_MAX_BYTES && mono_s() - r->refused_s < LINGER_S) return MHD_YES;
    SRV_LOG(DEBUG, "%s %s: %zu bytes sent after the refusal: connection closed", method, url,
            r->discarded);
    return MHD_NO;
  }
  if (*upload_data_size > 0) {
    size_t n = *upload_data_size;
    *upload_data_size = 0;
    if (r->len + n > body_limit(s, r)) {
      /* a chunked body passed the limit (one with Content-Length got its 413 before a byte
       * was read): refused now, not at its end */
      char detail[128];
      snprintf(detail, sizeof detail, "the body exceeds the limit of %zu bytes", body_limit(s, r));
      free(r->body);
      r->body = NULL;
      r->len = r->cap = 0;
      r->discarded = n;
      r->body_coming = 1; /* it is flowing (100 Continue or not): written on the socket */
      return problem(s, c, r, MHD_HTTP_CONTENT_TOO_LARGE, "body-too-large",
                     "Request body too large", detail, NULL, NULL, NULL);
    }
    if (r->len + n + 1 > r->cap) {
      size_t cap = r->cap ? r->cap : 16384;
      while (cap < r->len + n + 1)
        cap *= 2;
      char *b = realloc(r->body, cap);
      if (!b) return MHD_NO;
      r->body = b;
      r->cap = cap;
    }
    memcpy(r->body + r->len, upload_data, n);
    r->len += n;
    r->body[r->len] = 0;
    scan_body(r);
    if (s->cfg.max_json_values > 0 && r->values > (size_t)s->cfg.max_json_values) {
      r->body_coming = 1; /* refused while it is still coming: written on the socket */
      return too_many_values(s, c, r);
    }
    return MHD_YES;
  }
  guard_set_phase(s->guard, socket_ctx(c), GUARD_RESPONSE);
  r->body_coming = 0; /* the whole request is in: answers are queued as usual */
  if (!r->prechecked) {
    enum MHD_Result res;
    r->prechecked = 1;
    if (precheck(s, c, r, &res)) return res;
  }
  if (r->body) return dispatch_body(s, c, r);
  return dispatch(s, c, r);
}

/* JSON values in the body (commas, containers) counted without building a tree, an upper
 * bound of the cJSON items a parse would allocate (about 64 bytes each), and its UTF-8
 * checked: both as the body arrives, chunk by chunk, so that no HTTP thread spends one
 * long stretch on a whole 4 MiB body (its other connections, health probes among them,
 * would wait) and a body over the value limit is refused before the rest is read. */
static void scan_body(req *r) {
  if (r->values == 0) r->values = 1;
  for (size_t i = r->scanned; i < r->len; i++) {
    char ch = r->body[i];
    if (r->in_str) {
      if (r->esc)
        r->esc = 0;
      else if (ch == '\\')
        r->esc = 1;
      else if (ch == '"')
        r->in_str = 0;
    } else if (ch == '"') {
      r->in_str = 1;
    } else if (ch == ',' || ch == '[' || ch == '{') {
      r->values++;
    }
  }
  r->scanned = r->len;
  r->utf8_ok += utf8_valid_prefix(r->body + r->utf8_ok, r->len - r->utf8_ok);
}

static enum MHD_Result too_many_values(server *s, struct MHD_Connection *c, req *r) {
  char detail[160];
  snprintf(detail, sizeof detail, "the body holds %s%zu JSON values; the limit is %ld",
           r->body_coming ? "over " : "about ", r->values, s->cfg.max_json_values);
  return problem(s, c, r, MHD_HTTP_CONTENT_TOO_LARGE, "too-many-values", "Too many JSON values",
                 detail, NULL, NULL, NULL);
}

/* A whole body has arrived: it must be UTF-8 and hold at most --max-json-values values;
 * bodies over BIG_BODY_BYTES are parsed --max-big-parses at a time (503 beyond), which
 * bounds the memory of the cJSON trees in flight. */
#define BIG_BODY_BYTES ((size_t)64 * 1024)
static enum MHD_Result dispatch_body(server *s, struct MHD_Connection *c, req *r) {
  size_t ok = r->utf8_ok; /* scan_body stopped at the first byte that did not complete */
  if (ok != r->len) {
    api_errors e = {0};
    api_errors_add(&e, "", "the body is not valid UTF-8 at byte %zu (0x%02x)", ok,
                   (unsigned char)r->body[ok]);
    return problem(s, c, r, MHD_HTTP_BAD_REQUEST, "invalid-utf8", "Body is not UTF-8",
                   "JSON text must be UTF-8 (RFC 8259)", &e, "pointer", NULL);
  }
  if (s->cfg.max_json_values > 0 && r->values > (size_t)s->cfg.max_json_values)
    return too_many_values(s, c, r);
  int big = r->len > BIG_BODY_BYTES;
  if (big && atomic_fetch_add(&s->big_parses, 1) >= s->cfg.max_big_parses) {
    atomic_fetch_sub(&s->big_parses, 1);
    const char *hdrs[] = {"Retry-After", "1", NULL};
    char detail[128];
    snprintf(detail, sizeof detail, "%d large bodies (over %zu KiB) are being parsed; retry in 1 s",
             s->cfg.max_big_parses, BIG_BODY_BYTES / 1024);
    return problem(s, c, r, MHD_HTTP_SERVICE_UNAVAILABLE, "busy", "Busy", detail, NULL, NULL, hdrs);
  }
  enum MHD_Result rc = dispatch(s, c, r);
  if (big) atomic_fetch_sub(&s->big_parses, 1);
  return rc;
}

static void mhd_logger(void *cls, const char *fmt, va_list ap) {
  (void)cls;
  char msg[512];
  vsnprintf(msg, sizeof msg, fmt, ap);
  size_t n = strlen(msg);
  while (n && (msg[n - 1] == '\n' || msg[n - 1] == '\r'))
    msg[--n] = 0;
  /* mostly clients that went away or were cut by the guard: at debug, so that a flood of
   * bad connections cannot flood the log (the guard counts them in /metrics) */
  SRV_LOG(DEBUG, "http: %s", msg);
}

static void notify_connection(void *cls, struct MHD_Connection *c, void **socket_context,
                              enum MHD_ConnectionNotificationCode toe) {
  server *s = cls;
  if (toe == MHD_CONNECTION_NOTIFY_STARTED) {
    const union MHD_ConnectionInfo *ci =
        MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
    if (ci) guard_opened(s->guard, ci->connect_fd, socket_context);
  } else {
    guard_closed(s->guard, socket_context);
  }
}

int http_start(server *s, char *err, size_t errlen) {
  struct sockaddr_in addr;
  memset(&addr, 0, sizeof addr);
  addr.sin_family = AF_INET;
  addr.sin_port = htons((uint16_t)s->cfg.port);
  if (inet_pton(AF_INET, s->bind, &addr.sin_addr) != 1) {
    snprintf(err, errlen, "--bind '%s' is not an IPv4 address", s->bind);
    return -1;
  }
  if (!is_loopback_ipv4(s->bind) && !s->token) {
    snprintf(err, errlen,
             "--bind %s reaches beyond this machine: it needs --token-file (without a token "
             "anyone who can connect could submit and cancel runs)",
             s->bind);
    return -1;
  }
  guard_config gc = {.headers_s = s->cfg.headers_timeout_s,
                     .body_s = s->cfg.body_timeout_s,
                     .max_connections = s->cfg.max_connections,
                     .headroom = s->cfg.headroom,
                     .pressure_grace_s = 1.0};
  s->guard = guard_create(&gc);
  if (!s->guard) {
    snprintf(err, errlen, "cannot start the connection guard");
    return -1;
  }
  unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_ALLOW_SUSPEND_RESUME |
                   MHD_USE_ERROR_LOG;
  unsigned threads = s->cfg.http_threads > 0 ? (unsigned)s->cfg.http_threads : 1;
  s->d = MHD_start_daemon(
      flags, (uint16_t)s->cfg.port, NULL, NULL, access_handler, s, MHD_OPTION_EXTERNAL_LOGGER,
      mhd_logger, s, MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&addr, MHD_OPTION_THREAD_POOL_SIZE,
      threads, MHD_OPTION_CONNECTION_LIMIT, s->cfg.max_connections,
      MHD_OPTION_PER_IP_CONNECTION_LIMIT, s->cfg.max_per_ip, MHD_OPTION_CONNECTION_TIMEOUT,
      s->cfg.timeout_s, MHD_OPTION_CONNECTION_MEMORY_LIMIT, MHD_MEMORY_LIMIT,
      MHD_OPTION_NOTIFY_COMPLETED, completed, s, MHD_OPTION_NOTIFY_CONNECTION, notify_connection, s,
      MHD_OPTION_LISTEN_BACKLOG_SIZE, 1024u, MHD_OPTION_END);
  if (!s->d) {
    snprintf(err, errlen, "cannot listen on %s:%d (%s)", s->bind, s->cfg.port, strerror(errno));
    return -1;
  }
  const union MHD_DaemonInfo *info = MHD_get_daemon_info(s->d, MHD_DAEMON_INFO_BIND_PORT);
  s->port = info ? info->port : s->cfg.port;
  return 0;
}
