/* tests/test_traj_index.c - the trajectory time index (api/traj_index.h): a window starts
 * at an indexed row near its first time instead of the file's start; the index is
 * extended as the file grows and rebuilt when the file is written again; the windowed
 * output of server/traj.c equals a plain filter of the file. */
#define _DEFAULT_SOURCE /* mkdtemp */
#include "tests/support.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "api/traj_index.h"
#include "api/trajectory.h"
#include "server/traj.h"

static char dir[64], csv[128], idx[160];

/* Writes rows i0..i1-1 at t = dt * i (append when i0 > 0). */
static void write_rows(long i0, long i1, double dt) {
  FILE *f = fopen(csv, i0 ? "a" : "w");
  assert_non_null(f);
  if (!i0) fputs("t_s,a.x,a.y\n", f);
  for (long i = i0; i < i1; i++)
    fprintf(f, "%.17g,%.17g,%ld\n", dt * (double)i, sin(0.01 * (double)i), i);
  fclose(f);
}

static int setup(void **state) {
  (void)state;
  snprintf(dir, sizeof dir, "/tmp/aerotether-tidx-XXXXXX");
  assert_non_null(mkdtemp(dir));
  snprintf(csv, sizeof csv, "%s/r.csv", dir);
  snprintf(idx, sizeof idx, "%s.idx", csv);
  return 0;
}

static int teardown(void **state) {
  (void)state;
  char cmd[128];
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  assert_int_equal(system(cmd), 0);
  return 0;
}

/* The time of the row at off. */
static double time_at(long long off) {
  FILE *f = fopen(csv, "r");
  assert_non_null(f);
  assert_int_equal(fseek(f, (long)off, SEEK_SET), 0);
  char b[64];
  assert_non_null(fgets(b, sizeof b, f));
  fclose(f);
  return strtod(b, NULL);
}

static void test_find_extend_rebuild(void **state) {
  (void)state;
  write_rows(0, 10000, 0.1);
  const long long data0 = 12; /* "t_s,a.x,a.y\n" */
  long long off = api_traj_index_find(csv, data0, 500.0);
  struct stat sb;
  assert_int_equal(stat(idx, &sb), 0); /* built by the first request */
  double t = time_at(off);
  assert_true(t <= 500.0);
  assert_true(t > 500.0 - 0.1 * API_TRAJ_INDEX_EVERY); /* within one stride of rows */
  /* before the first row, at a row exactly, past the end */
  assert_int_equal(api_traj_index_find(csv, data0, -5.0), data0);
  off = api_traj_index_find(csv, data0, 25.6);
  assert_true(time_at(off) == 25.6);
  off = api_traj_index_find(csv, data0, 1e9);
  assert_true(time_at(off) >= 999.9 - 0.1 * API_TRAJ_INDEX_EVERY);
  /* the file grows (a running run): the index follows */
  write_rows(10000, 20000, 0.1);
  off = api_traj_index_find(csv, data0, 1900.0);
  t = time_at(off);
  assert_true(t <= 1900.0 && t > 1900.0 - 0.1 * API_TRAJ_INDEX_EVERY);
  /* the file is written again with other times: the index is rebuilt, not trusted */
  write_rows(0, 5000, 0.37);
  off = api_traj_index_find(csv, data0, 1000.0);
  t = time_at(off);
  assert_true(t <= 1000.0 && t > 1000.0 - 0.37 * API_TRAJ_INDEX_EVERY);
  api_traj_index_remove(csv);
  assert_int_not_equal(stat(idx, &sb), 0);
}

/* A reader seeks, then reads on: the first row it returns is at or before t0 and within
 * one index stride; every row after is the file's. */
static void test_reader_seek(void **state) {
  (void)state;
  write_rows(0, 50000, 0.01);
  api_traj_reader *r = NULL;
  assert_int_equal(api_traj_open(csv, &r), API_TRAJ_OK);
  assert_int_equal(api_traj_seek_time(r, 400.0), 0);
  assert_int_equal(api_traj_next(r), 1);
  double t = api_traj_value(r, 0, 0);
  long i = strtol(api_traj_text(r, 0, 2), NULL, 10);
  assert_true(t <= 400.0 && t > 400.0 - 0.01 * API_TRAJ_INDEX_EVERY);
  assert_int_equal(i % API_TRAJ_INDEX_EVERY, 0);
  long reads = 1;
  while (api_traj_next(r) == 1 && api_traj_value(r, 0, 0) < 400.0)
    reads++;
  assert_true(reads <= API_TRAJ_INDEX_EVERY + 1); /* not the 40000 rows before t0 */
  assert_int_equal(strtol(api_traj_text(r, 0, 2), NULL, 10), 40000);
  api_traj_close(r);
}

/* server/traj.c windows through the index: the same rows as a plain filter of the file,
 * for CSV output and min/max decimation. */
static void test_windows_equal_filter(void **state) {
  (void)state;
  write_rows(0, 30000, 0.01);
  for (int pass = 0; pass < 2; pass++) { /* pass 0 builds the index, pass 1 uses it */
    traj_query q = {.format = TRAJ_CSV, .t0_s = 123.456, .t1_s = 130.0, .stride = 1};
    traj_reader *tr = NULL;
    char msg[128];
    assert_int_equal(traj_open(csv, &q, &tr, msg, sizeof msg), TRAJ_OK);
    char buf[65536];
    size_t len = 0;
    ssize_t n;
    static char out[1 << 20];
    while ((n = traj_read(tr, buf, sizeof buf)) > 0) {
      assert_true(len + (size_t)n < sizeof out);
      memcpy(out + len, buf, (size_t)n);
      len += (size_t)n;
    }
    out[len] = 0;
    traj_close(tr);
    /* the expected: every row with 123.456 <= t <= 130 */
    char *exp = malloc(1 << 20);
    size_t el = (size_t)snprintf(exp, 64, "t_s,a.x,a.y\n");
    for (long i = 0; i < 30000; i++) {
      double t = 0.01 * (double)i;
      if (t >= 123.456 && t <= 130.0)
        el += (size_t)snprintf(exp + el, 128, "%.17g,%.17g,%ld\n", t, sin(0.01 * (double)i), i);
    }
    assert_string_equal(out, exp);
    free(exp);
  }
  /* min/max decimation of a late window keeps its extremes */
  traj_query q = {.format = TRAJ_CSV, .t0_s = 250.0, .t1_s = 299.99, .points = 10};
  traj_reader *tr = NULL;
  char msg[128];
  assert_int_equal(traj_open(csv, &q, &tr, msg, sizeof msg), TRAJ_OK);
  static char out[1 << 16];
  ssize_t n = 0;
  size_t len = 0;
  while ((n = traj_read(tr, out + len, sizeof out - len - 1)) > 0)
    len += (size_t)n;
  out[len] = 0;
  traj_close(tr);
  assert_non_null(strstr(out, "\n250,"));   /* the window's first row */
  assert_non_null(strstr(out, "\n299.99")); /* and its last */
  assert_null(strstr(out, "\n249.9"));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup_teardown(test_find_extend_rebuild, setup, teardown),
      cmocka_unit_test_setup_teardown(test_reader_seek, setup, teardown),
      cmocka_unit_test_setup_teardown(test_windows_equal_filter, setup, teardown),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
