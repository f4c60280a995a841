/* api/numtext.c - the shortest round-trip text of a double (see api/numtext.h). */
#include "api/numtext.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A decimal of p significant digits d[0..p-1] (ASCII) times 10^(x - p + 1): d[0].d[1..] e x. */
typedef struct {
  char d[24];
  int p, x;
} decimal;

/* The nearest p-digit decimal to a (>= 0), from printf's exactly rounded "%.*e". */
static void nearest(double a, int p, decimal *out) {
  char s[40];
  snprintf(s, sizeof s, "%.*e", p - 1, a);
  int n = 0;
  const char *c = s;
  for (; *c != 'e'; c++)
    if (*c != '.') out->d[n++] = *c;
  out->p = n;
  out->x = atoi(c + 1);
}

/* The next p-digit decimal above (up = 1) or below (up = 0) q, in place. */
static void step(decimal *q, int up) {
  int i = q->p - 1;
  if (up) {
    while (i >= 0 && q->d[i] == '9')
      q->d[i--] = '0';
    if (i >= 0) {
      q->d[i]++;
    } else { /* 99..9 -> 100..0, one decade up */
      q->d[0] = '1';
      q->x++;
    }
  } else {
    while (i >= 0 && q->d[i] == '0')
      q->d[i--] = '9';
    q->d[i]--;            /* d[0] >= '1', so i >= 0 */
    if (q->d[0] == '0') { /* 100..0 -> 99..9, one decade down */
      memmove(q->d, q->d + 1, (size_t)(q->p - 1));
      q->d[q->p - 1] = '9';
      q->x--;
    }
  }
}

/* x as printf's "%+03d" (sign = 1) or "%d" into s; its length. */
static int exponent(int x, int sign, char *s) {
  int k = 0, a = abs(x);
  if (x < 0 || sign) s[k++] = x < 0 ? '-' : '+';
  if (sign && a < 10) s[k++] = '0';
  char t[8];
  int n = 0;
  do
    t[n++] = (char)('0' + a % 10);
  while (a /= 10);
  while (n)
    s[k++] = t[--n];
  s[k] = 0;
  return k;
}

/* q as "d.ddde+x" for strtod. */
static void scientific(const decimal *q, char *s) {
  int n = 0;
  s[n++] = q->d[0];
  s[n++] = '.';
  memcpy(s + n, q->d + 1, (size_t)(q->p - 1));
  n += q->p - 1;
  s[n++] = 'e';
  exponent(q->x, 0, s + n);
}

/* q as %.Pg prints it (P = max(15, q's digits)): trailing zeros dropped, fixed notation for
 * -4 <= x < P, else d.ddde+xx. */
static int g_style(const decimal *q, int neg, char *buf) {
  int n = q->p, P = q->p < 15 ? 15 : q->p, k = 0;
  while (n > 1 && q->d[n - 1] == '0')
    n--;
  if (neg) buf[k++] = '-';
  if (q->x < -4 || q->x >= P) {
    buf[k++] = q->d[0];
    if (n > 1) {
      buf[k++] = '.';
      memcpy(buf + k, q->d + 1, (size_t)(n - 1));
      k += n - 1;
    }
    buf[k++] = 'e';
    return k + exponent(q->x, 1, buf + k);
  }
  if (q->x < 0) {
    buf[k++] = '0';
    buf[k++] = '.';
    for (int i = 0; i < -q->x - 1; i++)
      buf[k++] = '0';
    memcpy(buf + k, q->d, (size_t)n);
    k += n;
  } else {
    for (int i = 0; i <= q->x; i++)
      buf[k++] = i < n ? q->d[i] : '0';
    if (n > q->x + 1) {
      buf[k++] = '.';
      memcpy(buf + k, q->d + q->x + 1, (size_t)(n - q->x - 1));
      k += n - q->x - 1;
    }
  }
  buf[k] = 0;
  return k;
}

/* The exact path (zero, subnormals, powers of two): for p = 1, 2, ... the nearest p-digit
 * decimal, then its neighbour on the other side of v; the first that reads back. */
static int exact(double v, char *buf) {
  double a = fabs(v);
  for (int p = 1; p <= 17; p++) {
    decimal q;
    char s[40];
    nearest(a, p, &q);
    scientific(&q, s);
    double w = strtod(s, NULL);
    if (w == a) return g_style(&q, signbit(v) != 0, buf);
    step(&q, w < a);
    scientific(&q, s);
    if (strtod(s, NULL) == a) return g_style(&q, signbit(v) != 0, buf);
  }
  return snprintf(buf, API_NUMTEXT_MAX, "%.17g", v); /* not reached: 17 digits always do */
}

/* q: the p-digit rounding (p = 15 or 16) of the 17-digit d; returns |q - d| in units of d's
 * last digit. When d's digits past p are exactly a half (d, itself rounded, cannot tell the
 * way) q is printf's and the answer -1. */
static int round_to(double a, const decimal *d, int p, decimal *q) {
  if (d->d[p] == '5' && (p == 16 || d->d[16] == '0')) {
    nearest(a, p, q);
    return -1;
  }
  int tail = p == 16 ? d->d[16] - '0' : 10 * (d->d[15] - '0') + d->d[16] - '0';
  int unit = p == 16 ? 10 : 100;
  memcpy(q->d, d->d, (size_t)p);
  q->p = p;
  q->x = d->x;
  if (tail < unit / 2) return tail;
  step(q, 1);
  return unit - tail;
}

