/* server/batch.h - batches in the service: their runs fed to the ordinary run queue.
 *
 * DESIGN
 * A submitted batch is validated (api_batch_parse: every scenario it can generate), its
 * base resolved (an example is copied in, so the stored definition stands alone) and
 * stored; its runs are ordinary runs with ids derived from the batch id and the run index
 * (the batch id's first 24 hex digits + the index in 8), submitted through jobs_submit by
 * one feeder thread. Submitting is therefore idempotent: after a crash between inserting
 * a run and recording it in the batch, the re-submission meets STORE_CONFLICT and only
 * records it; no run is ever created twice, and the runs that were queued or running are
 * recovered by jobs.c like any run.
 *
 * Fairness: the feeder keeps at most `inflight` batch runs queued or running, over all
 * batches (round robin between them), so a run submitted interactively waits behind at
 * most that many batch runs; the default is the number of workers (batch runs never wait
 * in the queue ahead of an interactive one). A finished run's metrics are extracted once
 * (api_batch_metric over its summary) into the batch's row, so tables, statistics and
 * charts never re-read summaries. A search is planned by replay (api_batch_plan) from the
 * rows, so restarting needs no search state.
 *
 * Threads: batch_mgr_* from HTTP threads; the feeder thread polls the store every tick
 * (50 ms) for the in-flight runs; one mutex guards the list of active batches.
 */
#ifndef SERVER_BATCH_H
#define SERVER_BATCH_H

#include <cjson/cJSON.h>

#include "api/batch.h"
#include "server/jobs.h"
#include "server/store.h"

typedef struct batch_mgr batch_mgr;

typedef struct batch_mgr_config {
  const char *examples_dir; /* for bases given as {"example": name} */
  int max_runs;             /* runs per batch (limit) */
  int inflight;             /* batch runs queued or running at once, over all batches */
  double tick_s;            /* feeder period (s) */
} batch_mgr_config;

/* Loads the running batches from the store and starts the feeder. NULL with err. */
batch_mgr *batch_mgr_create(const batch_mgr_config *cfg, store *st, jobs *j, char *err,
                            size_t errlen);
/* Stops the feeder (before jobs_stop). */
void batch_mgr_stop(batch_mgr *m);
void batch_mgr_free(batch_mgr *m);

/* Called by the feeder after a tick that changed something, and at least every second
 * (SSE streams resume on it). Any thread may set it once, before streams exist. */
void batch_mgr_set_listener(batch_mgr *m, void (*fn)(void *), void *user);

/* Validates and stores a batch; *out gets its row. 0; -1 invalid (errs filled);
 * STORE_EIO. */
int batch_mgr_submit(batch_mgr *m, const char *text, size_t len, api_errors *errs,
                     store_batch *out);
/* Cancels a running batch: no further runs are submitted, its queued and running runs
 * are cancelled. STORE_OK, STORE_NOTFOUND, STORE_CONFLICT (already ended; *state). */
int batch_mgr_cancel(batch_mgr *m, const char *id, run_state *state);

/* A batch as the results endpoints see it. */
typedef struct batch_view {
  store_batch row;
  api_batch *def;
  int n;                    /* runs planned */
  api_batch_result *res;    /* n results (run ids, states, metrics as summaries) */
  cJSON **metrics;          /* n metric objects (owned), NULL where none */
  api_batch_plan_info plan; /* the plan from these results */
  int counts[5];            /* by api_batch_state */
} batch_view;

/* Loads batch id. STORE_OK, STORE_NOTFOUND, STORE_EIO. */
int batch_mgr_view(batch_mgr *m, const char *id, batch_view *v);
void batch_view_free(batch_view *v);
/* {id, name, kind, status, runs: {total, planned, done, succeeded, failed, cancelled,
 *  running, pending (queued or not yet submitted)}, progress, eta_s, created_at, finished_at,
 * links}. */
cJSON *batch_view_status(const batch_view *v);

/* The store the manager uses. */
store *batch_mgr_store(batch_mgr *m);

/* The id of run idx of batch id. */
void batch_run_id(const char *batch_id, int idx, char out[STORE_ID_LEN]);

#endif
