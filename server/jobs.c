/* server/jobs.c - queue and workers (see jobs.h for the design). */
#include "server/jobs.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <time.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "api/runner.h"
#include "api/traj_index.h"
#include "api/scenario.h"
#include "api/trajectory.h"
#include "server/log.h"

/* One run on the pool (freed by its done callback). */
typedef struct run_task {
  pool_task task;
  jobs *j;
  char id[STORE_ID_LEN];
} run_task;

/* A terminal transition the store could not write (disk full), retried by the guard. */
typedef struct deferred {
  char id[STORE_ID_LEN];
  run_state to;
  char *result, *error, *ev_type, *ev;
  struct deferred *next;
} deferred;

struct jobs {
  jobs_config cfg;
  char data_dir[2048];
  store *st;
  sse_hub *hub;
  metrics *m;
  task_pool *pool;
  pthread_mutex_t mu; /* serialises the queue-full check with the insert; fault_msg, deferred */
  pthread_cond_t cv;  /* the guard's timer; runs waiting for the storage */
  int stopping;
  int busy; /* runs executing (jobs mutex) */
  /* storage */
  atomic_int fault; /* 1 while the data directory cannot take writes */
  char fault_msg[320];
  deferred *deferred;
  pthread_t guard;
  int guard_started;
};

double jobs_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double mono_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static char *json_text(cJSON *o) {
  char *t = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  return t;
}

/* ---- storage faults (disk full) -------------------------------------------------- */

#define RESERVE_BYTES (4L << 20) /* <data>/reserve: freed when a write fails */

static int match_any(const pool_task *t, void *arg) {
  (void)t;
  (void)arg;
  return 1;
}

static void reserve_path(const jobs *j, char *out, size_t len) {
  snprintf(out, len, "%s/reserve", j->data_dir);
}

/* Writes the reserve file (RESERVE_BYTES of zeros, synced). 0 or -1. */
static int make_reserve(const jobs *j) {
  char path[2100];
  reserve_path(j, path, sizeof path);
  struct stat sb;
  if (stat(path, &sb) == 0 && sb.st_size >= RESERVE_BYTES) return 0;
  int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return -1;
  static const char zeros[65536];
  long done = 0;
  while (done < RESERVE_BYTES) {
    ssize_t n = write(fd, zeros, sizeof zeros);
    if (n <= 0) break;
    done += n;
  }
  int ok = done >= RESERVE_BYTES && fsync(fd) == 0;
  close(fd);
  if (!ok) unlink(path);
  return ok ? 0 : -1;
}

/* Free bytes for this process in the data directory; -1 if unknown. */
static double free_bytes(const jobs *j) {
  struct statvfs v;
  if (statvfs(j->data_dir, &v) != 0) return -1;
  return (double)v.f_bavail * (double)v.f_frsize;
}

/* Enters the fault state: the reserve is released (so the failure records below fit), every
 * running run is stopped (it fails with code "storage"), queued runs wait, submissions get
 * 503 and /readyz says not ready until the guard sees the directory writable again. */
