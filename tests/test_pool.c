/* tests/test_pool.c - server/pool.c: priorities (interactive before normal before batch,
 * FIFO within one), the per-priority bound, lanes that do not wait on each other, cancel,
 * shutdown (running flagged, queued dropped), the drain-rate Retry-After. */
#define _DEFAULT_SOURCE /* usleep */
#include "tests/support.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "server/pool.h"

typedef struct log_task {
  pool_task task;
  int id;
  int *order; /* shared log of run order */
  int *n_order;
  pthread_mutex_t *mu;
  atomic_int *gate; /* run blocks while *gate == 0 (NULL: never) */
  double sleep_s;
  int saw_cancel; /* the cancel reason seen when it finished */
  int local_value;
  atomic_int finished;
  atomic_int dropped;
} log_task;

static void log_run(pool_task *t, void **local) {
  log_task *k = (log_task *)t;
  if (!*local) *local = calloc(1, sizeof(int));
  k->local_value = ++*(int *)*local;
  pthread_mutex_lock(k->mu);
  k->order[(*k->n_order)++] = k->id;
  pthread_mutex_unlock(k->mu);
  while (k->gate && !atomic_load(k->gate) && atomic_load(&t->cancel) == POOL_CANCEL_NONE)
    usleep(1000);
  if (k->sleep_s > 0) usleep((useconds_t)(k->sleep_s * 1e6));
  k->saw_cancel = atomic_load(&t->cancel);
}

/* *n read under the tasks' mutex (the pool's threads append to the order under it). */
static int count_of(pthread_mutex_t *mu, const int *n) {
  pthread_mutex_lock(mu);
  int v = *n;
  pthread_mutex_unlock(mu);
  return v;
}

static void log_done(pool_task *t) {
  atomic_store(&((log_task *)t)->finished, 1);
}

static void log_dropped(pool_task *t) {
  atomic_store(&((log_task *)t)->dropped, 1);
}

static void make_pool(task_pool **p, int run_threads, int queue_max) {
  pool_lane_config lanes[POOL_LANE_COUNT];
  for (int i = 0; i < POOL_LANE_COUNT; i++)
    lanes[i] = (pool_lane_config){
        .threads = 1, .queue_max = queue_max, .dropped = log_dropped, .local_free = free};
  lanes[POOL_LANE_RUN].threads = run_threads;
  char err[128];
  *p = pool_create(lanes, err, sizeof err);
  assert_non_null(*p);
}

static void init_task(log_task *k, int id, int lane, int prio, int *order, int *n,
                      pthread_mutex_t *mu, atomic_int *gate) {
  memset(k, 0, sizeof *k);
  k->id = id;
  k->order = order;
  k->n_order = n;
  k->mu = mu;
  k->gate = gate;
  k->task.lane = lane;
  k->task.priority = prio;
  k->task.run = log_run;
  k->task.done = log_done;
}

static void wait_finished(log_task *k, double timeout_s) {
  for (int i = 0; i < (int)(timeout_s * 1000) && !atomic_load(&k->finished); i++)
    usleep(1000);
  assert_true(atomic_load(&k->finished));
}

/* The one run thread of a pool held by a blocker task: the tasks queued after it wait
 * until atomic_store(&h->gate, 1). order/n/mu log the order in which tasks start. */
typedef struct held {
  int order[16], n;
  pthread_mutex_t mu;
  atomic_int gate;
  log_task blocker;
} held;

static void hold_run_thread(task_pool *p, held *h) {
  h->n = 0;
  pthread_mutex_init(&h->mu, NULL);
  atomic_init(&h->gate, 0);
  init_task(&h->blocker, 0, POOL_LANE_RUN, POOL_PRIO_NORMAL, h->order, &h->n, &h->mu, &h->gate);
  assert_int_equal(pool_submit(p, &h->blocker.task, 0), POOL_OK);
  while (count_of(&h->mu, &h->n) == 0)
    usleep(1000);
}

/* With the one run thread held by a blocker: batch, normal, interactive, normal, batch
 * queued in that order run interactive, normal, normal, batch, batch. */
