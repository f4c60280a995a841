/* tests/test_traj.c - streaming a trajectory file as CSV / NDJSON / JSON (server/traj.c). */
#define _DEFAULT_SOURCE /* mkstemp */
#include "tests/support.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "api/traj_index.h"
#include "api/trajectory.h"
#include "server/traj.h"

static char path[64];

static void write_file(const char *text) {
  snprintf(path, sizeof path, "/tmp/aerotether-traj-XXXXXX");
  int fd = mkstemp(path);
  assert_true(fd >= 0);
  FILE *f = fdopen(fd, "w");
  fputs(text, f);
  fclose(f);
}

/* Reads everything through a tiny buffer (exercises chunking). */
static char *read_all(const traj_query *q, int *rc) {
  traj_reader *r = NULL;
  char msg[128];
  *rc = traj_open(path, q, &r, msg, sizeof msg);
  if (*rc) return NULL;
  char *out = NULL;
  size_t len = 0;
  char buf[7];
  ssize_t n;
  while ((n = traj_read(r, buf, sizeof buf)) > 0) {
    out = realloc(out, len + (size_t)n + 1);
    memcpy(out + len, buf, (size_t)n);
    len += (size_t)n;
  }
  assert_int_equal(n, 0);
  traj_close(r);
  if (!out) out = calloc(1, 1);
  out[len] = 0;
  return out;
}

static const char file[] =
    "t_s,a.x,a.z,l.tension_a\n"
    "0,1,2,3\n"
    "0.10000000000000001,1.0000000000000002,2.5,nan\n"
    "0.20000000000000001,1.5,-inf,4\n"
    "0.30000000000000004,2,3,5\n"
    "0.40000000000000002,2.5,3.5,6"; /* partial last line: still being written */

static void test_csv_all_is_identity(void **state) {
  (void)state;
  write_file(file);
  traj_query q = {.format = TRAJ_CSV, .t0_s = -INFINITY, .t1_s = INFINITY, .stride = 1};
  int rc;
  char *out = read_all(&q, &rc);
  assert_int_equal(rc, 0);
  /* the complete lines, byte for byte */
  const char *end = strrchr(file, '\n');
  assert_int_equal(strlen(out), (size_t)(end - file + 1));
  assert_memory_equal(out, file, strlen(out));
  free(out);
  unlink(path);
}

static void test_selection_window_stride(void **state) {
  (void)state;
  write_file(file);
  traj_query q = {.format = TRAJ_CSV,
                  .channels = "l.tension_a,a.x,a.x,t_s",
                  .t0_s = 0.05,
                  .t1_s = 0.35,
                  .stride = 2};
  int rc;
  char *out = read_all(&q, &rc);
  assert_int_equal(rc, 0);
  assert_string_equal(out, "t_s,l.tension_a,a.x\n"
                           "0.10000000000000001,nan,1.0000000000000002\n"
                           "0.30000000000000004,5,2\n");
  free(out);
  unlink(path);
}

static void test_ndjson_and_json(void **state) {
  (void)state;
  write_file(file);
  traj_query q = {.format = TRAJ_NDJSON,
                  .channels = "a.z,l.tension_a",
                  .t0_s = -INFINITY,
                  .t1_s = INFINITY,
                  .stride = 1};
  int rc;
  char *out = read_all(&q, &rc);
  assert_int_equal(rc, 0);
  int lines = 0;
  for (char *line = strtok(out, "\n"); line; line = strtok(NULL, "\n"), lines++) {
    cJSON *o = cJSON_Parse(line);
    assert_non_null(o);
    assert_int_equal(cJSON_GetArraySize(o), 3);
    if (lines == 1) assert_true(cJSON_IsNull(cJSON_GetObjectItem(o, "l.tension_a")));
    if (lines == 2) assert_true(cJSON_IsNull(cJSON_GetObjectItem(o, "a.z")));
    cJSON_Delete(o);
  }
  assert_int_equal(lines, 4);
  free(out);

  q.format = TRAJ_JSON;
  q.channels = NULL;
  out = read_all(&q, &rc);
  cJSON *o = cJSON_Parse(out);
  assert_non_null(o);
  cJSON *ch = cJSON_GetObjectItem(o, "channels"), *rows = cJSON_GetObjectItem(o, "rows");
  assert_int_equal(cJSON_GetArraySize(ch), 4);
  assert_string_equal(cJSON_GetArrayItem(ch, 0)->valuestring, "t_s");
  assert_int_equal(cJSON_GetArraySize(rows), 4);
  /* the digits survive: 1.0000000000000002 parses to the same double */
  assert_true(cJSON_GetArrayItem(cJSON_GetArrayItem(rows, 1), 1)->valuedouble ==
              1.0000000000000002);
  cJSON_Delete(o);
  free(out);

  /* an empty window is still valid JSON */
  q.t0_s = 100;
  out = read_all(&q, &rc);
  o = cJSON_Parse(out);
  assert_non_null(o);
  assert_int_equal(cJSON_GetArraySize(cJSON_GetObjectItem(o, "rows")), 0);
  cJSON_Delete(o);
  free(out);
  unlink(path);
}

