/* tests/test_traj_pipe.c - the CLI's trajectory writer (server/traj_pipe.h): the file is
 * byte for byte what the direct text writer gives, through a ring that wraps and fills; a
 * write error stops the rows and is reported. */
#define _DEFAULT_SOURCE /* mkstemp */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/trajectory.h"
#include "server/traj_pipe.h"
#include "tests/support.h"

enum { NCH = 500, ROWS = 5000 }; /* 4 kB rows: the 4 MB ring holds ~1000, so it wraps */

static sim_channel chs[NCH];
static const sim_channels ch = {.n = NCH, .ch = chs};

static double value(uint64_t *x) {
  *x ^= *x << 13; /* xorshift64: finite doubles of every size */
  *x ^= *x >> 7;
  *x ^= *x << 17;
  return ldexp((double)(*x >> 11), (int)(*x % 200) - 150) * (*x & 1 ? -1 : 1);
}

static FILE *temp(char *path) {
  return support_temp_file(path, "pipe", "w");
}

static void test_pipe_writes_the_text_writers_bytes(void **state) {
  (void)state;
  char pa[64], pb[64];
  FILE *fa = temp(pa), *fb = temp(pb);
  traj_pipe *p = traj_pipe_new(fa);
  assert_non_null(p);
  assert_int_equal(traj_pipe_header(p, &ch), 0);
  assert_int_equal(api_traj_write_header(fb, &ch), 0);
  static double row[NCH];
  uint64_t x = 42;
  for (int i = 0; i < ROWS; i++) {
    for (int k = 0; k < NCH; k++)
      row[k] = value(&x);
    assert_int_equal(traj_pipe_row(p, 0.001 * i, row, NCH), 0);
    assert_int_equal(api_traj_write_row(fb, 0.001 * i, row, NCH), 0);
  }
  assert_int_equal(traj_pipe_row(p, 1.0, row, NCH - 1), -1); /* not the header's width */
  assert_int_equal(traj_pipe_finish(p), 0);
  fclose(fa);
  fclose(fb);
  support_assert_same_file(pa, pb);
  unlink(pa);
  unlink(pb);
  /* no rows at all: the header only; no header: nothing, and finish is still clean */
  FILE *f = temp(pa);
  p = traj_pipe_new(f);
  assert_int_equal(traj_pipe_row(p, 0, row, NCH), -1);
  assert_int_equal(traj_pipe_finish(p), 0);
  fclose(f);
  unlink(pa);
}

/* /dev/full: every write fails; the rows are refused once the writer has seen it, and
 * finish reports it. */
static void test_pipe_write_error_stops_the_rows(void **state) {
  (void)state;
  FILE *f = fopen("/dev/full", "w");
  if (!f) skip();
  traj_pipe *p = traj_pipe_new(f);
  int rc = traj_pipe_header(p, &ch);
  static double row[NCH];
  int refused = rc != 0;
  for (int i = 0; i < 100000 && !refused; i++)
    refused = traj_pipe_row(p, 0.001 * i, row, NCH) != 0;
  assert_true(refused);
  assert_int_equal(traj_pipe_finish(p), -1);
  fclose(f);
}

int main(void) {
  for (int k = 0; k < NCH; k++) {
    snprintf(chs[k].name, sizeof chs[k].name, "c%d", k);
    chs[k].unit = "m";
  }
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_pipe_writes_the_text_writers_bytes),
                                     cmocka_unit_test(test_pipe_write_error_stops_the_rows)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
