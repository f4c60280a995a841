/* tests/test_http_hardening.c - the service against misbehaving clients (issue 13): slow
 * clients (slowloris) on several loopback addresses, per-request deadlines, and the
 * health probes that must keep answering meanwhile. The real server in-process on a
 * free port; raw sockets bound to 127.0.0.2..6 (all loopback) play the attackers. */
#define _DEFAULT_SOURCE /* mkdtemp */
#include "tests/support.h"

#include <arpa/inet.h>
#include <curl/curl.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "server/serve.h"
#include "server/utf8.h"
#include "tests/http_client.h"

/* The server of each test starts in the test (test_server_start: its own limits); the
 * fixture only holds it. */
typedef struct fixture {
  test_server *t;
} fixture;

static server_config base_config(void) {
  return test_server_config();
}

static void start(fixture *f, const server_config *cfg) {
  f->t = test_server_start("harden", cfg);
}

static int setup(void **state) {
  *state = calloc(1, sizeof(fixture));
  return 0;
}

static int teardown(void **state) {
  fixture *f = *state;
  test_server_stop(f->t);
  free(f);
  return 0;
}

/* ---- slow clients ---------------------------------------------------------------- */

/* A TCP connection from 127.0.0.<host> to the server, non-blocking, that has sent head.
 * Returns the socket, or -1 if the server refused or closed it at once. */
static int slow_open(int host, const char *head) {
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  assert_true(fd >= 0);
  struct sockaddr_in a = {.sin_family = AF_INET};
  a.sin_addr.s_addr = htonl(0x7f000000u | (unsigned)host);
  assert_int_equal(bind(fd, (struct sockaddr *)&a, sizeof a), 0);
  struct sockaddr_in to = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, (struct sockaddr *)&to, sizeof to) != 0 ||
      send(fd, head, strlen(head), MSG_NOSIGNAL) != (ssize_t)strlen(head)) {
    close(fd);
    return -1;
  }
  fcntl(fd, F_SETFL, O_NONBLOCK);
  return fd;
}

/* 1 if the server has closed fd (EOF or reset), 0 if it is still open. */
static int closed_by_server(int fd) {
  char b[512];
  for (;;) {
    ssize_t n = recv(fd, b, sizeof b, 0);
    if (n == 0) return 1;
    if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK ? 0 : 1;
  }
}

/* One more byte from every still-open slow client; returns how many are still open. */
static int trickle(int *fd, int n) {
  int open = 0;
  for (int i = 0; i < n; i++) {
    if (fd[i] < 0) continue;
    if (closed_by_server(fd[i]) || send(fd[i], "a", 1, MSG_NOSIGNAL) != 1) {
      close(fd[i]);
      fd[i] = -1;
      continue;
    }
    open++;
  }
  return open;
}

typedef struct probes {
  int sent, answered; /* answered: 200 within 1 s */
  double worst_s;
} probes;

static void probe(probes *p) {
  resp r = http("GET", "/healthz", NULL, 0, NULL, 2);
  p->sent++;
  if (r.code == 200 && r.seconds < 1.0) p->answered++;
  if (r.seconds > p->worst_s) p->worst_s = r.seconds;
  resp_free(&r);
}

/* 70 slow clients from five addresses against a 64-connection server (no per-address
 * limit): before, they held every connection until the idle timeout (60 s, reset by
 * every byte) and /healthz was refused; now the oldest slow ones are closed once the
 * open connections pass 64 - headroom, and the probes get through. Uses only the limits
 * the server always had, with its default deadlines. */
