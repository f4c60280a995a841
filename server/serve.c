/* server/serve.c - server lifecycle (the command line is server/serve_cli.c). */
#include "server/serve.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "api/traj_index.h"
#include "server/analysis.h"
#include "server/batch_http.h"
#include "server/http.h"
#include "server/log.h"
#include "server/retention.h"

static char *dup_or_null(const char *s) {
  return s ? strdup(s) : NULL;
}

static void server_free(server *s) {
  if (!s) return;
  batch_mgr_free(s->batch); /* its feeder submits to the pool */
  bhttp_free(s->batches);
  pool_free(s->pool); /* then: its threads use everything below */
  jobs_free(s->jobs);
  guard_free(s->guard);
  rhttp_pool_free(s->render);
  sse_hub_free(s->hub);
  store_close(s->st);
  metrics_free(s->m);
  pthread_mutex_destroy(&s->maint_mu);
  free(s->bind);
  free(s->data_dir);
  free(s->api_dir);
  free(s->static_dir);
  free(s->token);
  free(s->cors_origins);
  free(s->allowed_hosts);
  free(s);
}

/* Deletes the runs of ids (the store has already) : their trajectories and cached images. */
static void forget_runs(server *s, char (*ids)[STORE_ID_LEN], int n) {
  for (int i = 0; i < n; i++) {
    char path[4200];
    snprintf(path, sizeof path, "%s/runs/%s.csv", s->data_dir, ids[i]);
    unlink(path);
    api_traj_index_remove(path);
    rhttp_cache_forget(s->render, ids[i]);
  }
}

/* Bytes the data directory holds: trajectories and the store's files (the render cache has
 * its own bound). One stat per run: fine for tens of thousands of runs. */
static double data_usage(server *s) {
  double total = 0;
  char path[4200];
  static const char *const store_files[] = {"aerotether.db", "aerotether.db-wal",
                                            "aerotether.db-shm"};
  struct stat sb;
  for (size_t i = 0; i < sizeof store_files / sizeof store_files[0]; i++) {
    snprintf(path, sizeof path, "%s/%s", s->data_dir, store_files[i]);
    if (stat(path, &sb) == 0) total += (double)sb.st_size;
  }
  snprintf(path, sizeof path, "%s/runs", s->data_dir);
  DIR *d = opendir(path);
  if (!d) return total;
  struct dirent *e;
  while ((e = readdir(d))) {
    if (e->d_name[0] == '.') continue;
    snprintf(path, sizeof path, "%s/runs/%s", s->data_dir, e->d_name);
    if (stat(path, &sb) == 0 && S_ISREG(sb.st_mode)) total += (double)sb.st_size;
  }
  closedir(d);
  return total;
}

/* The finished run that finished first: its finish time, or 0 when there is none. */
static double oldest_finished(server *s) {
  double best = 0;
  for (int st = RUN_SUCCEEDED; st <= RUN_CANCELLED; st++) {
    char ids[1][STORE_ID_LEN];
    int n = 0;
    if (store_ids_in_state(s->st, (run_state)st, ids, 1, &n) != STORE_OK || n == 0) continue;
    store_run r;
    if (store_get(s->st, ids[0], 0, &r) != STORE_OK) continue;
    if (r.finished_s > 0 && (best == 0 || r.finished_s < best)) best = r.finished_s;
    store_run_clear(&r);
  }
  return best;
}

int server_quota_room(server *s, double need_bytes, double *used_out) {
  *used_out = 0;
  if (s->cfg.data_quota_mb <= 0) return 0;
  double quota = s->cfg.data_quota_mb * 1048576.0;
  pthread_mutex_lock(&s->maint_mu); /* one purge at a time */
  double used = data_usage(s);
  int purged = 0;
  while (s->cfg.quota_purge && used + need_bytes > quota) {
    double t = oldest_finished(s);
    if (t <= 0) break;
    enum { MAX = 256 };
    char(*ids)[STORE_ID_LEN] = malloc(MAX * sizeof *ids);
    int n = 0;
    int rc = ids ? store_purge(s->st, t + 1e-3, ids, MAX, &n) : STORE_EIO;
    if (rc == STORE_OK) forget_runs(s, ids, n < MAX ? n : MAX);
    free(ids);
    if (rc != STORE_OK || n == 0) break;
    purged += n;
    used = data_usage(s);
  }
  pthread_mutex_unlock(&s->maint_mu);
  if (purged)
    SRV_LOG(INFO, "quota: deleted the %d oldest finished run(s); %.1f of %.1f MB used", purged,
            used / 1048576.0, quota / 1048576.0);
  *used_out = used;
  return used + need_bytes > quota ? -1 : 0;
}

