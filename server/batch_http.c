/* server/batch_http.c - the /v1/batches routes (see server/batch_http.h). */
#include "server/batch_http.h"

#include <ctype.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render/chart.h"
#include "server/jobs.h"

typedef struct bstream {
  struct bhttp *h;
  struct MHD_Connection *conn;
  char id[STORE_ID_LEN];
  char *buf;
  size_t len, off, cap;
  char *last; /* the last status sent */
  double last_send;
  int suspended, dirty, ended;
  struct bstream *prev, *next;
} bstream;

struct bhttp {
  batch_mgr *m;
  pthread_mutex_t mu;
  bstream *head;
  int stopping;
};

static void wake_all(void *user) {
  bhttp *h = user;
  pthread_mutex_lock(&h->mu);
  for (bstream *s = h->head; s; s = s->next) {
    s->dirty = 1;
    if (s->suspended) {
      s->suspended = 0;
      MHD_resume_connection(s->conn);
    }
  }
  pthread_mutex_unlock(&h->mu);
}

bhttp *bhttp_create(batch_mgr *m) {
  bhttp *h = calloc(1, sizeof *h);
  if (!h) return NULL;
  h->m = m;
  pthread_mutex_init(&h->mu, NULL);
  batch_mgr_set_listener(m, wake_all, h);
  return h;
}

void bhttp_shutdown(bhttp *h) {
  if (!h) return;
  pthread_mutex_lock(&h->mu);
  h->stopping = 1;
  pthread_mutex_unlock(&h->mu);
  wake_all(h);
}

void bhttp_free(bhttp *h) {
  if (!h) return;
  pthread_mutex_destroy(&h->mu);
  free(h);
}

int bhttp_match(const char *url) {
  return strcmp(url, "/v1/batches") == 0 || strncmp(url, "/v1/batches/", 12) == 0;
}

static void set_problem(bhttp_out *o, unsigned code, const char *slug, const char *title,
                        const char *detail) {
  o->code = code;
  o->slug = slug;
  o->title = title;
  snprintf(o->detail, sizeof o->detail, "%s", detail ? detail : "");
}

static struct MHD_Response *text_response(const char *t, size_t n, const char *ctype) {
  struct MHD_Response *r =
      MHD_create_response_from_buffer(n, (void *)(size_t)t, MHD_RESPMEM_MUST_COPY);
  if (r) MHD_add_response_header(r, "Content-Type", ctype);
  return r;
}

static void json_out(bhttp_out *o, unsigned code, cJSON *j) {
  char *t = j ? api_batch_print(j, 0) : NULL; /* numbers exact to the bit */
  cJSON_Delete(j);
  if (!t) {
    set_problem(o, 500, "internal", "Internal server error", "out of memory");
    return;
  }
  o->code = code;
  o->resp = text_response(t, strlen(t), "application/json");
  free(t);
}

/* ---- SSE ---- */

static int put(bstream *s, const char *t, size_t n) {
  if (s->len + n > s->cap) {
    size_t cap = s->cap ? s->cap : 4096;
    while (cap < s->len + n)
      cap *= 2;
    char *b = realloc(s->buf, cap);
    if (!b) return -1;
    s->buf = b;
    s->cap = cap;
  }
  memcpy(s->buf + s->len, t, n);
  s->len += n;
  return 0;
}

static ssize_t copy_out(bstream *s, char *buf, size_t max) {
  size_t n = s->len - s->off;
  if (n > max) n = max;
  memcpy(buf, s->buf + s->off, n);
  s->off += n;
  if (s->off == s->len) s->off = s->len = 0;
  return (ssize_t)n;
}

/* Formats an event when the batch's status changed; 1 formatted, 0 nothing new, -1 gone. */
static int fetch(bstream *s) {
  batch_view v;
  if (batch_mgr_view(s->h->m, s->id, &v) != STORE_OK) return -1;
  cJSON *st = batch_view_status(&v);
  int terminal = run_state_terminal(v.row.state);
  batch_view_free(&v);
  cJSON_DeleteItemFromObject(st, "links");
  cJSON_DeleteItemFromObject(st, "eta_s"); /* changes every second: not a change */
  char *t = cJSON_PrintUnformatted(st);
  cJSON_Delete(st);
  if (!t) return -1;
  int fresh = !s->last || strcmp(s->last, t) != 0;
  if (fresh || terminal) {
    const char *type = terminal ? "finished" : "progress";
    char head[64];
    int n = snprintf(head, sizeof head, "event: %s\ndata: ", type);
    if (put(s, head, (size_t)n) || put(s, t, strlen(t)) || put(s, "\n\n", 2)) {
      free(t);
      return -1;
    }
    free(s->last);
    s->last = t;
    s->last_send = jobs_now();
    if (terminal) s->ended = 1;
    return 1;
  }
  free(t);
  return 0;
}

