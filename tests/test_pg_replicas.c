/* tests/test_pg_replicas.c - several replicas of the service (separate processes of the
 * aerotether binary) on one PostgreSQL started by tests/pgtest.c: the shared queue, any
 * replica serving any run, kill -9 chaos, a fenced write of a replica paused past its lease,
 * and a database restart during runs.
 *
 * PG_CHAOS_RUNS / PG_CHAOS_KILLS (environment) make the chaos test heavier (make chaos-pg).
 */
#define _DEFAULT_SOURCE /* mkdtemp, usleep */
#include "tests/support.h"

#include <curl/curl.h>
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "tests/http_client.h"
#include "tests/pgtest.h"

enum { MAX_REPLICAS = 3 };

typedef struct replica {
  pid_t pid;
  int port;
  char dir[64];
  char name[8];
} replica;

static pgtest pg;
static replica reps[MAX_REPLICAS];
static int n_reps;
static const char *lease = "2";

static resp at(const replica *r, const char *method, const char *path, const char *body) {
  port = r->port;
  return http(method, path, body, body ? strlen(body) : 0, NULL, 30);
}

/* Starts (or restarts) replica r and waits until it is ready. */
static void rep_start(replica *r) {
  const char *bin = getenv("AEROTETHER_BIN");
  if (!bin) bin = "build/aerotether";
  char portstr[16];
  snprintf(portstr, sizeof portstr, "%d", r->port);
  pid_t pid = fork();
  assert_true(pid >= 0);
  if (pid == 0) {
    char log[128];
    snprintf(log, sizeof log, "%s.log", r->dir);
    int fd = open(log, O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
    }
    execl(bin, bin, "serve", "--port", portstr, "--store", pg.url, "--data", r->dir, "--replica-id",
          r->name, "--workers", "2", "--lease", lease, "--max-attempts", "50", "--heartbeat", "0.5",
          "--queue", "256", "--log-level", "warn", (char *)NULL);
    _exit(127);
  }
  r->pid = pid;
  double t0 = now_s();
  for (;;) {
    resp q = at(r, "GET", "/readyz", NULL);
    long code = q.code;
    resp_free(&q);
    if (code == 200) break;
    assert_true(now_s() - t0 < 20);
    usleep(50000);
  }
}

static void rep_kill(replica *r) {
  if (r->pid <= 0) return;
  kill(r->pid, SIGKILL);
  waitpid(r->pid, NULL, 0);
  r->pid = 0;
}

static void reps_up(int n) {
  n_reps = n;
  for (int i = 0; i < n; i++) {
    replica *r = &reps[i];
    memset(r, 0, sizeof *r);
    snprintf(r->dir, sizeof r->dir, "/tmp/aerotether-rep-XXXXXX");
    assert_non_null(mkdtemp(r->dir));
    snprintf(r->name, sizeof r->name, "r%d", i + 1);
    r->port = pgtest_free_port();
    rep_start(r);
  }
}

static void reps_down(void) {
  for (int i = 0; i < n_reps; i++) {
    replica *r = &reps[i];
    if (r->pid > 0) {
      kill(r->pid, SIGCONT);
      kill(r->pid, SIGTERM);
      waitpid(r->pid, NULL, 0);
      r->pid = 0;
    }
    char cmd[200];
    snprintf(cmd, sizeof cmd, "rm -rf %s %s.log", r->dir, r->dir);
    if (system(cmd) != 0) print_error("cannot remove %s\n", r->dir);
  }
  n_reps = 0;
}

/* A fresh database per test: drop and create "aerotether". */
static int setup(void **state) {
  (void)state;
  char cmd[600];
  snprintf(cmd, sizeof cmd,
           "PGOPTIONS='-c client_min_messages=warning' psql -X -q '%s' -c 'DROP SCHEMA public "
           "CASCADE; CREATE SCHEMA public' >/dev/null",
           pg.url);
  return system(cmd) == 0 ? 0 : -1;
}

/* A replica test_fenced_write paused (SIGSTOP) and has not resumed yet: a failed check on
 * the way must not leave it stopped (it holds its port and its directory). */
static pid_t frozen = -1;

