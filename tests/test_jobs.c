/* tests/test_jobs.c - server/jobs.c through the HTTP service: cancel and shutdown during the
 * initial statics, a cancel persisted before its 202 (a restart never resurrects it),
 * /readyz with the queue full, 429 decided before the body is parsed, storage faults (disk
 * full), the output limits, the fsync of a finished run. */
#define _GNU_SOURCE /* mkdtemp, usleep, syscall */
#include "tests/support.h"

#include <curl/curl.h>
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "server/serve.h"
#include "server/store.h"
#include "tests/http_client.h"

/* A balloon on one tether of elements elements (tests/http_client.h); initial is
 * "as_given" or "static_equilibrium" (a 500-element statics takes minutes of CPU). */
static char *tether(int elements, double duration_s, double output_dt_s, const char *initial) {
  char name[16], extra[64];
  snprintf(name, sizeof name, "t%d", elements);
  snprintf(extra, sizeof extra, ",\"initial\":\"%s\"", initial);
  return test_tether(name, elements, duration_s, output_dt_s, extra);
}

typedef test_server fixture; /* tests/http_client.h */

static server_config base_config(void) {
  server_config cfg = test_server_config();
  cfg.queue_max = 4;
  cfg.progress_interval_s = 0.01;
  return cfg;
}

static void restart(fixture *f) {
  test_server_restart(f);
}

/* A server on dir (an existing directory), or on a new one when dir is NULL. */
static fixture *start_in(const char *dir, const server_config *cfg) {
  return dir ? test_server_start_in(dir, cfg) : test_server_start("jobs", cfg);
}

static double stop_timed(fixture *f) {
  double t0 = now_s();
  test_server_halt(f);
  return now_s() - t0;
}

/* Stops f; its directory is removed when remove_dir (whoever made it). */
static void finish(fixture *f, int remove_dir) {
  f->keep_dir = !remove_dir;
  test_server_stop(f);
}

static cJSON *get_run(const char *id) {
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s", id);
  resp r = get(path);
  assert_int_equal(r.code, 200);
  cJSON *o = json(&r);
  resp_free(&r);
  return o;
}

static resp cancel(const char *id) {
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s", id);
  return http("DELETE", path, NULL, 0, NULL, 10);
}

/* A server with one run of a 500-element tether in its initial statics (minutes of CPU),
 * running when this returns; id gets the run's id. */
static fixture *start_statics_run(char id[64]) {
  server_config cfg = base_config();
  fixture *f = start_in(NULL, &cfg);
  char *sc = tether(500, 10, 0.1, "static_equilibrium");
  submit(sc, id);
  free(sc);
  assert_true(wait_status(id, "running", 60) >= 0); /* a ceiling for sanitizer builds */
  return f;
}

/* ---- item 4: cancel and SIGTERM during the initial statics ---------------------------- */

/* DELETE during the initial statics of a 500-element tether (minutes of CPU): 202, and the
 * run is cancelled within a second or two (the statics poll the run's cancel flag). */
static void test_cancel_during_initial_statics(void **state) {
  (void)state;
  char id[64];
  fixture *f = start_statics_run(id);
  usleep(500000); /* well inside the statics */
  cJSON *o = get_run(id);
  assert_true(cJSON_GetObjectItem(cJSON_GetObjectItem(o, "progress"), "fraction")->valuedouble ==
              0);
  cJSON_Delete(o);
  resp r = cancel(id);
  assert_int_equal(r.code, 202);
  resp_free(&r);
  double dt = wait_status(id, "cancelled", 10);
  print_message("      cancelled during the initial statics after %.2f s\n", dt);
  assert_true(dt >= 0 && dt < 3.0);
  finish(f, 1);
}

/* server_stop (what SIGTERM does) during the initial statics returns at once and hands the
 * run back to the queue; the next start runs it again. */
