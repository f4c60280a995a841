/* server/traj.h - streaming a run's trajectory file out as CSV, NDJSON or JSON.
 *
 * DESIGN
 * Workers write <data>/runs/<id>.csv (the name is historic) in the binary format of
 * api/trajectory.h (raw doubles, no text formatting during the run); files of earlier
 * versions hold text CSV ("t_s,<channel>..." then "%.17g" numbers) and are read the same
 * way. A reader re-emits a selection of it in bounded chunks for an MHD content-reader
 * callback, so a response of any length costs one row buffer and one output buffer, never
 * a cJSON tree. A text file's numbers are copied as its text; a binary file's are printed
 * as their shortest round-trip text (api_traj_format, the CLI writer's format), so every
 * format carries the exact digits the CLI writes for the same doubles (bit for bit);
 * non-finite values become null in the JSON formats. A partial last row (the worker is still
 * writing) ends the stream. Min/max decimation (q.points) picks whole rows of the file, never
 * computed values: each channel's true maximum and minimum over the window are among the rows sent.
 */
#ifndef SERVER_TRAJ_H
#define SERVER_TRAJ_H

#include <stddef.h>
#include <sys/types.h>

typedef enum { TRAJ_CSV, TRAJ_NDJSON, TRAJ_JSON, TRAJ_FORMAT_COUNT } traj_format;
extern const char *const traj_format_names[TRAJ_FORMAT_COUNT];
extern const char *const traj_format_types[TRAJ_FORMAT_COUNT]; /* Content-Type */
int traj_format_from_name(const char *name);                   /* -1 if unknown */

typedef struct traj_query {
  traj_format format;
  const char *channels; /* comma-separated channel names; NULL or "" = all */
  double t0_s, t1_s;    /* keep rows with t0 <= t <= t1 (s) */
  long stride;          /* keep every stride-th row in the window, >= 1 */
  long points;          /* > 0: min/max decimation into this many equal time buckets of
                           the window: each bucket keeps, in time order, the rows that
                           hold a selected channel's minimum or maximum in it (so every
                           peak survives); 0 = off (then stride applies) */
} traj_query;

typedef struct traj_reader traj_reader;

enum { TRAJ_OK = 0, TRAJ_ENOFILE = 1, TRAJ_ECHANNEL = 2, TRAJ_EFORMAT = 3, TRAJ_ENOMEM = -1 };

/* The entity tag of the response q makes from run id's file at path (gzip: its gzip encoding),
 * for a finished run, whose file no longer changes: "t-" and 20 hex digits of a SHA-256 over
 * the run id, the file's size, the query, the encoding and the number format's version
 * (TRAJ_TEXT_VERSION), quotes included, into out (>= 32 bytes). Nothing of the local file
 * system (device, inode, time) goes in, so every replica that serves the run gives the same
 * tag (they serve the same bytes). A GET with If-None-Match naming it gets 304 without a byte
 * formatted. 0, or -1 (no file). */
#define TRAJ_TEXT_VERSION "shortest-1"
int traj_etag(const char *path, const char *run_id, const traj_query *q, int gzip, char *out,
              size_t len);

/* Opens path and reads its header. On TRAJ_ECHANNEL msg names the unknown channels. */
int traj_open(const char *path, const traj_query *q, traj_reader **out, char *msg, size_t msglen);
/* Copies up to max bytes of output; 0 at the end, -1 on a read error. */
ssize_t traj_read(traj_reader *r, char *buf, size_t max);
void traj_close(traj_reader *r);

#endif