static int teardown(void **state) {
  (void)state;
  if (frozen > 0) { /* SIGKILL ends a stopped process too; then reap it */
    kill(frozen, SIGKILL);
    kill(frozen, SIGCONT);
    waitpid(frozen, NULL, 0);
    frozen = -1;
  }
  reps_down();
  return 0;
}

static int group_setup(void **state) {
  (void)state;
  curl_global_init(CURL_GLOBAL_ALL);
  return pgtest_start(&pg);
}

static int group_teardown(void **state) {
  (void)state;
  pgtest_stop(&pg);
  return 0;
}

/* ---- scenarios and checks -------------------------------------------------------- */

/* A balloon on a 5-element tether; `duration_s` sets the cost (about 0.03 s of CPU per
 * simulated second), `wind` makes scenarios differ. */
static char *scenario(const char *name, double duration_s, double wind) {
  static const char fmt[] =
      "{\"name\":\"%s\",\"points\":["
      "{\"name\":\"anchor\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
      "{\"name\":\"balloon\",\"kind\":\"free\",\"position_m\":[10,0,99],\"mass_kg\":20,"
      "\"body\":{\"diameter_m\":3,\"drag\":\"sphere_reynolds\",\"net_buoyancy_N\":800}}],"
      "\"lines\":[{\"name\":\"tether\",\"from\":\"anchor\",\"to\":\"balloon\",\"length_m\":100,"
      "\"elements\":5,\"material\":{\"diameter_m\":0.0185,\"youngs_modulus_Pa\":3.74e10,"
      "\"density_kg_m3\":840,\"cd_normal\":1.2,\"damping_ratio\":0.017}}],"
      "\"environment\":{\"wind\":{\"profile\":\"power\",\"speed_m_s\":%g,"
      "\"reference_height_m\":100,\"exponent\":0.19,\"direction_deg\":0}},"
      "\"simulation\":{\"duration_s\":%g,\"dt_s\":0.001,\"output_dt_s\":0.05,"
      "\"integrator\":\"rk4\",\"initial\":\"as_given\"}}";
  size_t n = sizeof fmt + 256;
  char *s = malloc(n);
  snprintf(s, n, fmt, name, wind, duration_s);
  return s;
}

static void submit_to(const replica *r, const char *body, char id[64]) {
  resp q = at(r, "POST", "/v1/runs", body);
  if (q.code != 202) print_error("submit: %ld %s\n", q.code, q.body);
  assert_int_equal(q.code, 202);
  cJSON *o = json(&q);
  snprintf(id, 64, "%s", jstr(o, "id"));
  cJSON_Delete(o);
  resp_free(&q);
}

/* The run record through a live replica (any). */
static cJSON *run_record(const char *id) {
  for (int k = 0; k < 50; k++) {
    const replica *r = &reps[k % n_reps];
    if (r->pid <= 0) continue;
    char path[128];
    snprintf(path, sizeof path, "/v1/runs/%s", id);
    resp q = at(r, "GET", path, NULL);
    cJSON *o = q.code == 200 ? json(&q) : NULL;
    resp_free(&q);
    if (o) return o;
    usleep(100000);
  }
  fail_msg("no replica answers for run %s", id);
  return NULL;
}

static int terminal(const char *st) {
  return strcmp(st, "succeeded") == 0 || strcmp(st, "failed") == 0 || strcmp(st, "cancelled") == 0;
}

static void wait_all_terminal(char (*ids)[64], int n, double timeout_s) {
  double t0 = now_s();
  for (int i = 0; i < n; i++) {
    for (;;) {
      cJSON *o = run_record(ids[i]);
      int done = terminal(jstr(o, "status"));
      cJSON_Delete(o);
      if (done) break;
      if (now_s() - t0 > timeout_s) fail_msg("run %s did not end within %.0f s", ids[i], timeout_s);
      usleep(100000);
    }
  }
}

