/* server/sse.c - the event-stream hub (see sse.h for the design). */
#include "server/sse.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "server/log.h"

#define SSE_BATCH 64

typedef struct sse_stream {
  struct sse_stream *prev, *next;
  sse_hub *hub;
  struct MHD_Connection *conn;
  char id[STORE_ID_LEN];
  long long last;    /* last event id sent */
  int suspended;     /* connection is suspended (hub mutex) */
  int dirty;         /* a notification arrived since the last query (hub mutex) */
  int heartbeat_due; /* the heartbeat thread woke it (hub mutex) */
  int wake_pending;  /* resumed, reader not yet called (hub mutex) */
  int ended;         /* the terminal event has been formatted */
  int started;       /* the retry line has been sent */
  char *buf;         /* pending output */
  size_t len, off, cap;
} sse_stream;

struct sse_hub {
  store *st;
  double heartbeat_s;
  pthread_mutex_t mu;
  pthread_cond_t cv;
  sse_stream *head;
  int n;
  int stopping;
  pthread_t hb_thread;
  int hb_started;
};

int sse_event_is_terminal(const char *type) {
  return strcmp(type, "succeeded") == 0 || strcmp(type, "failed") == 0 ||
         strcmp(type, "cancelled") == 0;
}

static void resume_locked(sse_stream *s) {
  if (s->suspended) {
    s->suspended = 0;
    s->wake_pending = 1;
    MHD_resume_connection(s->conn);
  }
}

static void *heartbeat_main(void *arg) {
  sse_hub *h = arg;
  pthread_mutex_lock(&h->mu);
  while (!h->stopping) {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    double t = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec + h->heartbeat_s;
    ts.tv_sec = (time_t)t;
    ts.tv_nsec = (long)((t - (double)ts.tv_sec) * 1e9);
    int rc = 0;
    while (!h->stopping && rc == 0)
      rc = pthread_cond_timedwait(&h->cv, &h->mu, &ts);
    if (h->stopping) break;
    for (sse_stream *s = h->head; s; s = s->next) {
      s->heartbeat_due = 1;
      resume_locked(s);
    }
  }
  pthread_mutex_unlock(&h->mu);
  return NULL;
}

sse_hub *sse_hub_create(store *st, double heartbeat_s) {
  sse_hub *h = calloc(1, sizeof *h);
  if (!h) return NULL;
  h->st = st;
  h->heartbeat_s = heartbeat_s > 0 ? heartbeat_s : 15.0;
  pthread_mutex_init(&h->mu, NULL);
  pthread_cond_init(&h->cv, NULL);
  if (pthread_create(&h->hb_thread, NULL, heartbeat_main, h) != 0) {
    pthread_cond_destroy(&h->cv);
    pthread_mutex_destroy(&h->mu);
    free(h);
    return NULL;
  }
  h->hb_started = 1;
  return h;
}

void sse_hub_shutdown(sse_hub *h) {
  if (!h) return;
  pthread_mutex_lock(&h->mu);
  h->stopping = 1;
  pthread_cond_broadcast(&h->cv);
  for (sse_stream *s = h->head; s; s = s->next)
    resume_locked(s);
  pthread_mutex_unlock(&h->mu);
  if (h->hb_started) {
    pthread_join(h->hb_thread, NULL);
    h->hb_started = 0;
  }
  for (int i = 0; i < 200; i++) {
    int pending = 0;
    pthread_mutex_lock(&h->mu);
    for (sse_stream *s = h->head; s; s = s->next)
      pending += s->wake_pending || s->suspended;
    pthread_mutex_unlock(&h->mu);
    if (!pending) break;
    struct timespec ts = {0, 10 * 1000 * 1000};
    nanosleep(&ts, NULL);
  }
}

void sse_hub_free(sse_hub *h) {
  if (!h) return;
  sse_hub_shutdown(h);
  /* Streams still listed belong to MHD responses; MHD frees them when it stops. */
  pthread_cond_destroy(&h->cv);
  pthread_mutex_destroy(&h->mu);
  free(h);
}

void sse_hub_notify(sse_hub *h, const char *id) {
  pthread_mutex_lock(&h->mu);
  for (sse_stream *s = h->head; s; s = s->next)
    if (strcmp(s->id, id) == 0) {
      s->dirty = 1;
      resume_locked(s);
    }
  pthread_mutex_unlock(&h->mu);
}

void sse_hub_notify_all(sse_hub *h) {
  pthread_mutex_lock(&h->mu);
  for (sse_stream *s = h->head; s; s = s->next)
    if (s->suspended) {
      s->dirty = 1;
      resume_locked(s);
    }
  pthread_mutex_unlock(&h->mu);
}

int sse_hub_clients(sse_hub *h) {
  pthread_mutex_lock(&h->mu);
  int n = h->n;
  pthread_mutex_unlock(&h->mu);
  return n;
}

static int put(sse_stream *s, const char *text, size_t n) {
  if (s->len + n > s->cap) {
    size_t cap = s->cap ? s->cap : 4096;
    while (cap < s->len + n)
      cap *= 2;
    char *b = realloc(s->buf, cap);
    if (!b) return -1;
    s->buf = b;
    s->cap = cap;
  }
  memcpy(s->buf + s->len, text, n);
  s->len += n;
  return 0;
}

