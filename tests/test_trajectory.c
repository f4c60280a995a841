/* tests/test_trajectory.c - both trajectory formats (api/trajectory.h): the CSV text and the
 * binary rows round-trip every double bit for bit; the binary reader gives the text writer's
 * bytes; partial headers and rows (a worker still writing, or killed) are never read. */
#define _DEFAULT_SOURCE /* mkstemp, ftruncate */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/trajectory.h"
#include "tests/support.h"

static void test_header_and_round_trip(void **state) {
  (void)state;
  sim_channel chs[2] = {{.name = "a.x", .unit = "m"}, {.name = "line.tension_a", .unit = "N"}};
  sim_channels c = {.n = 2, .ch = chs};
  char *buf = NULL;
  size_t len = 0;
  FILE *f = open_memstream(&buf, &len);
  assert_non_null(f);
  assert_int_equal(api_traj_write_header(f, &c), 0);
  double vals[][2] = {{0.1, 1.0 / 3.0}, {-1e-300, 6.02214076e23}, {3.141592653589793, -0.0}};
  for (int i = 0; i < 3; i++)
    assert_int_equal(api_traj_write_row(f, 0.001 * i, vals[i], 2), 0);
  fclose(f);
  char *line = strtok(buf, "\n");
  assert_string_equal(line, "t_s,a.x,line.tension_a");
  for (int i = 0; i < 3; i++) {
    line = strtok(NULL, "\n");
    assert_non_null(line);
    char *end;
    double t = strtod(line, &end);
    double a = strtod(end + 1, &end), b = strtod(end + 1, &end);
    assert_true(t == 0.001 * i);
    assert_memory_equal(&a, &vals[i][0], sizeof a);
    assert_memory_equal(&b, &vals[i][1], sizeof b);
  }
  free(buf);
}

/* A double from 64 random bits: every sign, exponent (subnormals included) and mantissa;
 * NaN and Inf never appear in outputs, so those patterns are redrawn. */
static double random_double(uint64_t *x) {
  for (;;) {
    *x ^= *x << 13; /* xorshift64 */
    *x ^= *x >> 7;
    *x ^= *x << 17;
    double v;
    memcpy(&v, x, sizeof v);
    if (isfinite(v)) return v;
  }
}

static const double edge[] = {0.0,
                              -0.0,
                              DBL_MIN,
                              -DBL_MIN,
                              DBL_MAX,
                              -DBL_MAX,
                              DBL_TRUE_MIN,
                              -DBL_TRUE_MIN,
                              DBL_MIN - DBL_TRUE_MIN, /* the largest subnormal */
                              DBL_EPSILON,
                              1.0 + DBL_EPSILON,
                              1.0 - DBL_EPSILON / 2,
                              0.1,
                              1.0 / 3.0,
                              5e-324,
                              1e-310,
                              1e308,
                              9007199254740993.0,
                              123456789012345678.0,
                              2.2250738585072009e-308,
                              0.30000000000000004};

/* %.17g (api_traj_format, the CSV writer's and the export's number format) gives back
 * every double bit for bit through strtod: random bit patterns and the edges. */
static void test_format_round_trips_bits(void **state) {
  (void)state;
  uint64_t x = 0x9e3779b97f4a7c15ULL;
  int n = (int)(sizeof edge / sizeof edge[0]);
  for (int i = 0; i < 200000 + n; i++) {
    double v = i < n ? edge[i] : random_double(&x);
    char b[API_TRAJ_TEXT_MAX];
    int len = api_traj_format(v, b);
    assert_true(len > 0 && len < API_TRAJ_TEXT_MAX);
    char *end;
    double w = strtod(b, &end);
    assert_int_equal(*end, 0);
    if (memcmp(&v, &w, sizeof v) != 0) print_error("%s does not give back its double\n", b);
    assert_memory_equal(&v, &w, sizeof v);
  }
}

/* The byte-order functions (the big-endian machine's path for every value) on hand-made
 * little-endian bytes: known doubles, -0, the smallest subnormal, a NaN's payload; and on
 * this machine their bytes are the row's own (what one fwrite writes). */