static void storage_fault(jobs *j, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void storage_fault(jobs *j, const char *fmt, ...) {
  if (atomic_exchange(&j->fault, 1)) return;
  char msg[320];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  pthread_mutex_lock(&j->mu);
  snprintf(j->fault_msg, sizeof j->fault_msg, "%s", msg);
  pthread_mutex_unlock(&j->mu);
  char path[2100];
  reserve_path(j, path, sizeof path);
  unlink(path);
  SRV_LOG(ERROR, "storage: %s; running runs stop (code storage), submissions get 503", msg);
  pool_cancel_matching(j->pool, POOL_LANE_RUN, match_any, NULL, POOL_CANCEL_STORAGE);
}

int jobs_storage_fault(jobs *j, char *why, size_t len) {
  if (!atomic_load(&j->fault)) return 0;
  if (why) {
    pthread_mutex_lock(&j->mu);
    snprintf(why, len, "%s", j->fault_msg);
    pthread_mutex_unlock(&j->mu);
  }
  return 1;
}

static void publish(jobs *j, const char *id, const char *type, cJSON *data) {
  char *t = json_text(data);
  if (store_append_event(j->st, id, type, t, NULL) != STORE_OK)
    storage_fault(j, "the store could not record a %s event", type);
  free(t);
  sse_hub_notify(j->hub, id);
}

/* One log line per run transition: "run <id> <from> -> <to>", the error's code and where
 * for a failure. */
static void log_transition(const char *id, run_state from, run_state to, const cJSON *error) {
  const cJSON *code = cJSON_GetObjectItemCaseSensitive(error, "code");
  const cJSON *where = cJSON_GetObjectItemCaseSensitive(error, "where");
  SRV_LOG(INFO, "run %s %s -> %s%s%s%s%s", id, run_state_names[from], run_state_names[to],
          cJSON_IsString(code) ? " code=" : "", cJSON_IsString(code) ? code->valuestring : "",
          cJSON_IsString(where) ? " where=" : "", cJSON_IsString(where) ? where->valuestring : "");
}

static int transition(jobs *j, const char *id, run_state from, run_state to, const char *result,
                      cJSON *error, const char *ev_type, cJSON *ev) {
  char *e = error ? cJSON_PrintUnformatted(error) : NULL;
  char *t = json_text(ev);
  int rc = store_transition(j->st, id, from, to, jobs_now(), result, e, ev_type, t);
  if (rc == STORE_OK) log_transition(id, from, to, error);
  if (rc == STORE_EIO && from == RUN_RUNNING) {
    /* the end of a run must be recorded: keep it and retry when the store can write */
    storage_fault(j, "the store could not record that run %s %s", id, ev_type);
    deferred *d = calloc(1, sizeof *d);
    if (d) {
      snprintf(d->id, sizeof d->id, "%s", id);
      d->to = to;
      d->result = result ? strdup(result) : NULL;
      d->error = e;
      d->ev_type = strdup(ev_type);
      d->ev = t;
      e = t = NULL;
      pthread_mutex_lock(&j->mu);
      d->next = j->deferred;
      j->deferred = d;
      pthread_mutex_unlock(&j->mu);
    }
  } else if (rc == STORE_EIO) {
    storage_fault(j, "the store could not record that run %s %s", id, ev_type);
  }
  free(e);
  free(t);
  sse_hub_notify(j->hub, id);
  return rc;
}

static void deferred_free(deferred *d) {
  free(d->result);
  free(d->error);
  free(d->ev_type);
  free(d->ev);
  free(d);
}

/* Writes the deferred transitions; returns how many are still pending. */
static int retry_deferred(jobs *j) {
  pthread_mutex_lock(&j->mu);
  deferred *list = j->deferred;
  j->deferred = NULL;
  pthread_mutex_unlock(&j->mu);
  int left = 0;
  deferred *keep = NULL;
  for (deferred *d = list, *next; d; d = next) {
    next = d->next;
    int rc = store_transition(j->st, d->id, RUN_RUNNING, d->to, jobs_now(), d->result, d->error,
                              d->ev_type, d->ev);
    if (rc == STORE_OK) log_transition(d->id, RUN_RUNNING, d->to, NULL);
    if (rc == STORE_EIO) {
      d->next = keep;
      keep = d;
      left++;
      continue;
    }
    sse_hub_notify(j->hub, d->id);
    deferred_free(d);
  }
  if (keep) {
    pthread_mutex_lock(&j->mu);
    deferred **end = &keep;
    while (*end)
      end = &(*end)->next;
    *end = j->deferred;
    j->deferred = keep;
    pthread_mutex_unlock(&j->mu);
  }
  return left;
}

/* The guard: every 0.5 s, enters the fault state when free space falls below
 * min_free_bytes; in it, retries the deferred transitions and leaves it once they are
 * written, the space is back (min_free + the reserve) and the reserve is rewritten. */
static void *guard_main(void *arg) {
  jobs *j = arg;
  pthread_mutex_lock(&j->mu);
  while (!j->stopping) {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    ts.tv_nsec += 500000000L;
    if (ts.tv_nsec >= 1000000000L) {
      ts.tv_sec++;
      ts.tv_nsec -= 1000000000L;
    }
    pthread_cond_timedwait(&j->cv, &j->mu, &ts);
    if (j->stopping) break;
    pthread_mutex_unlock(&j->mu);
    double fb = free_bytes(j);
    if (!atomic_load(&j->fault)) {
      if (j->cfg.min_free_bytes > 0 && fb >= 0 && fb < j->cfg.min_free_bytes)
        storage_fault(j, "%.1f MB free in %s, below the minimum of %.1f MB (--min-free-mb)",
                      fb / 1048576.0, j->data_dir, j->cfg.min_free_bytes / 1048576.0);
    } else if (retry_deferred(j) == 0 &&
               (fb < 0 || fb >= j->cfg.min_free_bytes + (double)RESERVE_BYTES) &&
               make_reserve(j) == 0) {
      atomic_store(&j->fault, 0);
      SRV_LOG(INFO, "storage: writable again (%.1f MB free); runs and submissions resume",
              fb / 1048576.0);
      pthread_cond_broadcast(&j->cv);
    }
    pthread_mutex_lock(&j->mu);
  }
  pthread_mutex_unlock(&j->mu);
  return NULL;
}

/* A worker about to start a run waits while the storage is faulty (the run stays queued).
 * Returns 0 to go on, -1 when the server stops or the task was cancelled meanwhile. */
static int wait_writable(jobs *j, run_task *rt) {
  pthread_mutex_lock(&j->mu);
  while (atomic_load(&j->fault) && !j->stopping) {
    int c = atomic_load(&rt->task.cancel);
    if (c != POOL_CANCEL_NONE && c != POOL_CANCEL_STORAGE) break;
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    ts.tv_sec += 1;
    pthread_cond_timedwait(&j->cv, &j->mu, &ts);
  }
  int go = !atomic_load(&j->fault) && !j->stopping;
  pthread_mutex_unlock(&j->mu);
  int storage = POOL_CANCEL_STORAGE; /* a flag set while it waited in the queue */
  atomic_compare_exchange_strong(&rt->task.cancel, &storage, POOL_CANCEL_NONE);
  return go ? 0 : -1;
}

static cJSON *state_event(const char *id, run_state st) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "id", id);
  cJSON_AddStringToObject(o, "status", run_state_names[st]);
  return o;
}

