/* api/trajectory.c - the trajectory writers (text CSV, binary) and the one reader of both
 * (see api/trajectory.h). */
#define _DEFAULT_SOURCE /* pread under -std=c11 */
#include "api/trajectory.h"

#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "api/numtext.h"
#include "api/traj_index.h"

/* ---- text CSV ---------------------------------------------------------------------- */

int api_traj_write_header(FILE *f, const sim_channels *ch) {
  if (fputs("t_s", f) == EOF) return -1;
  for (int k = 0; k < ch->n; k++)
    if (fprintf(f, ",%s", ch->ch[k].name) < 0) return -1;
  return fputc('\n', f) == EOF ? -1 : 0;
}

int api_traj_write_row(FILE *f, double t_s, const double *row, int n) {
  char b[API_TRAJ_TEXT_MAX + 1];
  api_traj_format(t_s, b);
  if (fputs(b, f) == EOF) return -1;
  for (int k = 0; k < n; k++) {
    b[0] = ',';
    api_traj_format(row[k], b + 1);
    if (fputs(b, f) == EOF) return -1;
  }
  return fputc('\n', f) == EOF ? -1 : 0;
}

int api_traj_format(double v, char *buf) {
  return api_numtext(v, buf);
}

/* ---- binary ------------------------------------------------------------------------ */

static const unsigned char MAGIC[8] = {0x89, 'A', 'T', 'R', 'J', '\r', '\n', 0x1a};
enum { BIN_VERSION = 1, BIN_FIXED = 24, BIN_MAX_COLS = 1 << 20, BIN_MAX_HEADER = 64 << 20 };

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
#define BIN_SWAP 1
#else
#define BIN_SWAP 0
#endif

static void put_u32(unsigned char *p, uint32_t v) {
  for (int i = 0; i < 4; i++)
    p[i] = (unsigned char)(v >> (8 * i));
}