static void test_byte_order_functions(void **state) {
  (void)state;
  static const struct {
    unsigned char b[8];
    uint64_t bits;
  } known[] = {
      {{0, 0, 0, 0, 0, 0, 0xf0, 0x3f}, 0x3ff0000000000000ULL},                   /* 1 */
      {{0, 0, 0, 0, 0, 0, 0x04, 0xc0}, 0xc004000000000000ULL},                   /* -2.5 */
      {{0, 0, 0, 0, 0, 0, 0, 0x80}, 0x8000000000000000ULL},                      /* -0 */
      {{1, 0, 0, 0, 0, 0, 0, 0}, 0x0000000000000001ULL},                         /* 5e-324 */
      {{0x9a, 0x99, 0x99, 0x99, 0x99, 0x99, 0xb9, 0x3f}, 0x3fb999999999999aULL}, /* 0.1 */
      {{0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0xf7, 0x7f}, 0x7ff7060504030201ULL}, /* a NaN */
  };
  for (size_t i = 0; i < sizeof known / sizeof known[0]; i++) {
    double v = api_traj_double_le(known[i].b);
    uint64_t bits;
    memcpy(&bits, &v, 8);
    assert_true(bits == known[i].bits);
    unsigned char out[8];
    api_traj_le_double(v, out);
    assert_memory_equal(out, known[i].b, 8);
  }
  uint64_t x = 99;
  for (int i = 0; i < 10000; i++) {
    double v = random_double(&x), w;
    unsigned char out[8];
    api_traj_le_double(v, out);
    w = api_traj_double_le(out);
    assert_memory_equal(&v, &w, 8);
    const uint16_t one = 1;
    if (*(const unsigned char *)&one == 1) assert_memory_equal(out, &v, 8); /* little-endian */
  }
}

static char path[64], tpath[64];

static FILE *temp(char *p) {
  return support_temp_file(p, "trajectory", "wb");
}

static sim_channel chs3[3] = {{.name = "a.x", .unit = "m"},
                              {.name = "line.tension_a", .unit = "N"},
                              {.name = "b.psi_deg", .unit = "deg"}};
static const sim_channels c3 = {.n = 3, .ch = chs3};

/* rows rows of random doubles (t = 0.01 i) written both ways: binary at path, text at tpath. */
static void write_both(int rows, double (*vals)[3]) {
  FILE *b = temp(path), *t = temp(tpath);
  assert_int_equal(api_traj_bin_write_header(b, &c3), 0);
  assert_int_equal(api_traj_write_header(t, &c3), 0);
  uint64_t x = 12345;
  for (int i = 0; i < rows; i++) {
    for (int k = 0; k < 3; k++)
      vals[i][k] = i < 7 && k == 0 ? edge[i] : random_double(&x);
    assert_int_equal(api_traj_bin_write_row(b, 0.01 * i, vals[i], 3), 0);
    assert_int_equal(api_traj_write_row(t, 0.01 * i, vals[i], 3), 0);
  }
  fclose(b);
  fclose(t);
}

/* The binary file: its header (names, units), its values bit for bit, and the text of each
 * column and row exactly the text writer's line. */
static void test_binary_round_trip_and_text(void **state) {
  (void)state;
  enum { ROWS = 2000 };
  double(*vals)[3] = calloc(ROWS, sizeof *vals);
  write_both(ROWS, vals);
  api_traj_reader *b = NULL, *t = NULL;
  assert_int_equal(api_traj_open(path, &b), API_TRAJ_OK);
  assert_int_equal(api_traj_open(tpath, &t), API_TRAJ_OK);
  assert_int_equal(api_traj_is_binary(b), 1);
  assert_int_equal(api_traj_is_binary(t), 0);
  assert_int_equal(api_traj_ncol(b), 4);
  assert_null(api_traj_units(t));
  const char *const *units = api_traj_units(b);
  const char *const want_u[4] = {"s", "m", "N", "deg"};
  for (int c = 0; c < 4; c++) {
    assert_string_equal(api_traj_names(b)[c], api_traj_names(t)[c]);
    assert_string_equal(units[c], want_u[c]);
  }
  assert_int_equal(api_traj_find(b, "line.tension_a"), 2);
  long long h = 0, rb = 0;
  assert_int_equal(api_traj_bin_layout(path, &h, &rb), 1);
  assert_int_equal(h, api_traj_bin_header_bytes(&c3));
  assert_int_equal(rb, api_traj_bin_row_bytes(3));
  assert_int_equal(h % 8, 0);
  assert_int_equal(api_traj_bin_layout(tpath, &h, &rb), 0);
  char *lb = NULL, *lt = NULL;
  size_t cb = 0, ct = 0, nb = 0, nt = 0;
  for (int i = 0; i < ROWS; i++) {
    assert_int_equal(api_traj_next(b), 1);
    assert_int_equal(api_traj_next(t), 1);
    double tt = api_traj_value(b, 0, 0), want_t = 0.01 * i;
    assert_memory_equal(&tt, &want_t, sizeof tt);
    for (int k = 0; k < 3; k++) {
      double v = api_traj_value(b, 0, k + 1);
      assert_memory_equal(&v, &vals[i][k], sizeof v);
    }
    /* a column asked for alone, then the whole row */
    assert_string_equal(api_traj_text(b, 0, 2), api_traj_text(t, 0, 2));
    assert_int_equal(api_traj_row_text(b, 0, &lb, &cb, &nb), 0);
    assert_int_equal(api_traj_row_text(t, 0, &lt, &ct, &nt), 0);
    assert_int_equal(nb, nt);
    assert_string_equal(lb, lt);
  }
  assert_int_equal(api_traj_next(b), 0);
  /* the rows before stay readable, and a kept copy holds its row */
  assert_int_equal(api_traj_next(t), 0);
  assert_int_equal(api_traj_rows(b), 2);
  api_traj_row *keep = api_traj_row_new(b);
  assert_non_null(keep);
  assert_int_equal(api_traj_row_copy(keep, api_traj_at(b, 1)), 0);
  assert_string_equal(api_traj_row_col(keep, 1), api_traj_text(t, 1, 1));
  double kv = api_traj_row_value(keep, 3);
  assert_memory_equal(&kv, &vals[ROWS - 2][2], sizeof kv);
  api_traj_row_free(keep);
  free(lb);
  free(lt);
  api_traj_close(b);
  api_traj_close(t);
  double t0, t1;
  assert_int_equal(api_traj_first_time(path, &t0), 1);
  assert_int_equal(api_traj_last_time(path, &t1), 1);
  assert_true(t0 == 0 && t1 == 0.01 * (ROWS - 1));
  /* a time window: the first row at or after t, by binary search */
  assert_int_equal(api_traj_open(path, &b), API_TRAJ_OK);
  for (int i = 0; i < ROWS; i += 97) {
    assert_int_equal(api_traj_seek_time(b, 0.01 * i - 0.004), 0);
    assert_int_equal(api_traj_next(b), 1);
    assert_true(api_traj_value(b, 0, 0) == 0.01 * i);
  }
  assert_int_equal(api_traj_seek_time(b, 1e9), 0);
  assert_int_equal(api_traj_next(b), 0);
  api_traj_close(b);
  unlink(path);
  unlink(tpath);
  free(vals);
}