/* ---- the run of one scenario ---------------------------------------------------- */

typedef struct run_ctx {
  jobs *j;
  run_task *rt;
  const char *id;
  FILE *traj;
  int write_error;  /* errno of a failed trajectory write, or -1; 0 = none */
  int over_limit;   /* the trajectory passed max_traj_bytes */
  double wall0;     /* monotonic start (s) */
  double last_emit; /* monotonic time of the last progress event (s) */
  double last_fraction;
} run_ctx;

static int ctx_cancelled(run_ctx *c) {
  return atomic_load(&c->rt->task.cancel) != POOL_CANCEL_NONE;
}

/* The statics' and relaxation's cancel hook: the same flag as the step loop. */
static int ctx_stop(void *user) {
  return ctx_cancelled(user);
}

static int on_header(void *user, const sim_channels *ch) {
  run_ctx *c = user;
  if (api_traj_write_header(c->traj, ch)) {
    c->write_error = errno ? errno : -1;
    return 1;
  }
  return ctx_cancelled(c);
}

static int on_sample(void *user, double t_s, const double *row, int n) {
  run_ctx *c = user;
  if (api_traj_write_row(c->traj, t_s, row, n)) {
    c->write_error = errno ? errno : -1;
    return 1;
  }
  if (c->j->cfg.max_traj_bytes > 0 && (double)ftello(c->traj) > c->j->cfg.max_traj_bytes) {
    c->over_limit = 1;
    return 1;
  }
  return ctx_cancelled(c);
}

/* Flushes and fsyncs the trajectory, and its directory entry (a new file), then closes it.
 * *sync_s gets the time the flush and syncs took. Returns 0 or an errno. */
static int close_synced(jobs *j, FILE *f, double *sync_s) {
  double t0 = mono_now();
  int err = 0;
  if (fflush(f) != 0 || fsync(fileno(f)) != 0) err = errno ? errno : EIO;
  if (fclose(f) != 0 && !err) err = errno ? errno : EIO;
  char dir[2100];
  snprintf(dir, sizeof dir, "%s/runs", j->data_dir);
  int dfd = open(dir, O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    if (fsync(dfd) != 0 && !err && errno != EINVAL) err = errno;
    close(dfd);
  }
  *sync_s = mono_now() - t0;
  return err;
}

