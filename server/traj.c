/* server/traj.c - trajectory file -> CSV / NDJSON / JSON chunks (see traj.h). */
#include "server/traj.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <nettle/sha2.h>
#include <sys/stat.h>

#include "api/trajectory.h"

const char *const traj_format_names[TRAJ_FORMAT_COUNT] = {"csv", "ndjson", "json"};
const char *const traj_format_types[TRAJ_FORMAT_COUNT] = {
    "text/csv; charset=utf-8", "application/x-ndjson", "application/json"};

int traj_format_from_name(const char *name) {
  for (int i = 0; i < TRAJ_FORMAT_COUNT; i++)
    if (strcmp(name, traj_format_names[i]) == 0) return i;
  return -1;
}

struct traj_reader {
  api_traj_reader *tr; /* the one trajectory reader (api/trajectory.h) */
  char *path;          /* the file, for its first and last row times */
  traj_query q;
  int ncol;                 /* columns in the file, t_s included */
  const char *const *names; /* column names (ncol) */
  int nsel;                 /* selected columns, t_s first */
  int *sel;                 /* nsel */
  api_traj_row *row;        /* the row being emitted (the reader's, or a kept one) */
  long kept;                /* rows in the window seen so far */
  long emitted;             /* rows written */
  int started, done, failed;
  /* min/max decimation (q.points > 0): the window [lo_s, hi_s] in q.points buckets;
   * for the current bucket, per selected channel s >= 1 the rows holding its minimum
   * (slot 2s-2) and maximum (slot 2s-1), the bucket's last row (slot nslot-2) and its
   * first row (slot nslot-1): the decimated series spans the window's whole time range */
  double lo_s, hi_s;
  long bucket; /* current bucket, -1 before the first row */
  int nslot;
  long *slot_row;          /* row index in the file, -1 = empty */
  double *slot_val;        /* the slot's value */
  api_traj_row **slot_cpy; /* a copy of the row (its text, or its doubles) */
  long *slot_order;        /* 2 x nslot: flush_bucket's sort */
  long nrow;               /* data rows of the window read */
  char *out;
  size_t len, off, cap;
  char **keys;     /* NDJSON: each selected column's escaped "name": (nsel), made once */
  size_t *key_len; /* their lengths */
};

static int put(traj_reader *r, const char *s, size_t n) {
  if (r->len + n > r->cap) {
    size_t cap = r->cap ? r->cap : 65536;
    while (cap < r->len + n)
      cap *= 2;
    char *b = realloc(r->out, cap);
    if (!b) return -1;
    r->out = b;
    r->cap = cap;
  }
  memcpy(r->out + r->len, s, n);
  r->len += n;
  return 0;
}

static int puts_(traj_reader *r, const char *s) {
  return put(r, s, strlen(s));
}

static int put_json_string(traj_reader *r, const char *s) {
  if (put(r, "\"", 1)) return -1;
  for (const char *p = s; *p; p++) {
    unsigned char c = (unsigned char)*p;
    char esc[8];
    if (c == '"' || c == '\\') {
      esc[0] = '\\';
      esc[1] = (char)c;
      if (put(r, esc, 2)) return -1;
    } else if (c < 0x20) {
      snprintf(esc, sizeof esc, "\\u%04x", c);
      if (put(r, esc, 6)) return -1;
    } else if (put(r, p, 1)) {
      return -1;
    }
  }
  return put(r, "\"", 1);
}

/* A number token for JSON: the file's digits, or null when not finite (nan, inf). */
static int put_json_number(traj_reader *r, const char *t) {
  if (!*t || strpbrk(t, "nNiI")) return puts_(r, "null");
  return puts_(r, t);
}