static ssize_t stream_read(void *cls, uint64_t pos, char *buf, size_t max) {
  (void)pos;
  bstream *s = cls;
  bhttp *h = s->h;
  if (s->len > s->off) return copy_out(s, buf, max);
  pthread_mutex_lock(&h->mu);
  int stopping = h->stopping;
  s->dirty = 0;
  pthread_mutex_unlock(&h->mu);
  if (s->ended || stopping) return MHD_CONTENT_READER_END_OF_STREAM;
  int rc = fetch(s);
  if (rc < 0) return MHD_CONTENT_READER_END_WITH_ERROR;
  if (rc == 0 && jobs_now() - s->last_send > 15.0) {
    static const char hb[] = ": heartbeat\n\n";
    put(s, hb, sizeof hb - 1);
    s->last_send = jobs_now();
  }
  if (s->len > s->off) return copy_out(s, buf, max);
  pthread_mutex_lock(&h->mu);
  if (h->stopping || s->dirty) {
    pthread_mutex_unlock(&h->mu);
    return h->stopping ? MHD_CONTENT_READER_END_OF_STREAM : 0;
  }
  s->suspended = 1;
  MHD_suspend_connection(s->conn);
  pthread_mutex_unlock(&h->mu);
  return 0;
}

static void stream_free(void *cls) {
  bstream *s = cls;
  bhttp *h = s->h;
  pthread_mutex_lock(&h->mu);
  if (s->prev)
    s->prev->next = s->next;
  else
    h->head = s->next;
  if (s->next) s->next->prev = s->prev;
  pthread_mutex_unlock(&h->mu);
  free(s->buf);
  free(s->last);
  free(s);
}

static void events(bhttp *h, struct MHD_Connection *c, const char *id, bhttp_out *o) {
  bstream *s = calloc(1, sizeof *s);
  if (!s) {
    set_problem(o, 500, "internal", "Internal server error", "out of memory");
    return;
  }
  s->h = h;
  s->conn = c;
  snprintf(s->id, sizeof s->id, "%s", id);
  static const char retry[] = "retry: 2000\n\n";
  put(s, retry, sizeof retry - 1);
  struct MHD_Response *r =
      MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 16 * 1024, stream_read, s, stream_free);
  if (!r) {
    free(s->buf);
    free(s);
    set_problem(o, 500, "internal", "Internal server error", "out of memory");
    return;
  }
  MHD_add_response_header(r, "Content-Type", "text/event-stream");
  MHD_add_response_header(r, "Cache-Control", "no-cache");
  MHD_add_response_header(r, "X-Accel-Buffering", "no");
  pthread_mutex_lock(&h->mu);
  s->next = h->head;
  if (h->head) h->head->prev = s;
  h->head = s;
  pthread_mutex_unlock(&h->mu);
  o->code = 200;
  o->resp = r;
}

/* ---- handlers ---- */

static const char *arg(struct MHD_Connection *c, const char *name) {
  return MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, name);
}

static void list(bhttp *h, struct MHD_Connection *c, bhttp_out *o) {
  long limit = 50, before = 0;
  const char *l = arg(c, "limit"), *b = arg(c, "before");
  char *end;
  if (l) {
    limit = strtol(l, &end, 10);
    if (*end || limit < 1 || limit > 500) {
      set_problem(o, 400, "bad-parameter", "Invalid parameter", "limit must be 1 to 500");
      return;
    }
  }
  if (b) {
    before = strtol(b, &end, 10);
    if (*end || before < 0) {
      set_problem(o, 400, "bad-parameter", "Invalid parameter", "before must be a cursor >= 0");
      return;
    }
  }
  store_batch *rows = calloc((size_t)limit, sizeof *rows);
  int n = 0, more = 0;
  if (!rows || store_batch_list(batch_mgr_store(h->m), before, (int)limit, rows, &n, &more)) {
    free(rows);
    set_problem(o, 500, "internal", "Internal server error", "cannot list batches");
    return;
  }
  cJSON *out = cJSON_CreateObject();
  cJSON *a = cJSON_AddArrayToObject(out, "batches");
  for (int i = 0; i < n; i++) {
    batch_view bv;
    if (batch_mgr_view(h->m, rows[i].id, &bv) == STORE_OK) {
      cJSON_AddItemToArray(a, batch_view_status(&bv));
      batch_view_free(&bv);
    }
  }
  if (more && n)
    cJSON_AddNumberToObject(out, "next_before", (double)rows[n - 1].seq);
  else
    cJSON_AddNullToObject(out, "next_before");
  free(rows);
  json_out(o, 200, out);
}

