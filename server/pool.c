/* server/pool.c - the one bounded FIFO and its threads (see pool.h for the design). */
/* SCHED_IDLE */
#define _GNU_SOURCE
#include "server/pool.h"

#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

const char *const pool_lane_names[POOL_LANE_COUNT] = {"run", "render", "analysis"};
const char *const pool_priority_names[POOL_PRIO_COUNT] = {"interactive", "normal", "batch"};

#define POOL_RATE_WINDOW 16

typedef struct pool_thread {
  task_pool *p;
  int lane;
  int index; /* within the lane */
  long tid;  /* kernel thread id, for setpriority; 0 = unknown */
  pthread_t th;
  int started;
  pool_task *task; /* running, NULL when idle (pool mutex) */
  double task_start_s;
  void *local;
} pool_thread;

typedef struct lane_state {
  pool_lane_config cfg;
  pool_task *head[POOL_PRIO_COUNT], *tail[POOL_PRIO_COUNT];
  int queued[POOL_PRIO_COUNT];
  int running;
  long long completed;
  double done_s[POOL_RATE_WINDOW]; /* ring of completion times */
  int n_done;
  pthread_cond_t cv;
  int first_thread, n_threads;
} lane_state;

struct task_pool {
  pthread_mutex_t mu;
  int stopping;
  long long seq;
  lane_state lane[POOL_LANE_COUNT];
  pool_thread *t;
  int n;
};

double pool_mono_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void lower_priority(void) {
#ifdef SCHED_IDLE
  struct sched_param sp = {.sched_priority = 0};
  if (pthread_setschedparam(pthread_self(), SCHED_IDLE, &sp) == 0) return;
#endif
#ifdef SYS_gettid
  (void)setpriority(PRIO_PROCESS, (id_t)syscall(SYS_gettid), 10);
#endif
}

/* A low-priority thread whose task was cancelled gets the normal class back until its next
 * task, so that it notices the flag and hands the task back promptly even when other
 * processes keep every core busy (a SCHED_IDLE thread would then get no CPU at all). Best
 * effort: unprivileged processes may not be allowed to raise a priority. Caller holds the
 * mutex. */
static void boost_locked(pool_thread *th) {
  if (!th->started || !th->p->lane[th->lane].cfg.low_priority) return;
  struct sched_param sp = {.sched_priority = 0};
  (void)pthread_setschedparam(th->th, SCHED_OTHER, &sp);
  if (th->tid) (void)setpriority(PRIO_PROCESS, (id_t)th->tid, 0);
}

/* The next task of lane l, highest priority first; caller holds the mutex. */
static pool_task *pop_locked(lane_state *l) {
  for (int pr = 0; pr < POOL_PRIO_COUNT; pr++) {
    pool_task *t = l->head[pr];
    if (!t) continue;
    l->head[pr] = t->next;
    if (!l->head[pr]) l->tail[pr] = NULL;
    l->queued[pr]--;
    t->next = NULL;
    return t;
  }
  return NULL;
}

static void *thread_main(void *arg) {
  pool_thread *th = arg;
  task_pool *p = th->p;
  lane_state *l = &p->lane[th->lane];
#ifdef SYS_gettid
  long tid = (long)syscall(SYS_gettid);
#else
  long tid = 0;
#endif
  pthread_mutex_lock(&p->mu);
  th->tid = tid;
  for (;;) {
    pool_task *t = NULL;
    while (!p->stopping && !(t = pop_locked(l)))
      pthread_cond_wait(&l->cv, &p->mu);
    if (!t) break; /* stopping (queued tasks are dropped by pool_shutdown) */
    if (l->cfg.low_priority) lower_priority(); /* again: a cancel may have boosted it */
    th->task = t;
    t->worker = th->index;
    th->task_start_s = pool_mono_now();
    l->running++;
    pthread_mutex_unlock(&p->mu);
    t->run(t, &th->local);
    double now = pool_mono_now();
    pthread_mutex_lock(&p->mu);
    th->task = NULL;
    l->running--;
    l->completed++;
    l->done_s[l->n_done % POOL_RATE_WINDOW] = now;
    l->n_done++;
    pthread_mutex_unlock(&p->mu);
    if (t->done) t->done(t); /* the last touch: may free t */
    pthread_mutex_lock(&p->mu);
  }
  pthread_mutex_unlock(&p->mu);
  if (th->local && l->cfg.local_free) l->cfg.local_free(th->local);
  th->local = NULL;
  return NULL;
}