int server_start(const server_config *cfg, server **out, char *err, size_t errlen) {
  *out = NULL;
  server *s = calloc(1, sizeof *s);
  if (!s) {
    snprintf(err, errlen, "out of memory");
    return -1;
  }
  pthread_mutex_init(&s->maint_mu, NULL);
  s->cfg = *cfg;
  s->bind = dup_or_null(cfg->bind ? cfg->bind : "127.0.0.1");
  s->data_dir = dup_or_null(cfg->data_dir ? cfg->data_dir : "./data");
  s->api_dir = dup_or_null(cfg->api_dir ? cfg->api_dir : "api");
  s->static_dir = dup_or_null(cfg->static_dir ? cfg->static_dir : "static");
  s->token = dup_or_null(cfg->token && *cfg->token ? cfg->token : NULL);
  s->cors_origins = dup_or_null(cfg->cors_origins && *cfg->cors_origins ? cfg->cors_origins : NULL);
  s->cfg.bind = s->bind;
  s->cfg.data_dir = s->data_dir;
  s->cfg.api_dir = s->api_dir;
  s->cfg.static_dir = s->static_dir;
  s->cfg.token = s->token;
  s->cfg.cors_origins = s->cors_origins;
  s->allowed_hosts =
      dup_or_null(cfg->allowed_hosts && *cfg->allowed_hosts ? cfg->allowed_hosts : NULL);
  s->cfg.allowed_hosts = s->allowed_hosts;
  if (s->cfg.queue_max < 1) s->cfg.queue_max = 1;
  s->m = metrics_create();
  if (!s->m || !s->bind || !s->data_dir || !s->api_dir || !s->static_dir) {
    snprintf(err, errlen, "out of memory");
    server_free(s);
    return -1;
  }
  const char *loc = cfg->store && *cfg->store ? cfg->store : s->data_dir;
  if (store_open(store_type_for_location(loc), loc, &s->st, err, errlen) != STORE_OK) {
    server_free(s);
    return -1;
  }
  s->hub = sse_hub_create(s->st, s->cfg.heartbeat_s);
  if (!s->hub) {
    snprintf(err, errlen, "cannot start the event hub");
    server_free(s);
    return -1;
  }
  server_purge(s);
  s->limits = (server_limits){.max_nodes = s->cfg.max_nodes,
                              .max_steps = s->cfg.max_steps,
                              .max_statics_iterations = s->cfg.max_statics_iterations,
                              .max_samples = s->cfg.max_samples,
                              .max_traj_bytes = s->cfg.max_trajectory_mb * 1048576.0};
  /* the one pool: runs, renders, analyses, each on its own lane of threads */
  pool_lane_config lanes[POOL_LANE_COUNT] = {
      [POOL_LANE_RUN] = jobs_lane_config(s->cfg.workers, s->cfg.queue_max),
      [POOL_LANE_RENDER] = rhttp_lane_config(s->cfg.render_threads),
      [POOL_LANE_ANALYSIS] = analysis_lane_config(s->cfg.analysis_threads, s->cfg.analysis_queue)};
  s->pool = pool_create(lanes, err, errlen);
  if (!s->pool) {
    server_free(s);
    return -1;
  }
  s->render = rhttp_pool_create(s->pool, s->data_dir, (size_t)(s->cfg.render_cache_mb * 1048576.0),
                                s->m, err, errlen);
  if (!s->render) {
    server_free(s);
    return -1;
  }
  char host[64] = "";
  if (!cfg->replica_id || !*cfg->replica_id) gethostname(host, sizeof host - 1);
  jobs_config jc = {.replica = cfg->replica_id && *cfg->replica_id ? cfg->replica_id : host,
                    .lease_s = s->cfg.lease_s,
                    .max_attempts = s->cfg.max_attempts,
                    .data_dir = s->data_dir,
                    .progress_min_interval_s = s->cfg.progress_interval_s,
                    .max_traj_bytes = s->limits.max_traj_bytes,
                    .min_free_bytes = s->cfg.min_free_mb * 1048576.0,
                    .traj_text = s->cfg.traj_text};
  s->jobs = jobs_create(&jc, s->pool, s->st, s->hub, s->m, err, errlen);
  if (!s->jobs) {
    server_free(s);
    return -1;
  }
  char examples[4200];
  snprintf(examples, sizeof examples, "%s/examples", s->api_dir);
  batch_mgr_config bc = {.examples_dir = examples,
                         .max_runs = s->cfg.batch_max_runs,
                         .inflight =
                             s->cfg.batch_inflight > 0 ? s->cfg.batch_inflight : s->cfg.workers,
                         .tick_s = 0.05};
  s->batch = batch_mgr_create(&bc, s->st, s->jobs, err, errlen);
  s->batches = s->batch ? bhttp_create(s->batch) : NULL;
  if (!s->batches) {
    if (s->batch) snprintf(err, errlen, "out of memory");
    server_free(s);
    return -1;
  }
  if (http_start(s, err, errlen)) {
    server_free(s);
    return -1;
  }
  *out = s;
  return 0;
}

int server_port(const server *s) {
  return s ? s->port : 0;
}

void server_stop(server *s) {
  if (!s) return;
  s->stopping = 1;
  /* Let the workers hand their runs back (running -> queued, with an event) while the
   * streams can still deliver it; requests that arrive meanwhile are answered (a submit
   * gets 503 shutting-down). No MHD_quiesce_daemon: with a thread pool and epoll it races
   * a worker that takes the listen socket out of its epoll set (at the connection limit)
   * and then aborts the process ("Failed to remove listen FD from epoll set", seen in a
   * test teardown). */
  batch_mgr_stop(s->batch); /* no more batch submissions while the workers stop */
  jobs_stop(s->jobs);
  /* running runs go back to queued; queued and running renders and analyses answer 503
   * and resume their connections (MHD must not stop with suspended ones) */
  pool_shutdown(s->pool);
  sse_hub_shutdown(s->hub);
  bhttp_shutdown(s->batches); /* ends the batch event streams */
  /* the requests the pool just answered (503 shutting-down) get their answers out before
   * the connections close (bounded: a client that does not read is cut after 2 s) */
  for (int i = 0; i < 200 && atomic_load(&s->held) > 0; i++)
    nanosleep(&(struct timespec){.tv_nsec = 10000000}, NULL);
  if (s->d) MHD_stop_daemon(s->d);
  s->d = NULL;
  server_free(s);
}
