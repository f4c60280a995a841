/* server/report_files.h - the report of a run written by `aerotether run --out DIR`
 * (`aerotether run ... --report FILE`): the service's page (server/report.h) from the
 * directory's files, with the four views drawn from DIR/trajectory.csv exactly as the
 * service draws them (server/render_run.h, 960 x 540, the run's last row). */
#ifndef SERVER_REPORT_FILES_H
#define SERVER_REPORT_FILES_H

#include <stddef.h>

/* Writes the report of the run in dir (scenario.json, summary.json, trajectory.csv) to
 * path. A view that cannot be drawn (no GL) is left out and said in msg. 0, or -1 with
 * msg. */
int report_write_from_dir(const char *dir, const char *path, char *msg, size_t msglen);

#endif
