/* server/report_http.h - GET /v1/runs/{id}/report and /bundle.zip: the four views on the
 * render lane, then the page (server/report.h) and the archive (server/zipw.h).
 *
 * DESIGN
 * A report needs the run's four views (system, profile, track, attitude at the run's
 * latest row, 960 x 540): each is an ordinary render job (server/render_http.h), so it
 * comes from the PNG cache when an earlier request drew it, and is drawn on the render
 * lane otherwise, never on an HTTP thread. The HTTP connection is suspended while they
 * are drawn; the last render thread to finish builds the plots (one pass over the
 * trajectory) and the page there, then resumes the connection. A view that cannot be
 * drawn (no GL on this machine, a queued run) is left out with a line saying why. The
 * bundle holds run.json (the run resource), scenario.json (the submitted bytes),
 * result.json (or error.json), trajectory.csv (streamed from the file), the four PNGs and
 * report.html.
 */
#ifndef SERVER_REPORT_HTTP_H
#define SERVER_REPORT_HTTP_H

#include <stddef.h>

#include "server/render_http.h"
#include "server/store.h"
#include "server/zipw.h"

typedef struct report_job report_job;

/* What the page shows about the run (copied). */
typedef struct report_run_info {
  const store_run *run; /* loaded with its scenario and result */
  const char *run_json; /* the run resource as served (for run.json) */
  const char *created, *finished;
  const char *csv_path; /* the run's trajectory file */
} report_run_info;

/* Starts a report of a run: the view renders are prepared (cache hits served). *ready is 1
 * when the page is ready now (every view was cached, or none can be drawn); else suspend
 * the connection, then call report_job_submit: done(arg) is called once (from a render
 * thread, or from report_job_submit when the lane refuses) when the page is ready. NULL
 * when out of memory. */
report_job *report_job_start(rhttp_pool *rp, const report_run_info *info, int bundle,
                             void (*done)(void *arg), void *arg, int *ready);
void report_job_submit(report_job *j);
/* The finished page (NULL when it could not be built: out of memory). */
const char *report_job_html(const report_job *j, size_t *len);
/* The bundle's archive, handed over to the caller (free with zipw_free); NULL if none. */
zipw *report_job_take_zip(report_job *j);
void report_job_free(report_job *j);

#endif