static void test_errors(void **state) {
  (void)state;
  write_file(file);
  traj_query q = {.format = TRAJ_CSV,
                  .channels = "a.x,bogus,worse",
                  .t0_s = -INFINITY,
                  .t1_s = INFINITY,
                  .stride = 1};
  traj_reader *r = NULL;
  char msg[128];
  assert_int_equal(traj_open(path, &q, &r, msg, sizeof msg), TRAJ_ECHANNEL);
  assert_null(r);
  assert_non_null(strstr(msg, "'bogus'"));
  assert_non_null(strstr(msg, "'worse'"));
  unlink(path);
  assert_int_equal(traj_open("/nonexistent/x.csv", &q, &r, msg, sizeof msg), TRAJ_ENOFILE);
  write_file("t_s,a"); /* header not complete yet */
  q.channels = NULL;
  assert_int_equal(traj_open(path, &q, &r, msg, sizeof msg), TRAJ_ENOFILE);
  unlink(path);
  for (int i = 0; i < TRAJ_FORMAT_COUNT; i++)
    assert_int_equal(traj_format_from_name(traj_format_names[i]), i);
  assert_int_equal(traj_format_from_name("xml"), -1);
}

/* Min/max decimation: whole rows of the file, in time order, each bucket's extremes of
 * every selected channel kept (a one-sample peak survives any number of buckets), the
 * window's first and last rows kept; non-finite values are neither min nor max. */
static void test_minmax_keeps_peaks(void **state) {
  (void)state;
  enum { N = 10001 };
  size_t cap = (size_t)N * 80 + 64;
  char *text = malloc(cap), *p = text;
  p += sprintf(p, "t_s,a,b\n");
  for (int i = 0; i < N; i++) {
    double t = 0.01 * i, a = sin(0.05 * i), b = cos(0.003 * i);
    if (i == 4321) a = 7.25; /* a one-sample spike */
    if (i == 777) b = -3.5;  /* and a one-sample dip */
    if (i == 5000) a = NAN;  /* written as nan: not an extreme */
    p += sprintf(p, "%.17g,%.17g,%.17g\n", t, a, b);
  }
  write_file(text);
  for (int pass = 0; pass < 2; pass++) {
    traj_query q = {.format = TRAJ_JSON,
                    .t0_s = pass ? 10.0 : -INFINITY,
                    .t1_s = pass ? 60.0 : INFINITY,
                    .stride = 1,
                    .points = 50};
    int rc;
    char *out = read_all(&q, &rc);
    assert_int_equal(rc, 0);
    cJSON *o = cJSON_Parse(out);
    assert_non_null(o);
    cJSON *rows = cJSON_GetObjectItem(o, "rows");
    int n = cJSON_GetArraySize(rows);
    /* at most first + last + min and max of 2 channels per bucket */
    assert_true(n >= 50 && n <= 50 * 6);
    double prev = -1, amax = -INFINITY, bmin = INFINITY, t_first = 0, t_last = 0;
    for (int i = 0; i < n; i++) {
      cJSON *r = cJSON_GetArrayItem(rows, i);
      double t = cJSON_GetArrayItem(r, 0)->valuedouble;
      assert_true(t > prev); /* strictly increasing: each row once, in file order */
      prev = t;
      if (i == 0) t_first = t;
      t_last = t;
      cJSON *a = cJSON_GetArrayItem(r, 1), *b = cJSON_GetArrayItem(r, 2);
      if (cJSON_IsNumber(a) && a->valuedouble > amax) amax = a->valuedouble;
      if (b->valuedouble < bmin) bmin = b->valuedouble;
      /* a whole row of the file: b is cos(0.003 i) at its own t, unless the dip */
      int k = (int)lround(t / 0.01);
      if (k != 777) assert_true(fabs(b->valuedouble - cos(0.003 * k)) < 1e-15);
    }
    if (pass == 0) {
      assert_true(amax == 7.25);
      assert_true(bmin == -3.5);
      assert_true(t_first == 0.0);
      assert_true(fabs(t_last - 100.0) < 1e-12);
    } else {
      assert_true(amax == 7.25); /* 43.21 s is in the window */
      assert_true(bmin > -1.0);  /* 7.77 s is not */
      assert_true(fabs(t_first - 10.0) < 1e-12 && fabs(t_last - 60.0) < 1e-12);
    }
    cJSON_Delete(o);
    free(out);
  }
  free(text);
  unlink(path);
}