static int on_progress(void *user, double t_s, double fraction) {
  run_ctx *c = user;
  if (ctx_cancelled(c)) return 1;
  double now = mono_now();
  if (c->last_emit > 0 && now - c->last_emit < c->j->cfg.progress_min_interval_s && fraction < 1.0)
    return 0;
  c->last_emit = now;
  c->last_fraction = fraction;
  double wall = now - c->wall0;
  cJSON *o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "fraction", fraction);
  cJSON_AddNumberToObject(o, "t_s", t_s);
  cJSON_AddNumberToObject(o, "wall_s", wall);
  if (fraction > 0 && wall > 0) {
    cJSON_AddNumberToObject(o, "eta_s", wall * (1.0 - fraction) / fraction);
    cJSON_AddNumberToObject(o, "speed", t_s / wall);
  } else {
    cJSON_AddNullToObject(o, "eta_s");
    cJSON_AddNullToObject(o, "speed");
  }
  store_set_progress(c->j->st, c->id, fraction, t_s);
  publish(c->j, c->id, "progress", o);
  return 0;
}

static cJSON *error_json(const char *code, const char *message, const char *where, double t_s) {
  cJSON *e = cJSON_CreateObject();
  cJSON_AddStringToObject(e, "code", code);
  cJSON_AddStringToObject(e, "message", message);
  if (where && *where) cJSON_AddStringToObject(e, "where", where);
  if (t_s > 0) cJSON_AddNumberToObject(e, "t_s", t_s);
  return e;
}

static const char *sim_code_name(int code) {
  switch (code) {
  case SIM_EINVAL:
    return "invalid";
  case SIM_ENOMEM:
    return "out-of-memory";
  case SIM_EDIVERGED:
    return "diverged";
  case SIM_ENOCONVERGE:
    return "no-convergence";
  default:
    return "error";
  }
}

static void fail_run(jobs *j, const char *id, cJSON *err) {
  cJSON *ev = state_event(id, RUN_FAILED);
  cJSON_AddItemToObject(ev, "error", cJSON_Duplicate(err, 1));
  transition(j, id, RUN_RUNNING, RUN_FAILED, NULL, err, "failed", ev);
  cJSON_Delete(err);
}

/* 1 when a user's cancel of the run is on record (it must not be re-queued). */
static int cancel_was_asked(jobs *j, const char *id) {
  store_run r;
  if (store_get(j->st, id, 0, &r) != STORE_OK) return 0;
  int asked = r.cancel_requested;
  store_run_clear(&r);
  return asked;
}

