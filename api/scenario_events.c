/* api/scenario_events.c - "/events": scheduled tether breaks (sim/break.h).
 *
 *   "events": [{"t_s": 600, "break": "tether1/20"}]
 * breaks element 20 (counted from the line's "from" end, as the "<line>.e<k>.tension"
 * channels count) of line "tether1" at t = 600 s. A line breaks at most once. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/scenario_in.h"

#define BREAK_MAX (SIM_NAME_MAX + 16) /* "line/element" with its NUL (bytes) */

typedef struct event_in {
  double t_s;
} event_in;

enum { E_T, E_BREAK, E_N };
static const api_row event_rows[E_N] = {
    API_NUM("t_s", event_in, t_s, API_REQ, 0, 1e6, 0, "s"),
    /* "line/element", the element 1 from the line's "from" end */
    API_STRF("break", API_REQ, BREAK_MAX),
};
const api_table scn_event_table = API_TABLE(event_rows);

typedef struct events_in {
  scn_ctx *c;
  api_scenario *s;
  int lines_ok;
} events_in;

static void event(void *user, const cJSON *it, const char *p, int i) {
  events_in *in = user;
  api_scenario *s = in->s;
  event_in e = {NAN};
  const cJSON *f[E_N];
  sim_event_def *ev = &s->events[i];
  ev->t_s = 0.0;
  ev->line = -1;
  ev->element = -1;
  if (api_fields_object(in->c->errs, it, p, &scn_event_table, &e, f) != 0) return;
  if (isfinite(e.t_s)) ev->t_s = e.t_s;
  char q[PTR_MAX];
  api_pointer_key(q, p, "t_s");
  if (isfinite(e.t_s) && e.t_s > s->run.duration_s) {
    char a[48], b[48];
    api_fmt_num(a, sizeof a, e.t_s);
    api_fmt_num(b, sizeof b, s->run.duration_s);
    api_errors_add(in->c->errs, q, "must be within the run: %s s is after duration_s (%s s)", a, b);
  }
  const cJSON *br = f[E_BREAK];
  if (!cJSON_IsString(br) || strlen(br->valuestring) >= BREAK_MAX) return; /* reported */
  api_pointer_key(q, p, "break");
  char name[BREAK_MAX];
  snprintf(name, sizeof name, "%s", br->valuestring);
  char *slash = strrchr(name, '/');
  char *end = NULL;
  long k = slash ? strtol(slash + 1, &end, 10) : 0;
  if (slash) *slash = '\0';
  if (!slash || !end || *end || end == slash + 1 || !api_is_name(name, SIM_NAME_MAX - 1)) {
    api_errors_add(in->c->errs, q,
                   "must be \"line/element\": a line name and the element number from the "
                   "line's \"from\" end (1..elements); got \"%.48s\"",
                   br->valuestring);
    return;
  }
  if (!in->lines_ok) return;
  int l = -1;
  for (int j = 0; j < s->system.n_lines; j++)
    if (strcmp(s->lines[j].name, name) == 0) l = j;
  if (l < 0) {
    api_errors_add(in->c->errs, q, "unknown line \"%s\"", name);
    return;
  }
  if (k < 1 || k > s->lines[l].n_elements) {
    api_errors_add(in->c->errs, q, "line \"%s\" has elements 1..%d; got %ld", name,
                   s->lines[l].n_elements, k);
    return;
  }
  for (int j = 0; j < i; j++)
    if (s->events[j].line == l) {
      api_errors_add(in->c->errs, q, "line \"%s\" already breaks at /events/%d: a line breaks once",
                     name, j);
      return;
    }
  ev->line = l;
  ev->element = (int)(k - 1);
}

void scn_events(scn_ctx *c, const cJSON *arr, api_scenario *s) {
  int n = api_fields_array(c->errs, arr, "/events", 0, API_MAX_LINES, "event objects", NULL, NULL);
  if (n <= 0) return;
  s->events = calloc((size_t)n, sizeof *s->events);
  if (!s->events) {
    api_errors_add(c->errs, "/events", "out of memory");
    return;
  }
  events_in in = {c, s, s->system.n_lines > 0 && s->lines};
  api_fields_each(arr, "/events", n, event, &in);
  s->system.n_events = n;
  s->system.events = s->events;
}