static void test_stop_during_initial_statics(void **state) {
  (void)state;
  char id[64];
  fixture *f = start_statics_run(id);
  usleep(500000);
  double dt = stop_timed(f);
  print_message("      server_stop during the initial statics: %.2f s\n", dt);
  assert_true(dt < 3.0);
  restart(f);
  assert_true(wait_status(id, "running", 10) >= 0);
  cJSON *o = get_run(id);
  assert_int_equal(cJSON_GetObjectItem(o, "attempts")->valueint, 2);
  cJSON_Delete(o);
  assert_true(stop_timed(f) < 3.0);
  finish(f, 1);
}

/* A cancel answered 202 is final: stopping right after it and starting again never runs the
 * run again. */
static void test_cancel_then_stop_not_resurrected(void **state) {
  (void)state;
  char id[64];
  fixture *f = start_statics_run(id);
  usleep(300000);
  resp r = cancel(id);
  assert_int_equal(r.code, 202);
  resp_free(&r);
  assert_true(stop_timed(f) < 3.0);
  restart(f);
  usleep(500000);
  char *st = status_of(id);
  print_message("      after cancel, stop and restart: %s\n", st);
  assert_string_equal(st, "cancelled");
  free(st);
  finish(f, 1);
}

/* The persisted request alone is enough: a run left "running" with cancel_requested by a
 * dead process (kill -9 after the 202) is cancelled at start, not re-queued. */
static void test_recovery_honours_persisted_cancel(void **state) {
  (void)state;
  char dir[64];
  snprintf(dir, sizeof dir, "/tmp/aerotether-jobs-XXXXXX");
  assert_non_null(mkdtemp(dir));
  store *st = NULL;
  char err[256];
  assert_int_equal(store_open(&store_sqlite_type, dir, &st, err, sizeof err), STORE_OK);
  char *sc = tether(5, 10, 0.1, "as_given");
  store_run r;
  memset(&r, 0, sizeof r);
  snprintf(r.id, sizeof r.id, "0123456789abcdef0123456789abcdef");
  snprintf(r.name, sizeof r.name, "t5");
  r.state = RUN_QUEUED;
  r.created_s = 1;
  r.scenario = sc;
  assert_int_equal(store_insert(st, &r, "queued", "{}"), STORE_OK);
  assert_int_equal(
      store_transition(st, r.id, RUN_QUEUED, RUN_RUNNING, 2, NULL, NULL, "running", "{}"),
      STORE_OK);
  assert_int_equal(store_set_cancel_requested(st, r.id), STORE_OK);
  store_close(st);
  free(sc);
  server_config cfg = base_config();
  fixture *f = start_in(dir, &cfg);
  char *s = status_of(r.id);
  assert_string_equal(s, "cancelled");
  free(s);
  finish(f, 1);
}

/* ---- items 9 and 10: a full queue ---------------------------------------------------- */

/* With the queue full, /readyz says not ready (503 not-ready), and POST /v1/runs answers
 * 429 before reading the body: an invalid body gets 429, not 400. Retry-After is the
 * measured interval between two finished runs. */
static void test_full_queue_readyz_and_early_429(void **state) {
  (void)state;
  server_config cfg = base_config();
  cfg.queue_max = 1;
  fixture *f = start_in(NULL, &cfg);
  resp r = get("/readyz");
  assert_int_equal(r.code, 200);
  resp_free(&r);
  /* three short runs, so the lane has a measured drain rate (~ their wall time) */
  char *quick = tether(5, 0.5, 0.1, "as_given");
  for (int i = 0; i < 3; i++) {
    char id[64];
    submit(quick, id);
    assert_true(wait_status(id, "succeeded", 20) >= 0);
  }
  free(quick);
  char *slow = tether(5, 20000, 0.5, "as_given");
  char a[64], b[64];
  submit(slow, a);
  assert_true(wait_status(a, "running", 10) >= 0);
  submit(slow, b); /* waits: the queue (1) is full */
  r = get("/readyz");
  print_message("      /readyz with the queue full: %ld %s\n", r.code, r.body);
  assert_int_equal(r.code, 503);
  assert_non_null(strstr(r.body, "not-ready"));
  assert_non_null(strstr(r.body, "queue is full"));
  resp_free(&r);
  const char *bad = "{this is not json";
  r = post("/v1/runs", bad);
  char ra[16] = "";
  assert_int_equal(r.code, 429);
  assert_non_null(strstr(r.body, "queue-full"));
  assert_int_equal(resp_header(&r, "Retry-After", ra, sizeof ra), 0);
  print_message("      invalid body with the queue full: %ld, Retry-After %s s\n", r.code, ra);
  assert_true(atoi(ra) >= 1 && atoi(ra) <= 600);
  resp_free(&r);
  r = post("/v1/runs", slow);
  assert_int_equal(r.code, 429);
  resp_free(&r);
  /* a slot frees: ready again, submissions accepted */
  r = cancel(b);
  resp_free(&r);
  r = get("/readyz");
  assert_int_equal(r.code, 200);
  resp_free(&r);
  r = cancel(a);
  resp_free(&r);
  free(slow);
  finish(f, 1);
}

