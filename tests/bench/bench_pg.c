/* tests/bench/bench_pg.c - the shared PostgreSQL store against the embedded SQLite store
 * (issue 18's performance figures). Starts its own PostgreSQL (tests/pgtest.c) and replicas
 * of the aerotether binary ($AEROTETHER_BIN) as separate processes on loopback.
 *
 *   1. claim cost: store_claim + the final transition on one connection (us per run), and
 *      runs claimed per second by 3 replicas x 2 workers on short runs;
 *   2. submission -> first progress event (SSE), p50 / p99, PostgreSQL vs SQLite, one
 *      replica each, interleaved;
 *   3. GET /v1/runs/{id} p99 with 200 concurrent clients, PostgreSQL vs SQLite, interleaved;
 *   4. a 60-run grid on 1 replica vs 2 replicas (2 workers each) on the same PostgreSQL.
 * Every comparison is measured in this one invocation; the load average is printed.
 */
#define _DEFAULT_SOURCE /* mkdtemp, usleep */
#include <curl/curl.h>
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "server/store.h"
#include "tests/http_client.h"
#include "tests/pgtest.h"
#include "tests/support.h"

typedef struct rep {
  pid_t pid;
  int port;
  char dir[64];
} rep;

static pgtest pg;

/* store: a PostgreSQL URL or NULL (SQLite in the replica's directory). */
static int rep_start(rep *r, const char *store_url, const char *name) {
  const char *bin = getenv("AEROTETHER_BIN");
  if (!bin) bin = "build/aerotether";
  snprintf(r->dir, sizeof r->dir, "/tmp/aerotether-bench-XXXXXX");
  if (!mkdtemp(r->dir)) return -1;
  r->port = pgtest_free_port();
  char portstr[16];
  snprintf(portstr, sizeof portstr, "%d", r->port);
  r->pid = fork();
  if (r->pid == 0) {
    int fd = open("/dev/null", O_WRONLY);
    dup2(fd, 1);
    dup2(fd, 2);
    if (store_url)
      execl(bin, bin, "serve", "--port", portstr, "--store", store_url, "--data", r->dir,
            "--replica-id", name, "--workers", "2", "--queue", "100000", "--max-per-ip", "0",
            "--max-connections", "4096", "--http-threads", "4", "--log-level", "error",
            (char *)NULL);
    else
      execl(bin, bin, "serve", "--port", portstr, "--data", r->dir, "--workers", "2", "--queue",
            "100000", "--max-per-ip", "0", "--max-connections", "4096", "--http-threads", "4",
            "--log-level", "error", (char *)NULL);
    _exit(127);
  }
  double t0 = now_s();
  for (;;) {
    port = r->port;
    resp q = get("/readyz");
    long c = q.code;
    resp_free(&q);
    if (c == 200) return 0;
    if (now_s() - t0 > 20) return -1;
    usleep(50000);
  }
}

static void rep_stop(rep *r) {
  if (r->pid > 0) {
    kill(r->pid, SIGTERM);
    waitpid(r->pid, NULL, 0);
  }
  char cmd[128];
  snprintf(cmd, sizeof cmd, "rm -rf %s", r->dir);
  if (system(cmd) != 0) fprintf(stderr, "cannot remove %s\n", r->dir);
  r->pid = 0;
}

static void reset_db(void) {
  char cmd[600];
  snprintf(cmd, sizeof cmd,
           "PGOPTIONS='-c client_min_messages=warning' psql -X -q '%s' -c 'DROP SCHEMA public "
           "CASCADE; CREATE SCHEMA public' >/dev/null",
           pg.url);
  if (system(cmd) != 0) fprintf(stderr, "reset failed\n");
}

static char *scenario(double duration_s) {
  static const char fmt[] =
      "{\"name\":\"bench\",\"points\":["
      "{\"name\":\"anchor\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
      "{\"name\":\"balloon\",\"kind\":\"free\",\"position_m\":[10,0,99],\"mass_kg\":20,"
      "\"body\":{\"diameter_m\":3,\"drag\":\"sphere_reynolds\",\"net_buoyancy_N\":800}}],"
      "\"lines\":[{\"name\":\"tether\",\"from\":\"anchor\",\"to\":\"balloon\",\"length_m\":100,"
      "\"elements\":5,\"material\":{\"diameter_m\":0.0185,\"youngs_modulus_Pa\":3.74e10,"
      "\"density_kg_m3\":840,\"cd_normal\":1.2,\"damping_ratio\":0.017}}],"
      "\"environment\":{\"wind\":{\"profile\":\"power\",\"speed_m_s\":5,"
      "\"reference_height_m\":100,\"exponent\":0.19,\"direction_deg\":0}},"
      "\"simulation\":{\"duration_s\":%g,\"dt_s\":0.001,\"output_dt_s\":0.05,"
      "\"integrator\":\"rk4\",\"initial\":\"as_given\"}}";
  char *s = malloc(sizeof fmt + 64);
  snprintf(s, sizeof fmt + 64, fmt, duration_s);
  return s;
}