static void test_priority_then_fifo(void **state) {
  (void)state;
  task_pool *p;
  make_pool(&p, 1, 8);
  held h;
  hold_run_thread(p, &h);
  log_task k[5];
  const int prio[5] = {POOL_PRIO_BATCH, POOL_PRIO_NORMAL, POOL_PRIO_INTERACTIVE, POOL_PRIO_NORMAL,
                       POOL_PRIO_BATCH};
  for (int i = 0; i < 5; i++) {
    init_task(&k[i], i + 1, POOL_LANE_RUN, prio[i], h.order, &h.n, &h.mu, NULL);
    assert_int_equal(pool_submit(p, &k[i].task, 0), POOL_OK);
  }
  pool_lane_stats ls;
  pool_stats(p, POOL_LANE_RUN, &ls);
  assert_int_equal(ls.running, 1);
  assert_int_equal(ls.queued, 5);
  assert_int_equal(ls.queued_prio[POOL_PRIO_BATCH], 2);
  atomic_store(&h.gate, 1);
  for (int i = 0; i < 5; i++)
    wait_finished(&k[i], 5);
  const int want[6] = {0, 3, 2, 4, 1, 5};
  assert_int_equal(h.n, 6);
  for (int i = 0; i < 6; i++)
    assert_int_equal(h.order[i], want[i]);
  /* one thread ran them all: its local slot saw every task */
  assert_int_equal(k[4].local_value, 6);
  pool_free(p);
}

/* The bound is per lane and priority; unbounded submissions pass it. */
static void test_bound_per_priority(void **state) {
  (void)state;
  task_pool *p;
  make_pool(&p, 1, 2);
  held h;
  hold_run_thread(p, &h);
  log_task k[6];
  for (int i = 0; i < 6; i++)
    init_task(&k[i], i + 1, POOL_LANE_RUN, i < 3 ? POOL_PRIO_NORMAL : POOL_PRIO_BATCH, h.order,
              &h.n, &h.mu, NULL);
  assert_int_equal(pool_submit(p, &k[0].task, 0), POOL_OK);
  assert_int_equal(pool_submit(p, &k[1].task, 0), POOL_OK);
  assert_true(pool_full(p, POOL_LANE_RUN, POOL_PRIO_NORMAL));
  assert_false(pool_full(p, POOL_LANE_RUN, POOL_PRIO_BATCH));
  assert_int_equal(pool_submit(p, &k[2].task, 0), POOL_FULL);
  assert_int_equal(pool_submit(p, &k[3].task, 0), POOL_OK); /* batch has its own bound */
  assert_int_equal(pool_submit(p, &k[4].task, 0), POOL_OK);
  assert_int_equal(pool_submit(p, &k[5].task, 0), POOL_FULL);
  assert_int_equal(pool_submit(p, &k[5].task, 1), POOL_OK); /* unbounded */
  assert_int_equal(pool_submit(p, &k[2].task, 1), POOL_OK);
  atomic_store(&h.gate, 1);
  for (int i = 0; i < 6; i++)
    wait_finished(&k[i], 5);
  pool_free(p);
}

/* A run lane held by long tasks does not delay the render and analysis lanes. */
static void test_lanes_do_not_wait_on_each_other(void **state) {
  (void)state;
  task_pool *p;
  make_pool(&p, 2, 8);
  int order[16], n = 0;
  pthread_mutex_t mu = PTHREAD_MUTEX_INITIALIZER;
  atomic_int gate = 0;
  log_task runs[3], render, analysis;
  for (int i = 0; i < 3; i++) {
    init_task(&runs[i], i, POOL_LANE_RUN, POOL_PRIO_NORMAL, order, &n, &mu, &gate);
    assert_int_equal(pool_submit(p, &runs[i].task, 0), POOL_OK);
  }
  init_task(&render, 10, POOL_LANE_RENDER, POOL_PRIO_INTERACTIVE, order, &n, &mu, NULL);
  init_task(&analysis, 11, POOL_LANE_ANALYSIS, POOL_PRIO_INTERACTIVE, order, &n, &mu, NULL);
  assert_int_equal(pool_submit(p, &render.task, 0), POOL_OK);
  assert_int_equal(pool_submit(p, &analysis.task, 0), POOL_OK);
  wait_finished(&render, 2);
  wait_finished(&analysis, 2);
  assert_false(atomic_load(&runs[0].finished));
  atomic_store(&gate, 1);
  for (int i = 0; i < 3; i++)
    wait_finished(&runs[i], 5);
  pool_free(p);
}

static int match_id(const pool_task *t, void *arg) {
  return ((const log_task *)t)->id == *(int *)arg;
}