/* ---- item 2: disk full ------------------------------------------------------------ */

static resp events_of(const char *id, double timeout_s) {
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s/events", id);
  return http("GET", path, NULL, 0, NULL, timeout_s);
}

/* With --data on a small tmpfs filled up: the run that cannot write fails with code
 * "storage" (its worker is free, its event stream ends), /readyz says not ready and
 * submissions get 503 problem+json; once space returns, the service is ready again and
 * runs succeed. Before: the run stayed "running" forever and /readyz said ready. Twice:
 * caught by the free-space check (--min-free-mb 1), and by the failing write itself
 * (--min-free-mb 0: ENOSPC in the trajectory, the reserve file makes room for the record). */
static void disk_full_case(double min_free_mb) {
  char dir[64];
  snprintf(dir, sizeof dir, "/tmp/aerotether-full-XXXXXX");
  assert_non_null(mkdtemp(dir));
  char cmd[256];
  snprintf(cmd, sizeof cmd, "mount -t tmpfs -o size=24m tmpfs %s 2>/dev/null", dir);
  if (system(cmd) != 0) {
    rmdir(dir);
    print_message("      SKIPPED: cannot mount a tmpfs here (needs root)\n");
    skip();
  }
  server_config cfg = base_config();
  cfg.min_free_mb = min_free_mb;
  fixture *f = start_in(dir, &cfg);
  /* leave about 3 MB: the run below writes about 9 MB of trajectory */
  struct statvfs v;
  assert_int_equal(statvfs(dir, &v), 0);
  double avail = (double)v.f_bavail * (double)v.f_frsize;
  char filler[128];
  snprintf(filler, sizeof filler, "%s/filler", dir);
  FILE *fl = fopen(filler, "w");
  assert_non_null(fl);
  static char block[65536];
  for (double left = avail - 3.0 * 1048576.0; left > 0; left -= sizeof block)
    if (fwrite(block, 1, sizeof block, fl) != sizeof block) break;
  fclose(fl);
  resp r = get("/readyz");
  assert_int_equal(r.code, 200);
  resp_free(&r);
  char *big = tether(5, 1000, 0.1, "as_given");
  char id[64];
  submit(big, id);
  double dt = wait_status(id, "failed", 120); /* a ceiling (ASan at load 18: over 30 s) */
  assert_true(dt >= 0);
  cJSON *o = get_run(id);
  const cJSON *e = cJSON_GetObjectItem(o, "error");
  print_message("      full disk: run failed after %.2f s: %s: %s\n", dt, jstr(e, "code"),
                jstr(e, "message"));
  assert_string_equal(jstr(e, "code"), "storage");
  cJSON_Delete(o);
  r = events_of(id, 5); /* the stream ends with the failure */
  assert_int_equal(r.code, 200);
  assert_true(r.seconds < 4.0);
  assert_non_null(strstr(r.body, "event: failed"));
  resp_free(&r);
  r = get("/readyz");
  print_message("      /readyz: %ld %s\n", r.code, r.body);
  assert_int_equal(r.code, 503);
  assert_non_null(strstr(r.body, "storage"));
  resp_free(&r);
  char *small = tether(5, 1, 0.1, "as_given");
  r = post("/v1/runs", small);
  print_message("      submission during the fault: %ld %s\n", r.code, r.body);
  assert_int_equal(r.code, 503);
  assert_non_null(strstr(r.body, "urn:aerotether:problem:storage"));
  assert_schema(&r, "Problem");
  resp_free(&r);
  /* space returns */
  unlink(filler);
  double t0 = now_s();
  long code = 0;
  while (now_s() - t0 < 10) {
    r = get("/readyz");
    code = r.code;
    resp_free(&r);
    if (code == 200) break;
    usleep(100000);
  }
  print_message("      ready again %.2f s after the space returned\n", now_s() - t0);
  assert_int_equal(code, 200);
  submit(small, id);
  assert_true(wait_status(id, "succeeded", 30) >= 0);
  free(small);
  free(big);
  finish(f, 0);
  snprintf(cmd, sizeof cmd, "umount %s && rmdir %s", dir, dir);
  if (system(cmd) != 0) print_error("could not unmount %s\n", dir);
}