static void submit(bhttp *h, const char *body, size_t len, bhttp_out *o) {
  api_errors *errs = calloc(1, sizeof *errs);
  if (!errs) {
    set_problem(o, 500, "internal", "Internal server error", "out of memory");
    return;
  }
  store_batch row;
  int rc = batch_mgr_submit(h->m, body ? body : "", len, errs, &row);
  if (rc == -1) {
    char d[96];
    snprintf(d, sizeof d, "the batch has %d error%s%s", errs->n, errs->n == 1 ? "" : "s",
             errs->truncated ? " (list truncated)" : "");
    set_problem(o, 400, "validation", "Invalid batch", d);
    o->errs = errs;
    o->err_key = "pointer";
    return;
  }
  free(errs);
  if (rc != 0) {
    set_problem(o, 500, "internal", "Internal server error", "could not store the batch");
    return;
  }
  batch_view v;
  if (batch_mgr_view(h->m, row.id, &v) != STORE_OK) {
    set_problem(o, 500, "internal", "Internal server error", "could not read the batch back");
    return;
  }
  json_out(o, 202, batch_view_status(&v));
  batch_view_free(&v);
  char loc[96];
  snprintf(loc, sizeof loc, "/v1/batches/%s", row.id);
  if (o->resp) MHD_add_response_header(o->resp, "Location", loc);
}

/* An axis by name or index (NULL = dflt); -1 when unknown. */
static int axis_arg(const api_batch *b, const char *a, int dflt) {
  if (!a || !*a) return dflt;
  for (int i = 0; i < b->n_axes; i++)
    if (strcmp(b->axes[i].name, a) == 0 || strcmp(b->axes[i].pointer, a) == 0) return i;
  char *end;
  long k = strtol(a, &end, 10);
  return *end || k < 0 || k >= b->n_axes ? -1 : (int)k;
}

static void chart(bhttp *h, struct MHD_Connection *c, const batch_view *v, int heat, bhttp_out *o) {
  const api_batch *b = v->def;
  const char *metric = arg(c, "metric");
  if (!metric || !*metric) metric = b->metrics[0];
  int known = 0;
  for (int i = 0; i < b->n_metrics; i++)
    known |= strcmp(b->metrics[i], metric) == 0;
  if (!known) {
    set_problem(o, 400, "bad-parameter", "Invalid parameter",
                "metric must be one of the batch's metrics (see .../table columns)");
    return;
  }
  unsigned char *png = NULL;
  size_t len = 0;
  char err[256] = "";
  int rc;
  chart_layout lay;
  memset(&lay, 0, sizeof lay);
  if (heat) {
    int x = axis_arg(b, arg(c, "x"), 1), y = axis_arg(b, arg(c, "y"), 0);
    if (x < 0 || y < 0) {
      set_problem(o, 400, "bad-parameter", "Invalid parameter", "x and y must be axis names");
      return;
    }
    rc = chart_batch_heatmap(b, v->res, v->n, metric, x, y, &png, &len, &lay, err, sizeof err);
  } else {
    int ax = axis_arg(b, arg(c, "axis"), 0);
    if (ax < 0) {
      set_problem(o, 400, "bad-parameter", "Invalid parameter", "axis must be an axis name");
      return;
    }
    rc = chart_batch_line(b, v->res, v->n, metric, ax, &png, &len, err, sizeof err);
  }
  (void)h;
  if (rc) {
    set_problem(o, 422, "no-chart", "Cannot draw this chart", err);
    return;
  }
  o->code = 200;
  o->resp = MHD_create_response_from_buffer(len, png, MHD_RESPMEM_MUST_FREE);
  if (o->resp) {
    MHD_add_response_header(o->resp, "Content-Type", "image/png");
    MHD_add_response_header(o->resp, "Cache-Control", "no-cache");
    if (heat) { /* where the cells are: the dashboard maps clicks with it */
      char l[160];
      snprintf(l, sizeof l, "x0=%d,y0=%d,cell_w=%d,cell_h=%d,nx=%d,ny=%d", lay.x0, lay.y0,
               lay.cell_w, lay.cell_h, lay.nx, lay.ny);
      MHD_add_response_header(o->resp, "X-Heatmap-Layout", l);
    }
  } else {
    free(png);
  }
}

