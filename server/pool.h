/* server/pool.h - the server's one bounded FIFO and its worker threads, for runs, renders
 * and the synchronous analyses.
 *
 * DESIGN (after Redis bio.c: HTTP threads never compute)
 * One pool object, one mutex, one queue discipline, one set of threads. Work is a
 * pool_task the owner embeds in its own job struct (first member or not: the pool only
 * touches the pool_task). Each task names a lane (what kind of work: run, render,
 * analysis) and a priority (interactive before normal before batch); every thread serves
 * one lane (its `threads` of the lane config), and a thread takes the oldest task of the
 * highest priority queued in its lane: FIFO within a priority. Lanes with their own
 * threads, rather than any thread taking any task: a render (30 ms) or a statics (<= 10 s)
 * must not wait behind minutes-long runs when every thread is simulating, and a render
 * thread keeps its GL context (pool_task_local) for every render it does.
 *
 * Bounds: at most queue_max tasks wait per lane and priority; pool_submit answers
 * POOL_FULL beyond (the caller maps it to 429/503 + Retry-After, see
 * pool_retry_after_s); `unbounded` submissions (runs recovered at start-up) may exceed it.
 *
 * Cancellation: every task carries an atomic cancel reason, polled by the task itself
 * (a run's sample callback, the statics' sim_cancel hook). pool_cancel_matching flags
 * running and queued tasks; pool_shutdown flags every running task POOL_CANCEL_SHUTDOWN,
 * takes every queued task off the queue and hands it to its lane's `dropped` callback
 * (so renders and analyses answer 503 and resume their connection), then joins the
 * threads.
 *
 * Drain rate: each lane remembers the end times of its last POOL_RATE_WINDOW tasks;
 * pool_retry_after_s is the measured mean interval between two completions (the time a
 * queue slot takes to free), counted up to now so that a stalled lane's estimate grows.
 *
 * Threads: pool_submit, pool_cancel_matching, pool_stats from any thread; a task's run
 * and done callbacks on one pool thread; from done (or dropped) on the pool never touches
 * the task again, so the owner may free it there (not in run: pool_cancel_matching and
 * pool_shutdown may still flag a running task).
 */
#ifndef SERVER_POOL_H
#define SERVER_POOL_H

#include <stdatomic.h>
#include <stddef.h>

typedef enum {
  POOL_LANE_RUN,      /* simulations (minutes) */
  POOL_LANE_RENDER,   /* PNG renders (tens of ms) */
  POOL_LANE_ANALYSIS, /* statics, stability, design (<= the analysis budget) */
  POOL_LANE_COUNT
} pool_lane;
extern const char *const pool_lane_names[POOL_LANE_COUNT];

typedef enum {
  POOL_PRIO_INTERACTIVE, /* a user is waiting on it */
  POOL_PRIO_NORMAL,      /* submitted runs */
  POOL_PRIO_BATCH,       /* runs of a batch (issue 17): after every other queued run */
  POOL_PRIO_COUNT
} pool_priority;
extern const char *const pool_priority_names[POOL_PRIO_COUNT];

typedef enum {
  POOL_CANCEL_NONE,
  POOL_CANCEL_USER,       /* DELETE / :cancel */
  POOL_CANCEL_SHUTDOWN,   /* the server is stopping */
  POOL_CANCEL_DEADLINE,   /* the task's wall-clock budget ran out */
  POOL_CANCEL_DISCONNECT, /* the client went away */
  POOL_CANCEL_STORAGE,    /* the store cannot write */
  POOL_CANCEL_COUNT
} pool_cancel;

typedef struct pool_task pool_task;
struct pool_task {
  /* set by the owner before pool_submit */
  int lane;     /* pool_lane */
  int priority; /* pool_priority */
  /* On a pool thread. local: the thread's slot (NULL at first; what the task stores there
   * stays for the thread's next tasks and is freed by the lane's local_free). */
  void (*run)(pool_task *t, void **local);
  /* After run, once the pool has let go of t (the owner may free it, or resume the
   * connection that owns it). NULL: nothing. */
  void (*done)(pool_task *t);
  /* set by the pool */
  atomic_int cancel; /* pool_cancel; the owner may set it too */
  int worker;        /* index of the thread running it within its lane (from 0) */
  double queued_s;   /* monotonic time of pool_submit (s) */
  long long seq;     /* submission order */
  pool_task *next;   /* queue link (pool mutex) */
};

typedef struct pool_lane_config {
  int threads;   /* >= 1 */
  int queue_max; /* waiting tasks per priority before POOL_FULL, >= 1 */
  /* A task taken off the queue by pool_shutdown (never run); may free it. NULL: none. */
  void (*dropped)(pool_task *t);
  /* Frees a thread's local slot when the thread ends. NULL: nothing to free. */
  void (*local_free)(void *local);
  /* 1: the threads run in the SCHED_IDLE class (nice +10 as a fallback), so the HTTP
   * threads answer promptly when every core computes. */
  int low_priority;
} pool_lane_config;

typedef struct task_pool task_pool;

task_pool *pool_create(const pool_lane_config lanes[POOL_LANE_COUNT], char *err, size_t errlen);
/* Stops taking tasks, flags the running ones POOL_CANCEL_SHUTDOWN, drops the queued ones,
 * joins the threads. Idempotent. */
void pool_shutdown(task_pool *p);
void pool_free(task_pool *p);

enum { POOL_OK = 0, POOL_FULL = 1, POOL_STOPPING = 2 };
/* Queues t (lane, priority, run set); POOL_FULL / POOL_STOPPING leave it untouched. */
int pool_submit(task_pool *p, pool_task *t, int unbounded);

/* Sets reason on every task of lane (queued or running) for which match(t, arg) is
 * nonzero, under the pool mutex (the task cannot finish meanwhile). Returns how many. */
int pool_cancel_matching(task_pool *p, int lane, int (*match)(const pool_task *t, void *arg),
                         void *arg, int reason);

/* Takes every queued (not running) task of lane for which match(t, arg) is nonzero off the
 * queue and hands it to release (outside the mutex; NULL: nothing). Returns how many. */
int pool_unqueue_matching(task_pool *p, int lane, int (*match)(const pool_task *t, void *arg),
                          void *arg, void (*release)(pool_task *t));

typedef struct pool_lane_stats {
  int threads;
  int running;
  int queued; /* all priorities */
  int queued_prio[POOL_PRIO_COUNT];
  int queue_max;           /* per priority */
  long long completed;     /* tasks run to the end since start */
  double drain_interval_s; /* measured mean time between completions (s), 0 = none yet */
} pool_lane_stats;
void pool_stats(task_pool *p, int lane, pool_lane_stats *out);

/* Seconds to wait before a refused submission to lane is worth retrying: the measured
 * interval between completions (pool_lane_stats.drain_interval_s), or, before any task
 * has finished, the age of the oldest running task; 1..max_s. */
int pool_retry_after_s(task_pool *p, int lane, int max_s);

/* 1 when priority prio of lane has no free queue slot. */
int pool_full(task_pool *p, int lane, int prio);

double pool_mono_now(void); /* monotonic clock (s) */

#endif
