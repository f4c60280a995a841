/* server/traj_db.h - a run's trajectory file in a shared store, as compressed chunks.
 *
 * DESIGN
 * With a shared store (PostgreSQL) any replica serves any run, but a run's trajectory file
 * is written to the local disk of the replica that ran it. Before the run's final
 * transition that replica uploads the file as chunks of about TRAJ_DB_CHUNK bytes, cut at
 * row boundaries (the file's bytes as they are: binary rows, or the text CSV lines of
 * earlier versions; chunk 0 starts with the header, so the concatenation is the file and
 * the reader tells the format by its first bytes), each zlib-compressed and tagged with
 * the time span of its rows (t0..t1),
 * fenced by the run's lease token like every other write of the run. A replica asked for
 * a trajectory, a spectrum or a render of a finished run it does not have on disk
 * downloads the chunks once into <data>/runs/<id>.csv (written to a temporary name and
 * renamed, so a reader never sees half a file); from then on it is a local file like any
 * other (the HTTP code paths and the render cache are unchanged).
 */
#ifndef SERVER_TRAJ_DB_H
#define SERVER_TRAJ_DB_H

#include "server/store.h"

#define TRAJ_DB_CHUNK (1L << 20) /* raw bytes per chunk, about (cut at a row end) */

/* Uploads the file at path as the trajectory of run id (replacing any earlier attempt's
 * chunks). STORE_OK, STORE_FENCED (the lease is lost), STORE_NOTFOUND (no file: nothing
 * to upload), STORE_EIO. *bytes (may be NULL) gets the compressed size. */
int traj_db_upload(store *st, const char *id, long long token, const char *path, double *bytes);

/* Makes sure path (the run's local trajectory file) exists: when it does not and the store
 * holds chunks for run id, downloads them into it. STORE_OK when the file is there after,
 * STORE_NOTFOUND when neither is, STORE_EIO. */
int traj_db_fetch(store *st, const char *id, const char *path);

#endif