static double pct(double *v, int n, double p) {
  support_sort(v, n);
  int i = (int)(p * (n - 1) + 0.5);
  return v[i < 0 ? 0 : i >= n ? n - 1 : i];
}

static int submit_at(int p, const char *body, char id[64]) {
  port = p;
  resp q = post("/v1/runs", body);
  int ok = q.code == 202;
  if (ok) {
    cJSON *o = json(&q);
    snprintf(id, 64, "%s", jstr(o, "id"));
    cJSON_Delete(o);
  }
  resp_free(&q);
  return ok ? 0 : -1;
}

/* Waits until every run of ids is terminal (asked through port p). */
static void wait_done(int p, char (*ids)[64], int n) {
  for (int i = 0; i < n; i++) {
    port = p;
    char *st;
    while ((st = status_of(ids[i])) && (strcmp(st, "queued") == 0 || strcmp(st, "running") == 0)) {
      free(st);
      usleep(20000);
    }
    free(st);
  }
}

/* ---- 1. claims ------------------------------------------------------------------- */

static void bench_claims(void) {
  printf("\n1. claims (PostgreSQL)\n");
  reset_db();
  store *st = NULL;
  char err[256];
  if (store_open(&store_pg_type, pg.url, &st, err, sizeof err)) {
    printf("   cannot open: %s\n", err);
    return;
  }
  enum { N = 2000 };
  for (int i = 0; i < N; i++) {
    store_run r;
    memset(&r, 0, sizeof r);
    snprintf(r.id, sizeof r.id, "%032x", i);
    r.state = RUN_QUEUED;
    r.scenario = (char *)(uintptr_t) "{}";
    r.priority = i % 3;
    store_insert(st, &r, "queued", "{}");
  }
  double t0 = now_s();
  int n = 0;
  store_run r;
  while (store_claim(st, "bench", "bench/1", 1, 30, &r) == STORE_OK) {
    store_transition_fenced(st, r.id, RUN_RUNNING, RUN_SUCCEEDED, 2, "{}", NULL, "succeeded", "{}",
                            r.lease_token);
    store_run_clear(&r);
    n++;
  }
  double dt = now_s() - t0;
  printf("   one connection: %d claims + final transitions in %.2f s: %.0f us per run "
         "(%.0f runs/s)\n",
         n, dt, 1e6 * dt / n, n / dt);
  /* what a running run costs the database: a progress write (lease renewal + event) */
  store_run x;
  memset(&x, 0, sizeof x);
  snprintf(x.id, sizeof x.id, "%032x", N + 1);
  x.state = RUN_QUEUED;
  x.scenario = (char *)(uintptr_t) "{}";
  store_insert(st, &x, "queued", "{}");
  store_claim(st, "bench", "bench/1", 1, 30, &r);
  long long tok = r.lease_token;
  store_run_clear(&r);
  enum { W = 2000 };
  t0 = now_s();
  for (int i = 0; i < W; i++) {
    store_renew(st, x.id, tok, 2, 30, i / (double)W, i, NULL);
    store_append_event_fenced(st, x.id, "progress", "{\"fraction\":0.5,\"t_s\":1}", tok, NULL);
  }
  dt = now_s() - t0;
  printf("   one connection: %d progress writes (renewal + event) in %.2f s: %.0f us each\n", W, dt,
         1e6 * dt / W);
  store_close(st);

  reset_db();
  rep reps[3];
  for (int i = 0; i < 3; i++) {
    char name[8];
    snprintf(name, sizeof name, "r%d", i + 1);
    if (rep_start(&reps[i], pg.url, name)) printf("   replica %d did not start\n", i);
  }
  enum { RUNS = 150 };
  char *body = scenario(0.2);
  char(*ids)[64] = calloc(RUNS, sizeof *ids);
  t0 = now_s();
  for (int i = 0; i < RUNS; i++)
    submit_at(reps[i % 3].port, body, ids[i]);
  double t_sub = now_s() - t0;
  wait_done(reps[0].port, ids, RUNS);
  dt = now_s() - t0;
  printf("   3 replicas x 2 workers, %d runs of 0.2 s simulated: %.2f s (submitted in %.2f s): "
         "%.1f runs/s; load %s\n",
         RUNS, dt, t_sub, RUNS / dt, support_loadavg());
  for (int i = 0; i < 3; i++)
    rep_stop(&reps[i]);
  free(ids);
  free(body);
}