/* The result with the wall-clock figures removed (they differ between any two runs). */
static char *result_core(const replica *r, const char *id) {
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s/result", id);
  resp q = at(r, "GET", path, NULL);
  assert_int_equal(q.code, 200);
  cJSON *o = json(&q);
  resp_free(&q);
  assert_non_null(o);
  cJSON *run = cJSON_GetObjectItem(o, "run");
  static const char *const wall[] = {"wall_s", "real_time_factor", "ns_per_node_step"};
  for (size_t k = 0; k < 3; k++)
    cJSON_DeleteItemFromObject(run, wall[k]);
  cJSON *st = cJSON_GetObjectItem(o, "statics");
  if (st) cJSON_DeleteItemFromObject(st, "wall_s");
  char *t = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  return t;
}

static char *trajectory(const replica *r, const char *id, size_t *len) {
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory", id);
  resp q = at(r, "GET", path, NULL);
  assert_int_equal(q.code, 200);
  char *b = q.body;
  *len = q.len;
  q.body = NULL;
  resp_free(&q);
  return b;
}

typedef struct sse_ev {
  long id;
  char type[24];
} sse_ev;

static int parse_sse(const char *body, sse_ev *ev, int max) {
  int n = 0;
  sse_ev cur = {0};
  int have = 0;
  for (const char *p = body; *p;) {
    const char *e = strchr(p, '\n');
    size_t ll = e ? (size_t)(e - p) : strlen(p);
    if (ll == 0) {
      if (have && n < max) ev[n++] = cur;
      memset(&cur, 0, sizeof cur);
      have = 0;
    } else if (strncmp(p, "id: ", 4) == 0) {
      cur.id = atol(p + 4);
      have = 1;
    } else if (strncmp(p, "event: ", 7) == 0) {
      snprintf(cur.type, sizeof cur.type, "%.*s", (int)(ll - 7), p + 7);
    }
    if (!e) break;
    p = e + 1;
  }
  return n;
}

/* Every event of a run, checked: ids 1..n without a gap or a duplicate, exactly one
 * terminal event and it is the last. Returns n. */
static int check_events(const char *id, const char *want_terminal) {
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s/events", id);
  const replica *r = NULL;
  for (int k = 0; k < n_reps && !r; k++)
    if (reps[k].pid > 0) r = &reps[k];
  assert_non_null(r);
  resp q = at(r, "GET", path, NULL);
  assert_int_equal(q.code, 200);
  static sse_ev ev[20000];
  int n = parse_sse(q.body, ev, 20000);
  resp_free(&q);
  int terminals = 0;
  for (int i = 0; i < n; i++) {
    if (ev[i].id != i + 1) fail_msg("run %s: event %d has id %ld", id, i + 1, ev[i].id);
    if (terminal(ev[i].type)) terminals++;
  }
  assert_int_equal(terminals, 1);
  assert_string_equal(ev[n - 1].type, want_terminal);
  return n;
}

/* ---- tests ------------------------------------------------------------------------- */

/* Runs submitted through each replica are spread over the replicas' workers; every replica
 * serves every run's record, result and trajectory (bit for bit the same, with the same
 * entity tag: one replica's tag is a 304 at another); the record says which replica ran it;
 * /metrics names the replica. */