static void execute(jobs *j, run_task *rt) {
  const char *id = rt->id;
  if (wait_writable(j, rt) != 0) return; /* stays queued: the next start runs it */
  store_run r;
  if (store_get(j->st, id, 1, &r) != STORE_OK) return;
  if (r.state != RUN_QUEUED) { /* cancelled while queued, or already handled */
    store_run_clear(&r);
    return;
  }
  cJSON *ev = state_event(id, RUN_RUNNING);
  cJSON_AddNumberToObject(ev, "attempt", r.attempts + 1);
  cJSON_AddNumberToObject(ev, "worker", rt->task.worker);
  int claim = transition(j, id, RUN_QUEUED, RUN_RUNNING, NULL, NULL, "running", ev);
  if (claim != STORE_OK) {
    store_run_clear(&r);
    if (claim == STORE_EIO) execute(j, rt); /* still queued: wait for the storage, again */
    return;
  }
  double wall0 = mono_now();
  pthread_mutex_lock(&j->mu);
  j->busy++;
  pthread_mutex_unlock(&j->mu);

  api_scenario *sc = NULL;
  api_errors errs;
  memset(&errs, 0, sizeof errs);
  const char *text = r.scenario ? r.scenario : "";
  if (api_scenario_parse(text, strlen(text), &sc, &errs) != 0) {
    char msg[512];
    snprintf(msg, sizeof msg, "the stored scenario no longer validates: %s %s",
             errs.n ? errs.items[0].pointer : "", errs.n ? errs.items[0].message : "");
    fail_run(j, id, error_json("invalid-scenario", msg, NULL, 0));
    goto out;
  }
  char path[2300];
  snprintf(path, sizeof path, "%s/runs/%s.csv", j->data_dir, id);
  run_ctx c = {.j = j, .rt = rt, .id = id, .wall0 = wall0};
  /* cancel and shutdown reach the initial statics/relaxation and the inverse statics */
  sc->relax.cancel = (sim_cancel){.stop = ctx_stop, .user = &c};
  sc->control.inverse.statics.relax.cancel = sc->relax.cancel;
  api_traj_index_remove(path); /* the file starts again */
  c.traj = fopen(path, "w");
  if (!c.traj) {
    char msg[2600];
    snprintf(msg, sizeof msg, "cannot write the trajectory file %s: %s", path, strerror(errno));
    storage_fault(j, "%s", msg);
    fail_run(j, id, error_json("storage", msg, NULL, 0));
    metrics_run_finished(j->m, RUN_FAILED, 0);
    goto out;
  }
  setvbuf(c.traj, NULL, _IOFBF, 1 << 16);
  api_run_sink sink = {
      .user = &c, .on_header = on_header, .on_sample = on_sample, .on_progress = on_progress};
  cJSON *summary = NULL;
  sim_error serr;
  memset(&serr, 0, sizeof serr);
  int rc = api_run(sc, &sink, &summary, &serr);
  /* durable before "succeeded": the rows are on disk when the state says so */
  double sync_s = 0;
  int cerr = close_synced(j, c.traj, &sync_s);
  if (cerr && !c.write_error) c.write_error = cerr;
  double wall = mono_now() - wall0;
  int cancel = atomic_load(&rt->task.cancel);
  if (c.write_error) {
    cJSON_Delete(summary);
    char msg[512];
    snprintf(msg, sizeof msg, "writing the trajectory file failed: %s",
             c.write_error > 0 ? strerror(c.write_error) : "I/O error");
    storage_fault(j, "%s (run %s)", msg, id);
    fail_run(j, id, error_json("storage", msg, NULL, 0));
    metrics_run_finished(j->m, RUN_FAILED, wall);
  } else if (c.over_limit) {
    cJSON_Delete(summary);
    char msg[256];
    snprintf(msg, sizeof msg,
             "the trajectory passed this server's limit of %.0f MB per run "
             "(--max-trajectory-mb); raise simulation.output_dt_s",
             j->cfg.max_traj_bytes / 1048576.0);
    fail_run(j, id, error_json("output-limit", msg, "/simulation/output_dt_s", 0));
    metrics_run_finished(j->m, RUN_FAILED, wall);
  } else if (rc == SIM_CANCELLED && cancel == POOL_CANCEL_STORAGE) {
    cJSON_Delete(summary);
    char why[320], msg[400];
    jobs_storage_fault(j, why, sizeof why);
    snprintf(msg, sizeof msg, "the data directory cannot take writes: %s; the run was stopped",
             why);
    fail_run(j, id, error_json("storage", msg, NULL, 0));
    metrics_run_finished(j->m, RUN_FAILED, wall);
  } else if (rc == 0) {
    cJSON *warnings = cJSON_GetObjectItemCaseSensitive(summary, "warnings");
    cJSON *wi;
    cJSON_ArrayForEach(wi,
                       warnings) { /* {code, message, line, t_first_s, count} as in the result */
      cJSON *o = cJSON_IsObject(wi) ? cJSON_Duplicate(wi, 1) : cJSON_CreateObject();
      if (cJSON_IsString(wi)) cJSON_AddStringToObject(o, "message", wi->valuestring);
      if (cJSON_GetObjectItemCaseSensitive(o, "message"))
        publish(j, id, "warning", o);
      else
        cJSON_Delete(o);
    }
    char *result = cJSON_PrintUnformatted(summary);
    cJSON_Delete(summary);
    cJSON *done = state_event(id, RUN_SUCCEEDED);
    cJSON_AddNumberToObject(done, "wall_s", wall);
    cJSON_AddNumberToObject(done, "fsync_s", sync_s);
    char link[128];
    snprintf(link, sizeof link, "/v1/runs/%s/result", id);
    cJSON_AddStringToObject(done, "result", link);
    transition(j, id, RUN_RUNNING, RUN_SUCCEEDED, result ? result : "{}", NULL, "succeeded", done);
    free(result);
    metrics_run_finished(j->m, RUN_SUCCEEDED, wall);
  } else if (rc == SIM_CANCELLED && cancel == POOL_CANCEL_SHUTDOWN && !cancel_was_asked(j, id)) {
    cJSON *o = state_event(id, RUN_QUEUED);
    cJSON_AddStringToObject(o, "reason", "server shutting down; the run will restart");
    transition(j, id, RUN_RUNNING, RUN_QUEUED, NULL, NULL, "requeued", o);
  } else if (rc == SIM_CANCELLED) {
    cJSON *o = state_event(id, RUN_CANCELLED);
    cJSON_AddNumberToObject(o, "wall_s", wall);
    transition(j, id, RUN_RUNNING, RUN_CANCELLED, NULL, NULL, "cancelled", o);
    metrics_run_finished(j->m, RUN_CANCELLED, wall);
  } else {
    fail_run(j, id, error_json(sim_code_name(serr.code), serr.message, serr.where, serr.t_s));
    metrics_run_finished(j->m, RUN_FAILED, wall);
  }
out:
  api_scenario_free(sc);
  store_run_clear(&r);
  pthread_mutex_lock(&j->mu);
  j->busy--;
  pthread_mutex_unlock(&j->mu);
}