static int put_event(sse_stream *s, const store_event *e) {
  char head[96];
  int n = snprintf(head, sizeof head, "id: %lld\nevent: %s\ndata: ", e->seq, e->type);
  const char *data = e->data ? e->data : "{}";
  /* data is single-line JSON (cJSON_PrintUnformatted); guard against newlines anyway */
  if (put(s, head, (size_t)n)) return -1;
  for (const char *p = data; *p; p++) {
    if (*p == '\n') {
      if (put(s, "\ndata: ", 7)) return -1;
    } else if (*p != '\r' && put(s, p, 1)) {
      return -1;
    }
  }
  return put(s, "\n\n", 2);
}

static ssize_t copy_out(sse_stream *s, char *buf, size_t max) {
  size_t n = s->len - s->off;
  if (n > max) n = max;
  memcpy(buf, s->buf + s->off, n);
  s->off += n;
  if (s->off == s->len) s->off = s->len = 0;
  return (ssize_t)n;
}

/* Fills the pending buffer with new events; returns the number formatted, -1 on error. */
static int fetch(sse_stream *s) {
  store_event ev[SSE_BATCH];
  int n = 0;
  if (store_events(s->hub->st, s->id, s->last, SSE_BATCH, ev, &n) != STORE_OK) return -1;
  int rc = 0;
  for (int i = 0; i < n && rc == 0; i++) {
    rc = put_event(s, &ev[i]);
    s->last = ev[i].seq;
    if (sse_event_is_terminal(ev[i].type)) s->ended = 1;
  }
  store_events_clear(ev, n);
  return rc ? -1 : n;
}

static ssize_t sse_read(void *cls, uint64_t pos, char *buf, size_t max) {
  (void)pos;
  sse_stream *s = cls;
  sse_hub *h = s->hub;
  pthread_mutex_lock(&h->mu);
  s->wake_pending = 0;
  int stopping = h->stopping;
  pthread_mutex_unlock(&h->mu);
  if (s->len > s->off) return copy_out(s, buf, max);
  if (s->ended || stopping) return MHD_CONTENT_READER_END_OF_STREAM;
  if (!s->started) {
    s->started = 1;
    static const char retry[] = "retry: 2000\n\n";
    put(s, retry, sizeof retry - 1);
  }
  for (;;) {
    pthread_mutex_lock(&h->mu);
    s->dirty = 0;
    pthread_mutex_unlock(&h->mu);
    store_run r;
    int have_state = store_get(h->st, s->id, 0, &r) == STORE_OK;
    int terminal = have_state && run_state_terminal(r.state);
    if (have_state)
      store_run_clear(&r);
    else
      return MHD_CONTENT_READER_END_WITH_ERROR; /* run purged under us */
    int n = fetch(s);
    if (n < 0) return MHD_CONTENT_READER_END_WITH_ERROR;
    if (n == 0 && terminal) s->ended = 1;
    if (s->len > s->off) return copy_out(s, buf, max);
    if (s->ended) return MHD_CONTENT_READER_END_OF_STREAM;
    pthread_mutex_lock(&h->mu);
    if (h->stopping) {
      pthread_mutex_unlock(&h->mu);
      return MHD_CONTENT_READER_END_OF_STREAM;
    }
    if (s->dirty) {
      pthread_mutex_unlock(&h->mu);
      continue;
    }
    if (s->heartbeat_due) {
      s->heartbeat_due = 0;
      pthread_mutex_unlock(&h->mu);
      static const char hb[] = ": heartbeat\n\n";
      put(s, hb, sizeof hb - 1);
      return copy_out(s, buf, max);
    }
    s->suspended = 1;
    MHD_suspend_connection(s->conn);
    pthread_mutex_unlock(&h->mu);
    return 0;
  }
}

static void sse_free(void *cls) {
  sse_stream *s = cls;
  sse_hub *h = s->hub;
  pthread_mutex_lock(&h->mu);
  if (s->prev)
    s->prev->next = s->next;
  else
    h->head = s->next;
  if (s->next) s->next->prev = s->prev;
  h->n--;
  pthread_mutex_unlock(&h->mu);
  free(s->buf);
  free(s);
}

struct MHD_Response *sse_response(sse_hub *h, struct MHD_Connection *conn, const char *id,
                                  long long last_id) {
  sse_stream *s = calloc(1, sizeof *s);
  if (!s) return NULL;
  s->hub = h;
  s->conn = conn;
  snprintf(s->id, sizeof s->id, "%s", id);
  s->last = last_id > 0 ? last_id : 0;
  struct MHD_Response *resp =
      MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 16 * 1024, sse_read, s, sse_free);
  if (!resp) {
    free(s);
    return NULL;
  }
  MHD_add_response_header(resp, "Content-Type", "text/event-stream");
  MHD_add_response_header(resp, "Cache-Control", "no-cache");
  MHD_add_response_header(resp, "X-Accel-Buffering", "no");
  pthread_mutex_lock(&h->mu);
  s->next = h->head;
  if (h->head) h->head->prev = s;
  h->head = s;
  h->n++;
  pthread_mutex_unlock(&h->mu);
  return resp;
}