static void test_disk_full_fails_runs_and_recovers(void **state) {
  (void)state;
  disk_full_case(1.0);
  disk_full_case(0.0);
}

/* ---- item 3: a run's output is bounded ------------------------------------------------- */

/* Rows and bytes are checked at validation, with the field and the bound in the error. */
static void test_output_limits_at_validation(void **state) {
  (void)state;
  server_config cfg = base_config();
  cfg.max_samples = 5000;
  cfg.max_trajectory_mb = 2;
  fixture *f = start_in(NULL, &cfg);
  char *rows = tether(5, 1000, 0.1, "as_given"); /* 10001 rows */
  resp r = post("/v1/runs", rows);
  print_message("      %ld %s\n", r.code, r.body);
  assert_int_equal(r.code, 400);
  assert_non_null(strstr(r.body, "\"pointer\":\"/simulation/output_dt_s\""));
  assert_non_null(strstr(r.body, "at most 5000 per run"));
  assert_non_null(strstr(r.body, "at most 2 MB per run"));
  resp_free(&r);
  r = post("/v1/validate", rows);
  assert_int_equal(r.code, 400);
  resp_free(&r);
  free(rows);
  char *ok = tether(5, 100, 0.1, "as_given"); /* 1001 rows, about 50 kB */
  char id[64];
  submit(ok, id);
  assert_true(wait_status(id, "succeeded", 30) >= 0);
  free(ok);
  finish(f, 1);
}

/* The data-directory quota: at it a submission gets 507 naming the field; with
 * --quota-purge the oldest finished runs are deleted to make room instead. */
static void test_data_quota_507_or_purge(void **state) {
  (void)state;
  server_config cfg = base_config();
  cfg.data_quota_mb = 12;
  fixture *f = start_in(NULL, &cfg);
  char *sc = tether(5, 60, 0.01, "as_given"); /* ~2.2 MB written, ~6.5 MB estimated */
  char first[64] = "";
  int accepted = 0, refused = 0;
  for (int i = 0; i < 15 && !refused; i++) {
    resp r = post("/v1/runs", sc);
    if (r.code == 507) {
      refused = 1;
      print_message("      after %d runs: %ld %s\n", accepted, r.code, r.body);
      assert_non_null(strstr(r.body, "urn:aerotether:problem:quota"));
      assert_non_null(strstr(r.body, "\"pointer\":\"/simulation/output_dt_s\""));
      assert_schema(&r, "Problem");
    } else {
      assert_int_equal(r.code, 202);
      cJSON *o = json(&r);
      if (!first[0]) snprintf(first, sizeof first, "%s", jstr(o, "id"));
      assert_true(wait_status(jstr(o, "id"), "succeeded", 30) >= 0);
      cJSON_Delete(o);
      accepted++;
    }
    resp_free(&r);
  }
  assert_true(refused);
  assert_true(accepted >= 1);
  server_stop(f->srv);
  f->cfg.quota_purge = 1;
  restart(f);
  for (int i = 0; i < 4; i++) {
    char id[64];
    submit(sc, id);
    assert_true(wait_status(id, "succeeded", 30) >= 0);
  }
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s", first);
  resp r = get(path);
  print_message("      with --quota-purge 4 more runs succeeded; the first run: %ld\n", r.code);
  assert_int_equal(r.code, 404);
  resp_free(&r);
  free(sc);
  finish(f, 1);
}