static void test_shared_queue_any_replica_serves(void **state) {
  (void)state;
  reps_up(3);
  enum { N = 9 };
  char ids[N][64];
  char *body = scenario("shared", 8, 5);
  for (int i = 0; i < N; i++)
    submit_to(&reps[i % 3], body, ids[i]);
  wait_all_terminal(ids, N, 90);
  int by[3] = {0};
  for (int i = 0; i < N; i++) {
    cJSON *o = run_record(ids[i]);
    assert_string_equal(jstr(o, "status"), "succeeded");
    const char *rep = jstr(o, "replica");
    assert_non_null(rep);
    assert_true(rep[0] == 'r' && rep[1] >= '1' && rep[1] <= '3');
    by[rep[1] - '1']++;
    cJSON_Delete(o);
    char *ref = result_core(&reps[0], ids[0]);
    size_t rl = 0;
    char *tref = trajectory(&reps[0], ids[0], &rl);
    for (int k = 0; k < 3; k++) {
      char *res = result_core(&reps[k], ids[i]);
      assert_string_equal(res, ref); /* the same scenario: the same numbers */
      free(res);
      size_t tl = 0;
      char *t = trajectory(&reps[k], ids[i], &tl);
      assert_int_equal(tl, rl);
      assert_memory_equal(t, tref, rl);
      free(t);
      /* the same entity tag from every replica: one replica's tag is a 304 at another */
      char tpath[128], tag[64], tag_k[64], inm[96];
      snprintf(tpath, sizeof tpath, "/v1/runs/%.63s/trajectory", ids[i]);
      port = reps[0].port;
      resp a = http("GET", tpath, NULL, 0, NULL, 30);
      assert_int_equal(resp_header(&a, "ETag", tag, sizeof tag), 0);
      resp_free(&a);
      snprintf(inm, sizeof inm, "If-None-Match: %s", tag);
      const char *const h[] = {inm, NULL};
      port = reps[k].port;
      resp b = http("GET", tpath, NULL, 0, h, 30);
      assert_int_equal(b.code, 304);
      assert_int_equal(resp_header(&b, "ETag", tag_k, sizeof tag_k), 0);
      assert_string_equal(tag_k, tag);
      resp_free(&b);
    }
    free(ref);
    free(tref);
    check_events(ids[i], "succeeded");
  }
  print_message("runs per replica: r1 %d, r2 %d, r3 %d\n", by[0], by[1], by[2]);
  assert_int_equal(by[0] + by[1] + by[2], N);
  resp m = at(&reps[1], "GET", "/metrics", NULL);
  assert_non_null(strstr(m.body, "aerotether_replica_info{replica=\"r2\",store=\"postgres\"} 1"));
  resp_free(&m);
  free(body);
}

typedef struct sse_follow {
  int port;
  char path[160];
  long last_id; /* Last-Event-ID sent (0 = none) */
  char *body;
  double timeout_s;
  int running_seen; /* atomic: the stream has delivered the run's "running" event */
} sse_follow;

static size_t sse_sink(char *p, size_t sz, size_t nm, void *u) {
  sse_follow *f = u;
  size_t n = sz * nm, have = f->body ? strlen(f->body) : 0;
  char *b = realloc(f->body, have + n + 1);
  if (!b) return 0;
  memcpy(b + have, p, n);
  b[have + n] = 0;
  f->body = b;
  if (strstr(b, "event: running")) __atomic_store_n(&f->running_seen, 1, __ATOMIC_RELEASE);
  return n;
}

/* Reads an event stream until it ends, the connection breaks or the timeout. */
static void *sse_follow_main(void *arg) {
  sse_follow *f = arg;
  CURL *c = curl_easy_init();
  char url[256], hdr[64];
  snprintf(url, sizeof url, "http://127.0.0.1:%d%s", f->port, f->path);
  struct curl_slist *h = NULL;
  if (f->last_id > 0) {
    snprintf(hdr, sizeof hdr, "Last-Event-ID: %ld", f->last_id);
    h = curl_slist_append(h, hdr);
  }
  curl_easy_setopt(c, CURLOPT_URL, url);
  curl_easy_setopt(c, CURLOPT_HTTPHEADER, h);
  curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, sse_sink);
  curl_easy_setopt(c, CURLOPT_WRITEDATA, f);
  curl_easy_setopt(c, CURLOPT_TIMEOUT_MS, (long)(f->timeout_s * 1000));
  curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
  curl_easy_perform(c);
  curl_slist_free_all(h);
  curl_easy_cleanup(c);
  if (!f->body) f->body = calloc(1, 1);
  return NULL;
}

/* 3 replicas, runs submitted through random replicas, a random replica killed (-9) and
 * restarted every ~1 s: every run ends exactly once, succeeded, with the single-process
 * result and trajectory bit for bit, and gap-free events; a stream followed through a
 * replica that is killed resumes on another with Last-Event-ID. */