/* ---- 2. submission -> first progress ------------------------------------------- */

typedef struct first_prog {
  double t0, t_first;
  char buf[8192];
  size_t len;
} first_prog;

static size_t fp_sink(char *p, size_t sz, size_t nm, void *u) {
  first_prog *f = u;
  size_t n = sz * nm;
  size_t room = sizeof f->buf - 1 - f->len;
  memcpy(f->buf + f->len, p, n < room ? n : room);
  f->len += n < room ? n : room;
  f->buf[f->len] = 0;
  if (strstr(f->buf, "event: progress")) {
    f->t_first = now_s();
    return 0; /* abort the transfer */
  }
  return n;
}

static double first_progress(int p, const char *body) {
  first_prog f = {0};
  f.t0 = now_s();
  char id[64];
  if (submit_at(p, body, id)) return -1;
  CURL *c = curl_easy_init();
  char url[256];
  snprintf(url, sizeof url, "http://127.0.0.1:%d/v1/runs/%s/events", p, id);
  curl_easy_setopt(c, CURLOPT_URL, url);
  curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, fp_sink);
  curl_easy_setopt(c, CURLOPT_WRITEDATA, &f);
  curl_easy_setopt(c, CURLOPT_TIMEOUT_MS, 30000L);
  curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
  curl_easy_perform(c);
  curl_easy_cleanup(c);
  char ids[1][64];
  snprintf(ids[0], 64, "%s", id);
  wait_done(p, ids, 1);
  return f.t_first > 0 ? f.t_first - f.t0 : -1;
}

/* ---- 3. status p99 at 200 clients ------------------------------------------------ */

typedef struct poller_arg {
  int port;
  const char *id;
  double until;
  double lat[4096];
  int n;
} poller_arg;

static size_t discard(char *p, size_t sz, size_t nm, void *u) {
  (void)p;
  (void)u;
  return sz * nm;
}

static void *status_client(void *arg) {
  poller_arg *a = arg;
  CURL *c = curl_easy_init();
  char url[256];
  snprintf(url, sizeof url, "http://127.0.0.1:%d/v1/runs/%s", a->port, a->id);
  curl_easy_setopt(c, CURLOPT_URL, url);
  curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, discard);
  curl_easy_setopt(c, CURLOPT_TIMEOUT_MS, 10000L);
  curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
  while (now_s() < a->until && a->n < 4096) {
    double t0 = now_s();
    if (curl_easy_perform(c) == CURLE_OK) a->lat[a->n++] = now_s() - t0;
  }
  curl_easy_cleanup(c);
  return NULL;
}

static void status_p99(int p, const char *id, double secs, double *p50, double *p99, double *rps) {
  enum { CLIENTS = 200 };
  poller_arg *a = calloc(CLIENTS, sizeof *a);
  pthread_t th[CLIENTS];
  double until = now_s() + secs;
  for (int i = 0; i < CLIENTS; i++) {
    a[i].port = p;
    a[i].id = id;
    a[i].until = until;
    pthread_create(&th[i], NULL, status_client, &a[i]);
  }
  int total = 0;
  for (int i = 0; i < CLIENTS; i++) {
    pthread_join(th[i], NULL);
    total += a[i].n;
  }
  double *all = malloc(sizeof *all * (size_t)(total ? total : 1));
  int k = 0;
  for (int i = 0; i < CLIENTS; i++)
    for (int j = 0; j < a[i].n; j++)
      all[k++] = a[i].lat[j];
  *p50 = total ? pct(all, total, 0.5) : -1;
  *p99 = total ? pct(all, total, 0.99) : -1;
  *rps = total / secs;
  free(all);
  free(a);
}

