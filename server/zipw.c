/* server/zipw.c - streaming zip writer on zlib (see zipw.h; the layout is PKWARE's
 * APPNOTE.TXT 6.3: local header, data, data descriptor per entry; central directory;
 * end of central directory record). */
#include "server/zipw.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <zlib.h>

#define ZIPW_MAX_ENTRIES 64
#define CHUNK            65536

typedef struct entry {
  char *name;
  unsigned char *data; /* memory entry (owned), or NULL */
  size_t len;
  char *path; /* file entry */
  /* stream entry: read until 0 (-1 = error), then closed */
  ssize_t (*read)(void *user, char *buf, size_t max);
  void (*close)(void *user);
  void *user;
  uint32_t crc, csize, usize, offset;
} entry;

enum { ST_HEADER, ST_DATA, ST_DESCRIPTOR, ST_CENTRAL, ST_END, ST_DONE, ST_ERROR };

struct zipw {
  entry e[ZIPW_MAX_ENTRIES];
  int n, cur, state;
  uint16_t dos_time, dos_date;
  uint64_t written;   /* bytes of the archive handed out so far */
  uint64_t cd_offset; /* where the central directory starts */
  z_stream zs;
  int zs_open;
  FILE *f;
  size_t mem_pos;
  unsigned char in[CHUNK];
  unsigned char out[CHUNK + 1024]; /* pending output */
  size_t out_len, out_pos;
};

static void put16(unsigned char *p, unsigned v) {
  p[0] = (unsigned char)(v & 0xff);
  p[1] = (unsigned char)((v >> 8) & 0xff);
}

static void put32(unsigned char *p, uint32_t v) {
  put16(p, v & 0xffff);
  put16(p + 2, v >> 16);
}

zipw *zipw_new(double mtime_unix_s) {
  zipw *z = calloc(1, sizeof *z);
  if (!z) return NULL;
  time_t t = (time_t)mtime_unix_s;
  struct tm tm;
  gmtime_r(&t, &tm);
  if (tm.tm_year < 80) tm = (struct tm){.tm_year = 80, .tm_mday = 1};
  z->dos_time = (uint16_t)((tm.tm_hour << 11) | (tm.tm_min << 5) | (tm.tm_sec / 2));
  z->dos_date = (uint16_t)(((tm.tm_year - 80) << 9) | ((tm.tm_mon + 1) << 5) | tm.tm_mday);
  return z;
}

static entry *add(zipw *z, const char *name) {
  if (z->n == ZIPW_MAX_ENTRIES || strlen(name) > 255) return NULL;
  entry *e = &z->e[z->n];
  memset(e, 0, sizeof *e);
  e->name = strdup(name);
  if (!e->name) return NULL;
  z->n++;
  return e;
}

int zipw_add_mem(zipw *z, const char *name, const void *data, size_t len) {
  entry *e = add(z, name);
  if (!e) return -1;
  e->data = malloc(len ? len : 1);
  if (!e->data) return -1;
  memcpy(e->data, data, len);
  e->len = len;
  return 0;
}

int zipw_add_file(zipw *z, const char *name, const char *path) {
  entry *e = add(z, name);
  if (!e) return -1;
  e->path = strdup(path);
  return e->path ? 0 : -1;
}

int zipw_add_stream(zipw *z, const char *name, ssize_t (*read)(void *user, char *buf, size_t max),
                    void (*close)(void *user), void *user) {
  entry *e = add(z, name);
  if (!e) {
    close(user);
    return -1;
  }
  e->read = read;
  e->close = close;
  e->user = user;
  return 0;
}

/* Queues n bytes of output (n <= the room left). */
static void emit(zipw *z, const void *p, size_t n) {
  memcpy(z->out + z->out_len, p, n);
  z->out_len += n;
}

static void local_header(zipw *z, entry *e) {
  unsigned char h[30];
  size_t nl = strlen(e->name);
  put32(h, 0x04034b50);
  put16(h + 4, 20);                 /* version needed: 2.0 (deflate) */
  put16(h + 6, 1u << 3 | 1u << 11); /* data descriptor; UTF-8 names */
  put16(h + 8, 8);                  /* deflate */
  put16(h + 10, z->dos_time);
  put16(h + 12, z->dos_date);
  put32(h + 14, 0); /* crc, sizes: in the data descriptor */
  put32(h + 18, 0);
  put32(h + 22, 0);
  put16(h + 26, (unsigned)nl);
  put16(h + 28, 0);
  e->offset = (uint32_t)z->written;
  emit(z, h, sizeof h);
  emit(z, e->name, nl);
}

static void central_entry(zipw *z, const entry *e) {
  unsigned char h[46];
  size_t nl = strlen(e->name);
  put32(h, 0x02014b50);
  put16(h + 4, 3u << 8 | 20); /* made by: Unix, 2.0 */
  put16(h + 6, 20);
  put16(h + 8, 1u << 3 | 1u << 11);
  put16(h + 10, 8);
  put16(h + 12, z->dos_time);
  put16(h + 14, z->dos_date);
  put32(h + 16, e->crc);
  put32(h + 20, e->csize);
  put32(h + 24, e->usize);
  put16(h + 28, (unsigned)nl);
  put16(h + 30, 0);                       /* extra */
  put16(h + 32, 0);                       /* comment */
  put16(h + 34, 0);                       /* disk */
  put16(h + 36, 0);                       /* internal attributes */
  put32(h + 38, (uint32_t)0100644 << 16); /* external: -rw-r--r-- */
  put32(h + 42, e->offset);
  emit(z, h, sizeof h);
  emit(z, e->name, nl);
}