static void run_task_run(pool_task *t, void **local) {
  (void)local;
  run_task *rt = (run_task *)t;
  execute(rt->j, rt);
}

static void run_task_free(pool_task *t) {
  free(t);
}

pool_lane_config jobs_lane_config(int workers, int queue_max) {
  return (pool_lane_config){.threads = workers < 1 ? 1 : workers,
                            .queue_max = queue_max < 1 ? 1 : queue_max,
                            .dropped = run_task_free,
                            .local_free = NULL,
                            .low_priority = 1};
}

/* Queues a run task for id; caller holds the jobs mutex. */
static int enqueue_locked(jobs *j, const char *id, int priority, int unbounded) {
  run_task *rt = calloc(1, sizeof *rt);
  if (!rt) return STORE_EIO;
  rt->j = j;
  snprintf(rt->id, sizeof rt->id, "%s", id);
  rt->task.lane = POOL_LANE_RUN;
  rt->task.priority = priority;
  rt->task.run = run_task_run;
  rt->task.done = run_task_free;
  int rc = pool_submit(j->pool, &rt->task, unbounded);
  if (rc != POOL_OK) free(rt);
  return rc == POOL_OK ? 0 : rc == POOL_FULL ? JOBS_FULL : JOBS_STOPPING;
}

/* Re-queues what a previous process left queued or running. */
static void recover(jobs *j) {
  enum { BATCH = 256 };
  char(*ids)[STORE_ID_LEN] = malloc(BATCH * sizeof *ids);
  if (!ids) return;
  int n = 0, requeued = 0, failed = 0, cancelled = 0;
  /* running -> queued (or failed); loop until none is left in running */
  do {
    if (store_ids_in_state(j->st, RUN_RUNNING, ids, BATCH, &n) != STORE_OK) break;
    for (int i = 0; i < n; i++) {
      store_run r;
      if (store_get(j->st, ids[i], 0, &r) != STORE_OK) continue;
      if (r.cancel_requested) { /* cancelled before the stop: never resurrected */
        cJSON *ev = state_event(ids[i], RUN_CANCELLED);
        cJSON_AddStringToObject(ev, "reason", "cancelled before the server stopped");
        transition(j, ids[i], RUN_RUNNING, RUN_CANCELLED, NULL, NULL, "cancelled", ev);
        cancelled++;
      } else if (r.attempts >= j->cfg.max_attempts) {
        char msg[256];
        snprintf(msg, sizeof msg,
                 "the server stopped during this run %d times (max_attempts %d); giving up",
                 r.attempts, j->cfg.max_attempts);
        cJSON *err = error_json("interrupted", msg, NULL, 0);
        cJSON *ev = state_event(ids[i], RUN_FAILED);
        cJSON_AddItemToObject(ev, "error", cJSON_Duplicate(err, 1));
        transition(j, ids[i], RUN_RUNNING, RUN_FAILED, NULL, err, "failed", ev);
        cJSON_Delete(err);
        failed++;
      } else {
        cJSON *ev = state_event(ids[i], RUN_QUEUED);
        cJSON_AddStringToObject(ev, "reason", "the server restarted while the run was running");
        transition(j, ids[i], RUN_RUNNING, RUN_QUEUED, NULL, NULL, "requeued", ev);
      }
      store_run_clear(&r);
    }
  } while (n == BATCH);
  /* every queued run, oldest first */
  long counts[RUN_STATE_COUNT];
  if (store_count(j->st, counts) == STORE_OK && counts[RUN_QUEUED] > 0) {
    char(*all)[STORE_ID_LEN] = malloc((size_t)counts[RUN_QUEUED] * sizeof *all);
    int m = 0;
    if (all &&
        store_ids_in_state(j->st, RUN_QUEUED, all, (int)counts[RUN_QUEUED], &m) == STORE_OK) {
      pthread_mutex_lock(&j->mu);
      for (int i = 0; i < m; i++)
        if (enqueue_locked(j, all[i], POOL_PRIO_NORMAL, 1) == 0) requeued++;
      pthread_mutex_unlock(&j->mu);
    }
    free(all);
  }
  free(ids);
  if (requeued || failed || cancelled)
    SRV_LOG(INFO, "recovery: %d run(s) re-queued, %d failed after too many attempts, %d cancelled",
            requeued, failed, cancelled);
}

