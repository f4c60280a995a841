/* server/traj_db.c - trajectories as compressed chunks in a shared store (see traj_db.h). */
#define _DEFAULT_SOURCE /* mkstemp */
#include "server/traj_db.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

#include "api/trajectory.h"
#include "server/log.h"

/* A growing byte buffer. */
typedef struct acc {
  char *b;
  size_t n, cap;
} acc;

/* Appends n bytes of p (NULL: n bytes left for the caller to fill at a->b + a->n - n). */
static int acc_put(acc *a, const char *p, size_t n) {
  if (a->n + n > a->cap) {
    size_t cap = a->cap ? a->cap : (size_t)TRAJ_DB_CHUNK + 65536;
    while (cap < a->n + n)
      cap *= 2;
    char *g = realloc(a->b, cap);
    if (!g) return -1;
    a->b = g;
    a->cap = cap;
  }
  if (p) memcpy(a->b + a->n, p, n);
  a->n += n;
  return 0;
}

/* Compresses and stores chunk idx (rows t0..t1). */
static int put_chunk(store *st, const char *id, long long token, int idx, const acc *a, double t0,
                     double t1, double *bytes) {
  uLongf zlen = compressBound((uLong)a->n);
  unsigned char *z = malloc(zlen);
  if (!z) return STORE_EIO;
  int rc = compress2(z, &zlen, (const Bytef *)a->b, (uLong)a->n, 6) == Z_OK
               ? store_chunk_put(st, id, token, idx, t0, t1, (long)a->n, z, zlen)
               : STORE_EIO;
  if (bytes) *bytes += (double)zlen;
  free(z);
  return rc;
}

/* A binary file (api/trajectory.h) of header h and rows of rb bytes, already open as f:
 * chunk 0 starts with the header, every chunk holds whole rows (the time span from their
 * first doubles); a partial last row is not uploaded. */
static int upload_binary(store *st, const char *id, long long token, FILE *f, long long h,
                         long long rb, double *bytes) {
  long long per = TRAJ_DB_CHUNK / rb > 0 ? TRAJ_DB_CHUNK / rb : 1; /* rows per chunk */
  acc a = {0};
  int rc = store_chunk_clear(st, id, token), idx = 0;
  if (rc == STORE_OK && (acc_put(&a, NULL, (size_t)h) || fread(a.b, 1, (size_t)h, f) != (size_t)h))
    rc = STORE_EIO;
  unsigned char *row = malloc((size_t)rb);
  if (!row) rc = STORE_EIO;
  double t0 = 0, t1 = 0;
  long long rows = 0;
  while (rc == STORE_OK && fread(row, 1, (size_t)rb, f) == (size_t)rb) {
    double t = api_traj_bin_time(row);
    if (rows++ == 0) t0 = t;
    t1 = t;
    if (acc_put(&a, (const char *)row, (size_t)rb)) rc = STORE_EIO;
    if (rc == STORE_OK && rows == per) {
      rc = put_chunk(st, id, token, idx++, &a, t0, t1, bytes);
      a.n = 0;
      rows = 0;
    }
  }
  if (rc == STORE_OK && ferror(f)) rc = STORE_EIO;
  if (rc == STORE_OK && (a.n > 0 || idx == 0))
    rc = put_chunk(st, id, token, idx++, &a, t0, t1, bytes);
  free(row);
  free(a.b);
  return rc;
}

int traj_db_upload(store *st, const char *id, long long token, const char *path, double *bytes) {
  if (bytes) *bytes = 0;
  long long h = 0, rb = 0;
  int layout = api_traj_bin_layout(path, &h, &rb);
  FILE *f = fopen(path, "rb");
  if (!f) return STORE_NOTFOUND;
  if (layout != 0) {
    int rc = layout == 1 ? upload_binary(st, id, token, f, h, rb, bytes) : STORE_EIO;
    fclose(f);
    return rc;
  }
  int rc = store_chunk_clear(st, id, token);
  acc a = {0};
  char *line = NULL;
  size_t lcap = 0;
  ssize_t ln;
  int idx = 0, rows = 0;
  double t0 = 0, t1 = 0;
  while (rc == STORE_OK && (ln = getline(&line, &lcap, f)) > 0) {
    char *end = NULL;
    double t = strtod(line, &end);
    if (end != line && (*end == ',' || *end == '\n')) { /* a data row (not the header) */
      if (rows++ == 0) t0 = t;
      t1 = t;
    }
    if (acc_put(&a, line, (size_t)ln)) rc = STORE_EIO;
    if (rc == STORE_OK && a.n >= (size_t)TRAJ_DB_CHUNK) {
      rc = put_chunk(st, id, token, idx++, &a, t0, t1, bytes);
      a.n = 0;
      rows = 0;
      t0 = t1;
    }
  }
  if (rc == STORE_OK && a.n > 0) rc = put_chunk(st, id, token, idx++, &a, t0, t1, bytes);
  if (rc == STORE_OK && ferror(f)) rc = STORE_EIO;
  fclose(f);
  free(line);
  free(a.b);
  return rc;
}

int traj_db_fetch(store *st, const char *id, const char *path) {
  if (access(path, F_OK) == 0) return STORE_OK;
  if (!store_shared(st)) return STORE_NOTFOUND;
  enum { BATCH = 4 };
  store_chunk ch[BATCH];
  int n = 0, from = 0, total = 0;
  char tmp[4300];
  snprintf(tmp, sizeof tmp, "%s.fetch-XXXXXX", path);
  int fd = mkstemp(tmp);
  if (fd < 0) {
    SRV_LOG(ERROR, "trajectory of run %s: cannot create %s: %s", id, tmp, strerror(errno));
    return STORE_EIO;
  }
  FILE *f = fdopen(fd, "wb");
  int rc = f ? STORE_OK : STORE_EIO;
  unsigned char *raw = NULL;
  size_t raw_cap = 0;
  while (rc == STORE_OK) {
    rc = store_chunks(st, id, from, BATCH, ch, &n);
    if (rc != STORE_OK || n == 0) break;
    for (int i = 0; i < n && rc == STORE_OK; i++) {
      if (ch[i].idx != from + i || ch[i].raw_len < 0) {
        SRV_LOG(ERROR, "trajectory of run %s: chunk %d missing", id, from + i);
        rc = STORE_EIO;
        break;
      }
      if ((size_t)ch[i].raw_len > raw_cap) {
        unsigned char *g = realloc(raw, (size_t)ch[i].raw_len);
        if (!g) {
          rc = STORE_EIO;
          break;
        }
        raw = g;
        raw_cap = (size_t)ch[i].raw_len;
      }
      uLongf len = (uLongf)ch[i].raw_len;
      if (uncompress(raw, &len, ch[i].data, (uLong)ch[i].len) != Z_OK ||
          len != (uLongf)ch[i].raw_len || fwrite(raw, 1, len, f) != len)
        rc = STORE_EIO;
    }
    from += n;
    total += n;
    store_chunks_clear(ch, n);
    if (n < BATCH) break;
  }
  free(raw);
  if (f && fclose(f) != 0 && rc == STORE_OK) rc = STORE_EIO;
  if (!f) close(fd);
  if (rc == STORE_OK && total == 0) rc = STORE_NOTFOUND;
  if (rc == STORE_OK && rename(tmp, path) != 0) rc = STORE_EIO;
  if (rc != STORE_OK) unlink(tmp);
  return rc;
}
