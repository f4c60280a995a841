/* api/trajectory.h - the trajectory CSV format, shared by the CLI and the server: its
 * writer and its one reader.
 *
 * Header: "t_s,<channel>,<channel>,..." (channel names from sim_channels; the unit
 * of each is in the summary). Rows: every number printed with "%.17g" so a value
 * read back is bit-identical to the one simulated.
 *
 * The reader (every reader of a trajectory in the tree goes through it: the server's
 * trajectory route, the renderer's recorded path, `aerotether render --from DIR`)
 * reads the header once, then complete rows one at a time: a row is split into its
 * column texts (kept, so the exact digits can be re-emitted) and a value is converted
 * only when asked for. A partial last line (a worker is still writing it) ends the
 * rows. It keeps the latest three rows, so a caller that reads one row too far (past a
 * time cut-off) can step back once and still see the two rows before.
 */
#ifndef API_TRAJECTORY_H
#define API_TRAJECTORY_H

#include <stdio.h>

#include "sim/run.h"

/* Each returns 0, or -1 on a write error. */
int api_traj_write_header(FILE *f, const sim_channels *ch);
int api_traj_write_row(FILE *f, double t_s, const double *row, int n);

typedef struct api_traj_reader api_traj_reader;

enum { API_TRAJ_OK = 0, API_TRAJ_ENOFILE = 1, API_TRAJ_ENOMEM = -1 };

/* Opens path and reads its header. API_TRAJ_ENOFILE when the file or its complete
 * header is not there (yet). */
int api_traj_open(const char *path, api_traj_reader **out);
void api_traj_close(api_traj_reader *r);

/* Columns: their count (time included) and names ("t_s" first); -1 when not found. */
int api_traj_ncol(const api_traj_reader *r);
const char *const *api_traj_names(const api_traj_reader *r);
int api_traj_find(const api_traj_reader *r, const char *name);

/* Reads the next complete row: 1, 0 at the end (or a row still being written), -1 on a
 * malformed row (wrong column count; it is skipped, the next call goes on) or no memory. */
int api_traj_next(api_traj_reader *r);
/* Moves to a row at or before the first row with t >= t_s (s), through the file's time
 * index (api/traj_index.h, built or extended as needed), so that a window late in a long
 * file is not read from the start; api_traj_next then reads on from there (the rows kept
 * before are forgotten). Nothing happens for t_s = -inf. 0, or -1 on an I/O error (the
 * reader is then at an unknown row: close it). */
int api_traj_seek_time(api_traj_reader *r, double t_s);
/* Forgets the latest row (once after each api_traj_next): the row before is latest again. */
void api_traj_back(api_traj_reader *r);
/* Rows available back from the latest (0, 1, 2 or 3). */
int api_traj_rows(const api_traj_reader *r);
/* Text and value of column col of the row `age` rows before the latest (0 = latest). */
const char *api_traj_text(const api_traj_reader *r, int age, int col);
double api_traj_value(const api_traj_reader *r, int age, int col);

/* The column texts of the row `age` rows before the latest (ncol pointers). */
const char *const *api_traj_tokens(const api_traj_reader *r, int age);
/* The text of that row as in the file (no newline) into *buf (grown as needed, *cap its
 * size); its length in *len. 0, or -1 when out of memory or no such row. */
int api_traj_row_text(const api_traj_reader *r, int age, char **buf, size_t *cap, size_t *len);
/* Splits a row's text in place into exactly ncol column texts; 0, or -1 on another count. */
int api_traj_split(char *line, char **tok, int ncol);

/* Time of the first row of the file at path: 1 found, 0 no row yet, -1 error. */
int api_traj_first_time(const char *path, double *t_s);

/* Time of the last complete row of the file at path: 1 found, 0 no row yet (or no
 * file), -1 error. Reads only the file's tail. */
int api_traj_last_time(const char *path, double *t_s);

#endif