task_pool *pool_create(const pool_lane_config lanes[POOL_LANE_COUNT], char *err, size_t errlen) {
  task_pool *p = calloc(1, sizeof *p);
  if (!p) {
    snprintf(err, errlen, "out of memory");
    return NULL;
  }
  pthread_mutex_init(&p->mu, NULL);
  for (int i = 0; i < POOL_LANE_COUNT; i++) {
    lane_state *l = &p->lane[i];
    l->cfg = lanes[i];
    if (l->cfg.threads < 1) l->cfg.threads = 1;
    if (l->cfg.queue_max < 1) l->cfg.queue_max = 1;
    pthread_cond_init(&l->cv, NULL);
    l->first_thread = p->n;
    l->n_threads = l->cfg.threads;
    p->n += l->cfg.threads;
  }
  p->t = calloc((size_t)p->n, sizeof *p->t);
  if (!p->t) {
    snprintf(err, errlen, "out of memory");
    pool_free(p);
    return NULL;
  }
  for (int i = 0; i < POOL_LANE_COUNT; i++)
    for (int k = 0; k < p->lane[i].n_threads; k++) {
      pool_thread *th = &p->t[p->lane[i].first_thread + k];
      th->p = p;
      th->lane = i;
      th->index = k;
      if (pthread_create(&th->th, NULL, thread_main, th) != 0) {
        snprintf(err, errlen, "cannot start %s thread %d", pool_lane_names[i], k);
        pool_free(p);
        return NULL;
      }
      th->started = 1;
    }
  return p;
}

void pool_shutdown(task_pool *p) {
  if (!p) return;
  pool_task *dropped[POOL_LANE_COUNT] = {0};
  pthread_mutex_lock(&p->mu);
  p->stopping = 1;
  for (int i = 0; i < p->n; i++)
    if (p->t[i].task) { /* a reason already set (a user's cancel) stays */
      int none = POOL_CANCEL_NONE;
      atomic_compare_exchange_strong(&p->t[i].task->cancel, &none, POOL_CANCEL_SHUTDOWN);
      boost_locked(&p->t[i]);
    }
  for (int i = 0; i < POOL_LANE_COUNT; i++) {
    lane_state *l = &p->lane[i];
    pool_task **end = &dropped[i];
    pool_task *t;
    while ((t = pop_locked(l))) {
      *end = t;
      end = &t->next;
    }
    pthread_cond_broadcast(&l->cv);
  }
  pthread_mutex_unlock(&p->mu);
  for (int i = 0; i < POOL_LANE_COUNT; i++)
    for (pool_task *t = dropped[i], *next; t; t = next) {
      next = t->next;
      atomic_store(&t->cancel, POOL_CANCEL_SHUTDOWN);
      if (p->lane[i].cfg.dropped) p->lane[i].cfg.dropped(t);
    }
  for (int i = 0; p->t && i < p->n; i++)
    if (p->t[i].started) {
      pthread_join(p->t[i].th, NULL);
      p->t[i].started = 0;
    }
}

void pool_free(task_pool *p) {
  if (!p) return;
  pool_shutdown(p);
  for (int i = 0; i < POOL_LANE_COUNT; i++)
    pthread_cond_destroy(&p->lane[i].cv);
  pthread_mutex_destroy(&p->mu);
  free(p->t);
  free(p);
}

int pool_submit(task_pool *p, pool_task *t, int unbounded) {
  if (t->lane < 0 || t->lane >= POOL_LANE_COUNT) t->lane = POOL_LANE_RUN;
  if (t->priority < 0 || t->priority >= POOL_PRIO_COUNT) t->priority = POOL_PRIO_NORMAL;
  pthread_mutex_lock(&p->mu);
  lane_state *l = &p->lane[t->lane];
  int rc = POOL_OK;
  if (p->stopping)
    rc = POOL_STOPPING;
  else if (!unbounded && l->queued[t->priority] >= l->cfg.queue_max)
    rc = POOL_FULL;
  if (rc == POOL_OK) {
    atomic_store(&t->cancel, POOL_CANCEL_NONE);
    t->queued_s = pool_mono_now();
    t->seq = ++p->seq;
    t->next = NULL;
    if (l->tail[t->priority])
      l->tail[t->priority]->next = t;
    else
      l->head[t->priority] = t;
    l->tail[t->priority] = t;
    l->queued[t->priority]++;
    pthread_cond_signal(&l->cv);
  }
  pthread_mutex_unlock(&p->mu);
  return rc;
}