static void test_chaos_kill9(void **state) {
  (void)state;
  int runs = getenv("PG_CHAOS_RUNS") ? atoi(getenv("PG_CHAOS_RUNS")) : 30;
  int kills = getenv("PG_CHAOS_KILLS") ? atoi(getenv("PG_CHAOS_KILLS")) : 10;
  if (runs < 4) runs = 4;
  reps_up(3);
  enum { KINDS = 3 };
  char *bodies[KINDS];
  for (int k = 0; k < KINDS; k++)
    bodies[k] = scenario("chaos", 24 + 8 * k, 4 + k);
  /* the single-process references: one replica alone, nothing killed */
  char ref_ids[KINDS][64];
  for (int k = 0; k < KINDS; k++)
    submit_to(&reps[0], bodies[k], ref_ids[k]);
  wait_all_terminal(ref_ids, KINDS, 60);
  char *ref[KINDS], *tref[KINDS];
  size_t tlen[KINDS];
  for (int k = 0; k < KINDS; k++) {
    ref[k] = result_core(&reps[0], ref_ids[k]);
    tref[k] = trajectory(&reps[0], ref_ids[k], &tlen[k]);
  }
  /* a long run followed by a stream on r1, which is the first to be killed */
  char *long_body = scenario("followed", 600, 5); /* seconds of wall: still running at the kill */
  char follow_id[64];
  submit_to(&reps[1], long_body, follow_id);
  sse_follow f1 = {.port = reps[0].port, .timeout_s = 60};
  snprintf(f1.path, sizeof f1.path, "/v1/runs/%s/events", follow_id);
  pthread_t th;
  assert_int_equal(pthread_create(&th, NULL, sse_follow_main, &f1), 0);

  /* the first kill: r1, as soon as its stream has shown the followed run running */
  double tw = now_s();
  while (!__atomic_load_n(&f1.running_seen, __ATOMIC_ACQUIRE) && now_s() - tw < 30)
    usleep(5000);
  assert_true(__atomic_load_n(&f1.running_seen, __ATOMIC_ACQUIRE));
  rep_kill(&reps[0]);
  pthread_join(th, NULL); /* r1's stream broke with it */
  rep_start(&reps[0]);
  char(*ids)[64] = calloc((size_t)runs, sizeof *ids);
  int *kind = calloc((size_t)runs, sizeof *kind);
  unsigned seed = 12345;
  int submitted = 0, killed = 1;
  double next_kill = now_s() + 0.5;
  while (submitted < runs || killed < kills) {
    if (submitted < runs) {
      replica *r = &reps[rand_r(&seed) % 3];
      if (r->pid > 0) {
        kind[submitted] = submitted % KINDS;
        resp q = at(r, "POST", "/v1/runs", bodies[kind[submitted]]);
        if (q.code == 202) {
          cJSON *o = json(&q);
          snprintf(ids[submitted++], 64, "%s", jstr(o, "id"));
          cJSON_Delete(o);
        }
        resp_free(&q);
      }
    }
    if (killed < kills && now_s() >= next_kill) {
      replica *r = &reps[rand_r(&seed) % 3];
      rep_kill(r);
      killed++;
      rep_start(r);
      next_kill = now_s() + 0.4 + 0.6 * (rand_r(&seed) % 1000) / 1000.0;
    }
    usleep(submitted < runs ? 150000 : 50000);
  }
  print_message("%d runs submitted, %d kills (load %s)\n", submitted, killed, support_loadavg());
  /* the stream resumes on r2 after the last id r1 sent */
  sse_ev ev1[4096];
  int n1 = parse_sse(f1.body, ev1, 4096);
  assert_true(n1 >= 1);
  for (int i = 0; i < n1; i++)
    assert_int_equal(ev1[i].id, i + 1);
  assert_false(terminal(ev1[n1 - 1].type)); /* cut by the kill, not ended */
  sse_follow f2 = {.port = reps[1].port, .timeout_s = 120, .last_id = ev1[n1 - 1].id};
  snprintf(f2.path, sizeof f2.path, "/v1/runs/%s/events", follow_id);
  sse_follow_main(&f2);
  static sse_ev ev2[20000];
  int n2 = parse_sse(f2.body, ev2, 20000);
  assert_true(n2 >= 1);
  for (int i = 0; i < n2; i++)
    assert_int_equal(ev2[i].id, ev1[n1 - 1].id + 1 + i); /* no gap, no duplicate */
  assert_string_equal(ev2[n2 - 1].type, "succeeded");
  print_message("stream: %d events on r1 before its kill, %d more on r2 after Last-Event-ID %ld\n",
                n1, n2, ev1[n1 - 1].id);
  free(f1.body);
  free(f2.body);

  wait_all_terminal(ids, submitted, 180);
  int retried = 0;
  for (int i = 0; i < submitted; i++) {
    cJSON *o = run_record(ids[i]);
    assert_string_equal(jstr(o, "status"), "succeeded");
    retried += cJSON_GetObjectItem(o, "attempts")->valueint > 1;
    cJSON_Delete(o);
    check_events(ids[i], "succeeded");
    const replica *r = &reps[i % 3];
    char *res = result_core(r, ids[i]);
    assert_string_equal(res, ref[kind[i]]);
    free(res);
    size_t tl = 0;
    char *t = trajectory(r, ids[i], &tl);
    assert_int_equal(tl, tlen[kind[i]]);
    assert_memory_equal(t, tref[kind[i]], tl);
    free(t);
  }
  print_message("%d of %d runs were interrupted and retried\n", retried, submitted);
  for (int k = 0; k < KINDS; k++) {
    free(bodies[k]);
    free(ref[k]);
    free(tref[k]);
  }
  free(long_body);
  free(ids);
  free(kind);
}