/* ---- item 12: fsync before "succeeded" ------------------------------------------------- */

/* fsync is interposed: the test binary's definition wins over libc's for the server code
 * linked into it. It logs the paths of the trajectory files synced. */
static pthread_mutex_t fs_mu = PTHREAD_MUTEX_INITIALIZER;
static char fs_log[256][160];
static int fs_n;

int fsync(int fd) {
  char link[64], path[160];
  snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
  ssize_t n = readlink(link, path, sizeof path - 1);
  if (n > 0) {
    path[n] = 0;
    pthread_mutex_lock(&fs_mu);
    if (fs_n < 256 && strstr(path, ".csv")) snprintf(fs_log[fs_n++], sizeof fs_log[0], "%s", path);
    pthread_mutex_unlock(&fs_mu);
  }
  return (int)syscall(SYS_fsync, fd);
}

static int fsynced(const char *path) {
  int found = 0;
  pthread_mutex_lock(&fs_mu);
  for (int i = 0; i < fs_n; i++)
    found |= strcmp(fs_log[i], path) == 0;
  pthread_mutex_unlock(&fs_mu);
  return found;
}

/* A succeeded run's trajectory was fsynced (before the state changed: the succeeded event
 * carries the time the sync took). Prints the cost over a few runs. */
static void test_trajectory_fsynced_before_succeeded(void **state) {
  (void)state;
  server_config cfg = base_config();
  fixture *f = start_in(NULL, &cfg);
  enum { RUNS = 5 };
  double cost[RUNS];
  double bytes = 0;
  for (int k = 0; k < RUNS; k++) {
    char *sc = tether(5, 60, 0.01, "as_given"); /* 6001 rows, about 0.3 MB */
    char id[64];
    submit(sc, id);
    free(sc);
    assert_true(wait_status(id, "succeeded", 30) >= 0);
    char path[256];
    snprintf(path, sizeof path, "%s/runs/%s.csv", f->dir, id);
    char real[PATH_MAX];
    assert_non_null(realpath(path, real));
    assert_true(fsynced(real));
    struct stat sb;
    assert_int_equal(stat(path, &sb), 0);
    bytes = (double)sb.st_size;
    resp r = events_of(id, 10);
    const char *p = strstr(r.body, "\"fsync_s\":");
    assert_non_null(p);
    cost[k] = strtod(p + 10, NULL);
    resp_free(&r);
  }
  double mn = cost[0], sum = 0;
  for (int k = 0; k < RUNS; k++) {
    mn = fmin(mn, cost[k]);
    sum += cost[k];
  }
  print_message("      fsync of a %.2f MB trajectory + its directory in %s: min %.2f ms, mean "
                "%.2f ms over %d runs (load %s)\n",
                bytes / 1048576.0, f->dir, 1e3 * mn, 1e3 * sum / RUNS, RUNS, support_loadavg());
  finish(f, 1);
}

int main(void) {
  curl_global_init(CURL_GLOBAL_DEFAULT);
  openapi = support_load_json("api/openapi.json");
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_cancel_during_initial_statics),
      cmocka_unit_test(test_stop_during_initial_statics),
      cmocka_unit_test(test_cancel_then_stop_not_resurrected),
      cmocka_unit_test(test_recovery_honours_persisted_cancel),
      cmocka_unit_test(test_full_queue_readyz_and_early_429),
      cmocka_unit_test(test_disk_full_fails_runs_and_recovers),
      cmocka_unit_test(test_output_limits_at_validation),
      cmocka_unit_test(test_data_quota_507_or_purge),
      cmocka_unit_test(test_trajectory_fsynced_before_succeeded),
  };
  int rc = cmocka_run_group_tests(tests, NULL, NULL);
  curl_global_cleanup();
  cJSON_Delete(openapi);
  return rc;
}