/* Cancel flags the matching running task; shutdown flags the others (a user's reason
 * stays), drops the queued ones through the lane callback and refuses new ones. */
static void test_cancel_and_shutdown(void **state) {
  (void)state;
  task_pool *p;
  make_pool(&p, 2, 8);
  int order[16], n = 0;
  pthread_mutex_t mu = PTHREAD_MUTEX_INITIALIZER;
  atomic_int gate = 0;
  log_task k[4];
  for (int i = 0; i < 4; i++) {
    init_task(&k[i], i, POOL_LANE_RUN, POOL_PRIO_NORMAL, order, &n, &mu, &gate);
    assert_int_equal(pool_submit(p, &k[i].task, 0), POOL_OK);
  }
  while (count_of(&mu, &n) < 2)
    usleep(1000);
  int first = order[0], second = order[1];
  /* cancel the first running one: it sees the reason and ends at once */
  assert_int_equal(pool_cancel_matching(p, POOL_LANE_RUN, match_id, &first, POOL_CANCEL_USER), 1);
  wait_finished(&k[first], 2);
  assert_int_equal(k[first].saw_cancel, POOL_CANCEL_USER);
  /* a third task starts on the freed thread, then shutdown */
  while (count_of(&mu, &n) < 3)
    usleep(1000);
  pool_shutdown(p);
  assert_int_equal(k[second].saw_cancel, POOL_CANCEL_SHUTDOWN);
  int dropped = 0, finished = 0;
  for (int i = 0; i < 4; i++) {
    dropped += atomic_load(&k[i].dropped);
    finished += atomic_load(&k[i].finished);
  }
  assert_int_equal(finished, 3);
  assert_int_equal(dropped, 1);
  log_task late;
  init_task(&late, 9, POOL_LANE_RUN, POOL_PRIO_NORMAL, order, &n, &mu, NULL);
  assert_int_equal(pool_submit(p, &late.task, 0), POOL_STOPPING);
  pool_free(p);
}

/* Retry-After follows the measured interval between completions: tasks of 0.3 s on one
 * thread drain one slot per ~0.3 s -> 1 s (the floor); tasks of 1.2 s -> 2 s. */
static void test_retry_after_from_drain_rate(void **state) {
  (void)state;
  task_pool *p;
  make_pool(&p, 1, 8);
  int order[16], n = 0;
  pthread_mutex_t mu = PTHREAD_MUTEX_INITIALIZER;
  log_task k[3];
  /* before any completion: the age of the running task */
  init_task(&k[0], 0, POOL_LANE_RUN, POOL_PRIO_NORMAL, order, &n, &mu, NULL);
  k[0].sleep_s = 2.2;
  assert_int_equal(pool_submit(p, &k[0].task, 0), POOL_OK);
  usleep(1600000);
  int ra0 = pool_retry_after_s(p, POOL_LANE_RUN, 600);
  print_message("      retry-after with no completion yet, the task 1.6 s old: %d s\n", ra0);
  assert_true(ra0 >= 2 && ra0 <= 3);
  wait_finished(&k[0], 5);
  for (int i = 1; i < 3; i++) {
    init_task(&k[i], i, POOL_LANE_RUN, POOL_PRIO_NORMAL, order, &n, &mu, NULL);
    k[i].sleep_s = 1.2;
    assert_int_equal(pool_submit(p, &k[i].task, 0), POOL_OK);
  }
  wait_finished(&k[2], 10);
  pool_lane_stats ls;
  pool_stats(p, POOL_LANE_RUN, &ls);
  int ra = pool_retry_after_s(p, POOL_LANE_RUN, 600);
  print_message("      3 completions, mean interval %.2f s -> Retry-After %d s\n",
                ls.drain_interval_s, ra);
  assert_int_equal(ls.completed, 3);
  assert_true(ls.drain_interval_s > 1.0 && ls.drain_interval_s < 2.0);
  assert_int_equal(ra, 2);
  assert_int_equal(pool_retry_after_s(p, POOL_LANE_RUN, 1), 1); /* the cap */
  pool_free(p);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_priority_then_fifo),
      cmocka_unit_test(test_bound_per_priority),
      cmocka_unit_test(test_lanes_do_not_wait_on_each_other),
      cmocka_unit_test(test_cancel_and_shutdown),
      cmocka_unit_test(test_retry_after_from_drain_rate),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
