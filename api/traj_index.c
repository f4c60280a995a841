/* api/traj_index.c - the time index of a trajectory CSV (see traj_index.h). */
#define _DEFAULT_SOURCE /* fseeko, ftello, getline */
#include "api/traj_index.h"

#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

typedef struct entry {
  double t;
  long long off;
} entry;

typedef struct tindex {
  entry *e;
  int n, cap;
  long long scanned; /* bytes of the file covered */
  long long rows;    /* complete rows in them */
} tindex;

static int push(tindex *x, double t, long long off) {
  if (x->n == x->cap) {
    int cap = x->cap ? 2 * x->cap : 256;
    entry *e = realloc(x->e, (size_t)cap * sizeof *e);
    if (!e) return -1;
    x->e = e;
    x->cap = cap;
  }
  x->e[x->n++] = (entry){t, off};
  return 0;
}

static void idx_path(const char *csv, char *out, size_t len) {
  snprintf(out, len, "%s.idx", csv);
}

/* Loads the index file; 0 (x empty when there is none or it is not ours). */
static int load(const char *csv, long long data0, tindex *x) {
  memset(x, 0, sizeof *x);
  x->scanned = data0;
  char p[4200];
  idx_path(csv, p, sizeof p);
  FILE *f = fopen(p, "r");
  if (!f) return 0;
  int every = 0;
  long long scanned = 0, rows = 0;
  if (fscanf(f, "aerotether-traj-index 1 %d %lld %lld\n", &every, &scanned, &rows) == 3 &&
      every == API_TRAJ_INDEX_EVERY && scanned >= data0) {
    double t;
    long long off;
    while (fscanf(f, "%lf %lld\n", &t, &off) == 2)
      if (push(x, t, off)) break;
    x->scanned = scanned;
    x->rows = rows;
  }
  fclose(f);
  return 0;
}

static int save(const char *csv, const tindex *x) {
  static atomic_uint counter;
  char p[4200], tmp[4300];
  idx_path(csv, p, sizeof p);
  snprintf(tmp, sizeof tmp, "%s.tmp.%ld.%u", p, (long)getpid(), atomic_fetch_add(&counter, 1));
  FILE *f = fopen(tmp, "w");
  if (!f) return -1;
  fprintf(f, "aerotether-traj-index 1 %d %lld %lld\n", API_TRAJ_INDEX_EVERY, x->scanned, x->rows);
  for (int i = 0; i < x->n; i++)
    fprintf(f, "%.17g %lld\n", x->e[i].t, x->e[i].off);
  int bad = ferror(f);
  if (fclose(f) != 0 || bad || rename(tmp, p) != 0) {
    unlink(tmp);
    return -1;
  }
  return 0;
}

/* Reads the complete rows from x->scanned to the end, adding an entry every EVERY rows. */
static int extend(FILE *f, tindex *x) {
  if (fseeko(f, (off_t)x->scanned, SEEK_SET) != 0) return -1;
  char *line = NULL;
  size_t cap = 0;
  ssize_t n;
  long long off = x->scanned;
  while ((n = getline(&line, &cap, f)) > 0) {
    if (line[n - 1] != '\n') break; /* the writer is still on this row */
    if (x->rows % API_TRAJ_INDEX_EVERY == 0) {
      char *end;
      double t = strtod(line, &end);
      if (end != line && *end == ',' && push(x, t, off)) {
        free(line);
        return -1;
      }
    }
    x->rows++;
    off += n;
  }
  free(line);
  x->scanned = off;
  return 0;
}

/* 1 if the row at off starts with time t (the index belongs to this file). */
static int row_has_time(FILE *f, long long off, double t) {
  char b[64];
  if (fseeko(f, (off_t)off, SEEK_SET) != 0 || !fgets(b, sizeof b, f)) return 0;
  char *end;
  double v = strtod(b, &end);
  return end != b && *end == ',' && v == t;
}

long long api_traj_index_find(const char *csv_path, long long data0, double t_s) {
  FILE *f = fopen(csv_path, "r");
  if (!f) return -1;
  struct stat sb;
  if (fstat(fileno(f), &sb) != 0) {
    fclose(f);
    return -1;
  }
  tindex x;
  load(csv_path, data0, &x);
  /* the last entry and one in the middle must be where the index says: else the file was
   * written again, and the index starts over */
  if (x.n > 0 &&
      (x.scanned > (long long)sb.st_size || !row_has_time(f, x.e[x.n - 1].off, x.e[x.n - 1].t) ||
       !row_has_time(f, x.e[x.n / 2].off, x.e[x.n / 2].t))) {
    free(x.e);
    memset(&x, 0, sizeof x);
    x.scanned = data0;
  }
  int covered = x.n > 0 && x.e[x.n - 1].t >= t_s;
  if (!covered && (long long)sb.st_size > x.scanned) {
    long long before = x.scanned;
    if (extend(f, &x) == 0 && x.scanned > before) save(csv_path, &x);
  }
  fclose(f);
  long long off = data0;
  int lo = 0, hi = x.n - 1; /* the last entry with t <= t_s */
  while (lo <= hi) {
    int mid = (lo + hi) / 2;
    if (x.e[mid].t <= t_s) {
      off = x.e[mid].off;
      lo = mid + 1;
    } else {
      hi = mid - 1;
    }
  }
  free(x.e);
  return off;
}

void api_traj_index_remove(const char *csv_path) {
  char p[4200];
  idx_path(csv_path, p, sizeof p);
  unlink(p);
}
