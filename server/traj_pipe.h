/* server/traj_pipe.h - the CLI's trajectory writer: binary rows during the run, CSV text
 * formatted off the step loop.
 *
 * `aerotether run` writes DIR/trajectory.csv, text. Formatting a row there costs far more
 * than the step that made it (~100 us for 167 values against ~13 us a step of the LAR
 * example), so the sample hook only copies the row's doubles into a bounded ring (no text,
 * no I/O), and one writer thread takes them out in order, formats them (api_traj_write_row:
 * the shortest round-trip text, the same bytes the service's CSV export gives) and writes
 * the file. On two cores the run's wall time is the larger of the two, not their sum.
 * A full ring makes the hook wait (memory stays bounded: TRAJ_PIPE_RING_BYTES); a write
 * error makes it fail the run. traj_pipe_finish writes what is left, so a run that fails or
 * is cancelled leaves every row it sampled, as the text writer did. */
#ifndef SERVER_TRAJ_PIPE_H
#define SERVER_TRAJ_PIPE_H

#include <stdio.h>

#include "sim/run.h"

/* Bytes of rows the ring holds (at least 2 rows). */
#define TRAJ_PIPE_RING_BYTES (4 << 20)

typedef struct traj_pipe traj_pipe;

/* A pipe writing to f (kept open; the caller closes it after traj_pipe_finish). NULL when
 * out of memory. */
traj_pipe *traj_pipe_new(FILE *f);
/* The CSV header, the ring for ch->n channels and the writer thread; 0, or -1 (write
 * error, no memory, no thread). Once, before the first row. */
int traj_pipe_header(traj_pipe *p, const sim_channels *ch);
/* Queues one row (t_s, then n channel values; n as in the header): 0, or -1 once the
 * writer has failed (the run should stop). Waits while the ring is full. */
int traj_pipe_row(traj_pipe *p, double t_s, const double *row, int n);
/* Writes the rows still queued, stops the thread and frees p: 0, or -1 when a write failed
 * (at any time). Flushes f. */
int traj_pipe_finish(traj_pipe *p);

#endif
