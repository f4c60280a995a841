/* tests/test_numtext.c - the shortest round-trip text of a double (api/numtext.h): known
 * shortest forms, and for random bit patterns and the edges: it reads back bit for bit, no
 * text of one digit fewer does, and of the texts of its length it is the nearest. */
#define _DEFAULT_SOURCE
#include <fenv.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/numtext.h"
#include "tests/support.h"

static const struct {
  double v;
  const char *text;
} known[] = {
    {0.1, "0.1"},
    {0.1 + 0.2, "0.30000000000000004"},
    {1.0 / 3.0, "0.3333333333333333"},
    {2.0 / 3.0, "0.6666666666666666"},
    {1e23, "1e+23"},
    {5e-324, "5e-324"},
    {-5e-324, "-5e-324"},
    {1e-323, "1e-323"},
    {DBL_MIN, "2.2250738585072014e-308"},
    {DBL_MAX, "1.7976931348623157e+308"},
    {1e308, "1e+308"},
    {9007199254740994.0, "9007199254740994"},         /* 2^53 + 2 */
    {9007199254740992.0, "9007199254740992"},         /* 2^53 */
    {1152921504606846976.0, "1.152921504606847e+18"}, /* 2^60 */
    {123456789012345678.0, "1.2345678901234568e+17"},
    {0.0, "0"},
    {-0.0, "-0"},
    {1.0, "1"},
    {-1.5, "-1.5"},
    {100.0, "100"},
    {123456.0, "123456"},
    {1e15, "1e+15"},
    {1e16, "1e+16"},
    {123456789012345.0, "123456789012345"},
    {1234567890123456.0, "1234567890123456"},
    {0.0001, "0.0001"},
    {1e-5, "1e-05"},
    {-1.5e-7, "-1.5e-07"},
    {0.001 * 3, "0.003"},
    {0.01 * 7, "0.07"},
    {6.02214076e23, "6.02214076e+23"},
    {3.141592653589793, "3.141592653589793"},
    {2.718281828459045, "2.718281828459045"},
    {7.120236347223045e-307, "7.120236347223045e-307"}, /* a power of two: the nearest 16
                                                            digits fall below its interval */
    {9.5, "9.5"},
    {0.5, "0.5"},
    {0.25, "0.25"},
    {1024.0, "1024"},
};

static void test_known_shortest_forms(void **state) {
  (void)state;
  int n = (int)(sizeof known / sizeof known[0]);
  for (int i = 0; i < n; i++) {
    char b[API_NUMTEXT_MAX];
    int len = api_numtext(known[i].v, b);
    if (strcmp(b, known[i].text) != 0) print_error("want %s, got %s\n", known[i].text, b);
    assert_string_equal(b, known[i].text);
    assert_int_equal(len, (int)strlen(b));
  }
  /* not finite: as %.17g (the JSON exports turn those into null) */
  char b[API_NUMTEXT_MAX], want[API_NUMTEXT_MAX];
  const double nf[] = {NAN, -NAN, INFINITY, -INFINITY};
  for (int i = 0; i < 4; i++) {
    api_numtext(nf[i], b);
    snprintf(want, sizeof want, "%.17g", nf[i]);
    assert_string_equal(b, want);
  }
}

/* The significant digits of a number's text (no sign, point, exponent, leading or trailing
 * zeros: "0" for zero) into d; their count. */
static int digits_of(const char *t, char *d) {
  int n = 0;
  for (; *t && *t != 'e'; t++)
    if (*t >= '0' && *t <= '9' && (n || *t != '0')) d[n++] = *t;
  while (n > 1 && d[n - 1] == '0')
    n--;
  if (!n) d[n++] = '0';
  d[n] = 0;
  return n;
}

/* 1 when some decimal of p significant digits reads back as a (> 0): then one of the two
 * p-digit decimals bracketing a does (they are nearer), and printf rounding down and up
 * (glibc's printf follows the rounding mode) gives those two. */
static int some_decimal_reads_back(double a, int p) {
  static const int mode[2] = {FE_DOWNWARD, FE_UPWARD};
  for (int m = 0; m < 2; m++) {
    char s[48];
    fesetround(mode[m]);
    snprintf(s, sizeof s, "%.*e", p - 1, a);
    fesetround(FE_TONEAREST);
    if (strtod(s, NULL) == a) return 1;
  }
  return 0;
}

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

/* One value: reads back bit for bit; shortest; the nearest of its length. */
static void check_one(double v) {
  char b[API_NUMTEXT_MAX], d[API_NUMTEXT_MAX], want[48];
  int len = api_numtext(v, b);
  assert_true(len > 0 && len < 25);
  char *end;
  double w = strtod(b, &end);
  assert_int_equal(*end, 0);
  if (memcmp(&v, &w, sizeof v) != 0) print_error("%s does not give back its double\n", b);
  assert_memory_equal(&v, &w, sizeof v);
  double a = fabs(v);
  int p = digits_of(b, d);
  if (a == 0) {
    assert_int_equal(p, 1);
    return;
  }
  if (p > 1 && some_decimal_reads_back(a, p - 1)) print_error("%s is not the shortest\n", b);
  assert_false(p > 1 && some_decimal_reads_back(a, p - 1));
  /* the nearest p-digit decimal, when it reads back, is the one */
  snprintf(want, sizeof want, "%.*e", p - 1, a);
  if (strtod(want, NULL) == a) {
    char dw[48];
    digits_of(want, dw);
    if (strcmp(dw, d) != 0) print_error("%s: the nearest is %s\n", b, want);
    assert_string_equal(dw, d);
  }
}

static void test_round_trip_shortest_nearest(void **state) {
  (void)state;
  uint64_t x = 0x243f6a8885a308d3ULL;
  for (int i = 0; i < 200000; i++)
    check_one(random_double(&x));
  /* every binary exponent, both signs: its power of two, its neighbours, a random significand */
  for (uint64_t e = 0; e < 2047; e++)
    for (int s = 0; s < 2; s++) {
      uint64_t base = (uint64_t)s << 63 | e << 52;
      const uint64_t m[] = {0, 1, 2, (UINT64_C(1) << 52) - 1, x >> 12};
      for (int k = 0; k < 5; k++) {
        uint64_t u = base | m[k];
        double v;
        memcpy(&v, &u, sizeof v);
        check_one(v);
      }
      random_double(&x);
    }
  /* the integer path's range (2^-56 .. 2^57, both signs, past both of its ends) */
  for (int i = 0; i < 200000; i++) {
    random_double(&x);
    uint64_t u = (x >> 63) << 63 | (uint64_t)(1023 - 56 + (int)(x % 114)) << 52 | x >> 12;
    double v;
    memcpy(&v, &u, sizeof v);
    check_one(v);
  }
  /* the decades' edges, and output-like values (times, integers, fractions) */
  for (int k = -323; k <= 308; k++) {
    double d = pow(10.0, k);
    check_one(d);
    check_one(nextafter(d, 0));
    check_one(nextafter(d, INFINITY));
  }
  for (int i = 0; i < 20000; i++) {
    check_one(0.001 * i);
    check_one(0.1 * i);
    check_one(i / 3.0);
    check_one((double)i);
    check_one(1e-7 * i);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {cmocka_unit_test(test_known_shortest_forms),
                                     cmocka_unit_test(test_round_trip_shortest_nearest)};
  return cmocka_run_group_tests(tests, NULL, NULL);
}