int pool_cancel_matching(task_pool *p, int lane, int (*match)(const pool_task *t, void *arg),
                         void *arg, int reason) {
  int n = 0;
  pthread_mutex_lock(&p->mu);
  lane_state *l = &p->lane[lane];
  for (int i = l->first_thread; i < l->first_thread + l->n_threads; i++) {
    pool_task *t = p->t[i].task;
    if (t && match(t, arg)) {
      atomic_store(&t->cancel, reason);
      boost_locked(&p->t[i]);
      n++;
    }
  }
  for (int pr = 0; pr < POOL_PRIO_COUNT; pr++)
    for (pool_task *t = l->head[pr]; t; t = t->next)
      if (match(t, arg)) {
        atomic_store(&t->cancel, reason);
        n++;
      }
  pthread_mutex_unlock(&p->mu);
  return n;
}

int pool_unqueue_matching(task_pool *p, int lane, int (*match)(const pool_task *t, void *arg),
                          void *arg, void (*release)(pool_task *t)) {
  pool_task *out = NULL, **end = &out;
  int n = 0;
  pthread_mutex_lock(&p->mu);
  lane_state *l = &p->lane[lane];
  for (int pr = 0; pr < POOL_PRIO_COUNT; pr++) {
    pool_task **link = &l->head[pr], *prev = NULL;
    while (*link) {
      pool_task *t = *link;
      if (!match(t, arg)) {
        prev = t;
        link = &t->next;
        continue;
      }
      *link = t->next;
      if (l->tail[pr] == t) l->tail[pr] = prev;
      l->queued[pr]--;
      t->next = NULL;
      *end = t;
      end = &t->next;
      n++;
    }
  }
  pthread_mutex_unlock(&p->mu);
  for (pool_task *t = out, *next; t; t = next) {
    next = t->next;
    if (release) release(t);
  }
  return n;
}

/* Mean interval between completions over the window, counted up to now; 0 = unknown.
 * Caller holds the mutex. */
static double drain_interval_locked(const lane_state *l, double now) {
  int k = l->n_done < POOL_RATE_WINDOW ? l->n_done : POOL_RATE_WINDOW;
  if (k == 0) return 0;
  double oldest = l->done_s[(l->n_done - k) % POOL_RATE_WINDOW];
  double newest = l->done_s[(l->n_done - 1) % POOL_RATE_WINDOW];
  /* k completions; the k-1 gaps between them, and the time since the last one as an open
   * gap once it exceeds the mean (a lane that stopped draining) */
  double mean = k > 1 ? (newest - oldest) / (k - 1) : now - newest;
  double open = now - newest;
  return open > mean ? (newest - oldest + open) / k : mean;
}

void pool_stats(task_pool *p, int lane, pool_lane_stats *out) {
  memset(out, 0, sizeof *out);
  double now = pool_mono_now();
  pthread_mutex_lock(&p->mu);
  const lane_state *l = &p->lane[lane];
  out->threads = l->n_threads;
  out->running = l->running;
  for (int pr = 0; pr < POOL_PRIO_COUNT; pr++) {
    out->queued_prio[pr] = l->queued[pr];
    out->queued += l->queued[pr];
  }
  out->queue_max = l->cfg.queue_max;
  out->completed = l->completed;
  out->drain_interval_s = drain_interval_locked(l, now);
  pthread_mutex_unlock(&p->mu);
}

int pool_full(task_pool *p, int lane, int prio) {
  if (prio < 0 || prio >= POOL_PRIO_COUNT) prio = POOL_PRIO_NORMAL;
  pthread_mutex_lock(&p->mu);
  int full = p->lane[lane].queued[prio] >= p->lane[lane].cfg.queue_max;
  pthread_mutex_unlock(&p->mu);
  return full;
}

int pool_retry_after_s(task_pool *p, int lane, int max_s) {
  double now = pool_mono_now();
  pthread_mutex_lock(&p->mu);
  const lane_state *l = &p->lane[lane];
  double est = drain_interval_locked(l, now);
  if (est <= 0) { /* nothing finished yet: the oldest running task has run this long */
    for (int i = l->first_thread; i < l->first_thread + l->n_threads; i++)
      if (p->t[i].task && now - p->t[i].task_start_s > est) est = now - p->t[i].task_start_s;
  }
  pthread_mutex_unlock(&p->mu);
  int s = (int)ceil(est);
  return s < 1 ? 1 : s > max_s ? max_s : s;
}
