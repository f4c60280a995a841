/* server/guard.c - see server/guard.h. One list of connections under one mutex; the
 * reaper holds the mutex while it calls shutdown(2), and guard_closed() takes it before
 * libmicrohttpd closes the socket, so a descriptor is never shut after it was reused. */
#define _DEFAULT_SOURCE
#include "server/guard.h"

#include <pthread.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <time.h>

typedef struct conn {
  struct conn *prev, *next;
  int fd;
  guard_phase phase;
  double since; /* monotonic time the phase began (s) */
  int shut;     /* shutdown already called */
} conn;

struct guard {
  guard_config cfg;
  pthread_mutex_t mu;
  pthread_cond_t cv;
  conn head; /* sentinel of a circular list in opening order */
  int open;
  int stop;
  unsigned long long dropped[3];
  pthread_t reaper;
};

static double mono_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void drop(guard *g, conn *c, int reason) {
  shutdown(c->fd, SHUT_RDWR);
  c->shut = 1;
  g->dropped[reason]++;
}

/* One pass: deadlines, then the pressure rule. Called with the mutex held. */
static void reap(guard *g, double now) {
  for (conn *c = g->head.next; c != &g->head; c = c->next) {
    if (c->shut) continue;
    if (c->phase == GUARD_HEADERS && now - c->since > g->cfg.headers_s)
      drop(g, c, 0);
    else if (c->phase == GUARD_BODY && now - c->since > g->cfg.body_s)
      drop(g, c, 1);
  }
  unsigned soft = g->cfg.max_connections > g->cfg.headroom
                      ? g->cfg.max_connections - g->cfg.headroom
                      : g->cfg.max_connections / 2;
  int live = 0;
  for (conn *c = g->head.next; c != &g->head; c = c->next)
    live += !c->shut;
  while ((unsigned)live > soft) {
    conn *oldest = NULL;
    for (conn *c = g->head.next; c != &g->head; c = c->next)
      if (!c->shut && c->phase != GUARD_RESPONSE && now - c->since > g->cfg.pressure_grace_s &&
          (!oldest || c->since < oldest->since))
        oldest = c;
    if (!oldest) break;
    drop(g, oldest, 2);
    live--;
  }
}

static void *reaper_main(void *arg) {
  guard *g = arg;
  pthread_mutex_lock(&g->mu);
  while (!g->stop) {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    ts.tv_nsec += 100 * 1000 * 1000; /* ten passes a second */
    if (ts.tv_nsec >= 1000000000L) {
      ts.tv_sec++;
      ts.tv_nsec -= 1000000000L;
    }
    pthread_cond_timedwait(&g->cv, &g->mu, &ts);
    if (!g->stop) reap(g, mono_now());
  }
  pthread_mutex_unlock(&g->mu);
  return NULL;
}

guard *guard_create(const guard_config *cfg) {
  guard *g = calloc(1, sizeof *g);
  if (!g) return NULL;
  g->cfg = *cfg;
  g->head.next = g->head.prev = &g->head;
  pthread_mutex_init(&g->mu, NULL);
  pthread_cond_init(&g->cv, NULL);
  if (pthread_create(&g->reaper, NULL, reaper_main, g) != 0) {
    pthread_cond_destroy(&g->cv);
    pthread_mutex_destroy(&g->mu);
    free(g);
    return NULL;
  }
  return g;
}

void guard_free(guard *g) {
  if (!g) return;
  pthread_mutex_lock(&g->mu);
  g->stop = 1;
  pthread_cond_signal(&g->cv);
  pthread_mutex_unlock(&g->mu);
  pthread_join(g->reaper, NULL);
  for (conn *c = g->head.next, *n; c != &g->head; c = n) {
    n = c->next;
    free(c);
  }
  pthread_cond_destroy(&g->cv);
  pthread_mutex_destroy(&g->mu);
  free(g);
}

void guard_opened(guard *g, int fd, void **ctx) {
  conn *c = calloc(1, sizeof *c);
  *ctx = c;
  if (!c) return; /* untracked: only the idle timeout applies to it */
  c->fd = fd;
  c->phase = GUARD_HEADERS;
  c->since = mono_now();
  pthread_mutex_lock(&g->mu);
  c->prev = g->head.prev;
  c->next = &g->head;
  g->head.prev->next = c;
  g->head.prev = c;
  g->open++;
  pthread_mutex_unlock(&g->mu);
}

void guard_closed(guard *g, void **ctx) {
  conn *c = *ctx;
  if (!c) return;
  pthread_mutex_lock(&g->mu);
  c->prev->next = c->next;
  c->next->prev = c->prev;
  g->open--;
  pthread_mutex_unlock(&g->mu);
  free(c);
  *ctx = NULL;
}

void guard_set_phase(guard *g, void *ctx, guard_phase phase) {
  conn *c = ctx;
  if (!c) return;
  double now = mono_now();
  pthread_mutex_lock(&g->mu);
  if (c->phase != phase) {
    c->phase = phase;
    c->since = now;
  }
  pthread_mutex_unlock(&g->mu);
}

void guard_get_stats(guard *g, guard_stats *out) {
  pthread_mutex_lock(&g->mu);
  out->open = g->open;
  for (int i = 0; i < 3; i++)
    out->dropped[i] = g->dropped[i];
  pthread_mutex_unlock(&g->mu);
}
