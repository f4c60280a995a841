/* tests/bench/bench_batch.c - batch throughput: the seed 000 grid (api/examples/batches/
 * lar-table-grid.json: 60 runs) with each run shortened to BENCH_BATCH_DURATION_S (default
 * 20 s of the 600 s; the per-run cost is linear in it, the batch overhead is not).
 *
 *   1. local executor (the `batch` CLI), 1 thread vs 2 threads, interleaved, 2 repetitions:
 *      wall time, runs/hour, the 2-thread speed-up (min and median), and the split:
 *      simulation (the sum of the runs' wall times) vs everything else;
 *   2. the service with 1 worker: the batch's wall time minus the sum of its runs' wall
 *      times, per run = the batch overhead (queueing, storing, metric extraction, the
 *      feeder's poll), and that as a fraction of a 60 s run;
 *   3. the full grid's projected wall time on 2 workers at 600 s per run.
 * Prints /proc/loadavg before and after: the machine is shared. */
#define _DEFAULT_SOURCE
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "api/batch.h"
#include "api/batch_exec.h"
#include "api/file.h"
#include "server/batch.h"
#include "server/serve.h"
#include "tests/http_client.h"
#include "tests/support.h"

static void loadavg(const char *when) {
  printf("loadavg %s: %s\n", when, support_loadavg());
}

static char *grid_definition(double duration) {
  size_t len = 0;
  char *text = api_read_file("api/examples/batches/lar-table-grid.json", 1 << 20, &len);
  if (!text) return NULL;
  cJSON *d = cJSON_ParseWithLength(text, len);
  free(text);
  cJSON *ov = cJSON_GetObjectItem(d, "overrides");
  cJSON_ReplaceItemInObject(ov, "/simulation/duration_s", cJSON_CreateNumber(duration));
  char *out = cJSON_PrintUnformatted(d);
  cJSON_Delete(d);
  return out;
}

/* The batch def through an in-process service with `workers` workers (trajectories stored as
 * the scenarios say): the wall time from the POST to the end, the runs' summed wall times, the
 * run count and the data directory's size (MB). Returns 0. */
static int service_batch(const char *def, int workers, double *wall, double *runs_wall, int *n_runs,
                         double *mb) {
  char dir[] = "/tmp/aerotether-bench-batch-XXXXXX";
  if (!mkdtemp(dir)) return 1;
  server_config cfg = server_default_config();
  cfg.port = 0;
  cfg.data_dir = dir;
  cfg.workers = workers;
  cfg.http_threads = 2;
  cfg.render_threads = 1;
  cfg.max_body_bytes = 8u << 20;
  server *srv = NULL;
  char err[256];
  if (server_start(&cfg, &srv, err, sizeof err)) {
    fprintf(stderr, "bench_batch: %s\n", err);
    return 1;
  }
  port = server_port(srv);
  double t0 = now_s();
  resp r = post("/v1/batches", def);
  cJSON *o = json(&r);
  char id[64], path[128];
  snprintf(id, sizeof id, "%s", jstr(o, "id"));
  cJSON_Delete(o);
  resp_free(&r);
  if (wait_batch(id, 3600) < 0) return 1;
  *wall = now_s() - t0;
  snprintf(path, sizeof path, "/v1/batches/%s/table", id);
  r = get(path);
  o = json(&r);
  *runs_wall = 0;
  *n_runs = 0;
  const cJSON *row;
  cJSON_ArrayForEach(row, cJSON_GetObjectItem(o, "rows")) {
    *runs_wall += cJSON_GetObjectItem(row, "wall_s")->valuedouble;
    (*n_runs)++;
  }
  cJSON_Delete(o);
  resp_free(&r);
  server_stop(srv);
  char cmd[160];
  *mb = 0;
  snprintf(cmd, sizeof cmd, "du -sm %s", dir);
  FILE *du = popen(cmd, "r");
  if (du) {
    if (fscanf(du, "%lf", mb) != 1) *mb = 0;
    pclose(du);
  }
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  if (system(cmd) != 0) fprintf(stderr, "bench_batch: cannot remove %s\n", dir);
  return 0;
}

