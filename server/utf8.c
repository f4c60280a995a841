/* server/utf8.c - see server/utf8.h. */
#include "server/utf8.h"

#include <string.h>

/* Length of the valid sequence at s (at most n bytes), or 0 if it is invalid/truncated. */
static size_t seq_len(const unsigned char *s, size_t n) {
  unsigned c = s[0];
  if (c < 0x80) return 1;
  size_t len;
  unsigned lo = 0x80, hi = 0xbf; /* bounds of the second byte */
  if (c >= 0xc2 && c <= 0xdf) {
    len = 2;
  } else if (c >= 0xe0 && c <= 0xef) {
    len = 3;
    if (c == 0xe0) lo = 0xa0; /* overlong */
    if (c == 0xed) hi = 0x9f; /* surrogates */
  } else if (c >= 0xf0 && c <= 0xf4) {
    len = 4;
    if (c == 0xf0) lo = 0x90; /* overlong */
    if (c == 0xf4) hi = 0x8f; /* past U+10FFFF */
  } else {
    return 0;
  }
  if (n < len || s[1] < lo || s[1] > hi) return 0;
  for (size_t i = 2; i < len; i++)
    if ((s[i] & 0xc0) != 0x80) return 0;
  return len;
}

size_t utf8_valid_prefix(const char *s, size_t n) {
  const unsigned char *u = (const unsigned char *)s;
  size_t i = 0;
  while (i < n) {
    if (u[i] < 0x80) { /* ASCII runs are the common case */
      i++;
      continue;
    }
    size_t k = seq_len(u + i, n - i);
    if (!k) return i;
    i += k;
  }
  return n;
}

void utf8_copy(char *dst, size_t cap, const char *src) {
  const unsigned char *u = (const unsigned char *)src;
  size_t n = strlen(src), i = 0, o = 0;
  while (i < n) {
    size_t k = seq_len(u + i, n - i);
    if (!k) {
      if (o + 1 >= cap) break;
      dst[o++] = '?';
      i++;
      continue;
    }
    if (o + k >= cap) break; /* the whole character fits, or none of it */
    memcpy(dst + o, src + i, k);
    o += k;
    i += k;
  }
  dst[o] = 0;
}
