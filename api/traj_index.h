/* api/traj_index.h - a time index of a trajectory CSV, so that a time window does not
 * read the file from its start.
 *
 * DESIGN
 * "<csv>.idx" holds, every API_TRAJ_INDEX_EVERY rows, a row's time and the byte offset
 * where it starts. It is built on the first request that needs it (one pass over the
 * file, which that request would have read anyway) and extended, from where it stopped,
 * when the file has grown (a running run); it is written to a temporary file and renamed,
 * so readers never see half of one and concurrent builders cannot corrupt it. Because the
 * file is append-only, an index of a prefix stays right; a file written again from the
 * start (a run started again) is caught when the row at an indexed offset does not hold
 * the indexed time, and the index is rebuilt. Text lines: a header
 * "aerotether-traj-index 1 <every> <bytes scanned> <rows scanned>", then "<t> <offset>".
 */
#ifndef API_TRAJ_INDEX_H
#define API_TRAJ_INDEX_H

#define API_TRAJ_INDEX_EVERY 256 /* rows between entries */

/* The byte offset of a row start at or before the first row with t >= t_s (s), the rows
 * starting at data0 (the offset after the header). data0 when nothing is known; -1 on an
 * I/O error. */
long long api_traj_index_find(const char *csv_path, long long data0, double t_s);

/* Removes the index of csv_path (a run's file is deleted or written again). */
void api_traj_index_remove(const char *csv_path);

#endif