static uint32_t get_u32(const unsigned char *p) {
  return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* Little-endian bytes of v (a no-op copy on little-endian machines). */
void api_traj_le_double(double v, unsigned char *p) {
  uint64_t u;
  memcpy(&u, &v, 8);
  for (int i = 0; i < 8; i++)
    p[i] = (unsigned char)(u >> (8 * i));
}

double api_traj_double_le(const unsigned char *p) {
  uint64_t u = 0;
  for (int i = 0; i < 8; i++)
    u |= (uint64_t)p[i] << (8 * i);
  double v;
  memcpy(&v, &u, 8);
  return v;
}

double api_traj_bin_time(const unsigned char *row) {
  return api_traj_double_le(row);
}

static size_t strings_bytes(const sim_channels *ch) {
  size_t n = sizeof "t_s" + sizeof "s";
  for (int k = 0; k < ch->n; k++)
    n += strlen(ch->ch[k].name) + 1 + strlen(ch->ch[k].unit ? ch->ch[k].unit : "") + 1;
  return n;
}

long api_traj_bin_header_bytes(const sim_channels *ch) {
  return (long)((BIN_FIXED + strings_bytes(ch) + 7) / 8 * 8);
}

long api_traj_bin_row_bytes(int n) {
  return 8L * (n + 1);
}

int api_traj_bin_write_header(FILE *f, const sim_channels *ch) {
  size_t h = (size_t)api_traj_bin_header_bytes(ch);
  unsigned char *b = calloc(1, h);
  if (!b) return -1;
  memcpy(b, MAGIC, 8);
  put_u32(b + 8, BIN_VERSION);
  put_u32(b + 12, (uint32_t)ch->n + 1);
  put_u32(b + 16, (uint32_t)h);
  size_t o = BIN_FIXED;
  memcpy(b + o, "t_s\0s", 6);
  o += 6;
  for (int k = 0; k < ch->n; k++) {
    const char *u = ch->ch[k].unit ? ch->ch[k].unit : "";
    size_t nl = strlen(ch->ch[k].name) + 1, ul = strlen(u) + 1;
    memcpy(b + o, ch->ch[k].name, nl);
    memcpy(b + o + nl, u, ul);
    o += nl + ul;
  }
  int rc = fwrite(b, 1, h, f) == h ? 0 : -1;
  free(b);
  return rc;
}

int api_traj_bin_write_row(FILE *f, double t_s, const double *row, int n) {
  if (!BIN_SWAP)
    return fwrite(&t_s, 8, 1, f) == 1 && fwrite(row, 8, (size_t)n, f) == (size_t)n ? 0 : -1;
  unsigned char b[8];
  api_traj_le_double(t_s, b);
  if (fwrite(b, 8, 1, f) != 1) return -1;
  for (int k = 0; k < n; k++) {
    api_traj_le_double(row[k], b);
    if (fwrite(b, 8, 1, f) != 1) return -1;
  }
  return 0;
}

/* A binary file's fixed header from its first BIN_FIXED bytes: 1 valid (ncol, hbytes
 * set), 0 not a binary header, -1 a binary magic with a header this reader does not know. */
static int bin_fixed(const unsigned char *b, uint32_t *ncol, uint32_t *hbytes) {
  if (memcmp(b, MAGIC, 8) != 0) return 0;
  *ncol = get_u32(b + 12);
  *hbytes = get_u32(b + 16);
  if (get_u32(b + 8) != BIN_VERSION || *ncol < 1 || *ncol > BIN_MAX_COLS ||
      *hbytes < BIN_FIXED + 2 * *ncol || *hbytes > BIN_MAX_HEADER || *hbytes % 8)
    return -1;
  return 1;
}

/* ---- rows -------------------------------------------------------------------------- */

struct api_traj_row {
  int ncol, bin;
  char *line; /* text: the row's bytes, split in place (NULs for the commas) */
  size_t cap, len;
  char **tok;         /* ncol column texts (text: into line; binary: into txt) */
  double *v;          /* binary: the ncol values */
  char *txt;          /* binary: ncol x API_TRAJ_TEXT_MAX bytes of formatted text */
  unsigned char *fmt; /* binary: 1 when tok[c] holds v[c]'s text */
};

static void row_clear(api_traj_row *x) {
  free(x->line);
  free(x->tok);
  free(x->v);
  free(x->txt);
  free(x->fmt);
  memset(x, 0, sizeof *x);
}

static int row_init(api_traj_row *x, int ncol, int bin) {
  memset(x, 0, sizeof *x);
  x->ncol = ncol;
  x->bin = bin;
  x->tok = calloc((size_t)ncol, sizeof *x->tok);
  if (bin) {
    x->v = calloc((size_t)ncol, sizeof *x->v);
    x->txt = malloc((size_t)ncol * API_TRAJ_TEXT_MAX);
    x->fmt = calloc((size_t)ncol, 1);
    if (x->txt)
      for (int c = 0; c < ncol; c++)
        x->tok[c] = x->txt + (size_t)c * API_TRAJ_TEXT_MAX;
  }
  if (!x->tok || (bin && (!x->v || !x->txt || !x->fmt))) {
    row_clear(x);
    return -1;
  }
  return 0;
}

const char *api_traj_row_col(api_traj_row *x, int col) {
  if (!x || col < 0 || col >= x->ncol) return "";
  if (x->bin && !x->fmt[col]) {
    api_traj_format(x->v[col], x->tok[col]);
    x->fmt[col] = 1;
  }
  return x->tok[col];
}

double api_traj_row_value(const api_traj_row *x, int col) {
  if (!x || col < 0 || col >= x->ncol) return NAN;
  if (x->bin) return x->v[col];
  return *x->tok[col] ? strtod(x->tok[col], NULL) : NAN;
}

void api_traj_row_free(api_traj_row *x) {
  if (!x) return;
  row_clear(x);
  free(x);
}

int api_traj_row_copy(api_traj_row *dst, const api_traj_row *src) {
  if (dst->ncol != src->ncol || dst->bin != src->bin) return -1;
  if (src->bin) {
    memcpy(dst->v, src->v, (size_t)src->ncol * sizeof *src->v);
    memset(dst->fmt, 0, (size_t)src->ncol);
    return 0;
  }
  if (dst->cap < src->len + 1) {
    char *b = realloc(dst->line, src->len + 1);
    if (!b) return -1;
    dst->line = b;
    dst->cap = src->len + 1;
  }
  memcpy(dst->line, src->line, src->len + 1);
  dst->len = src->len;
  for (int c = 0; c < src->ncol; c++)
    dst->tok[c] = dst->line + (src->tok[c] - src->line);
  return 0;
}

/* ---- the reader -------------------------------------------------------------------- */

#define SLOTS 3

struct api_traj_reader {
  FILE *f;
  int bin;
  char *header; /* text: the header line; binary: the whole header */
  char **names; /* ncol, into header */
  char **units; /* binary: ncol, into header */
  int ncol;
  long long rowbytes; /* binary: 8 ncol */
  unsigned char *raw; /* binary: one row's bytes (big-endian machines) */
  api_traj_row s[SLOTS];
  int cur;         /* slot of the latest row */
  int rows;        /* valid rows back from cur (0..SLOTS) */
  long long data0; /* offset of the first row (after the header) */
  char *path;      /* the file's path (the text index's name) */
};

int api_traj_split(char *line, char **tok, int n) {
  int k = 0;
  tok[k++] = line;
  for (char *p = line; *p; p++)
    if (*p == ',') {
      *p = 0;
      if (k == n) return -1;
      tok[k++] = p + 1;
    }
  return k == n ? 0 : -1;
}

/* Reads a binary header (the file at its start): API_TRAJ_OK, _ENOFILE (incomplete or not
 * one this reader knows), _ENOMEM. */
static int open_binary(api_traj_reader *r) {
  unsigned char fixed[BIN_FIXED];
  uint32_t ncol = 0, h = 0;
  if (fread(fixed, 1, BIN_FIXED, r->f) != BIN_FIXED || bin_fixed(fixed, &ncol, &h) != 1)
    return API_TRAJ_ENOFILE;
  r->header = malloc(h + 1);
  if (!r->header) return API_TRAJ_ENOMEM;
  memcpy(r->header, fixed, BIN_FIXED);
  if (fread(r->header + BIN_FIXED, 1, h - BIN_FIXED, r->f) != h - BIN_FIXED)
    return API_TRAJ_ENOFILE;
  r->header[h] = 0;
  r->ncol = (int)ncol;
  r->data0 = h;
  r->rowbytes = 8LL * ncol;
  r->names = calloc(ncol, sizeof *r->names);
  r->units = calloc(ncol, sizeof *r->units);
  r->raw = malloc((size_t)r->rowbytes);
  if (!r->names || !r->units || !r->raw) return API_TRAJ_ENOMEM;
  char *p = r->header + BIN_FIXED, *end = r->header + h;
  for (uint32_t c = 0; c < 2 * ncol; c++) {
    char *z = memchr(p, 0, (size_t)(end - p));
    if (!z) return API_TRAJ_ENOFILE; /* a header that does not hold its strings */
    if (c % 2)
      r->units[c / 2] = p;
    else
      r->names[c / 2] = p;
    p = z + 1;
  }
  return API_TRAJ_OK;
}

static int open_text(api_traj_reader *r) {
  size_t cap = 0;
  ssize_t n = getline(&r->header, &cap, r->f);
  if (n <= 0 || r->header[n - 1] != '\n') return API_TRAJ_ENOFILE; /* not written yet */
  r->header[n - 1] = 0;
  r->data0 = (long long)n;
  r->ncol = 1;
  for (char *p = r->header; *p; p++)
    r->ncol += *p == ',';
  r->names = calloc((size_t)r->ncol, sizeof *r->names);
  if (!r->names) return API_TRAJ_ENOMEM;
  api_traj_split(r->header, r->names, r->ncol);
  return API_TRAJ_OK;
}

int api_traj_open(const char *path, api_traj_reader **out) {
  *out = NULL;
  FILE *f = fopen(path, "rb");
  if (!f) return API_TRAJ_ENOFILE;
  api_traj_reader *r = calloc(1, sizeof *r);
  if (!r) {
    fclose(f);
    return API_TRAJ_ENOMEM;
  }
  r->f = f;
  unsigned char m[8];
  size_t got = fread(m, 1, sizeof m, f);
  int rc = API_TRAJ_ENOFILE;
  if (got > 0 && memcmp(m, MAGIC, got) == 0) { /* binary (or the start of its magic) */
    r->bin = 1;
    if (got == sizeof m && fseeko(f, 0, SEEK_SET) == 0) rc = open_binary(r);
  } else if (got > 0 && fseeko(f, 0, SEEK_SET) == 0) {
    rc = open_text(r);
  }
  r->path = rc == API_TRAJ_OK ? strdup(path) : NULL;
  if (rc == API_TRAJ_OK && !r->path) rc = API_TRAJ_ENOMEM;
  for (int i = 0; i < SLOTS && rc == API_TRAJ_OK; i++)
    if (row_init(&r->s[i], r->ncol, r->bin)) rc = API_TRAJ_ENOMEM;
  if (rc != API_TRAJ_OK) {
    api_traj_close(r);
    return rc;
  }
  r->cur = SLOTS - 1;
  *out = r;
  return API_TRAJ_OK;
}

void api_traj_close(api_traj_reader *r) {
  if (!r) return;
  if (r->f) fclose(r->f);
  free(r->header);
  free(r->names);
  free(r->units);
  free(r->raw);
  free(r->path);
  for (int i = 0; i < SLOTS; i++)
    if (r->s[i].tok) row_clear(&r->s[i]);
  free(r);
}

int api_traj_ncol(const api_traj_reader *r) {
  return r->ncol;
}

const char *const *api_traj_names(const api_traj_reader *r) {
  return (const char *const *)r->names;
}

const char *const *api_traj_units(const api_traj_reader *r) {
  return (const char *const *)r->units;
}

int api_traj_is_binary(const api_traj_reader *r) {
  return r->bin;
}

int api_traj_find(const api_traj_reader *r, const char *name) {
  for (int c = 0; c < r->ncol; c++)
    if (strcmp(r->names[c], name) == 0) return c;
  return -1;
}

api_traj_row *api_traj_row_new(const api_traj_reader *r) {
  api_traj_row *x = malloc(sizeof *x);
  if (!x || row_init(x, r->ncol, r->bin)) {
    free(x);
    return NULL;
  }
  return x;
}

/* The next binary row into s: 1, or 0 at the end (a partial row is left for later). */
static int next_binary(api_traj_reader *r, api_traj_row *s) {
  unsigned char *dst = BIN_SWAP ? r->raw : (unsigned char *)s->v;
  size_t got = fread(dst, 1, (size_t)r->rowbytes, r->f);
  if (got < (size_t)r->rowbytes) { /* the writer is still on this row: come back later */
    if (got > 0 && fseeko(r->f, -(off_t)got, SEEK_CUR) != 0) got = 0;
    clearerr(r->f);
    return 0;
  }
  if (BIN_SWAP)
    for (int c = 0; c < r->ncol; c++)
      s->v[c] = api_traj_double_le(r->raw + 8 * c);
  memset(s->fmt, 0, (size_t)r->ncol);
  return 1;
}

int api_traj_next(api_traj_reader *r) {
  int k = (r->cur + 1) % SLOTS;
  api_traj_row *s = &r->s[k];
  if (r->rows == SLOTS) r->rows = SLOTS - 1; /* slot k held the oldest row */
  if (r->bin) {
    if (!next_binary(r, s)) return 0;
  } else {
    ssize_t n = getline(&s->line, &s->cap, r->f);
    if (n <= 0) {
      clearerr(r->f);
      return 0;
    }
    if (s->line[n - 1] != '\n') { /* the writer is still on this row: come back to it later */
      if (fseeko(r->f, -(off_t)n, SEEK_CUR) != 0) clearerr(r->f);
      return 0;
    }
    s->line[n - 1] = 0;
    s->len = (size_t)n - 1;
    if (api_traj_split(s->line, s->tok, r->ncol)) return -1;
  }
  r->cur = k;
  if (r->rows < SLOTS) r->rows++;
  return 1;
}

/* Complete rows of a binary file of size bytes with header h and rows of rb bytes. */
static long long bin_rows(long long size, long long h, long long rb) {
  return size > h ? (size - h) / rb : 0;
}

/* Time of binary row i (pread: the stream's position is kept); 0, or -1. */
static int bin_time(int fd, long long h, long long rb, long long i, double *t) {
  unsigned char b[8];
  if (pread(fd, b, 8, (off_t)(h + i * rb)) != 8) return -1;
  *t = api_traj_double_le(b);
  return 0;
}

/* The first row with t >= t_s of a binary file (rows in time order): a binary search. */
static long long bin_seek_row(api_traj_reader *r, double t_s) {
  struct stat sb;
  int fd = fileno(r->f);
  if (fstat(fd, &sb) != 0) return -1;
  long long lo = 0, hi = bin_rows((long long)sb.st_size, r->data0, r->rowbytes);
  while (lo < hi) {
    long long mid = lo + (hi - lo) / 2;
    double t;
    if (bin_time(fd, r->data0, r->rowbytes, mid, &t)) return -1;
    if (t < t_s)
      lo = mid + 1;
    else
      hi = mid;
  }
  return lo;
}

int api_traj_seek_time(api_traj_reader *r, double t_s) {
  if (!(t_s > -INFINITY)) return 0;
  long long off;
  if (r->bin) {
    long long row = bin_seek_row(r, t_s);
    off = row < 0 ? -1 : r->data0 + row * r->rowbytes;
  } else {
    off = api_traj_index_find(r->path, r->data0, t_s);
  }
  if (off < 0 || fseeko(r->f, (off_t)off, SEEK_SET) != 0) return -1;
  r->rows = 0;
  return 0;
}

void api_traj_back(api_traj_reader *r) {
  if (r->rows == 0) return;
  r->cur = (r->cur + SLOTS - 1) % SLOTS;
  r->rows--;
}

int api_traj_rows(const api_traj_reader *r) {
  return r->rows;
}

api_traj_row *api_traj_at(api_traj_reader *r, int age) {
  if (age < 0 || age >= r->rows) return NULL;
  return &r->s[(r->cur + SLOTS - age) % SLOTS];
}

const char *api_traj_text(api_traj_reader *r, int age, int col) {
  return api_traj_row_col(api_traj_at(r, age), col);
}

double api_traj_value(const api_traj_reader *r, int age, int col) {
  if (age < 0 || age >= r->rows) return NAN;
  return api_traj_row_value(&r->s[(r->cur + SLOTS - age) % SLOTS], col);
}

const char *const *api_traj_tokens(api_traj_reader *r, int age) {
  api_traj_row *x = api_traj_at(r, age);
  if (!x) return NULL;
  for (int c = 0; x->bin && c < x->ncol; c++)
    api_traj_row_col(x, c);
  return (const char *const *)x->tok;
}

int api_traj_row_text(api_traj_reader *r, int age, char **buf, size_t *cap, size_t *len) {
  api_traj_row *x = api_traj_at(r, age);
  if (!x) return -1;
  size_t n = x->len;
  if (x->bin) {
    n = (size_t)x->ncol - 1; /* the commas */
    for (int c = 0; c < x->ncol; c++)
      n += strlen(api_traj_row_col(x, c));
  }
  if (*cap < n + 1) {
    char *b = realloc(*buf, n + 1);
    if (!b) return -1;
    *buf = b;
    *cap = n + 1;
  }
  if (x->bin) {
    size_t o = 0;
    for (int c = 0; c < x->ncol; c++) {
      size_t l = strlen(x->tok[c]);
      if (c) (*buf)[o++] = ',';
      memcpy(*buf + o, x->tok[c], l);
      o += l;
    }
  } else {
    memcpy(*buf, x->line, n);
    for (size_t i = 0; i < n; i++) /* the split's NULs were the commas */
      if ((*buf)[i] == 0) (*buf)[i] = ',';
  }
  (*buf)[n] = 0;
  *len = n;
  return 0;
}

/* Header of the binary file open as fd: its bytes and columns, 1; 0 when it is not a
 * (complete) binary header. */
static int bin_probe(int fd, long long *h, long long *rb) {
  unsigned char b[BIN_FIXED];
  uint32_t ncol, hb;
  if (pread(fd, b, BIN_FIXED, 0) != BIN_FIXED || bin_fixed(b, &ncol, &hb) != 1) return 0;
  *h = hb;
  *rb = 8LL * ncol;
  return 1;
}

/* 1 when the file starts like a binary one (its magic, or a prefix of it). */
static int bin_magic(int fd) {
  unsigned char b[8];
  ssize_t n = pread(fd, b, 8, 0);
  return n > 0 && memcmp(b, MAGIC, (size_t)n) == 0;
}

int api_traj_bin_layout(const char *path, long long *h, long long *rb) {
  int fd = open(path, O_RDONLY);
  if (fd < 0) return 0;
  unsigned char b[BIN_FIXED];
  uint32_t ncol = 0, hb = 0;
  int rc = pread(fd, b, BIN_FIXED, 0) == BIN_FIXED ? bin_fixed(b, &ncol, &hb) : 0;
  close(fd);
  if (rc == 1) {
    *h = hb;
    *rb = 8LL * ncol;
  }
  return rc;
}

/* First (last = 0) or last (last = 1) row time of a binary file: 1, 0 none yet, -1. */
static int bin_end_time(int fd, int last, double *t) {
  long long h, rb;
  struct stat sb;
  if (!bin_probe(fd, &h, &rb)) return 0;
  if (fstat(fd, &sb) != 0) return -1;
  long long n = bin_rows((long long)sb.st_size, h, rb);
  if (n == 0) return 0;
  double v;
  if (bin_time(fd, h, rb, last ? n - 1 : 0, &v)) return -1;
  if (!isfinite(v)) return -1;
  *t = v;
  return 1;
}

int api_traj_first_time(const char *path, double *t) {
  FILE *f = fopen(path, "rb");
  if (!f) return 0;
  if (bin_magic(fileno(f))) {
    int rc = bin_end_time(fileno(f), 0, t);
    fclose(f);
    return rc;
  }
  int c, rc = 0;
  while ((c = fgetc(f)) != EOF && c != '\n') /* the header */
    ;
  char b[64];
  if (c == '\n' && fgets(b, sizeof b, f)) {
    char *end;
    double v = strtod(b, &end);
    rc = end != b && *end == ',' ? 1 : -1;
    if (rc == 1) *t = v;
  }
  fclose(f);
  return rc;
}

int api_traj_last_time(const char *path, double *t) {
  int fd = open(path, O_RDONLY);
  if (fd < 0) return 0;
  if (bin_magic(fd)) {
    int rc = bin_end_time(fd, 1, t);
    close(fd);
    return rc;
  }
  struct stat sb;
  if (fstat(fd, &sb) != 0) {
    close(fd);
    return -1;
  }
  off_t size = sb.st_size;
  int rc = 0;
  for (size_t chunk = 65536;; chunk *= 4) {
    off_t start = size > (off_t)chunk ? size - (off_t)chunk : 0;
    size_t n = (size_t)(size - start);
    char *buf = malloc(n + 1);
    if (!buf) {
      rc = -1;
      break;
    }
    ssize_t got = pread(fd, buf, n, start);
    if (got != (ssize_t)n) {
      free(buf);
      rc = -1;
      break;
    }
    buf[n] = 0;
    /* the last '\n' ends the last complete line; the one before it starts it */
    ssize_t e = (ssize_t)n - 1;
    while (e >= 0 && buf[e] != '\n')
      e--;
    if (e < 0) {
      free(buf);
      if (start == 0) break; /* not even a header yet */
      continue;
    }
    ssize_t b = e - 1;
    while (b >= 0 && buf[b] != '\n')
      b--;
    if (b < 0 && start > 0) {
      free(buf);
      continue; /* the line is longer than the chunk */
    }
    if (b < 0) { /* the only complete line is the header */
      free(buf);
      break;
    }
    char *end;
    double v = strtod(buf + b + 1, &end);
    int ok = end != buf + b + 1 && *end == ',' && isfinite(v);
    free(buf);
    if (ok) {
      *t = v;
      rc = 1;
    } else {
      rc = -1;
    }
    break;
  }
  close(fd);
  return rc;
}