static int minmax_setup(traj_reader *r) {
  double a = INFINITY, b = -INFINITY; /* no rows: an empty window */
  if (api_traj_first_time(r->path, &a) != 1) a = INFINITY;
  if (api_traj_last_time(r->path, &b) != 1) b = -INFINITY;
  r->lo_s = r->q.t0_s > a ? r->q.t0_s : a;
  r->hi_s = r->q.t1_s < b ? r->q.t1_s : b;
  r->bucket = -1;
  r->nslot = 2 * (r->nsel - 1) + 2;
  r->slot_row = malloc((size_t)r->nslot * sizeof *r->slot_row);
  r->slot_val = calloc((size_t)r->nslot, sizeof *r->slot_val);
  r->slot_cpy = calloc((size_t)r->nslot, sizeof *r->slot_cpy);
  r->slot_order = malloc(2 * (size_t)r->nslot * sizeof *r->slot_order);
  if (!r->slot_row || !r->slot_val || !r->slot_cpy || !r->slot_order) return -1;
  for (int k = 0; k < r->nslot; k++) {
    r->slot_row[k] = -1;
    if (!(r->slot_cpy[k] = api_traj_row_new(r->tr))) return -1;
  }
  return 0;
}

int traj_open(const char *path, const traj_query *q, traj_reader **out, char *msg, size_t msglen) {
  *out = NULL;
  if (msglen) msg[0] = 0;
  if ((int)q->format < 0 || q->format >= TRAJ_FORMAT_COUNT) return TRAJ_EFORMAT;
  api_traj_reader *tr = NULL;
  int orc = api_traj_open(path, &tr);
  if (orc) return orc == API_TRAJ_ENOFILE ? TRAJ_ENOFILE : TRAJ_ENOMEM; /* no header yet */
  traj_reader *r = calloc(1, sizeof *r);
  if (!r) {
    api_traj_close(tr);
    return TRAJ_ENOMEM;
  }
  r->tr = tr;
  r->q = *q;
  r->q.channels = NULL;
  if (r->q.stride < 1) r->q.stride = 1;
  r->ncol = api_traj_ncol(tr);
  r->names = api_traj_names(tr);
  r->path = strdup(path);
  r->sel = calloc((size_t)r->ncol + 1, sizeof *r->sel);
  if (!r->path || !r->sel) {
    traj_close(r);
    return TRAJ_ENOMEM;
  }
  r->sel[r->nsel++] = 0;
  if (q->channels && *q->channels) {
    char *list = strdup(q->channels);
    if (!list) {
      traj_close(r);
      return TRAJ_ENOMEM;
    }
    size_t mlen = 0;
    char *save = NULL;
    for (char *name = strtok_r(list, ",", &save); name; name = strtok_r(NULL, ",", &save)) {
      int found = -1;
      for (int c = 1; c < r->ncol; c++)
        if (strcmp(r->names[c], name) == 0) found = c;
      if (strcmp(name, "t_s") == 0) continue;
      if (found < 0) {
        if (mlen < msglen)
          mlen += (size_t)snprintf(msg + mlen, msglen - mlen, "%s'%s'", mlen ? ", " : "", name);
        continue;
      }
      int dup = 0;
      for (int s = 0; s < r->nsel; s++)
        dup |= r->sel[s] == found;
      if (!dup && r->nsel < r->ncol) r->sel[r->nsel++] = found;
    }
    free(list);
    if (mlen) {
      traj_close(r);
      return TRAJ_ECHANNEL;
    }
  } else {
    for (int c = 1; c < r->ncol; c++)
      r->sel[r->nsel++] = c;
  }
  if (r->q.points > 0 && minmax_setup(r)) {
    traj_close(r);
    return TRAJ_ENOMEM;
  }
  /* a window's first rows through the file's time index, not from the file's start */
  if (api_traj_seek_time(tr, r->q.points > 0 ? r->lo_s : r->q.t0_s)) {
    traj_close(r);
    return TRAJ_ENOMEM;
  }
  *out = r;
  return TRAJ_OK;
}

static int emit_header(traj_reader *r) {
  int rc = 0;
  if (r->q.format == TRAJ_CSV) {
    for (int s = 0; s < r->nsel && !rc; s++) {
      if (s) rc |= put(r, ",", 1);
      rc |= puts_(r, r->names[r->sel[s]]);
    }
    rc |= put(r, "\n", 1);
  } else if (r->q.format == TRAJ_JSON) {
    rc |= puts_(r, "{\"channels\":[");
    for (int s = 0; s < r->nsel && !rc; s++) {
      if (s) rc |= put(r, ",", 1);
      rc |= put_json_string(r, r->names[r->sel[s]]);
    }
    rc |= puts_(r, "],\"rows\":[");
  }
  return rc;
}