static int count_in_file(const char *path, const char *needle) {
  FILE *f = fopen(path, "r");
  if (!f) return 0;
  char line[2048];
  int n = 0;
  while (fgets(line, sizeof line, f))
    n += strstr(line, needle) != NULL;
  fclose(f);
  return n;
}

/* r1 runs a run and is paused (SIGSTOP) past its lease; r2 takes the run over and finishes
 * it; r1 resumes (SIGCONT): its late writes are rejected, the result is r2's. */
static void test_fenced_write(void **state) {
  (void)state;
  reps_up(1);
  char *body = scenario("fenced", 120, 5);
  char id[64];
  submit_to(&reps[0], body, id);
  for (;;) { /* running on r1, with some progress */
    cJSON *o = run_record(id);
    int go = strcmp(jstr(o, "status"), "running") == 0 &&
             cJSON_GetObjectItem(cJSON_GetObjectItem(o, "progress"), "fraction")->valuedouble > 0;
    cJSON_Delete(o);
    if (go) break;
    usleep(20000);
  }
  /* r1 freezes mid-run (at once: the run takes about 0.3 s), then a second replica starts */
  frozen = reps[0].pid;
  reps[0].pid = -1; /* not asked while frozen; the teardown kills it if a check fails */
  kill(frozen, SIGSTOP);
  n_reps = 2;
  replica *r2 = &reps[1];
  memset(r2, 0, sizeof *r2);
  snprintf(r2->dir, sizeof r2->dir, "/tmp/aerotether-rep-XXXXXX");
  assert_non_null(mkdtemp(r2->dir));
  snprintf(r2->name, sizeof r2->name, "r2");
  r2->port = pgtest_free_port();
  rep_start(r2);
  char ids[1][64];
  snprintf(ids[0], 64, "%s", id);
  wait_all_terminal(ids, 1, 120);
  cJSON *o = run_record(id);
  assert_string_equal(jstr(o, "status"), "succeeded");
  assert_string_equal(jstr(o, "replica"), "r2");
  assert_int_equal(cJSON_GetObjectItem(o, "attempts")->valueint, 2);
  cJSON_Delete(o);
  char *res = result_core(r2, id);
  int n_before = check_events(id, "succeeded");
  /* r1 wakes up with a run it believes it still has */
  reps[0].pid = frozen;
  frozen = -1; /* reps_down's again */
  kill(reps[0].pid, SIGCONT);
  char log[128];
  snprintf(log, sizeof log, "%s.log", reps[0].dir);
  double t0 = now_s();
  while (count_in_file(log, "lost") == 0 && now_s() - t0 < 15)
    usleep(100000);
  assert_true(count_in_file(log, "lost") > 0); /* it noticed: lost lease, outcome discarded */
  usleep(500000);
  o = run_record(id);
  assert_string_equal(jstr(o, "status"), "succeeded");
  assert_string_equal(jstr(o, "replica"), "r2");
  cJSON_Delete(o);
  char *res2 = result_core(&reps[0], id);
  assert_string_equal(res2, res);
  assert_int_equal(check_events(id, "succeeded"), n_before); /* nothing written after */
  resp q = at(&reps[0], "GET", "/readyz", NULL);             /* r1 is alive and well */
  assert_int_equal(q.code, 200);
  resp_free(&q);
  free(res);
  free(res2);
  free(body);
}