static void test_slowloris_keeps_health(void **state) {
  fixture *f = *state;
  server_config cfg = base_config();
  cfg.max_connections = 64;
  cfg.max_per_ip = 0;
  start(f, &cfg);
  enum { SLOW = 70 };
  int fd[SLOW];
  int opened = 0;
  for (int i = 0; i < SLOW; i++) {
    fd[i] = slow_open(2 + i % 5, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ");
    opened += fd[i] >= 0;
  }
  probes p = {0};
  double t0 = now_s();
  int open = 0;
  while (now_s() - t0 < 4.0) { /* 4 s of attack: a byte per client every 0.2 s */
    open = trickle(fd, SLOW);
    probe(&p);
    usleep(200000);
  }
  print_message("      %d slow clients connected, %d still open after 4 s; /healthz answered "
                "%d/%d probes within 1 s (worst %.3f s)\n",
                opened, open, p.answered, p.sent, p.worst_s);
  for (int i = 0; i < SLOW; i++)
    if (fd[i] >= 0) close(fd[i]);
  /* the first second is the grace before slow clients are dropped */
  assert_true(p.answered >= p.sent - 6);
  assert_true(open <= 64);
}

/* Per-request deadlines: headers trickled past headers_timeout_s and a body trickled past
 * body_timeout_s are cut; a per-address limit refuses the connections over it. */
static void test_request_deadlines_and_per_ip(void **state) {
  fixture *f = *state;
  server_config cfg = base_config();
  cfg.headers_timeout_s = 1.0;
  cfg.body_timeout_s = 2.0;
  cfg.max_per_ip = 8;
  start(f, &cfg);
  enum { N = 8 };
  int hdr[N], body[2];
  double t_hdr = now_s();
  for (int i = 0; i < N; i++)
    hdr[i] = slow_open(2, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ");
  /* the ninth from the same address is over its limit; another address is not */
  int extra = slow_open(2, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  usleep(300000);
  assert_true(extra < 0 || closed_by_server(extra));
  if (extra >= 0) close(extra);
  for (int i = 0; i < 2; i++)
    body[i] = slow_open(3, "POST /v1/validate HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                           "Content-Type: application/json\r\nContent-Length: 1000\r\n\r\n{");
  double t0 = now_s(), hdr_gone = -1, body_gone = -1;
  while (now_s() - t0 < 6.0 && (hdr_gone < 0 || body_gone < 0)) {
    if (hdr_gone < 0 && trickle(hdr, N) == 0) hdr_gone = now_s() - t_hdr;
    if (body_gone < 0 && trickle(body, 2) == 0) body_gone = now_s() - t0;
    usleep(100000);
  }
  print_message("      trickled headers cut after %.2f s (deadline 1 s), trickled body after "
                "%.2f s (deadline 2 s)\n",
                hdr_gone, body_gone);
  assert_true(hdr_gone >= 0.9 && hdr_gone < 2.5);
  assert_true(body_gone >= 1.9 && body_gone < 3.5);
  resp r = get("/metrics");
  assert_int_equal(r.code, 200);
  assert_non_null(strstr(r.body, "cut_total{reason=\"headers_deadline\"} 8\n"));
  assert_non_null(strstr(r.body, "cut_total{reason=\"body_deadline\"} 2\n"));
  resp_free(&r);
}

/* ---- writes closed by default ------------------------------------------------------ */

static const char small_scenario[] =
    "{\"name\":\"w\",\"points\":[{\"name\":\"a\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
    "{\"name\":\"b\",\"kind\":\"free\",\"position_m\":[5,0,99],\"mass_kg\":20,"
    "\"body\":{\"diameter_m\":3,\"drag\":\"sphere_reynolds\",\"net_buoyancy_N\":800}}],"
    "\"lines\":[{\"name\":\"t\",\"from\":\"a\",\"to\":\"b\",\"length_m\":100,\"elements\":4,"
    "\"material\":{\"diameter_m\":0.0185,\"youngs_modulus_Pa\":3.74e10,\"density_kg_m3\":840,"
    "\"cd_normal\":1.2,\"damping_ratio\":0.017}}],"
    "\"simulation\":{\"duration_s\":0.2,\"dt_s\":0.001,\"output_dt_s\":0.1,\"integrator\":\"rk4\","
    "\"initial\":\"as_given\"}}";

static long code_of(const char *method, const char *path, const char *body,
                    const char *const *hdrs) {
  resp r = http(method, path, body, body ? strlen(body) : 0, hdrs, 30);
  long c = r.code;
  if (c >= 400) print_message("      %s %s -> %ld %s\n", method, path, c, r.body);
  resp_free(&r);
  return c;
}

/* A non-loopback bind needs a token; a loopback bind answers only loopback Host names
 * (DNS rebinding); cross-origin and non-JSON writes are refused (CSRF). */
static void test_writes_closed_by_default(void **state) {
  fixture *f = *state;
  server_config cfg = base_config();
  start(f, &cfg);
  cfg.bind = "0.0.0.0";
  char refused[] = "/tmp/aerotether-harden-bind-XXXXXX";
  assert_non_null(mkdtemp(refused));
  cfg.data_dir = refused;
  server *s = NULL;
  char err[256] = "";
  assert_int_not_equal(server_start(&cfg, &s, err, sizeof err), 0);
  print_message("      --bind 0.0.0.0 without a token: %s\n", err);
  assert_non_null(strstr(err, "--token-file"));
  char cmd[96];
  snprintf(cmd, sizeof cmd, "rm -rf %s", refused);
  if (system(cmd) != 0) print_error("could not remove %s\n", refused);
  char h_local[64];
  snprintf(h_local, sizeof h_local, "Host: localhost:%d", port);
  const char *rebind[] = {"Host: evil.example:8080", NULL};
  const char *local[] = {h_local, NULL};
  assert_int_equal(code_of("GET", "/v1/runs", NULL, rebind), 421);
  assert_int_equal(code_of("GET", "/v1/runs", NULL, local), 200);
  const char *text[] = {"Content-Type: text/plain", NULL};
  const char *form[] = {"Content-Type: application/x-www-form-urlencoded", NULL};
  assert_int_equal(code_of("POST", "/v1/runs", small_scenario, text), 415);
  assert_int_equal(code_of("POST", "/v1/validate", small_scenario, form), 415);
  const char *evil[] = {"Origin: https://evil.example", NULL};
  assert_int_equal(code_of("POST", "/v1/runs", small_scenario, evil), 403);
  char same[96];
  snprintf(same, sizeof same, "Origin: http://127.0.0.1:%d", port);
  const char *same_origin[] = {same, NULL};
  assert_int_equal(code_of("POST", "/v1/validate", small_scenario, same_origin), 200);
  resp r = post("/v1/runs", small_scenario); /* curl-like: no Origin, JSON */
  assert_int_equal(r.code, 202);
  cJSON *o = cJSON_ParseWithLength(r.body, r.len);
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s:cancel",
           cJSON_GetStringValue(cJSON_GetObjectItem(o, "id")));
  cJSON_Delete(o);
  resp_free(&r);
  assert_int_equal(code_of("POST", path, NULL, evil), 403); /* a bodyless cross-site cancel */
}

/* With a token and --auth read,write, reads need it too, except /healthz and /readyz; on
 * a non-loopback bind, --allowed-hosts names the Host headers served. */
static void test_auth_reads_and_allowed_hosts(void **state) {
  fixture *f = *state;
  server_config cfg = base_config();
  cfg.bind = "0.0.0.0"; /* all interfaces, briefly: every request of the test is loopback */
  cfg.token = "t0ken";
  cfg.auth_reads = 1;
  cfg.allowed_hosts = "aero.example, other.example:8443";
  start(f, &cfg);
  const char *tok[] = {"Authorization: Bearer t0ken", NULL};
  assert_int_equal(code_of("GET", "/v1/runs", NULL, NULL), 401);
  assert_int_equal(code_of("GET", "/metrics", NULL, NULL), 401);
  assert_int_equal(code_of("GET", "/v1/runs", NULL, tok), 200);
  assert_int_equal(code_of("GET", "/healthz", NULL, NULL), 200);
  assert_int_equal(code_of("GET", "/readyz", NULL, NULL), 200);
  const char *named[] = {"Authorization: Bearer t0ken", "Host: aero.example:8080", NULL};
  const char *port_ok[] = {"Authorization: Bearer t0ken", "Host: other.example:8443", NULL};
  const char *port_bad[] = {"Authorization: Bearer t0ken", "Host: other.example:9999", NULL};
  const char *unnamed[] = {"Authorization: Bearer t0ken", "Host: evil.example", NULL};
  assert_int_equal(code_of("GET", "/v1/runs", NULL, named), 200);
  assert_int_equal(code_of("GET", "/v1/runs", NULL, port_ok), 200);
  assert_int_equal(code_of("GET", "/v1/runs", NULL, port_bad), 421);
  assert_int_equal(code_of("GET", "/v1/runs", NULL, unnamed), 421);
}

/* ---- bodies: UTF-8, size, values --------------------------------------------------- */

/* The small scenario with its name replaced by name (raw bytes). */
static char *named_scenario(const char *name) {
  const char *at = strstr(small_scenario, "\"w\"");
  size_t n = strlen(small_scenario) + strlen(name) + 8;
  char *t = malloc(n);
  snprintf(t, n, "%.*s\"%s\"%s", (int)(at - small_scenario), small_scenario, name, at + 3);
  return t;
}

static int valid_utf8(const resp *r) {
  return utf8_valid_prefix(r->body, r->len) == r->len;
}

/* Invalid UTF-8 is refused with its byte offset; names and messages are cut on character
 * boundaries (before, a \xff name was stored and echoed, and long messages ended in half a
 * character: strict JSON clients of GET /v1/runs broke). */
static void test_utf8(void **state) {
  fixture *f = *state;
  server_config cfg = base_config();
  start(f, &cfg);
  char *bad = named_scenario("caf\xc3\xa9-\xff\xfe");
  size_t off = (size_t)(strstr(bad, "\xff") - bad);
  char want[64];
  snprintf(want, sizeof want, "at byte %zu", off);
  const char *routes[] = {"/v1/validate", "/v1/runs"};
  for (int i = 0; i < 2; i++) {
    resp r = post(routes[i], bad);
    print_message("      %s: %ld %s\n", routes[i], r.code, r.body);
    assert_int_equal(r.code, 400);
    assert_non_null(strstr(r.body, "invalid-utf8"));
    assert_non_null(strstr(r.body, want));
    resp_free(&r);
  }
  free(bad);
  /* an overlong form and a surrogate are not UTF-8 either */
  const char *bad2[] = {"\xc0\xaf", "\xed\xa0\x80", "\xf4\x90\x80\x80"};
  for (int i = 0; i < 3; i++) {
    char *t = named_scenario(bad2[i]);
    resp r = post("/v1/validate", t);
    assert_int_equal(r.code, 400);
    resp_free(&r);
    free(t);
  }
  /* a long name of 2-byte characters: stored cut on a character boundary */
  char name[601];
  for (int i = 0; i < 300; i++)
    memcpy(name + 2 * i, "\xc3\xa9", 2);
  name[600] = 0;
  char *t = named_scenario(name);
  resp r = post("/v1/runs", t);
  free(t);
  if (r.code == 202) {
    resp_free(&r);
    r = get("/v1/runs");
    assert_int_equal(r.code, 200);
    assert_true(valid_utf8(&r));
  }
  resp_free(&r);
  /* an unknown key of 300 2-byte characters (after 0 or 1 ASCII byte, so that the cut
   * falls inside a character once): its message is cut, and still UTF-8 */
  for (int shift = 0; shift < 2; shift++) {
    size_t cap = strlen(small_scenario) + 700;
    char *key = malloc(cap);
    snprintf(key, cap, "{\"%s%s\":1,%s", shift ? "a" : "", name, small_scenario + 1);
    r = post("/v1/validate", key);
    assert_int_equal(r.code, 400);
    assert_true(valid_utf8(&r));
    cJSON *o = cJSON_ParseWithLength(r.body, r.len);
    assert_non_null(o);
    cJSON_Delete(o);
    resp_free(&r);
    free(key);
  }
}

/* The synchronous routes take smaller bodies than a run submission, and a body with more
 * JSON values than --max-json-values is refused before a tree is built. */
static void test_body_limits(void **state) {
  fixture *f = *state;
  server_config cfg = base_config();
  cfg.max_json_values = 10000;
  start(f, &cfg);
  size_t n = (size_t)1536 * 1024; /* 1.5 MiB: over --max-sync-body, under --max-body */
  char *big = malloc(n + 1);
  memset(big, ' ', n);
  memcpy(big, small_scenario, strlen(small_scenario));
  big[n] = 0;
  assert_int_equal(code_of("POST", "/v1/validate", big, NULL), 413);
  assert_int_equal(code_of("POST", "/v1/stability", big, NULL), 413);
  long runs = code_of("POST", "/v1/runs", big, NULL);
  assert_true(runs == 202 || runs == 400); /* under the run limit: parsed */
  free(big);
  /* 20000 numbers in 40 kB: refused by count, not by size */
  size_t m = 40100;
  char *many = malloc(m);
  size_t k = (size_t)snprintf(many, m, "{\"pad\":[0");
  for (int i = 0; i < 20000; i++)
    k += (size_t)snprintf(many + k, m - k, ",0");
  snprintf(many + k, m - k, "]}");
  resp r = post("/v1/runs", many);
  print_message("      %zu bytes, 20001 numbers: %ld %s\n", strlen(many), r.code, r.body);
  assert_int_equal(r.code, 413);
  assert_non_null(strstr(r.body, "too-many-values"));
  resp_free(&r);
  free(many);
}

/* ---- libmicrohttpd's own errors ------------------------------------------------------ */

/* Sends req on a new connection and returns what came back (at most cap - 1 bytes). */
static size_t raw_exchange(const char *req, size_t len, char *out, size_t cap) {
  int fd = slow_open(1, "");
  assert_true(fd >= 0);
  int fl = fcntl(fd, F_GETFL);
  fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
  struct timeval tv = {5, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  size_t off = 0;
  while (off < len) {
    ssize_t k = send(fd, req + off, len - off, MSG_NOSIGNAL);
    if (k <= 0) break;
    off += (size_t)k;
  }
  size_t n = 0;
  for (ssize_t k; n + 1 < cap && (k = recv(fd, out + n, cap - 1 - n, 0)) > 0;)
    n += (size_t)k;
  out[n] = 0;
  close(fd);
  return n;
}

/* A too long request target and a too large header section are answered problem+json
 * (before: libmicrohttpd's HTML page); a chunked body over the limit gets its 413
 * problem+json as it passes the limit, while the client is still sending (server/http.c
 * write_refusal). */
static void test_protocol_errors_problem_json(void **state) {
  fixture *f = *state;
  server_config cfg = base_config();
  start(f, &cfg);
  size_t cap = 65536;
  char *req = malloc(cap), *out = malloc(cap);
  int k = snprintf(req, cap, "GET /v1/runs?x=");
  memset(req + k, 'a', 10000);
  snprintf(req + k + 10000, cap - (size_t)k - 10000, " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  raw_exchange(req, strlen(req), out, cap);
  print_message("      10 kB target: %.60s...\n", out);
  assert_non_null(strstr(out, "HTTP/1.1 414"));
  assert_non_null(strstr(out, "application/problem+json"));
  assert_non_null(strstr(out, "uri-too-long"));
  k = snprintf(req, cap, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: ");
  memset(req + k, 'b', 20000);
  snprintf(req + k + 20000, cap - (size_t)k - 20000, "\r\n\r\n");
  raw_exchange(req, strlen(req), out, cap);
  print_message("      20 kB header: %.60s...\n", out);
  assert_non_null(strstr(out, "HTTP/1.1 431"));
  assert_non_null(strstr(out, "headers-too-large"));
  /* 32 MiB chunked to /v1/validate (limit 1 MiB), read while sent as curl does: the 413
   * problem+json comes as the body passes the limit (before: nothing came back; the
   * server read 1 MiB more, then closed) */
  int fd = slow_open(1, "POST /v1/validate HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                        "Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n");
  assert_true(fd >= 0);
  size_t chunk = 65536, sent = 0, total = (size_t)32 << 20, got = 0;
  char *buf = malloc(chunk + 32);
  int h = snprintf(buf, 32, "%zx\r\n", chunk);
  memset(buf + h, ' ', chunk);
  memcpy(buf + h + chunk, "\r\n", 2);
  double t0 = now_s();
  size_t off = 0, len = (size_t)h + chunk + 2;
  int eof = 0;
  while (sent < total && now_s() - t0 < 20 && !eof) {
    struct pollfd pfd = {.fd = fd, .events = POLLIN | POLLOUT};
    if (poll(&pfd, 1, 1000) <= 0) continue;
    if (pfd.revents & (POLLIN | POLLHUP | POLLERR)) {
      ssize_t rk = recv(fd, out + got, cap - 1 - got, 0);
      if (rk <= 0)
        eof = 1;
      else
        got += (size_t)rk;
      out[got] = 0;
      if (strstr(out, "\r\n\r\n") && strstr(out, "}")) break; /* the whole answer */
      continue;
    }
    if (pfd.revents & POLLOUT) {
      ssize_t w = send(fd, buf + off, len - off, MSG_NOSIGNAL);
      if (w <= 0) break;
      off += (size_t)w;
      if (off == len) {
        off = 0;
        sent += chunk;
      }
    }
  }
  double dt = now_s() - t0;
  close(fd);
  print_message("      chunked 32 MiB upload: answered after %.1f MiB were sent (%.2f s): %.40s\n",
                (double)sent / 1048576.0, dt, out);
  assert_non_null(strstr(out, "HTTP/1.1 413"));
  assert_non_null(strstr(out, "application/problem+json"));
  assert_non_null(strstr(out, "body-too-large"));
  assert_true(sent < total / 2);
  resp r = get("/metrics");
  assert_non_null(strstr(r.body, "type=\"body-too-large\"} 1"));
  resp_free(&r);
  free(buf);
  free(req);
  free(out);
}

int main(void) {
  curl_global_init(CURL_GLOBAL_DEFAULT);
  signal(SIGPIPE, SIG_IGN);
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup_teardown(test_slowloris_keeps_health, setup, teardown),
      cmocka_unit_test_setup_teardown(test_request_deadlines_and_per_ip, setup, teardown),
      cmocka_unit_test_setup_teardown(test_writes_closed_by_default, setup, teardown),
      cmocka_unit_test_setup_teardown(test_auth_reads_and_allowed_hosts, setup, teardown),
      cmocka_unit_test_setup_teardown(test_utf8, setup, teardown),
      cmocka_unit_test_setup_teardown(test_body_limits, setup, teardown),
      cmocka_unit_test_setup_teardown(test_protocol_errors_problem_json, setup, teardown),
  };
  int rc = cmocka_run_group_tests(tests, NULL, NULL);
  curl_global_cleanup();
  return rc;
}
