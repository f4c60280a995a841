/* server/jobs.c - queue and workers (see jobs.h for the design). */
#include "server/jobs.h"

#include <dirent.h>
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
#include "server/traj_db.h"

/* One run on the pool (freed by its done callback). */
typedef struct run_task {
  pool_task task;
  jobs *j;
  char id[STORE_ID_LEN];
  /* shared store: a claimer task claims queued runs until none is left */
  int claimer;
  long long token;              /* lease token of the run it runs (0 = none: sqlite) */
  atomic_int lost;              /* the lease is lost: another replica has the run */
  struct run_task *next_active; /* the jobs' active list (jobs mutex) */
} run_task;

/* A terminal transition the store could not write (disk full), retried by the guard. */
typedef struct deferred {
  char id[STORE_ID_LEN];
  long long token;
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
  /* shared store */
  int shared;
  char replica[64];
  char owner[128];     /* lease owner: replica/pid-random, unique per process */
  atomic_int db_down;  /* the store does not answer */
  atomic_int claimers; /* claimer tasks queued or running */
  run_task *active;    /* runs this process runs under a lease (jobs mutex) */
  pthread_t poller;
  int poller_started;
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

/* A shared store did not answer: not ready, no claims, submissions 503, until a ping
 * answers (the poller). Running runs go on. */
static void db_fault(jobs *j, const char *what) {
  if (!atomic_exchange(&j->db_down, 1))
    SRV_LOG(ERROR, "store: the database does not answer (%s); not ready until it does", what);
}

/* A store write failed: the database (shared store) or the data directory (sqlite). */
static void store_failed(jobs *j, const char *what, const char *id) {
  if (j->shared)
    db_fault(j, what);
  else
    storage_fault(j, "the store could not record %s%s%s", what, id ? " of run " : "", id ? id : "");
}

static int publish_tok(jobs *j, const char *id, const char *type, cJSON *data, long long token) {
  char *t = json_text(data);
  int rc = store_append_event_fenced(j->st, id, type, t, token, NULL);
  if (rc == STORE_EIO) store_failed(j, "an event", id);
  free(t);
  sse_hub_notify(j->hub, id);
  return rc;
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

static int transition_tok(jobs *j, const char *id, run_state from, run_state to, const char *result,
                          cJSON *error, const char *ev_type, cJSON *ev, long long token) {
  char *e = error ? cJSON_PrintUnformatted(error) : NULL;
  char *t = json_text(ev);
  int rc = store_transition_fenced(j->st, id, from, to, jobs_now(), result, e, ev_type, t, token);
  if (rc == STORE_OK) log_transition(id, from, to, error);
  if (rc == STORE_FENCED && token > 0) {
    SRV_LOG(WARN, "run %s: lease lost (token %lld): another replica has it; '%s' not recorded", id,
            token, ev_type ? ev_type : "?");
  } else if (rc == STORE_EIO && from == RUN_RUNNING && token >= 0) {
    /* the end of a run must be recorded: keep it and retry when the store can write */
    store_failed(j, "the end of a run", id);
    deferred *d = calloc(1, sizeof *d);
    if (d) {
      snprintf(d->id, sizeof d->id, "%s", id);
      d->token = token;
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
    store_failed(j, "a state change", id);
  }
  free(e);
  free(t);
  sse_hub_notify(j->hub, id);
  return rc;
}

static int transition(jobs *j, const char *id, run_state from, run_state to, const char *result,
                      cJSON *error, const char *ev_type, cJSON *ev) {
  return transition_tok(j, id, from, to, result, error, ev_type, ev, 0);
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
    int rc = store_transition_fenced(j->st, d->id, RUN_RUNNING, d->to, jobs_now(), d->result,
                                     d->error, d->ev_type, d->ev, d->token);
    if (rc == STORE_OK) log_transition(d->id, RUN_RUNNING, d->to, NULL);
    if (rc == STORE_FENCED)
      SRV_LOG(WARN, "run %s: lease lost while its end waited for the store; not recorded", d->id);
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
  return atomic_load(&c->rt->task.cancel) != POOL_CANCEL_NONE || atomic_load(&c->rt->lost);
}

/* The statics' and relaxation's cancel hook: the same flag as the step loop. */
static int ctx_stop(void *user) {
  return ctx_cancelled(user);
}

static int on_header(void *user, const sim_channels *ch) {
  run_ctx *c = user;
  if (!c->traj) return ctx_cancelled(c); /* simulation.trajectory false: the summary only */
  if ((c->j->cfg.traj_text ? api_traj_write_header : api_traj_bin_write_header)(c->traj, ch)) {
    c->write_error = errno ? errno : -1;
    return 1;
  }
  return ctx_cancelled(c);
}

static int on_sample(void *user, double t_s, const double *row, int n) {
  run_ctx *c = user;
  if (!c->traj) return ctx_cancelled(c);
  if ((c->j->cfg.traj_text ? api_traj_write_row : api_traj_bin_write_row)(c->traj, t_s, row, n)) {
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
  if (c->rt->token) {
    /* shared store: the progress write renews the lease; a lost lease stops the run */
    int cancel = 0;
    int rc = store_renew(c->j->st, c->id, c->rt->token, jobs_now(), c->j->cfg.lease_s, fraction,
                         t_s, &cancel);
    if (rc == STORE_FENCED) {
      atomic_store(&c->rt->lost, 1);
      cJSON_Delete(o);
      return 1;
    }
    if (rc == STORE_EIO) db_fault(c->j, "progress");
    if (cancel) atomic_store(&c->rt->task.cancel, POOL_CANCEL_USER);
  } else {
    store_set_progress(c->j->st, c->id, fraction, t_s);
  }
  publish_tok(c->j, c->id, "progress", o, c->rt->token);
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

static void fail_run(jobs *j, const char *id, long long token, cJSON *err) {
  cJSON *ev = state_event(id, RUN_FAILED);
  cJSON_AddItemToObject(ev, "error", cJSON_Duplicate(err, 1));
  transition_tok(j, id, RUN_RUNNING, RUN_FAILED, NULL, err, "failed", ev, token);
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

static void run_claimed(jobs *j, run_task *rt, store_run *rr);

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
  run_claimed(j, rt, &r);
}

/* Runs the claimed (running) run r of task rt to its end, writing its events, trajectory
 * and final state (fenced by rt->token with a shared store); frees r's strings. */
static void run_claimed(jobs *j, run_task *rt, store_run *rr) {
  const char *id = rt->id;
  store_run r = *rr;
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
    fail_run(j, id, rt->token, error_json("invalid-scenario", msg, NULL, 0));
    goto out;
  }
  char path[2300];
  snprintf(path, sizeof path, "%s/runs/%s.csv", j->data_dir, id);
  run_ctx c = {.j = j, .rt = rt, .id = id, .wall0 = wall0};
  /* cancel and shutdown reach the initial statics/relaxation and the inverse statics */
  sc->relax.cancel = (sim_cancel){.stop = ctx_stop, .user = &c};
  sc->control.inverse.statics.relax.cancel = sc->relax.cancel;
  api_traj_index_remove(path);       /* the file starts again */
  if (!sc->trajectory) unlink(path); /* none: not an earlier attempt's either */
  c.traj = sc->trajectory ? fopen(path, "w") : NULL;
  if (sc->trajectory && !c.traj) {
    char msg[2600];
    snprintf(msg, sizeof msg, "cannot write the trajectory file %s: %s", path, strerror(errno));
    storage_fault(j, "%s", msg);
    fail_run(j, id, rt->token, error_json("storage", msg, NULL, 0));
    metrics_run_finished(j->m, RUN_FAILED, 0);
    goto out;
  }
  if (c.traj) setvbuf(c.traj, NULL, _IOFBF, 1 << 16);
  api_run_sink sink = {
      .user = &c, .on_header = on_header, .on_sample = on_sample, .on_progress = on_progress};
  cJSON *summary = NULL;
  sim_error serr;
  memset(&serr, 0, sizeof serr);
  int rc = api_run(sc, &sink, &summary, &serr);
  /* durable before "succeeded": the rows are on disk when the state says so */
  double sync_s = 0;
  int cerr = c.traj ? close_synced(j, c.traj, &sync_s) : 0;
  if (cerr && !c.write_error) c.write_error = cerr;
  double wall = mono_now() - wall0;
  int cancel = atomic_load(&rt->task.cancel);
  int ends = !(rc == SIM_CANCELLED && cancel == POOL_CANCEL_SHUTDOWN && !cancel_was_asked(j, id));
  if (rt->token && !atomic_load(&rt->lost) && ends && !c.write_error) {
    /* shared store: the trajectory goes to the database before the run's end is recorded */
    int up = traj_db_upload(j->st, id, rt->token, path, NULL);
    if (up == STORE_FENCED) atomic_store(&rt->lost, 1);
    if (up == STORE_EIO) {
      /* not recordable now: leave the run to its lease (another attempt runs it) */
      db_fault(j, "the trajectory upload");
      atomic_store(&rt->lost, 1);
    }
  }
  if (atomic_load(&rt->lost)) {
    cJSON_Delete(summary);
    SRV_LOG(WARN, "run %s: this replica's lease (token %lld) is lost; its outcome is discarded", id,
            rt->token);
    unlink(path); /* not the run's trajectory: another attempt writes that */
  } else if (c.write_error) {
    cJSON_Delete(summary);
    char msg[512];
    snprintf(msg, sizeof msg, "writing the trajectory file failed: %s",
             c.write_error > 0 ? strerror(c.write_error) : "I/O error");
    storage_fault(j, "%s (run %s)", msg, id);
    fail_run(j, id, rt->token, error_json("storage", msg, NULL, 0));
    metrics_run_finished(j->m, RUN_FAILED, wall);
  } else if (c.over_limit) {
    cJSON_Delete(summary);
    char msg[256];
    snprintf(msg, sizeof msg,
             "the trajectory passed this server's limit of %.0f MB per run "
             "(--max-trajectory-mb); raise simulation.output_dt_s",
             j->cfg.max_traj_bytes / 1048576.0);
    fail_run(j, id, rt->token, error_json("output-limit", msg, "/simulation/output_dt_s", 0));
    metrics_run_finished(j->m, RUN_FAILED, wall);
  } else if (rc == SIM_CANCELLED && cancel == POOL_CANCEL_STORAGE) {
    cJSON_Delete(summary);
    char why[320], msg[400];
    jobs_storage_fault(j, why, sizeof why);
    snprintf(msg, sizeof msg, "the data directory cannot take writes: %s; the run was stopped",
             why);
    fail_run(j, id, rt->token, error_json("storage", msg, NULL, 0));
    metrics_run_finished(j->m, RUN_FAILED, wall);
  } else if (rc == 0) {
    cJSON *warnings = cJSON_GetObjectItemCaseSensitive(summary, "warnings");
    cJSON *wi;
    cJSON_ArrayForEach(wi,
                       warnings) { /* {code, message, line, t_first_s, count} as in the result */
      cJSON *o = cJSON_IsObject(wi) ? cJSON_Duplicate(wi, 1) : cJSON_CreateObject();
      if (cJSON_IsString(wi)) cJSON_AddStringToObject(o, "message", wi->valuestring);
      if (cJSON_GetObjectItemCaseSensitive(o, "message"))
        publish_tok(j, id, "warning", o, rt->token);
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
    if (transition_tok(j, id, RUN_RUNNING, RUN_SUCCEEDED, result ? result : "{}", NULL, "succeeded",
                       done, rt->token) == STORE_FENCED)
      unlink(path);
    free(result);
    metrics_run_finished(j->m, RUN_SUCCEEDED, wall);
  } else if (rc == SIM_CANCELLED && cancel == POOL_CANCEL_SHUTDOWN && !cancel_was_asked(j, id)) {
    cJSON *o = state_event(id, RUN_QUEUED);
    cJSON_AddStringToObject(o, "reason", "server shutting down; the run will restart");
    transition_tok(j, id, RUN_RUNNING, RUN_QUEUED, NULL, NULL, "requeued", o, rt->token);
    if (rt->token) unlink(path); /* the next attempt may run elsewhere */
  } else if (rc == SIM_CANCELLED) {
    cJSON *o = state_event(id, RUN_CANCELLED);
    cJSON_AddNumberToObject(o, "wall_s", wall);
    transition_tok(j, id, RUN_RUNNING, RUN_CANCELLED, NULL, NULL, "cancelled", o, rt->token);
    metrics_run_finished(j->m, RUN_CANCELLED, wall);
  } else {
    fail_run(j, id, rt->token,
             error_json(sim_code_name(serr.code), serr.message, serr.where, serr.t_s));
    metrics_run_finished(j->m, RUN_FAILED, wall);
  }
out:
  api_scenario_free(sc);
  store_run_clear(&r);
  pthread_mutex_lock(&j->mu);
  j->busy--;
  pthread_mutex_unlock(&j->mu);
}

/* ---- the shared queue ---------------------------------------------------------------- */

static void run_task_run(pool_task *t, void **local);
static void run_task_free(pool_task *t);
static int recover_run(jobs *j, const char *id, long long token);

static int can_claim(jobs *j) {
  return !j->stopping && !atomic_load(&j->fault) && !atomic_load(&j->db_down);
}

/* A claimer task: claims and runs queued runs (any replica's) until none is left. */
static void claim_loop(jobs *j, run_task *rt) {
  while (can_claim(j)) {
    store_run r;
    int rc = store_claim(j->st, j->replica, j->owner, jobs_now(), j->cfg.lease_s, &r);
    if (rc == STORE_NOTFOUND) break;
    if (rc != STORE_OK) {
      db_fault(j, "a claim");
      break;
    }
    pthread_mutex_lock(&j->mu);
    snprintf(rt->id, sizeof rt->id, "%s", r.id);
    rt->token = r.lease_token;
    atomic_store(&rt->lost, 0);
    int stale = atomic_load(&rt->task.cancel); /* a user's cancel of the previous run */
    if (!j->stopping && stale != POOL_CANCEL_SHUTDOWN)
      atomic_store(&rt->task.cancel, POOL_CANCEL_NONE);
    rt->next_active = j->active;
    j->active = rt;
    pthread_mutex_unlock(&j->mu);
    cJSON *ev = state_event(rt->id, RUN_RUNNING);
    cJSON_AddNumberToObject(ev, "attempt", r.attempts);
    cJSON_AddNumberToObject(ev, "worker", rt->task.worker);
    cJSON_AddStringToObject(ev, "replica", j->replica);
    if (publish_tok(j, rt->id, "running", ev, rt->token) == STORE_FENCED)
      atomic_store(&rt->lost, 1);
    run_claimed(j, rt, &r);
    pthread_mutex_lock(&j->mu);
    for (run_task **p = &j->active; *p; p = &(*p)->next_active)
      if (*p == rt) {
        *p = rt->next_active;
        break;
      }
    rt->id[0] = 0;
    rt->token = 0;
    pthread_mutex_unlock(&j->mu);
    if (atomic_load(&rt->task.cancel) == POOL_CANCEL_SHUTDOWN && j->stopping) break;
  }
  atomic_fetch_sub(&j->claimers, 1);
}

/* Starts up to n claimer tasks (no more than the workers). */
static void start_claimers(jobs *j, int n) {
  pool_lane_stats ls;
  pool_stats(j->pool, POOL_LANE_RUN, &ls);
  for (int i = 0; i < n && atomic_load(&j->claimers) < ls.threads && can_claim(j); i++) {
    run_task *rt = calloc(1, sizeof *rt);
    if (!rt) return;
    rt->j = j;
    rt->claimer = 1;
    atomic_init(&rt->lost, 0);
    rt->task.lane = POOL_LANE_RUN;
    rt->task.priority = POOL_PRIO_NORMAL;
    rt->task.run = run_task_run;
    rt->task.done = run_task_free;
    atomic_fetch_add(&j->claimers, 1);
    if (pool_submit(j->pool, &rt->task, 1) != POOL_OK) {
      atomic_fetch_sub(&j->claimers, 1);
      free(rt);
      return;
    }
  }
}

/* Renews the leases of this process's runs; flags a run whose lease is lost (it stops and
 * discards its outcome) or whose cancel was asked through another replica. */
static void renew_leases(jobs *j) {
  enum { MAX = 256 };
  struct {
    run_task *rt;
    long long token;
    char id[STORE_ID_LEN];
  } a[MAX];
  int n = 0;
  pthread_mutex_lock(&j->mu);
  for (run_task *rt = j->active; rt && n < MAX; rt = rt->next_active) {
    a[n].rt = rt;
    a[n].token = rt->token;
    snprintf(a[n].id, sizeof a[n].id, "%s", rt->id);
    n++;
  }
  pthread_mutex_unlock(&j->mu);
  for (int i = 0; i < n; i++) {
    int cancel = 0;
    int rc = store_renew(j->st, a[i].id, a[i].token, jobs_now(), j->cfg.lease_s, -1, 0, &cancel);
    if (rc == STORE_EIO) {
      db_fault(j, "a lease renewal");
      return;
    }
    if (rc == STORE_OK && !cancel) continue;
    pthread_mutex_lock(&j->mu);
    for (run_task *rt = j->active; rt; rt = rt->next_active)
      if (rt == a[i].rt && rt->token == a[i].token) {
        if (rc == STORE_FENCED) {
          atomic_store(&rt->lost, 1);
          SRV_LOG(WARN, "run %s: lease lost (another replica re-queued it); stopping it", a[i].id);
        } else {
          atomic_store(&rt->task.cancel, POOL_CANCEL_USER);
        }
      }
    pthread_mutex_unlock(&j->mu);
  }
}

/* Takes back the runs whose lease expired (their replica died or hangs). */
static void sweep_expired(jobs *j) {
  char ids[32][STORE_ID_LEN];
  int n = 0;
  if (store_expired(j->st, jobs_now(), ids, 32, &n) != STORE_OK) {
    db_fault(j, "the lease sweep");
    return;
  }
  for (int i = 0; i < n; i++) {
    int to = recover_run(j, ids[i], STORE_TOKEN_EXPIRED);
    if (to == RUN_FAILED || to == RUN_CANCELLED) metrics_run_finished(j->m, (run_state)to, 0);
  }
}

/* The poller of a shared store (see jobs.h). */
static void *poller_main(void *arg) {
  jobs *j = arg;
  double last_renew = 0, last_sweep = 0;
  pthread_mutex_lock(&j->mu);
  while (!j->stopping) {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    double t = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec + j->cfg.poll_s;
    ts.tv_sec = (time_t)t;
    ts.tv_nsec = (long)((t - (double)ts.tv_sec) * 1e9);
    pthread_cond_timedwait(&j->cv, &j->mu, &ts);
    if (j->stopping) break;
    pthread_mutex_unlock(&j->mu);
    double now = mono_now();
    if (atomic_load(&j->db_down)) {
      if (store_ping(j->st) == 0) {
        atomic_store(&j->db_down, 0);
        SRV_LOG(INFO, "store: the database answers again");
      }
    }
    if (!atomic_load(&j->db_down) && now - last_renew >= j->cfg.lease_s / 3) {
      last_renew = now;
      renew_leases(j);
    }
    if (!atomic_load(&j->db_down) && now - last_sweep >= 1.0) {
      last_sweep = now;
      sweep_expired(j);
    }
    if (!atomic_load(&j->db_down)) retry_deferred(j);
    char one[1][STORE_ID_LEN];
    int n = 0;
    if (can_claim(j) && store_ids_in_state(j->st, RUN_QUEUED, one, 1, &n) == STORE_OK && n > 0)
      start_claimers(j, 1 << 20);
    sse_hub_notify_all(j->hub); /* streams of runs running on other replicas */
    pthread_mutex_lock(&j->mu);
  }
  pthread_mutex_unlock(&j->mu);
  return NULL;
}

const char *jobs_replica(jobs *j) {
  return j->replica;
}

const char *jobs_lease_owner(jobs *j) {
  return j->owner;
}

double jobs_lease_s(jobs *j) {
  return j->cfg.lease_s;
}

int jobs_db_down(jobs *j, char *why, size_t len) {
  if (!atomic_load(&j->db_down)) return 0;
  if (why) snprintf(why, len, "the database does not answer");
  return 1;
}

static void run_task_run(pool_task *t, void **local) {
  (void)local;
  run_task *rt = (run_task *)t;
  if (rt->claimer)
    claim_loop(rt->j, rt);
  else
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

/* A running run whose worker is gone (the process died: token 0 at start-up; or, with a
 * shared store, its lease expired: STORE_TOKEN_EXPIRED) goes back to queued, or is failed
 * after max_attempts starts, or cancelled when a cancel was asked. Returns the state it
 * went to, -1 when it did not change (someone else got there first). */
static int recover_run(jobs *j, const char *id, long long token) {
  store_run r;
  if (store_get(j->st, id, 0, &r) != STORE_OK) return -1;
  int to, rc;
  const char *why =
      token ? "its replica stopped renewing its lease (it died or hangs)" : "the server stopped";
  if (r.cancel_requested) { /* cancelled before the stop: never resurrected */
    cJSON *ev = state_event(id, RUN_CANCELLED);
    cJSON_AddStringToObject(ev, "reason",
                            token ? "cancelled; its replica stopped"
                                  : "cancelled before the server stopped");
    rc = transition_tok(j, id, RUN_RUNNING, RUN_CANCELLED, NULL, NULL, "cancelled", ev, token);
    to = RUN_CANCELLED;
  } else if (r.attempts >= j->cfg.max_attempts) {
    char msg[256];
    snprintf(msg, sizeof msg, "%s during this run %d times (max_attempts %d); giving up",
             token ? "a replica stopped" : "the server stopped", r.attempts, j->cfg.max_attempts);
    cJSON *err = error_json("interrupted", msg, NULL, 0);
    cJSON *ev = state_event(id, RUN_FAILED);
    cJSON_AddItemToObject(ev, "error", cJSON_Duplicate(err, 1));
    rc = transition_tok(j, id, RUN_RUNNING, RUN_FAILED, NULL, err, "failed", ev, token);
    cJSON_Delete(err);
    to = RUN_FAILED;
  } else {
    cJSON *ev = state_event(id, RUN_QUEUED);
    char reason[160];
    snprintf(reason, sizeof reason, "%s while the run was running",
             token ? why : "the server restarted");
    cJSON_AddStringToObject(ev, "reason", reason);
    if (token && r.replica[0]) cJSON_AddStringToObject(ev, "replica", r.replica);
    rc = transition_tok(j, id, RUN_RUNNING, RUN_QUEUED, NULL, NULL, "requeued", ev, token);
    to = RUN_QUEUED;
  }
  if (rc == STORE_OK && token)
    SRV_LOG(WARN, "run %s: lease of replica '%s' expired after %d attempt(s): %s", id, r.replica,
            r.attempts, run_state_names[to]);
  store_run_clear(&r);
  return rc == STORE_OK ? to : -1;
}

/* Shared store: the local trajectory files are copies of the database's (or partial files
 * of attempts a crash interrupted); a start empties <data>/runs. */
static void clear_local_trajectories(jobs *j) {
  char dir[2100];
  snprintf(dir, sizeof dir, "%s/runs", j->data_dir);
  DIR *d = opendir(dir);
  if (!d) return;
  struct dirent *e;
  while ((e = readdir(d))) {
    size_t n = strlen(e->d_name);
    if (n < 5 || e->d_name[0] == '.') continue;
    char path[2400];
    snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
    unlink(path);
  }
  closedir(d);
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
      int to = recover_run(j, ids[i], 0);
      failed += to == RUN_FAILED;
      cancelled += to == RUN_CANCELLED;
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
  j->shared = store_shared(st);
  snprintf(j->replica, sizeof j->replica, "%s",
           cfg->replica && *cfg->replica ? cfg->replica : "local");
  for (char *q = j->replica; *q; q++) /* a label value and a file-name-safe word */
    if (!((*q >= 'a' && *q <= 'z') || (*q >= 'A' && *q <= 'Z') || (*q >= '0' && *q <= '9') ||
          *q == '.' || *q == '-' || *q == '_'))
      *q = '_';
  if (j->cfg.lease_s <= 0) j->cfg.lease_s = 15;
  if (j->cfg.poll_s <= 0) j->cfg.poll_s = 0.25;
  {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    snprintf(j->owner, sizeof j->owner, "%s/%ld-%lx", j->replica, (long)getpid(),
             (unsigned long)ts.tv_nsec ^ (unsigned long)ts.tv_sec);
  }
  /* shared store: a progress event is two statements (lease renewal + event) on the one
   * database every replica writes to; at most two per second per run (bench-pg measures) */
  if (j->shared && j->cfg.progress_min_interval_s < 0.5) j->cfg.progress_min_interval_s = 0.5;
  if (j->shared)
    clear_local_trajectories(j); /* a cache of the database's: attempts may have moved */
  else
    recover(j);
  if (pthread_create(&j->guard, NULL, guard_main, j) != 0) {
    snprintf(err, errlen, "cannot start the storage guard thread");
    jobs_free(j);
    return NULL;
  }
  j->guard_started = 1;
  if (j->shared) {
    if (pthread_create(&j->poller, NULL, poller_main, j) != 0) {
      snprintf(err, errlen, "cannot start the queue poller thread");
      jobs_free(j);
      return NULL;
    }
    j->poller_started = 1;
  }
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
  if (j->poller_started) {
    pthread_join(j->poller, NULL);
    j->poller_started = 0;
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

/* Shared store: the queue bound is the database's queued runs (all replicas). */
static int shared_full(jobs *j, int priority) {
  (void)priority;
  pool_lane_stats ls;
  pool_stats(j->pool, POOL_LANE_RUN, &ls);
  int n = 0;
  char(*ids)[STORE_ID_LEN] = malloc((size_t)ls.queue_max * sizeof *ids);
  if (!ids) return 1;
  int rc = store_ids_in_state(j->st, RUN_QUEUED, ids, ls.queue_max, &n);
  free(ids);
  return rc == STORE_OK && n >= ls.queue_max;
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
  } else if (atomic_load(&j->fault) || atomic_load(&j->db_down)) {
    rc = JOBS_STORAGE;
  } else if (!(flags & JOBS_UNBOUNDED) &&
             (j->shared ? shared_full(j, priority) : pool_full(j->pool, POOL_LANE_RUN, priority))) {
    rc = JOBS_FULL;
  } else {
    cJSON *ev = state_event(r->id, RUN_QUEUED);
    cJSON_AddNumberToObject(ev, "position", j->shared ? jobs_depth(j) + 1 : ls.queued + 1);
    char *t = json_text(ev);
    store_run rp = *r;
    rp.priority = priority;
    rc = store_insert(j->st, &rp, "queued", t);
    free(t);
    if (rc == STORE_OK) SRV_LOG(INFO, "run %s queued name=%s", r->id, r->name);
    if (rc == STORE_EIO) {
      pthread_mutex_unlock(&j->mu);
      store_failed(j, "a new run", NULL);
      return JOBS_STORAGE;
    }
    if (rc == STORE_OK && j->shared) { /* committed: any replica's idle worker may take it */
      pthread_mutex_unlock(&j->mu);
      start_claimers(j, 1);
      return STORE_OK;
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
  if (j->shared) { /* here, or the renewal of the replica that runs it sees the request */
    pthread_mutex_lock(&j->mu);
    for (run_task *rt = j->active; rt; rt = rt->next_active)
      if (strcmp(rt->id, id) == 0) atomic_store(&rt->task.cancel, POOL_CANCEL_USER);
    pthread_mutex_unlock(&j->mu);
    return STORE_OK;
  }
  pool_cancel_matching(j->pool, POOL_LANE_RUN, match_id, (void *)(uintptr_t)id, POOL_CANCEL_USER);
  return STORE_OK;
}

int jobs_depth(jobs *j) {
  long counts[RUN_STATE_COUNT];
  if (j->shared) return store_count(j->st, counts) == STORE_OK ? (int)counts[RUN_QUEUED] : 0;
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
  if (j->shared) return shared_full(j, priority);
  return pool_full(j->pool, POOL_LANE_RUN, priority);
}

int jobs_retry_after_s(jobs *j) {
  return pool_retry_after_s(j->pool, POOL_LANE_RUN, 600);
}