/* 1 when q reads back as a. dist: |q - d17| in units of d17's last digit u (-1: unknown);
 * h: half of a's ulp in units of u. Since |d17 - a| <= u / 2, |q - a| is dist +- 1/2: when
 * that is clearly inside or outside h the answer needs no strtod. */
static int decimal_reads_back(double a, const decimal *q, int dist, double h) {
  if (dist >= 0 && dist + 0.5 < h - 1e-9) return 1;
  if (dist >= 0 && dist - 0.5 > h + 1e-9) return 0;
  char s[40];
  scientific(q, s);
  return strtod(s, NULL) == a;
}

#if defined(__SIZEOF_INT128__)
__extension__ typedef unsigned __int128 u128;

/* The integer path (about 1e-14 <= a < 2^53, a significand mp = 2^52 + m not a power of
 * two): a = mp 2^q (q <= 0); the decimals that read back as a are those strictly inside
 * (a - 2^(q-1), a + 2^(q-1)), the ends included when mp is even (ties go to the even
 * significand). Scaled by 10^k0 (k0 = 17 - x0, x0 <= floor(log10 a) <= x0 + 1: 18 or 19
 * digits, where at least one decimal always lies inside) the ends are (2 mp -+ 1) 10^k0 /
 * 2^s with s = 1 - q, that is (2 mp -+ 1) 5^k0 / 2^(s - k0) when s > k0: exact in 128 bits
 * (2^54 10^22 and 2^54 5^31 < 2^128). The integers n_lo..n_hi inside are then thinned by 10
 * while a multiple of 10 remains (the shortest), and of those left the nearest to a is taken
 * (exact: 2 mp 10^k0 / 2^s rounded half to even). 0 when a is out of its range. */
static int integer_path(uint64_t mp, int q, int neg, char *buf) {
  int E = q + 52; /* 2^E <= a < 2^(E+1) */
  int x0 = (int)floor((double)E * 0.30102999566398120);
  int k0 = 17 - x0, s = 1 - q, five = s > k0;
  if (q > 0 || k0 > (five ? 31 : 22)) return 0;
  u128 p10 = 1; /* 5^k0 or 10^k0 */
  for (int i = 0; i < k0; i++)
    p10 *= five ? 5 : 10;
  if (five) s -= k0;
  u128 lo = (u128)(2 * mp - 1) * p10, hi = (u128)(2 * mp + 1) * p10, c = (u128)(2 * mp) * p10;
  u128 mask = ((u128)1 << s) - 1;
  int odd = (int)(mp & 1);
  uint64_t n_lo = (uint64_t)(lo >> s) + ((lo & mask) != 0 || odd);
  uint64_t n_hi = (uint64_t)(hi >> s) - ((hi & mask) == 0 && odd);
  int k = k0;
  while (n_hi / 10 >= (n_lo + 9) / 10) {
    n_lo = (n_lo + 9) / 10;
    n_hi /= 10;
    k--;
  }
  /* the nearest: c / (2^s 10^(k0 - k)), rounded half to even, kept within n_lo..n_hi */
  uint64_t p = 1;
  for (int i = k; i < k0; i++)
    p *= 10;
  u128 cq = c / p;
  int rest = c % p != 0;
  uint64_t n = (uint64_t)(cq >> s);
  u128 f = cq & mask, half = (u128)1 << (s - 1);
  if (f > half || (f == half && (rest || (n & 1)))) n++;
  n = n < n_lo ? n_lo : n > n_hi ? n_hi : n;
  decimal d;
  char t[24];
  int len = 0;
  for (; n; n /= 10)
    t[len++] = (char)('0' + n % 10);
  for (int i = 0; i < len; i++)
    d.d[i] = t[len - 1 - i];
  d.p = len;
  d.x = len - 1 - k;
  return g_style(&d, neg, buf);
}
#endif

int api_numtext(double v, char *buf) {
  if (!isfinite(v)) return snprintf(buf, API_NUMTEXT_MAX, "%.17g", v);
  if (v == 0) return snprintf(buf, API_NUMTEXT_MAX, signbit(v) ? "-0" : "0");
  uint64_t u;
  memcpy(&u, &v, sizeof u);
  uint64_t e = u >> 52 & 0x7ff, m = u & ((UINT64_C(1) << 52) - 1);
  if (e == 0 || m == 0) return exact(v, buf);
#if defined(__SIZEOF_INT128__)
  int n = integer_path(m | UINT64_C(1) << 52, (int)e - 1075, (int)(u >> 63), buf);
  if (n) return n;
#endif
  /* One exact print of 17 digits D; the 16- and 15-digit nearest are its roundings. If the
   * 16-digit one does not read back, no shorter one does (symmetric interval). a is
   * (2^52 + m) ulps and D (as an integer) units of its last digit, so half an ulp is
   * D / (2 (2^52 + m)) of those units (to a relative 1e-15). */
  double a = fabs(v);
  int neg = signbit(v) != 0;
  decimal d17, q16, q15;
  nearest(a, 17, &d17);
  uint64_t digits = 0;
  for (int i = 0; i < 17; i++)
    digits = 10 * digits + (uint64_t)(d17.d[i] - '0');
  double h = 0.5 * (double)digits / (double)(m | UINT64_C(1) << 52);
  int dist = round_to(a, &d17, 16, &q16);
  if (!decimal_reads_back(a, &q16, dist, h)) return g_style(&d17, neg, buf);
  dist = round_to(a, &d17, 15, &q15);
  return g_style(decimal_reads_back(a, &q15, dist, h) ? &q15 : &q16, neg, buf);
}
