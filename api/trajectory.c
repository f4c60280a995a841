/* api/trajectory.c - the trajectory CSV writer and reader (see api/trajectory.h). */
#define _DEFAULT_SOURCE /* pread under -std=c11 */
#include "api/trajectory.h"

#include <fcntl.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "api/traj_index.h"

int api_traj_write_header(FILE *f, const sim_channels *ch) {
  if (fputs("t_s", f) == EOF) return -1;
  for (int k = 0; k < ch->n; k++)
    if (fprintf(f, ",%s", ch->ch[k].name) < 0) return -1;
  return fputc('\n', f) == EOF ? -1 : 0;
}

int api_traj_write_row(FILE *f, double t_s, const double *row, int n) {
  if (fprintf(f, "%.17g", t_s) < 0) return -1;
  for (int k = 0; k < n; k++)
    if (fprintf(f, ",%.17g", row[k]) < 0) return -1;
  return fputc('\n', f) == EOF ? -1 : 0;
}

#define SLOTS 3

typedef struct slot {
  char *line;
  size_t cap, len; /* len: the row's bytes (no newline) */
  char **tok;      /* ncol */
} slot;

struct api_traj_reader {
  FILE *f;
  char *header;
  char **names; /* ncol, into header */
  int ncol;
  slot s[SLOTS];
  int cur;         /* slot of the latest row */
  int rows;        /* valid rows back from cur (0..SLOTS) */
  long long data0; /* offset of the first row (after the header) */
  char *path;      /* the file's path (the index's name) */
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

int api_traj_open(const char *path, api_traj_reader **out) {
  *out = NULL;
  FILE *f = fopen(path, "r");
  if (!f) return API_TRAJ_ENOFILE;
  api_traj_reader *r = calloc(1, sizeof *r);
  if (!r) {
    fclose(f);
    return API_TRAJ_ENOMEM;
  }
  r->f = f;
  size_t cap = 0;
  ssize_t n = getline(&r->header, &cap, f);
  if (n <= 0 || r->header[n - 1] != '\n') {
    api_traj_close(r);
    return API_TRAJ_ENOFILE; /* the header is not written yet */
  }
  r->header[n - 1] = 0;
  r->data0 = (long long)n;
  r->path = strdup(path);
  r->ncol = 1;
  for (char *p = r->header; *p; p++)
    r->ncol += *p == ',';
  r->names = calloc((size_t)r->ncol, sizeof *r->names);
  for (int i = 0; i < SLOTS; i++)
    r->s[i].tok = calloc((size_t)r->ncol, sizeof(char *));
  if (!r->names || !r->path || !r->s[0].tok || !r->s[1].tok || !r->s[2].tok) {
    api_traj_close(r);
    return API_TRAJ_ENOMEM;
  }
  api_traj_split(r->header, r->names, r->ncol);
  r->cur = SLOTS - 1;
  *out = r;
  return API_TRAJ_OK;
}

void api_traj_close(api_traj_reader *r) {
  if (!r) return;
  if (r->f) fclose(r->f);
  free(r->header);
  free(r->names);
  free(r->path);
  for (int i = 0; i < SLOTS; i++) {
    free(r->s[i].line);
    free(r->s[i].tok);
  }
  free(r);
}

int api_traj_ncol(const api_traj_reader *r) {
  return r->ncol;
}

const char *const *api_traj_names(const api_traj_reader *r) {
  return (const char *const *)r->names;
}

int api_traj_find(const api_traj_reader *r, const char *name) {
  for (int c = 0; c < r->ncol; c++)
    if (strcmp(r->names[c], name) == 0) return c;
  return -1;
}

int api_traj_next(api_traj_reader *r) {
  int k = (r->cur + 1) % SLOTS;
  slot *s = &r->s[k];
  if (r->rows == SLOTS) r->rows = SLOTS - 1; /* slot k held the oldest row */
  ssize_t n = getline(&s->line, &s->cap, r->f);
  if (n <= 0) return 0;
  if (s->line[n - 1] != '\n') { /* the writer is still on this row: come back to it later */
    if (fseeko(r->f, -(off_t)n, SEEK_CUR) != 0) clearerr(r->f);
    return 0;
  }
  s->line[n - 1] = 0;
  s->len = (size_t)n - 1;
  if (api_traj_split(s->line, s->tok, r->ncol)) return -1;
  r->cur = k;
  if (r->rows < SLOTS) r->rows++;
  return 1;
}

int api_traj_seek_time(api_traj_reader *r, double t_s) {
  if (!(t_s > -INFINITY)) return 0;
  long long off = api_traj_index_find(r->path, r->data0, t_s);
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

const char *api_traj_text(const api_traj_reader *r, int age, int col) {
  if (age < 0 || age >= r->rows || col < 0 || col >= r->ncol) return "";
  return r->s[(r->cur + SLOTS - age) % SLOTS].tok[col];
}

const char *const *api_traj_tokens(const api_traj_reader *r, int age) {
  if (age < 0 || age >= r->rows) return NULL;
  return (const char *const *)r->s[(r->cur + SLOTS - age) % SLOTS].tok;
}

int api_traj_row_text(const api_traj_reader *r, int age, char **buf, size_t *cap, size_t *len) {
  if (age < 0 || age >= r->rows) return -1;
  const slot *s = &r->s[(r->cur + SLOTS - age) % SLOTS];
  if (*cap < s->len + 1) {
    char *b = realloc(*buf, s->len + 1);
    if (!b) return -1;
    *buf = b;
    *cap = s->len + 1;
  }
  memcpy(*buf, s->line, s->len);
  for (size_t i = 0; i < s->len; i++) /* the split's NULs were the commas */
    if ((*buf)[i] == 0) (*buf)[i] = ',';
  (*buf)[s->len] = 0;
  *len = s->len;
  return 0;
}

int api_traj_first_time(const char *path, double *t) {
  FILE *f = fopen(path, "r");
  if (!f) return 0;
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

double api_traj_value(const api_traj_reader *r, int age, int col) {
  const char *t = api_traj_text(r, age, col);
  return *t ? strtod(t, NULL) : NAN;
}

int api_traj_last_time(const char *path, double *t) {
  int fd = open(path, O_RDONLY);
  if (fd < 0) return 0;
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