jobs *jobs_create(const jobs_config *cfg, task_pool *p, store *st, sse_hub *hub, metrics *m,
                  char *err, size_t errlen) {
  jobs *j = calloc(1, sizeof *j);
  if (!j) {
    snprintf(err, errlen, "out of memory");
    return NULL;
  }
  j->cfg = *cfg;
  if (j->cfg.max_attempts < 1) j->cfg.max_attempts = 1;
  snprintf(j->data_dir, sizeof j->data_dir, "%s", cfg->data_dir);
  j->cfg.data_dir = j->data_dir;
  j->pool = p;
  j->st = st;
  j->hub = hub;
  j->m = m;
  pthread_mutex_init(&j->mu, NULL);
  pthread_cond_init(&j->cv, NULL);
  atomic_init(&j->fault, 0);
  char dir[2100];
  snprintf(dir, sizeof dir, "%s/runs", j->data_dir);
  if (mkdir(dir, 0755) != 0 && errno != EEXIST) {
    snprintf(err, errlen, "cannot create %s: %s", dir, strerror(errno));
    jobs_free(j);
    return NULL;
  }
  if (make_reserve(j) != 0)
    storage_fault(j, "cannot write the %ld MB reserve file in %s: %s", RESERVE_BYTES >> 20,
                  j->data_dir, strerror(errno));
  recover(j);
  if (pthread_create(&j->guard, NULL, guard_main, j) != 0) {
    snprintf(err, errlen, "cannot start the storage guard thread");
    jobs_free(j);
    return NULL;
  }
  j->guard_started = 1;
  return j;
}

void jobs_stop(jobs *j) {
  if (!j) return;
  pthread_mutex_lock(&j->mu);
  j->stopping = 1;
  pthread_cond_broadcast(&j->cv);
  pthread_mutex_unlock(&j->mu);
  if (j->guard_started) {
    pthread_join(j->guard, NULL);
    j->guard_started = 0;
  }
}

void jobs_free(jobs *j) {
  if (!j) return;
  jobs_stop(j);
  while (j->deferred) { /* unrecorded: the next start finds these runs running and recovers them */
    deferred *d = j->deferred;
    j->deferred = d->next;
    deferred_free(d);
  }
  pthread_cond_destroy(&j->cv);
  pthread_mutex_destroy(&j->mu);
  free(j);
}

int jobs_submit(jobs *j, const store_run *r) {
  return jobs_submit_at(j, r, POOL_PRIO_NORMAL, 0);
}

