/* server/report.h - a run's report: one self-contained, printable HTML page (GET
 * /v1/runs/{id}/report, `aerotether run ... --report FILE`, report.html in bundle.zip).
 *
 * DESIGN
 * The page needs nothing but itself: the CSS is inline, the pictures are PNG data URIs
 * (base64 by nettle), there is no script. It holds, in this order: the run's identity
 * (name, id, status, labels, note, dates), the provenance (version, scenario hash, seed),
 * the key figures (the dashboard's KPI strip, from the result: real-time factor, E_max /
 * P_max and winch tensions for a controlled receiver, per line max / p99 / mean tension
 * with the time of the maximum and, when the result has a safety block, the minimum
 * factor of safety; excursions and attitude of the moving bodies; motion reduction), the
 * warnings, the error of a failed run, the four rendered views, the main plots (each
 * line's larger-end tension and the aerostat's height against time, min/max per time
 * bucket so that peaks show, and the control error for a controlled receiver) and the
 * scenario as submitted. Print CSS keeps figures whole on A4/Letter.
 * The service and the CLI fill report_input from their own sources (store / files) and
 * share report_plots and report_html, so both write the same page for the same run.
 */
#ifndef SERVER_REPORT_H
#define SERVER_REPORT_H

#include <stddef.h>

typedef struct report_png {
  char title[160];
  unsigned char *png; /* owned by the caller of report_html */
  size_t len;
} report_png;

#define REPORT_MAX_PLOTS 8

typedef struct report_input {
  const char *name;     /* the run's (scenario's) name */
  const char *id;       /* run id, or NULL (CLI) */
  const char *status;   /* run state name, or NULL (CLI: succeeded) */
  const char *labels;   /* labels JSON object text, or NULL */
  const char *note;     /* or NULL */
  const char *created;  /* ISO 8601 times, or NULL */
  const char *finished; /* or NULL */
  const char *scenario; /* the submitted text */
  const char *result;   /* the result (summary) JSON text, NULL when none */
  const char *error;    /* the error JSON text of a failed run, or NULL */
  const report_png *views;
  int n_views;
  const report_png *plots;
  int n_plots;
} report_input;

/* The main plots of a run from its trajectory file (see DESIGN) into out (at most max;
 * the caller frees each png); their count, or -1 when the file cannot be read. */
int report_plots(const char *csv_path, const char *result_json, report_png *out, int max);

/* The page (a new NUL-terminated buffer, caller frees), or NULL when out of memory. */
char *report_html(const report_input *in, size_t *len);

#endif
