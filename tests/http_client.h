/* tests/http_client.h - helpers shared by the end-to-end HTTP tests: the in-process server
 * in a temporary data directory (start, restart, stop), the tether scenario they submit,
 * libcurl requests against 127.0.0.1:port, response headers, run submission and polling,
 * and a small JSON-Schema checker for api/openapi.json. */
#ifndef TESTS_HTTP_CLIENT_H
#define TESTS_HTTP_CLIENT_H

#include <stddef.h>
#include <sys/types.h>

#include <cjson/cJSON.h>

#include "server/serve.h"

/* ---- the server under test ---------------------------------------------------------- */

/* A server in-process on a free port with its own data directory. */
typedef struct test_server {
  server *srv;       /* NULL while stopped */
  server_config cfg; /* as started (data_dir points at dir) */
  char dir[128];     /* the data directory, /tmp/aerotether-<tag>-XXXXXX */
  int keep_dir;      /* the caller's directory: test_server_stop leaves it */
} test_server;

/* The tests' base configuration: a free port, 1 worker, 2 HTTP threads, 0.3 s SSE
 * heartbeats (the rest: server_default_config). */
server_config test_server_config(void);
/* Makes a new data directory /tmp/aerotether-<tag>-XXXXXX and starts a server on it with
 * cfg (copied; its data_dir is replaced); sets port. Asserts that it starts. */
test_server *test_server_start(const char *tag, const server_config *cfg);
/* The same on the existing directory dir, which test_server_stop leaves in place. */
test_server *test_server_start_in(const char *dir, const server_config *cfg);
/* Starts t again on the same data directory with t->cfg (after test_server_halt). */
void test_server_restart(test_server *t);
/* Stops the server (if running) and keeps the data directory. */
void test_server_halt(test_server *t);
/* Stops the server (if running), removes the data directory and frees t (NULL: nothing). */
void test_server_stop(test_server *t);
/* Starts a server on cfg in a forked child process (the one a test kills with SIGKILL:
 * nothing of it is shut down cleanly) and sets port to its port. Returns the child's pid;
 * the child serves until it is killed. */
pid_t test_server_fork(const server_config *cfg);

/* Runs tests/browser/dashboard.sh (with BROWSER_SCRIPT=script unless script is NULL: the
 * dashboard's own walk) in headless Chromium against $AEROTETHER_BIN or build/aerotether.
 * Skips the test when Chromium or the binary is missing, or Chromium cannot start (exit
 * 77); else asserts exit 0. */
void test_browser(const char *script);

/* A balloon on one tether of elements elements, 100 m, in a 5 m/s power-law wind, named
 * name; sim_extra is appended to the "simulation" object (e.g. ",\"initial\":\"as_given\"",
 * "" for the defaults). */
char *test_tether(const char *name, int elements, double duration_s, double output_dt_s,
                  const char *sim_extra);

/* ---- HTTP client ---------------------------------------------------------------------- */

typedef struct resp {
  long code;
  char *body;
  size_t len;
  char *headers;
  size_t hlen;
  double seconds;
  int timed_out; /* the client's timeout ended the transfer (a stream still open) */
} resp;

void resp_free(resp *r);
int resp_header(const resp *r, const char *name, char *out, size_t len);
double now_s(void);
resp http(const char *method, const char *path, const char *body, size_t blen,
          const char *const *hdrs, double timeout_s);
resp get(const char *path);
resp post(const char *path, const char *body);
cJSON *json(const resp *r);
const char *jstr(const cJSON *o, const char *key);
void submit(const char *body, char id[64]);
char *status_of(const char *id);
double wait_status(const char *id, const char *want, double timeout_s);
/* Polls GET /v1/batches/{id} until its status is no longer "running"; returns the seconds
 * waited, or -1 after timeout_s. */
double wait_batch(const char *id, double timeout_s);
extern int port;       /* port of the server under test, set by the fixture */
extern cJSON *openapi; /* api/openapi.json, loaded by the test */
/* Loads api/openapi.json into openapi; 0, or -1 with a message naming the test. */
int load_openapi(const char *test);
int check_schema(const cJSON *schema, const cJSON *v, const char *path);
void assert_schema(const resp *r, const char *name);

#endif
