/* server/outcome.c - see server/outcome.h. */
#include "server/outcome.h"

#include <stdarg.h>
#include <stdio.h>

void outcome_problem(task_outcome *o, int status, const char *slug, const char *title,
                     const char *fmt, ...) {
  o->status = status;
  o->slug = slug;
  o->title = title;
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(o->detail, sizeof o->detail, fmt, ap);
  va_end(ap);
}

void outcome_done(task_outcome *o) {
  o->done(o->done_arg);
}