/* A file cut at every byte (a worker killed mid-write, or a reader ahead of the writer's
 * buffer): no partial header is taken for one, no partial row is read, every complete row
 * is, and rows written later are read on by the same reader. */
static void test_binary_partial_header_and_rows(void **state) {
  (void)state;
  enum { ROWS = 3 };
  double vals[ROWS][3];
  write_both(ROWS, vals);
  size_t len = 0;
  FILE *f = fopen(path, "rb");
  assert_non_null(f);
  unsigned char all[4096];
  len = fread(all, 1, sizeof all, f);
  fclose(f);
  long long h = api_traj_bin_header_bytes(&c3), rb = api_traj_bin_row_bytes(3);
  assert_int_equal((long long)len, h + ROWS * rb);
  for (size_t cut = 0; cut <= len; cut++) {
    f = fopen(path, "wb");
    fwrite(all, 1, cut, f);
    fclose(f);
    api_traj_reader *r = NULL;
    int rc = api_traj_open(path, &r);
    double t = -1;
    if ((long long)cut < h) {
      assert_int_equal(rc, API_TRAJ_ENOFILE);
      assert_int_equal(api_traj_first_time(path, &t), 0);
      assert_int_equal(api_traj_last_time(path, &t), 0);
      continue;
    }
    assert_int_equal(rc, API_TRAJ_OK);
    long long whole = ((long long)cut - h) / rb;
    for (long long i = 0; i < whole; i++)
      assert_int_equal(api_traj_next(r), 1);
    assert_int_equal(api_traj_next(r), 0);
    assert_int_equal(api_traj_last_time(path, &t), whole ? 1 : 0);
    if (whole) assert_true(t == 0.01 * (double)(whole - 1));
    /* the writer goes on: the same reader reads the rest */
    f = fopen(path, "ab");
    fwrite(all + cut, 1, len - cut, f);
    fclose(f);
    for (long long i = whole; i < ROWS; i++) {
      assert_int_equal(api_traj_next(r), 1);
      assert_true(api_traj_value(r, 0, 0) == 0.01 * (double)i);
      double v = api_traj_value(r, 0, 3);
      assert_memory_equal(&v, &vals[i][2], sizeof v);
    }
    assert_int_equal(api_traj_next(r), 0);
    api_traj_close(r);
  }
  /* a binary magic with an unknown version is not read as anything */
  all[8] = 2;
  f = fopen(path, "wb");
  fwrite(all, 1, len, f);
  fclose(f);
  api_traj_reader *r = NULL;
  assert_int_equal(api_traj_open(path, &r), API_TRAJ_ENOFILE);
  long long hh, rr;
  assert_int_equal(api_traj_bin_layout(path, &hh, &rr), -1);
  unlink(path);
  unlink(tpath);
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_header_and_round_trip),
                                     cmocka_unit_test(test_format_round_trips_bits),
                                     cmocka_unit_test(test_byte_order_functions),
                                     cmocka_unit_test(test_binary_round_trip_and_text),
                                     cmocka_unit_test(test_binary_partial_header_and_rows)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