/* PostgreSQL restarts (immediate stop: the server crashes, then recovers) while runs run
 * on two replicas: /readyz says not ready while it is down; every run ends succeeded;
 * nothing acknowledged is lost. */
static void test_database_restart(void **state) {
  (void)state;
  reps_up(2);
  enum { N = 8 };
  char ids[N][64];
  char *body = scenario("pgrestart", 40, 5);
  for (int i = 0; i < N; i++)
    submit_to(&reps[i % 2], body, ids[i]);
  usleep(700000);
  assert_int_equal(pgtest_pause(&pg, 1), 0);
  double t0 = now_s();
  long code = 200;
  while (code == 200 && now_s() - t0 < 10) {
    resp q = at(&reps[0], "GET", "/readyz", NULL);
    code = q.code;
    resp_free(&q);
    usleep(100000);
  }
  assert_int_equal(code, 503); /* not ready while the database is away */
  resp q = at(&reps[1], "POST", "/v1/runs", body);
  assert_true(q.code == 503 || q.code == 500); /* no 202 it could not commit */
  resp_free(&q);
  usleep(1500000);
  assert_int_equal(pgtest_resume(&pg), 0);
  t0 = now_s();
  for (int k = 0; k < 2; k++)
    for (;;) {
      resp z = at(&reps[k], "GET", "/readyz", NULL);
      long c = z.code;
      resp_free(&z);
      if (c == 200) break;
      assert_true(now_s() - t0 < 30);
      usleep(100000);
    }
  wait_all_terminal(ids, N, 180);
  for (int i = 0; i < N; i++) {
    cJSON *o = run_record(ids[i]);
    assert_string_equal(jstr(o, "status"), "succeeded");
    cJSON_Delete(o);
  }
  char *ref = result_core(&reps[0], ids[0]);
  for (int i = 1; i < N; i++) {
    char *res = result_core(&reps[i % 2], ids[i]);
    assert_string_equal(res, ref);
    free(res);
  }
  free(ref);
  free(body);
}

/* A batch fed by r1, which is killed (-9, not restarted) while the batch runs: r2 adopts it
 * when r1's feeder lease runs out, and the batch ends with every run succeeded. A cancel of
 * another batch asked through the replica that does not feed it stops that batch. */
