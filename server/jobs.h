/* server/jobs.h - runs: submission to the pool's run lane, the worker side of a run, cancel
 * and recovery.
 *
 * DESIGN (after Redis bio.c)
 * HTTP threads never simulate: they validate, insert the run in the store and queue a task
 * for it in the server's one pool (server/pool.h, lane "run", a priority per run: normal for
 * POST /v1/runs, batch for the runs of a batch). A pool thread claims the run in the store
 * (queued -> running, a conditional update, so a run cancelled while queued is simply
 * skipped), runs it with api_run, writing the trajectory CSV under <data>/runs/<id>.csv and
 * publishing events to the store + SSE hub, and records the outcome. Submissions are bounded
 * per priority (jobs_submit answers JOBS_FULL, which the HTTP layer turns into 429); runs
 * recovered at start-up, and JOBS_UNBOUNDED submissions, may exceed the bound.
 *
 * Cancellation: each task has the pool's atomic cancel flag, polled by the run's sample and
 * progress callbacks (every output sample) and, through sim_cancel in the relax config, by
 * the initial statics, the relaxation and the inverse statics, so a running run stops
 * within one sample interval or a few ms of statics work. A user's cancel is written to the
 * store (cancel_requested) before the flag is set and before the HTTP answer: a run stopped
 * by shutdown or a crash after that is cancelled, never re-queued. Shutdown sets every other
 * running task's flag to "shutdown": those runs go back to queued, so the next start runs
 * them again. A run found still "running" at start (the process died) is re-queued, or
 * failed once it has been started max_attempts times.
 *
 * Storage: a failed trajectory or store write, or less than min_free_bytes free in the data
 * directory (checked every 0.5 s by a guard thread), puts the jobs in the fault state: the
 * 4 MB reserve file <data>/reserve is deleted (room for the records that follow), running
 * runs are flagged POOL_CANCEL_STORAGE and fail with code "storage", a terminal transition
 * the store still cannot write is kept and retried by the guard, workers do not start
 * queued runs, submissions get JOBS_STORAGE. The guard clears the fault once the kept
 * transitions are written, min_free_bytes + the reserve are free and the reserve is
 * rewritten. Before a run becomes "succeeded" its trajectory and the runs/ directory are
 * fsynced (the time is the event's fsync_s).
 *
 * Shared store (PostgreSQL, several replicas; store_shared): the queue is the database's.
 * jobs_submit inserts the run (with its priority) and wakes one local worker; a worker
 * claims the next queued run of any replica (store_claim: interactive before normal
 * before batch, FIFO within; SKIP LOCKED) and keeps claiming until none is left. A claim
 * carries a lease and a fencing token; every write of the run (events, progress, the
 * trajectory chunks, the final transition) carries the token, and a write the store
 * rejects as STORE_FENCED means another replica took the run over: the worker stops and
 * discards what it had. A poller thread (every poll_s) renews this replica's leases every
 * lease_s / 3 (and picks up a cancel asked through another replica), re-queues runs whose
 * lease expired (a replica died or hangs: failed after max_attempts starts, cancelled when
 * a cancel was asked), starts idle workers when runs are queued and wakes the event
 * streams (they poll the events table: events of runs running elsewhere). A store that
 * does not answer marks the jobs "database down" (not ready, submissions 503, workers
 * claim nothing; running runs go on and their final transition is kept and retried) until
 * a ping answers. There is no start-up recovery: runs of a dead replica come back through
 * their expired leases. Progress events are at least 0.5 s apart (each is a lease renewal
 * and an event row in the shared database).
 *
 * Threads: jobs_submit/jobs_cancel from HTTP threads; the jobs mutex serialises the
 * queue-full check with the store insert and guards the fault message and the kept
 * transitions; the pool, store and hub are thread-safe.
 */
#ifndef SERVER_JOBS_H
#define SERVER_JOBS_H

#include "server/metrics.h"
#include "server/pool.h"
#include "server/sse.h"
#include "server/store.h"

typedef struct jobs jobs;

