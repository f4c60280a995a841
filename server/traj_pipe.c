/* server/traj_pipe.c - binary rows in a bounded ring, CSV text in a writer thread (see
 * server/traj_pipe.h). */
#include "server/traj_pipe.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "api/trajectory.h"

struct traj_pipe {
  FILE *f;
  pthread_mutex_t mu;
  pthread_cond_t can_put, can_take;
  double *ring; /* cap rows of ncol doubles: t_s, then the channels */
  int cap, ncol;
  int head, count; /* the queued rows: head .. head + count - 1 (mod cap) */
  int done;        /* no more rows will come */
  int failed;      /* a write failed: the hook refuses rows */
  int started;     /* the thread runs */
  pthread_t th;
};

traj_pipe *traj_pipe_new(FILE *f) {
  traj_pipe *p = calloc(1, sizeof *p);
  if (!p) return NULL;
  p->f = f;
  pthread_mutex_init(&p->mu, NULL);
  pthread_cond_init(&p->can_put, NULL);
  pthread_cond_init(&p->can_take, NULL);
  return p;
}

/* The writer: takes the queued rows in contiguous runs, formats them without the lock (the
 * hook never touches queued slots), then frees their slots. */
static void *writer(void *arg) {
  traj_pipe *p = arg;
  pthread_mutex_lock(&p->mu);
  for (;;) {
    while (p->count == 0 && !p->done)
      pthread_cond_wait(&p->can_take, &p->mu);
    if (p->count == 0) break; /* done, and nothing left */
    int head = p->head, k = p->count < p->cap - head ? p->count : p->cap - head;
    int failed = p->failed;
    pthread_mutex_unlock(&p->mu);
    for (int i = 0; i < k && !failed; i++) {
      const double *d = p->ring + (size_t)(head + i) * (size_t)p->ncol;
      failed = api_traj_write_row(p->f, d[0], d + 1, p->ncol - 1) != 0;
    }
    pthread_mutex_lock(&p->mu);
    p->head = (head + k) % p->cap;
    p->count -= k;
    p->failed |= failed;
    pthread_cond_signal(&p->can_put);
  }
  pthread_mutex_unlock(&p->mu);
  return NULL;
}

int traj_pipe_header(traj_pipe *p, const sim_channels *ch) {
  if (p->ring || api_traj_write_header(p->f, ch)) return -1;
  p->ncol = ch->n + 1;
  size_t row = (size_t)p->ncol * sizeof(double);
  p->cap = TRAJ_PIPE_RING_BYTES / row > 2 ? (int)(TRAJ_PIPE_RING_BYTES / row) : 2;
  p->ring = malloc((size_t)p->cap * row);
  if (!p->ring) return -1;
  if (pthread_create(&p->th, NULL, writer, p) != 0) return -1;
  p->started = 1;
  return 0;
}

int traj_pipe_row(traj_pipe *p, double t_s, const double *row, int n) {
  if (!p->started || n != p->ncol - 1) return -1;
  pthread_mutex_lock(&p->mu);
  while (p->count == p->cap && !p->failed)
    pthread_cond_wait(&p->can_put, &p->mu);
  int failed = p->failed, slot = (p->head + p->count) % p->cap;
  pthread_mutex_unlock(&p->mu);
  if (failed) return -1;
  double *d = p->ring + (size_t)slot * (size_t)p->ncol; /* not queued: the writer leaves it */
  d[0] = t_s;
  memcpy(d + 1, row, (size_t)n * sizeof *row);
  pthread_mutex_lock(&p->mu);
  p->count++;
  pthread_cond_signal(&p->can_take);
  pthread_mutex_unlock(&p->mu);
  return 0;
}

int traj_pipe_finish(traj_pipe *p) {
  if (!p) return 0;
  if (p->started) {
    pthread_mutex_lock(&p->mu);
    p->done = 1;
    pthread_cond_signal(&p->can_take);
    pthread_mutex_unlock(&p->mu);
    pthread_join(p->th, NULL);
  }
  int failed = p->failed || fflush(p->f) != 0;
  pthread_mutex_destroy(&p->mu);
  pthread_cond_destroy(&p->can_put);
  pthread_cond_destroy(&p->can_take);
  free(p->ring);
  free(p);
  return failed ? -1 : 0;
}