/* The next input of the current entry: bytes into z->in; 0 at its end, -1 on an error. */
static long next_input(zipw *z, entry *e) {
  if (e->data) {
    size_t n = e->len - z->mem_pos;
    if (n > CHUNK) n = CHUNK;
    memcpy(z->in, e->data + z->mem_pos, n);
    z->mem_pos += n;
    return (long)n;
  }
  if (e->read) {
    size_t got = 0;
    while (got < CHUNK) {
      ssize_t n = e->read(e->user, (char *)z->in + got, CHUNK - got);
      if (n < 0) return -1;
      if (n == 0) break;
      got += (size_t)n;
    }
    return (long)got;
  }
  size_t n = fread(z->in, 1, CHUNK, z->f);
  return ferror(z->f) ? -1 : (long)n;
}

/* Produces output into z->out (at least some bytes, or a state change). */
static int step(zipw *z) {
  entry *e = z->cur < z->n ? &z->e[z->cur] : NULL;
  switch (z->state) {
  case ST_HEADER:
    if (!e) {
      z->state = ST_CENTRAL;
      z->cur = 0;
      z->cd_offset = z->written; /* step runs with no output pending: written is exact */
      return 0;
    }
    if (e->path && !(z->f = fopen(e->path, "rb"))) return -1;
    memset(&z->zs, 0, sizeof z->zs);
    if (deflateInit2(&z->zs, 6, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY) != Z_OK) return -1;
    z->zs_open = 1;
    z->mem_pos = 0;
    local_header(z, e);
    z->state = ST_DATA;
    return 0;
  case ST_DATA: {
    int flush = Z_NO_FLUSH;
    if (z->zs.avail_in == 0) {
      long n = next_input(z, e);
      if (n < 0) return -1;
      if (e->usize + (uint64_t)n > UINT32_MAX) return -1;
      e->crc = (uint32_t)crc32(e->crc, z->in, (uInt)n);
      e->usize += (uint32_t)n;
      z->zs.next_in = z->in;
      z->zs.avail_in = (uInt)n;
      if (n == 0) flush = Z_FINISH;
    }
    z->zs.next_out = z->out + z->out_len;
    z->zs.avail_out = (uInt)(CHUNK - z->out_len);
    int rc = deflate(&z->zs, flush);
    size_t made = (size_t)(CHUNK - z->out_len) - z->zs.avail_out;
    z->out_len += made;
    if ((uint64_t)e->csize + made > UINT32_MAX) return -1;
    e->csize += (uint32_t)made;
    if (rc == Z_STREAM_END) {
      deflateEnd(&z->zs);
      z->zs_open = 0;
      if (z->f) fclose(z->f);
      z->f = NULL;
      z->state = ST_DESCRIPTOR;
    } else if (rc != Z_OK && rc != Z_BUF_ERROR) {
      return -1;
    }
    return 0;
  }
  case ST_DESCRIPTOR: {
    unsigned char d[16];
    put32(d, 0x08074b50);
    put32(d + 4, e->crc);
    put32(d + 8, e->csize);
    put32(d + 12, e->usize);
    emit(z, d, sizeof d);
    z->cur++;
    z->state = ST_HEADER;
    return 0;
  }
  case ST_CENTRAL:
    if (z->cur < z->n) {
      central_entry(z, &z->e[z->cur++]);
      return 0;
    }
    z->state = ST_END;
    return 0;
  case ST_END: {
    unsigned char h[22];
    uint64_t cd_off = z->cd_offset, cd_size = z->written + z->out_len - cd_off;
    if (z->written + z->out_len > UINT32_MAX) return -1;
    put32(h, 0x06054b50);
    put16(h + 4, 0);
    put16(h + 6, 0);
    put16(h + 8, (unsigned)z->n);
    put16(h + 10, (unsigned)z->n);
    put32(h + 12, (uint32_t)cd_size);
    put32(h + 16, (uint32_t)cd_off);
    put16(h + 20, 0);
    emit(z, h, sizeof h);
    z->state = ST_DONE;
    return 0;
  }
  default:
    return 0;
  }
}

ssize_t zipw_read(zipw *z, char *buf, size_t max) {
  if (z->state == ST_ERROR) return -1;
  size_t got = 0;
  while (got < max) {
    if (z->out_pos < z->out_len) {
      size_t n = z->out_len - z->out_pos;
      if (n > max - got) n = max - got;
      memcpy(buf + got, z->out + z->out_pos, n);
      z->out_pos += n;
      got += n;
      continue;
    }
    z->written += z->out_len;
    z->out_len = z->out_pos = 0;
    if (z->state == ST_DONE) break;
    if (step(z) != 0) {
      z->state = ST_ERROR;
      return got ? (ssize_t)got : -1;
    }
  }
  return (ssize_t)got;
}

void zipw_free(zipw *z) {
  if (!z) return;
  if (z->zs_open) deflateEnd(&z->zs);
  if (z->f) fclose(z->f);
  for (int i = 0; i < z->n; i++) {
    free(z->e[i].name);
    free(z->e[i].data);
    free(z->e[i].path);
    if (z->e[i].close) z->e[i].close(z->e[i].user);
  }
  free(z);
}