/* The escaped keys of the NDJSON rows, once per response (escaping every name on every row
 * cost more than formatting its number). 0, or -1 when out of memory. */
static int ndjson_keys(traj_reader *r) {
  r->keys = calloc((size_t)r->nsel, sizeof *r->keys);
  r->key_len = calloc((size_t)r->nsel, sizeof *r->key_len);
  if (!r->keys || !r->key_len) return -1;
  for (int s = 0; s < r->nsel; s++) {
    traj_reader k = {0}; /* put() only grows out/len/cap */
    if (put_json_string(&k, r->names[r->sel[s]]) || put(&k, ":", 1)) {
      free(k.out);
      return -1;
    }
    r->keys[s] = k.out;
    r->key_len[s] = k.len;
  }
  return 0;
}

static int emit_row(traj_reader *r) {
  int rc = 0;
  switch (r->q.format) {
  case TRAJ_CSV:
    for (int s = 0; s < r->nsel; s++) {
      if (s) rc |= put(r, ",", 1);
      rc |= puts_(r, api_traj_row_col(r->row, r->sel[s]));
    }
    rc |= put(r, "\n", 1);
    break;
  case TRAJ_NDJSON:
    if (!r->keys && ndjson_keys(r)) return -1;
    rc |= put(r, "{", 1);
    for (int s = 0; s < r->nsel; s++) {
      if (s) rc |= put(r, ",", 1);
      rc |= put(r, r->keys[s], r->key_len[s]);
      rc |= put_json_number(r, api_traj_row_col(r->row, r->sel[s]));
    }
    rc |= put(r, "}\n", 2);
    break;
  case TRAJ_JSON:
    rc |= puts_(r, r->emitted ? ",\n[" : "\n[");
    for (int s = 0; s < r->nsel; s++) {
      if (s) rc |= put(r, ",", 1);
      rc |= put_json_number(r, api_traj_row_col(r->row, r->sel[s]));
    }
    rc |= put(r, "]", 1);
    break;
  default:
    break;
  }
  r->emitted++;
  return rc;
}

static int emit_footer(traj_reader *r) {
  return r->q.format == TRAJ_JSON ? puts_(r, "\n]}\n") : 0;
}

static int keep_slot(traj_reader *r, int k, const api_traj_row *x, double v) {
  if (api_traj_row_copy(r->slot_cpy[k], x)) return -1;
  r->slot_row[k] = r->nrow;
  r->slot_val[k] = v;
  return 0;
}

static int by_row(const void *a, const void *b) {
  long x = ((const long *)a)[0], y = ((const long *)b)[0];
  return (x > y) - (x < y);
}

/* Emits the current bucket's kept rows in file order, each once, and empties it. */
static int flush_bucket(traj_reader *r) {
  long(*order)[2] = (long(*)[2])r->slot_order; /* {row, slot} */
  int n = 0;
  for (int k = 0; k < r->nslot; k++)
    if (r->slot_row[k] >= 0) {
      order[n][0] = r->slot_row[k];
      order[n++][1] = k;
      r->slot_row[k] = -1;
    }
  qsort(order, (size_t)n, sizeof order[0], by_row);
  for (int i = 0; i < n; i++) {
    if (i && order[i][0] == order[i - 1][0]) continue;
    r->row = r->slot_cpy[order[i][1]];
    if (emit_row(r)) return -1;
  }
  return 0;
}

/* Moves to the bucket of time t, emitting the previous one when t leaves it (r->row is
 * then a kept row). */
static int minmax_bucket(traj_reader *r, double t) {
  long nb = r->q.points;
  long b = r->hi_s > r->lo_s ? (long)((t - r->lo_s) / (r->hi_s - r->lo_s) * (double)nb) : 0;
  if (b >= nb) b = nb - 1;
  if (b < 0) b = 0;
  if (b == r->bucket) return 0;
  r->bucket = b;
  return flush_bucket(r);
}