int jobs_submit_at(jobs *j, const store_run *r, int priority, unsigned flags) {
  pthread_mutex_lock(&j->mu);
  int rc;
  pool_lane_stats ls;
  pool_stats(j->pool, POOL_LANE_RUN, &ls);
  if (j->stopping) {
    rc = JOBS_STOPPING;
  } else if (atomic_load(&j->fault)) {
    rc = JOBS_STORAGE;
  } else if (!(flags & JOBS_UNBOUNDED) && pool_full(j->pool, POOL_LANE_RUN, priority)) {
    rc = JOBS_FULL;
  } else {
    cJSON *ev = state_event(r->id, RUN_QUEUED);
    cJSON_AddNumberToObject(ev, "position", ls.queued + 1);
    char *t = json_text(ev);
    rc = store_insert(j->st, r, "queued", t);
    free(t);
    if (rc == STORE_OK) SRV_LOG(INFO, "run %s queued name=%s", r->id, r->name);
    if (rc == STORE_EIO) {
      pthread_mutex_unlock(&j->mu);
      storage_fault(j, "the store could not record a new run");
      return JOBS_STORAGE;
    }
    /* the slot was checked above under the mutex: unbounded here. On failure the run stays
     * queued in the store and the next start recovers it. */
    if (rc == STORE_OK) {
      int q = enqueue_locked(j, r->id, priority, 1);
      if (q == JOBS_STOPPING)
        rc = JOBS_STOPPING;
      else if (q != 0)
        rc = STORE_EIO;
    }
  }
  pthread_mutex_unlock(&j->mu);
  return rc;
}

static int match_id(const pool_task *t, void *arg) {
  return strcmp(((const run_task *)t)->id, arg) == 0;
}

int jobs_cancel(jobs *j, const char *id, run_state *state) {
  cJSON *ev = state_event(id, RUN_CANCELLED);
  cJSON_AddStringToObject(ev, "reason", "cancelled while queued");
  int rc = transition(j, id, RUN_QUEUED, RUN_CANCELLED, NULL, NULL, "cancelled", ev);
  if (rc == STORE_OK) {
    /* its queue slot frees at once (a worker would only skip it) */
    pool_unqueue_matching(j->pool, POOL_LANE_RUN, match_id, (void *)(uintptr_t)id, run_task_free);
    metrics_run_finished(j->m, RUN_CANCELLED, 0);
    *state = RUN_CANCELLED;
    return STORE_OK;
  }
  if (rc != STORE_CONFLICT) return rc;
  store_run r;
  rc = store_get(j->st, id, 0, &r);
  if (rc != STORE_OK) return rc;
  *state = r.state;
  store_run_clear(&r);
  if (run_state_terminal(*state)) return STORE_CONFLICT;
  /* running: persist the request first (a restart then cancels instead of re-queueing it),
   * then flag the task; its step loop, statics or relaxation stop within milliseconds */
  rc = store_set_cancel_requested(j->st, id);
  if (rc != STORE_OK) return rc;
  pool_cancel_matching(j->pool, POOL_LANE_RUN, match_id, (void *)(uintptr_t)id, POOL_CANCEL_USER);
  return STORE_OK;
}

int jobs_depth(jobs *j) {
  pool_lane_stats ls;
  pool_stats(j->pool, POOL_LANE_RUN, &ls);
  return ls.queued;
}

int jobs_capacity(jobs *j) {
  pool_lane_stats ls;
  pool_stats(j->pool, POOL_LANE_RUN, &ls);
  return ls.queue_max;
}

int jobs_workers(jobs *j) {
  pool_lane_stats ls;
  pool_stats(j->pool, POOL_LANE_RUN, &ls);
  return ls.threads;
}

int jobs_busy(jobs *j) {
  pthread_mutex_lock(&j->mu);
  int n = j->busy;
  pthread_mutex_unlock(&j->mu);
  return n;
}

int jobs_full(jobs *j, int priority) {
  return pool_full(j->pool, POOL_LANE_RUN, priority);
}

int jobs_retry_after_s(jobs *j) {
  return pool_retry_after_s(j->pool, POOL_LANE_RUN, 600);
}
