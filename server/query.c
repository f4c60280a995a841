/* server/query.c - see server/query.h. */
#include "server/query.h"

#include <errno.h>
#include <stdlib.h>

int query_long(const char *t, long lo, long hi, long *out) {
  if (!t || !*t) return -1;
  char *end;
  errno = 0;
  long v = strtol(t, &end, 10);
  if (*end || errno || v < lo || v > hi) return -1;
  *out = v;
  return 0;
}