/* One row of the window (x) into the current bucket. */
static int minmax_row(traj_reader *r, const api_traj_row *x, double t) {
  int first = r->nslot - 1;
  if (r->slot_row[first] < 0 && keep_slot(r, first, x, t)) return -1;
  if (keep_slot(r, r->nslot - 2, x, t)) return -1;
  for (int s = 1; s < r->nsel; s++) {
    double v = api_traj_row_value(x, r->sel[s]);
    if (!isfinite(v)) continue; /* neither a min nor a max */
    int lo = 2 * s - 2, hi = 2 * s - 1;
    if ((r->slot_row[lo] < 0 || v < r->slot_val[lo]) && keep_slot(r, lo, x, v)) return -1;
    if ((r->slot_row[hi] < 0 || v > r->slot_val[hi]) && keep_slot(r, hi, x, v)) return -1;
  }
  return 0;
}

/* Produces the next chunk of output into r->out. */
static int produce(traj_reader *r) {
  if (!r->started) {
    r->started = 1;
    return emit_header(r);
  }
  for (int lines = 0; lines < 256 && r->len < 32768; lines++) {
    int nr = api_traj_next(r->tr);
    int minmax = r->q.points > 0;
    if (nr == 0) { /* end, or a row still being written */
      r->done = 1;
      return (minmax && flush_bucket(r)) || emit_footer(r);
    }
    if (nr < 0) continue; /* a malformed row */
    api_traj_row *x = api_traj_at(r->tr, 0);
    r->row = x;
    double t = api_traj_row_value(x, 0);
    if (minmax) {
      if (t < r->lo_s) continue;
      if (t > r->hi_s) {
        r->done = 1;
        return flush_bucket(r) || emit_footer(r);
      }
      if (minmax_bucket(r, t)) return -1; /* may emit kept rows */
      if (minmax_row(r, x, t)) return -1;
      r->nrow++;
      continue;
    }
    if (t < r->q.t0_s) continue;
    if (t > r->q.t1_s) {
      r->done = 1;
      return emit_footer(r);
    }
    if (r->kept++ % r->q.stride) continue;
    if (emit_row(r)) return -1;
  }
  return 0;
}

ssize_t traj_read(traj_reader *r, char *buf, size_t max) {
  while (r->off == r->len) {
    r->off = r->len = 0;
    if (r->done || r->failed) return 0;
    if (produce(r)) {
      r->failed = 1;
      return -1;
    }
  }
  size_t n = r->len - r->off;
  if (n > max) n = max;
  memcpy(buf, r->out + r->off, n);
  r->off += n;
  return (ssize_t)n;
}

void traj_close(traj_reader *r) {
  if (!r) return;
  api_traj_close(r->tr);
  free(r->path);
  free(r->sel);
  free(r->out);
  for (int k = 0; r->slot_cpy && k < r->nslot; k++)
    api_traj_row_free(r->slot_cpy[k]);
  free(r->slot_cpy);
  free(r->slot_row);
  free(r->slot_val);
  free(r->slot_order);
  for (int s = 0; r->keys && s < r->nsel; s++)
    free(r->keys[s]);
  free(r->keys);
  free(r->key_len);
  free(r);
}

int traj_etag(const char *path, const char *run_id, const traj_query *q, int gzip, char *out,
              size_t len) {
  struct stat st;
  if (stat(path, &st) != 0 || len < 32 || !run_id) return -1;
  char key[512];
  int n =
      snprintf(key, sizeof key, "%s|%.128s|%lld|%d|%a|%a|%ld|%ld|%d|", TRAJ_TEXT_VERSION, run_id,
               (long long)st.st_size, (int)q->format, q->t0_s, q->t1_s, q->stride, q->points, gzip);
  struct sha256_ctx ctx;
  sha256_init(&ctx);
  sha256_update(&ctx, n > 0 ? (size_t)n : 0, (const uint8_t *)key);
  if (q->channels) sha256_update(&ctx, strlen(q->channels), (const uint8_t *)q->channels);
  uint8_t d[SHA256_DIGEST_SIZE];
  sha256_digest(&ctx, sizeof d, d);
  int k = snprintf(out, len, "\"t-");
  for (int i = 0; i < 10; i++)
    k += snprintf(out + k, len - (size_t)k, "%02x", d[i]);
  snprintf(out + k, len - (size_t)k, "\"");
  return 0;
}