int main(void) {
  const char *env = getenv("BENCH_BATCH_DURATION_S");
  double duration = env ? atof(env) : 20.0;
  char *def = grid_definition(duration);
  if (!def) {
    fprintf(stderr, "bench_batch: cannot read the grid example\n");
    return 1;
  }
  api_errors *errs = calloc(1, sizeof *errs);
  api_batch *b = NULL;
  if (api_batch_parse(def, strlen(def), "api/examples", 0, &b, errs)) {
    fprintf(stderr, "bench_batch: %s: %s\n", errs->items[0].pointer, errs->items[0].message);
    return 1;
  }
  free(errs);
  printf("== batch: lar-table-grid, %d runs of %g s (the example has 600 s)\n", b->n_runs,
         duration);
  loadavg("before");
  enum { REPS = 2 };
  double wall[2][REPS], sim[2][REPS];
  for (int rep = 0; rep < REPS; rep++)
    for (int j = 0; j < 2; j++) {
      api_batch_outcome o;
      if (api_batch_exec(b, j + 1, api_batch_run_sim, NULL, NULL, &o)) return 1;
      double s = 0;
      int ok = 0;
      for (int i = 0; i < o.n; i++) {
        s += o.res[i].wall_s;
        ok += o.res[i].state == API_BATCH_SUCCEEDED;
      }
      wall[j][rep] = o.wall_s;
      sim[j][rep] = s;
      printf("  local, %d thread%s, rep %d: %.2f s wall, %d/%d ok, runs %.2f s summed\n", j + 1,
             j ? "s" : " ", rep, o.wall_s, ok, o.n, s);
      api_batch_outcome_free(&o);
    }
  double w1[REPS], w2[REPS], ratio[REPS];
  for (int r = 0; r < REPS; r++) {
    w1[r] = wall[0][r];
    w2[r] = wall[1][r];
    ratio[r] = wall[0][r] / wall[1][r];
  }
  support_sort(w1, REPS);
  support_sort(w2, REPS);
  support_sort(ratio, REPS);
  double med1 = 0.5 * (w1[0] + w1[REPS - 1]), med2 = 0.5 * (w2[0] + w2[REPS - 1]);
  printf("local 1 thread: min %.2f s, median %.2f s = %.0f runs/hour\n", w1[0], med1,
         b->n_runs / w1[0] * 3600);
  printf("local 2 threads: min %.2f s, median %.2f s = %.0f runs/hour\n", w2[0], med2,
         b->n_runs / w2[0] * 3600);
  printf("speed-up 2 vs 1 threads: min %.2fx, median %.2fx (goal >= 1.8x)\n", w1[0] / w2[0],
         0.5 * (ratio[0] + ratio[REPS - 1]));
  double other = wall[0][0] - sim[0][0];
  printf("split (1 thread, rep 0): simulation %.2f s, everything else %.3f s (%.2f%%)\n", sim[0][0],
         other, 100 * other / wall[0][0]);
  double per_run = sim[0][0] / b->n_runs;
  printf("projected full grid (600 s runs) on 2 threads: %.0f s = %.1f min\n",
         w2[0] * 600.0 / duration, w2[0] * 600.0 / duration / 60);

  /* the service, 1 worker */
  double batch_wall, runs_wall, mb;
  int n;
  if (service_batch(def, 1, &batch_wall, &runs_wall, &n, &mb)) return 1;
  double over = (batch_wall - runs_wall) / (n ? n : 1);
  printf("service, 1 worker: %d runs in %.2f s (%.0f runs/hour), runs %.2f s summed\n", n,
         batch_wall, n / batch_wall * 3600, runs_wall);
  printf("service batch overhead: %.1f ms per run = %.3f%% of a 60 s run (goal < 2%%), "
         "%.1f%% of these %.2f s runs\n",
         1e3 * over, 100 * over / 60.0, 100 * over / per_run, per_run);

  /* the whole grid as shipped (600 s runs; issue 15: <= 20 s on 2 cores with trajectories off,
     <= 40 s with them): the local executor on 2 threads (no trajectories), then the service on 2
     workers (trajectories stored). BENCH_BATCH_FULL=0 skips it. */
  const char *full = getenv("BENCH_BATCH_FULL");
  if (!full || atoi(full) != 0) {
    char *def600 = grid_definition(600.0);
    api_batch *b600 = NULL;
    api_errors *e600 = calloc(1, sizeof *e600);
    if (!def600 || api_batch_parse(def600, strlen(def600), "api/examples", 0, &b600, e600))
      return 1;
    free(e600);
    loadavg("before the full grid");
    api_batch_outcome o6;
    if (api_batch_exec(b600, 2, api_batch_run_sim, NULL, NULL, &o6)) return 1;
    int ok6 = 0;
    for (int i = 0; i < o6.n; i++)
      ok6 += o6.res[i].state == API_BATCH_SUCCEEDED;
    printf("full grid (60 x 600 s, as shipped), local, 2 threads, trajectories off: %.2f s wall, "
           "%d/%d ok (goal <= 20 s)\n",
           o6.wall_s, ok6, o6.n);
    api_batch_outcome_free(&o6);
    if (service_batch(def600, 2, &batch_wall, &runs_wall, &n, &mb)) return 1;
    printf("full grid, service, 2 workers, trajectories stored: %.2f s wall, %d runs, %.0f MB "
           "(goal <= 40 s)\n",
           batch_wall, n, mb);
    api_batch_free(b600);
    free(def600);
  }
  loadavg("after");
  api_batch_free(b);
  free(def);
  return 0;
}