/* The same rows stored as text CSV (the format of earlier versions) and as binary (the
 * workers' now): every export (CSV, NDJSON, JSON; all channels or a selection; windows,
 * strides, min/max decimation) is byte for byte the same, and a partial last row of either
 * is not sent. */
static void test_binary_exports_equal_text(void **state) {
  (void)state;
  enum { N = 3000 };
  sim_channel chs[4] = {{.name = "a.x", .unit = "m"},
                        {.name = "a.z", .unit = "m"},
                        {.name = "l.tension_a", .unit = "N"},
                        {.name = "b.psi_deg", .unit = "deg"}};
  sim_channels ch = {.n = 4, .ch = chs};
  char tpath[64], bpath[64];
  FILE *f[2];
  char *paths[2] = {tpath, bpath};
  for (int k = 0; k < 2; k++) {
    snprintf(paths[k], 64, "/tmp/aerotether-traj-XXXXXX");
    int fd = mkstemp(paths[k]);
    assert_true(fd >= 0);
    f[k] = fdopen(fd, "wb");
  }
  assert_int_equal(api_traj_write_header(f[0], &ch), 0);
  assert_int_equal(api_traj_bin_write_header(f[1], &ch), 0);
  for (int i = 0; i < N; i++) {
    double t = 0.01 * i;
    double row[4] = {sin(0.1 * i) * 1e3 / 3.0, 1e-310 * i, exp(0.002 * i) - 1.0, -0.0};
    if (i == 1234) row[2] = 1e6; /* a peak */
    if (i == 17) row[0] = NAN;   /* non-finite: null in JSON, neither min nor max */
    if (i == 18) row[1] = -INFINITY;
    assert_int_equal(api_traj_write_row(f[0], t, row, 4), 0);
    assert_int_equal(api_traj_bin_write_row(f[1], t, row, 4), 0);
  }
  /* a last row half written */
  fputs("30.001,1,2", f[0]);
  fwrite("\0\0\0\0\0\0\x3e\x40\1\2", 1, 10, f[1]);
  fclose(f[0]);
  fclose(f[1]);
  const char *sel[] = {NULL, "l.tension_a,a.x,a.x,t_s", "b.psi_deg"};
  const double win[][2] = {{-INFINITY, INFINITY}, {0.055, 21.3}, {29.0, 1e9}, {100, 200}};
  int cases = 0;
  for (int fmt = 0; fmt < TRAJ_FORMAT_COUNT; fmt++)
    for (int c = 0; c < 3; c++)
      for (int w = 0; w < 4; w++)
        for (int mode = 0; mode < 3; mode++) {
          traj_query q = {.format = (traj_format)fmt,
                          .channels = sel[c],
                          .t0_s = win[w][0],
                          .t1_s = win[w][1],
                          .stride = mode == 1 ? 7 : 1,
                          .points = mode == 2 ? 37 : 0};
          char *out[2];
          for (int k = 0; k < 2; k++) {
            snprintf(path, sizeof path, "%s", paths[k]);
            int rc;
            out[k] = read_all(&q, &rc);
            assert_int_equal(rc, 0);
          }
          if (strcmp(out[0], out[1]) != 0)
            print_error("format %d, channels %s, window %d, mode %d differ\n", fmt,
                        sel[c] ? sel[c] : "(all)", w, mode);
          assert_string_equal(out[0], out[1]);
          if (w == 0 && c == 0 && mode == 0 && fmt == TRAJ_CSV)
            assert_non_null(strstr(out[1], "\n29.990000000000002,")); /* the last whole row */
          cases++;
          free(out[0]);
          free(out[1]);
        }
  assert_int_equal(cases, 3 * 3 * 4 * 3);
  unlink(tpath);
  unlink(bpath);
  api_traj_index_remove(tpath);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_csv_all_is_identity), cmocka_unit_test(test_selection_window_stride),
      cmocka_unit_test(test_ndjson_and_json),     cmocka_unit_test(test_errors),
      cmocka_unit_test(test_minmax_keeps_peaks),  cmocka_unit_test(test_binary_exports_equal_text),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