static void bench_latency(void) {
  reset_db();
  rep pgr, sqr;
  if (rep_start(&pgr, pg.url, "pg") || rep_start(&sqr, NULL, NULL)) {
    printf("   replicas did not start\n");
    return;
  }
  char *body = scenario(1.0);
  enum { SAMPLES = 25 };
  double a[SAMPLES], b[SAMPLES];
  int na = 0, nb = 0;
  for (int i = 0; i < SAMPLES; i++) { /* interleaved */
    double x = first_progress(pgr.port, body);
    if (x >= 0) a[na++] = x;
    double y = first_progress(sqr.port, body);
    if (y >= 0) b[nb++] = y;
  }
  printf("\n2. submission -> first progress event (SSE), %d interleaved samples; load %s\n",
         SAMPLES, support_loadavg());
  double a50 = pct(a, na, 0.5), a99 = pct(a, na, 0.99), b50 = pct(b, nb, 0.5),
         b99 = pct(b, nb, 0.99);
  printf("   PostgreSQL: p50 %.1f ms, p99 %.1f ms, min %.1f ms (n %d)\n", 1e3 * a50, 1e3 * a99,
         1e3 * a[0], na);
  printf("   SQLite:     p50 %.1f ms, p99 %.1f ms, min %.1f ms (n %d)\n", 1e3 * b50, 1e3 * b99,
         1e3 * b[0], nb);
  printf("   ratio PG/SQLite: p50 %.2f, p99 %.2f\n", a50 / b50, a99 / b99);

  char ida[64], idb[64];
  submit_at(pgr.port, body, ida);
  submit_at(sqr.port, body, idb);
  char ids[1][64];
  snprintf(ids[0], 64, "%s", ida);
  wait_done(pgr.port, ids, 1);
  snprintf(ids[0], 64, "%s", idb);
  wait_done(sqr.port, ids, 1);
  printf("\n3. GET /v1/runs/{id} with 200 concurrent clients, 3 s each, interleaved x2\n");
  double pr[2][3], sr[2][3];
  for (int rep_i = 0; rep_i < 2; rep_i++) {
    status_p99(pgr.port, ida, 3, &pr[rep_i][0], &pr[rep_i][1], &pr[rep_i][2]);
    status_p99(sqr.port, idb, 3, &sr[rep_i][0], &sr[rep_i][1], &sr[rep_i][2]);
    printf("   round %d: PostgreSQL p50 %.1f ms p99 %.1f ms (%.0f req/s) | SQLite p50 %.1f ms "
           "p99 %.1f ms (%.0f req/s)\n",
           rep_i + 1, 1e3 * pr[rep_i][0], 1e3 * pr[rep_i][1], pr[rep_i][2], 1e3 * sr[rep_i][0],
           1e3 * sr[rep_i][1], sr[rep_i][2]);
  }
  double pbest = pr[0][1] < pr[1][1] ? pr[0][1] : pr[1][1];
  double sbest = sr[0][1] < sr[1][1] ? sr[0][1] : sr[1][1];
  printf("   p99 ratio PG/SQLite (best round of each): %.2f; load %s\n", pbest / sbest,
         support_loadavg());
  rep_stop(&pgr);
  rep_stop(&sqr);
  free(body);
}

/* ---- 4. a 60-run grid on 1 vs 2 replicas ---------------------------------------- */

static double grid(int replicas, const char *body) {
  reset_db();
  rep reps[2];
  for (int i = 0; i < replicas; i++) {
    char name[8];
    snprintf(name, sizeof name, "g%d", i + 1);
    if (rep_start(&reps[i], pg.url, name)) return -1;
  }
  enum { RUNS = 60 };
  char ids[RUNS][64];
  double t0 = now_s();
  for (int i = 0; i < RUNS; i++)
    submit_at(reps[i % replicas].port, body, ids[i]);
  wait_done(reps[0].port, ids, RUNS);
  double dt = now_s() - t0;
  for (int i = 0; i < replicas; i++)
    rep_stop(&reps[i]);
  return dt;
}

static void bench_grid(void) {
  char *body = scenario(40.0);
  double one[2], two[2];
  for (int k = 0; k < 2; k++) { /* interleaved */
    one[k] = grid(1, body);
    two[k] = grid(2, body);
  }
  double o = one[0] < one[1] ? one[0] : one[1], t = two[0] < two[1] ? two[0] : two[1];
  printf("\n4. 60-run grid (40 s simulated each), 2 workers per replica, best of 2 interleaved\n");
  printf("   1 replica: %.2f s (%.2f, %.2f); 2 replicas: %.2f s (%.2f, %.2f); speed-up %.2f on "
         "%ld cores; load %s\n",
         o, one[0], one[1], t, two[0], two[1], o / t, sysconf(_SC_NPROCESSORS_ONLN),
         support_loadavg());
  free(body);
}

int main(void) {
  signal(SIGPIPE, SIG_IGN);
  curl_global_init(CURL_GLOBAL_ALL);
  if (pgtest_start(&pg)) return 1;
  printf("bench_pg: PostgreSQL store vs SQLite (load %s)\n", support_loadavg());
  bench_claims();
  bench_latency();
  bench_grid();
  pgtest_stop(&pg);
  return 0;
}