static void test_batch_survives_its_replica(void **state) {
  (void)state;
  reps_up(2);
  char *sc = scenario("batched", 120, 5); /* runs long enough that the batch outlives r1 */
  size_t n = strlen(sc) + 1024;
  char *body = malloc(n);
  snprintf(body, n,
           "{\"name\":\"grid\",\"base\":{\"scenario\":%s},\"sweep\":{\"axes\":[{\"name\":"
           "\"u\",\"pointer\":\"/environment/wind/speed_m_s\",\"from\":3,\"to\":8,\"count\":"
           "8}]},\"metrics\":[\"tension_max.tether\"]}",
           sc);
  resp q = at(&reps[0], "POST", "/v1/batches", body);
  if (q.code != 202) print_error("POST /v1/batches: %ld %s\n", q.code, q.body);
  assert_int_equal(q.code, 202);
  cJSON *o = json(&q);
  char id[64];
  snprintf(id, sizeof id, "%s", jstr(o, "id"));
  cJSON_Delete(o);
  resp_free(&q);
  char path[160];
  snprintf(path, sizeof path, "/v1/batches/%s", id);
  /* r1 has fed its first runs (one ended, the batch still running): then kill it. A
   * fixed wait let the whole batch end first on an idle machine. */
  double tw = now_s();
  for (;;) {
    q = at(&reps[1], "GET", path, NULL);
    assert_int_equal(q.code, 200);
    cJSON *w = json(&q);
    resp_free(&q);
    const cJSON *wr = cJSON_GetObjectItem(w, "runs");
    int done = (int)cJSON_GetObjectItem(wr, "done")->valuedouble;
    int running = strcmp(jstr(w, "status"), "running") == 0;
    cJSON_Delete(w);
    assert_true(running); /* not ended before the kill */
    if (done >= 1) break;
    assert_true(now_s() - tw < 120);
    usleep(50000);
  }
  rep_kill(&reps[0]);
  double t0 = now_s();
  const char *st = "";
  cJSON *b = NULL;
  while (now_s() - t0 < 120) {
    cJSON_Delete(b);
    q = at(&reps[1], "GET", path, NULL);
    assert_int_equal(q.code, 200);
    b = json(&q);
    resp_free(&q);
    st = jstr(b, "status");
    if (strcmp(st, "running") != 0) break;
    usleep(200000);
  }
  assert_string_equal(st, "succeeded");
  cJSON *runs = cJSON_GetObjectItem(b, "runs");
  assert_int_equal((int)cJSON_GetObjectItem(runs, "succeeded")->valuedouble, 8);
  assert_int_equal((int)cJSON_GetObjectItem(runs, "total")->valuedouble, 8);
  cJSON_Delete(b);
  char log[128];
  snprintf(log, sizeof log, "%s.log", reps[1].dir);
  print_message("batch finished %.1f s after its feeder was killed\n", now_s() - t0);
  assert_true(count_in_file(log, "adopted") > 0); /* r2 took it over */

  /* a second batch (longer runs) fed by r2, cancelled through r1 (restarted) */
  rep_start(&reps[0]);
  char *sc2 = scenario("batched-long", 600, 5); /* seconds each: some still queued at the cancel */
  char *body2 = malloc(strlen(sc2) + 1024);
  snprintf(body2, strlen(sc2) + 1024,
           "{\"name\":\"grid2\",\"base\":{\"scenario\":%s},\"sweep\":{\"axes\":[{\"name\":"
           "\"u\",\"pointer\":\"/environment/wind/speed_m_s\",\"from\":3,\"to\":8,\"count\":"
           "8}]},\"metrics\":[\"tension_max.tether\"]}",
           sc2);
  q = at(&reps[1], "POST", "/v1/batches", body2);
  assert_int_equal(q.code, 202);
  o = json(&q);
  snprintf(id, sizeof id, "%s", jstr(o, "id"));
  cJSON_Delete(o);
  resp_free(&q);
  usleep(500000);
  snprintf(path, sizeof path, "/v1/batches/%s:cancel", id);
  q = at(&reps[0], "POST", path, "");
  assert_true(q.code == 202 || q.code == 200);
  resp_free(&q);
  snprintf(path, sizeof path, "/v1/batches/%s", id);
  t0 = now_s();
  int running = 1, cancelled = 0, ok = 0;
  while (running && now_s() - t0 < 30) {
    usleep(300000);
    q = at(&reps[1], "GET", path, NULL);
    b = json(&q);
    resp_free(&q);
    assert_string_equal(jstr(b, "status"), "cancelled");
    runs = cJSON_GetObjectItem(b, "runs");
    running = (int)cJSON_GetObjectItem(runs, "running")->valuedouble;
    cancelled = (int)cJSON_GetObjectItem(runs, "cancelled")->valuedouble;
    ok = (int)cJSON_GetObjectItem(runs, "succeeded")->valuedouble;
    cJSON_Delete(b);
  }
  print_message("batch cancelled through the other replica: %d runs cancelled, %d succeeded, "
                "none running after %.1f s\n",
                cancelled, ok, now_s() - t0);
  assert_int_equal(running, 0);
  assert_true(cancelled >= 1);
  assert_true(ok < 8);
  free(body2);
  free(sc2);
  free(body);
  free(sc);
}

int main(void) {
  signal(SIGPIPE, SIG_IGN);
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup_teardown(test_shared_queue_any_replica_serves, setup, teardown),
      cmocka_unit_test_setup_teardown(test_fenced_write, setup, teardown),
      cmocka_unit_test_setup_teardown(test_database_restart, setup, teardown),
      cmocka_unit_test_setup_teardown(test_batch_survives_its_replica, setup, teardown),
      cmocka_unit_test_setup_teardown(test_chaos_kill9, setup, teardown),
  };
  return cmocka_run_group_tests(tests, group_setup, group_teardown);
}