static int is_id(const char *s, size_t n) {
  if (n != STORE_ID_LEN - 1) return 0;
  for (size_t i = 0; i < n; i++)
    if (!isxdigit((unsigned char)s[i]) || isupper((unsigned char)s[i])) return 0;
  return 1;
}

void bhttp_handle(bhttp *h, struct MHD_Connection *c, int post, const char *url, const char *body,
                  size_t len, bhttp_out *o) {
  memset(o, 0, sizeof *o);
  const char *rest = url + strlen("/v1/batches");
  if (*rest == '\0') {
    if (post)
      submit(h, body, len, o);
    else
      list(h, c, o);
    return;
  }
  const char *id = rest + 1;
  size_t n = strcspn(id, "/:");
  if (!is_id(id, n)) {
    set_problem(o, 404, "not-found", "Not found", "no such batch");
    return;
  }
  char bid[STORE_ID_LEN];
  snprintf(bid, sizeof bid, "%.*s", (int)n, id);
  const char *sub = id + n;
  if (strcmp(sub, ":cancel") == 0) {
    if (!post) {
      set_problem(o, 405, "method-not-allowed", "Method not allowed", "use POST");
      return;
    }
    run_state st;
    int rc = batch_mgr_cancel(h->m, bid, &st);
    if (rc == STORE_NOTFOUND) {
      set_problem(o, 404, "not-found", "Not found", "no such batch");
      return;
    }
    if (rc == STORE_CONFLICT) {
      char d[96];
      snprintf(d, sizeof d, "the batch has already ended (%s)", run_state_names[st]);
      set_problem(o, 409, "already-finished", "Already finished", d);
      return;
    }
    if (rc != STORE_OK) {
      set_problem(o, 500, "internal", "Internal server error", "cannot cancel");
      return;
    }
  } else if (post) {
    set_problem(o, 405, "method-not-allowed", "Method not allowed", "use GET");
    return;
  }
  if (strcmp(sub, "/events") == 0) {
    store_batch row;
    if (store_batch_get(batch_mgr_store(h->m), bid, 0, &row) != STORE_OK) {
      set_problem(o, 404, "not-found", "Not found", "no such batch");
      return;
    }
    events(h, c, bid, o);
    return;
  }
  batch_view v;
  int rc = batch_mgr_view(h->m, bid, &v);
  if (rc == STORE_NOTFOUND) {
    set_problem(o, 404, "not-found", "Not found", "no such batch");
    return;
  }
  if (rc != STORE_OK) {
    set_problem(o, 500, "internal", "Internal server error", "cannot read the batch");
    return;
  }
  const char *fmt = arg(c, "format");
  if (*sub == '\0' || strcmp(sub, ":cancel") == 0) {
    json_out(o, 200, batch_view_status(&v));
  } else if (strcmp(sub, "/table.csv") == 0 ||
             (strcmp(sub, "/table") == 0 && fmt && strcmp(fmt, "csv") == 0)) {
    char *csv = api_batch_table_csv(v.def, &v.plan, v.res, v.n);
    if (csv) {
      o->code = 200;
      o->resp = text_response(csv, strlen(csv), "text/csv; charset=utf-8");
      free(csv);
    } else {
      set_problem(o, 500, "internal", "Internal server error", "out of memory");
    }
  } else if (strcmp(sub, "/table") == 0) {
    cJSON *t = api_batch_table(v.def, &v.plan, v.res, v.n);
    if (t) cJSON_AddStringToObject(t, "id", bid);
    json_out(o, 200, t);
  } else if (strcmp(sub, "/stats") == 0) {
    cJSON *t = api_batch_stats(v.def, &v.plan, v.res, v.n);
    if (t) cJSON_AddStringToObject(t, "id", bid);
    json_out(o, 200, t);
  } else if (strcmp(sub, "/heatmap.png") == 0 || strcmp(sub, "/line.png") == 0) {
    chart(h, c, &v, sub[1] == 'h', o);
  } else {
    set_problem(o, 404, "not-found", "Not found", "no such batch resource");
  }
  batch_view_free(&v);
}