typedef struct jobs_config {
  int max_attempts;               /* starts before a run interrupted by crashes is failed */
  const char *data_dir;           /* trajectory files go in <data_dir>/runs/ */
  double progress_min_interval_s; /* least wall time between two progress events (s) */
  double max_traj_bytes;          /* a run writing more trajectory bytes fails (B); 0 = none */
  double min_free_bytes;          /* below this free space the storage counts as faulty (B) */
  int traj_text; /* 1: trajectories in text CSV (the format before the binary one, read the
                    same way; benchmarks and compatibility tests); 0: binary (api/trajectory.h) */
  /* shared store (store_shared): several replicas claim from one queue */
  const char *replica; /* this replica's name (run records, /metrics); NULL = "local" */
  double lease_s;      /* lease of a claimed run, renewed every lease_s / 3 (s); 0 = 15 */
  double poll_s;       /* how often idle workers look for queued runs, leases are swept and
                        * event streams look for other replicas' events (s); 0 = 0.25 */
} jobs_config;

/* The run lane of the server's pool: workers simulation threads (SCHED_IDLE), queue_max
 * queued runs per priority; a run dropped at shutdown simply stays queued in the store. */
pool_lane_config jobs_lane_config(int workers, int queue_max);

enum { JOBS_OK = 0, JOBS_FULL = 3, JOBS_STOPPING = 4, JOBS_STORAGE = 5 };

/* Re-queues on p's run lane what the store holds as queued/running (the pool's threads
 * start on them at once). The pool outlives the jobs object. */
jobs *jobs_create(const jobs_config *cfg, task_pool *p, store *st, sse_hub *hub, metrics *m,
                  char *err, size_t errlen);
/* Refuses further submissions (JOBS_STOPPING). Running runs are stopped by pool_shutdown:
 * they return to queued. */
void jobs_stop(jobs *j);
void jobs_free(jobs *j);

/* Inserts r (state queued) into the store with its "queued" event and enqueues it.
 * JOBS_FULL when the queue is at its limit, STORE_CONFLICT on a duplicate id or
 * idempotency key, STORE_EIO, JOBS_STOPPING. */
int jobs_submit(jobs *j, const store_run *r);

/* Flags of jobs_submit_at. */
enum { JOBS_UNBOUNDED = 1u /* past the queue bound (the caller bounds its own submissions) */ };

/* jobs_submit at a priority (pool_priority): POOL_PRIO_NORMAL is what jobs_submit uses;
 * POOL_PRIO_BATCH runs wait until no normal run is queued (FIFO among themselves) and have
 * their own queue bound (the same size), or none with JOBS_UNBOUNDED. The priority is not
 * stored: runs recovered at start-up come back at normal priority, oldest first. */
int jobs_submit_at(jobs *j, const store_run *r, int priority, unsigned flags);
/* 1 when a submission at priority would get JOBS_FULL (checked before parsing a body). */
int jobs_full(jobs *j, int priority);

/* Cancels a run: a queued run becomes cancelled at once (*state = RUN_CANCELLED); a
 * running run gets its cancel flag (*state = RUN_RUNNING, stops within a sample).
 * Returns STORE_OK, STORE_NOTFOUND, or STORE_CONFLICT if it had already finished
 * (*state = its final state). */
int jobs_cancel(jobs *j, const char *id, run_state *state);

/* 1 while the data directory cannot take writes (a write failed, or less than min_free_bytes
 * is free); why gets the reason. Runs stop with code "storage", queued runs wait, submissions
 * get JOBS_STORAGE; a guard thread checks every 0.5 s and clears it when writes work again. */
int jobs_storage_fault(jobs *j, char *why, size_t len);

int jobs_depth(jobs *j);
int jobs_capacity(jobs *j);
int jobs_busy(jobs *j);
int jobs_workers(jobs *j);
/* Seconds a client should wait before retrying a refused submission: the measured interval
 * between two run completions (pool_retry_after_s), 1..600. */
int jobs_retry_after_s(jobs *j);

double jobs_now(void); /* unix time (s) */

/* This replica's name (jobs_config.replica). */
const char *jobs_replica(jobs *j);
/* The lease owner of this process (unique per process) and the lease (s) (shared store). */
const char *jobs_lease_owner(jobs *j);
double jobs_lease_s(jobs *j);
/* 1 while a shared store does not answer (why gets the reason). */
int jobs_db_down(jobs *j, char *why, size_t len);

#endif
