/* api/trajectory.h - the trajectory formats, shared by the CLI and the server: their
 * writers and their one reader.
 *
 * TWO FORMATS, ONE READER
 * - Text CSV (the CLI's trajectory.csv, and every run file written before the binary
 *   format): header "t_s,<channel>,<channel>,..." (channel names from sim_channels; the
 *   unit of each is in the summary), then rows with every number printed as its shortest
 *   round-trip text (api/numtext.h; files written before that have "%.17g"), so a value
 *   read back is bit-identical to the one simulated.
 * - Binary (the service's run files since format 1, written during the run: no text
 *   formatting in the step loop): a self-describing header, then fixed-size rows of
 *   little-endian IEEE 754 doubles, row-major:
 *     bytes 0..7   magic "\x89ATRJ\r\n\x1a" (never the start of a CSV; a text-mode
 *                  transfer that mangles line ends breaks it visibly, as PNG's does)
 *     8..11        format version (1), little-endian uint32
 *     12..15       ncol: columns per row, t_s included (uint32)
 *     16..19       header bytes H, a multiple of 8 (uint32): the first row starts at H
 *     20..23       0 (reserved)
 *     24..         ncol pairs of NUL-terminated strings: name, unit ("t_s", "s" first),
 *                  then zero padding to H
 *     H + 8 ncol i row i: t_s, then the channels (8-byte doubles each)
 *   Rows of one size make the file's row count its size, a row's offset arithmetic (a time
 *   window is a binary search on t, no index) and a partial last row (a worker still
 *   writing, or killed) a short tail that is ignored, as a partial CSV line is.
 * The format is detected by the first 8 bytes, so old data directories and old PostgreSQL
 * chunks (text) stay readable beside new ones.
 *
 * The reader (every reader of a trajectory in the tree goes through it: the server's
 * trajectory route, the renderer's recorded path, spectra, reports, `aerotether render
 * --from DIR`) reads the header once, then complete rows one at a time. A CSV row is split
 * into its column texts (kept, so the exact digits can be re-emitted) and a value is
 * converted only when asked for; a binary row keeps its doubles and formats a column's
 * text (api_traj_format) only when asked for (so a CSV or NDJSON export of a binary file is
 * byte for byte what the text writer would have written for the same doubles). A partial
 * last line or row (a worker is still writing it) ends the rows. It keeps the latest three
 * rows, so a caller that reads one row too far (past a time cut-off) can step back once and
 * still see the two rows before.
 */
#ifndef API_TRAJECTORY_H
#define API_TRAJECTORY_H

#include <stdio.h>

#include "sim/run.h"

/* The text CSV writer (the CLI). Each returns 0, or -1 on a write error. */
int api_traj_write_header(FILE *f, const sim_channels *ch);
int api_traj_write_row(FILE *f, double t_s, const double *row, int n);

/* The binary writer (the service's run files; see above). Each returns 0, or -1 on a write
 * error. A row is n + 1 doubles (t_s first): one fwrite on a little-endian machine. */
int api_traj_bin_write_header(FILE *f, const sim_channels *ch);
int api_traj_bin_write_row(FILE *f, double t_s, const double *row, int n);
/* Bytes of a binary file's header and of one row for n channels (t_s not counted in n). */
long api_traj_bin_header_bytes(const sim_channels *ch);
long api_traj_bin_row_bytes(int n);

/* The layout of the file at path: 1 binary (*header_bytes, *row_bytes set), 0 text CSV (or
 * no file, or too short to tell), -1 a binary file this version cannot read. */
int api_traj_bin_layout(const char *path, long long *header_bytes, long long *row_bytes);

/* The byte order of the binary format, whatever the machine's: the 8 little-endian bytes of
 * v into p, and the double of 8 little-endian bytes. A little-endian machine writes and reads
 * rows with one fwrite/fread; a big-endian one goes through these for every value. */
void api_traj_le_double(double v, unsigned char *p);
double api_traj_double_le(const unsigned char *p);

/* The time (the first double) of a binary row's bytes. */
double api_traj_bin_time(const unsigned char *row);

/* The text of v into buf (at least API_TRAJ_TEXT_MAX bytes); its length. The CSV writer's
 * and every export's number format: the shortest text strtod reads back as v bit for bit
 * (api_numtext: every finite double, subnormals and -0 included; "nan", "inf" as %.17g). */
#define API_TRAJ_TEXT_MAX 32
int api_traj_format(double v, char *buf);

typedef struct api_traj_reader api_traj_reader;

enum { API_TRAJ_OK = 0, API_TRAJ_ENOFILE = 1, API_TRAJ_ENOMEM = -1 };

/* Opens path (either format) and reads its header. API_TRAJ_ENOFILE when the file or its
 * complete header is not there (yet), or it is not a trajectory. */
int api_traj_open(const char *path, api_traj_reader **out);
void api_traj_close(api_traj_reader *r);

/* Columns: their count (time included) and names ("t_s" first); -1 when not found. */
int api_traj_ncol(const api_traj_reader *r);
const char *const *api_traj_names(const api_traj_reader *r);
int api_traj_find(const api_traj_reader *r, const char *name);
/* 1 for a binary file, 0 for text CSV. */
int api_traj_is_binary(const api_traj_reader *r);
/* Column units (ncol; "s" first) of a binary file; NULL for text CSV (no units in it). */
const char *const *api_traj_units(const api_traj_reader *r);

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
/* Text and value of column col of the row `age` rows before the latest (0 = latest); ""
 * and NaN when there is no such row or column. The text of a binary row is formatted on
 * the first ask (hence the non-const reader). */
const char *api_traj_text(api_traj_reader *r, int age, int col);
double api_traj_value(const api_traj_reader *r, int age, int col);

/* The column texts of the row `age` rows before the latest (ncol pointers). */
const char *const *api_traj_tokens(api_traj_reader *r, int age);
/* The text of that row as in the file, or as the CSV writer would have written it (no
 * newline) into *buf (grown as needed, *cap its size); its length in *len. 0, or -1 when
 * out of memory or no such row. */
int api_traj_row_text(api_traj_reader *r, int age, char **buf, size_t *cap, size_t *len);

/* A row kept apart from the reader (server/traj.c's min/max decimation keeps the rows of
 * the extremes of a bucket): a copy of a text row's columns or of a binary row's doubles. */
typedef struct api_traj_row api_traj_row;
/* The row `age` rows before the latest, owned by the reader (NULL: no such row); valid
 * until the next api_traj_next or api_traj_seek_time. */
api_traj_row *api_traj_at(api_traj_reader *r, int age);
api_traj_row *api_traj_row_new(const api_traj_reader *r); /* NULL: no memory */
void api_traj_row_free(api_traj_row *x);
/* Copies src (a row of the same reader) into dst; 0, or -1 when out of memory. */
int api_traj_row_copy(api_traj_row *dst, const api_traj_row *src);
/* A column's text (the file's digits, or api_traj_format of a binary row's double) and value. */
const char *api_traj_row_col(api_traj_row *x, int col);
double api_traj_row_value(const api_traj_row *x, int col);
/* Splits a row's text in place into exactly ncol column texts; 0, or -1 on another count. */
int api_traj_split(char *line, char **tok, int ncol);

/* Time of the first row of the file at path (either format): 1 found, 0 no row yet, -1
 * error. */
int api_traj_first_time(const char *path, double *t_s);

/* Time of the last complete row of the file at path: 1 found, 0 no row yet (or no
 * file), -1 error. Reads only the file's tail. */
int api_traj_last_time(const char *path, double *t_s);

#endif
