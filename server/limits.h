/* server/limits.h - this server's bounds on a valid scenario (beyond the scenario schema's):
 * model size, steps, the statics iteration budget, the run's output. Checked after
 * api_scenario_parse on submission, /v1/validate and the synchronous analyses; every error
 * names the field (JSON pointer), the bound and its unit. */
#ifndef SERVER_LIMITS_H
#define SERVER_LIMITS_H

#include "api/scenario.h"

typedef struct server_limits {
  long max_nodes;              /* nodes per scenario; 0 = no limit */
  double max_steps;            /* integration steps per scenario; 0 = no limit */
  long max_statics_iterations; /* bound of simulation.statics_max_iterations; 0 = none */
  double max_samples;          /* trajectory rows per run; 0 = no limit */
  double max_traj_bytes;       /* trajectory file bytes per run (B); 0 = no limit */
} server_limits;

/* Bytes a trajectory value takes in the CSV (its shortest round-trip text and a comma; 17-18
 * on the examples, 25 at most): the CLI's trajectory.csv and every CSV export, an upper
 * estimate. */
#define SERVER_BYTES_PER_VALUE 24.0
/* Bytes a value takes in the service's stored trajectory (binary rows of doubles, api/trajectory.h;
 * the header aside): the estimate of the bounds and the quota at validation time; the worker
 * counts the real bytes. */
#define SERVER_STORED_BYTES_PER_VALUE 8.0

/* Trajectory rows and values per row (time + channels) of a run of sc, computed as the
 * runner will (duration / output interval + 1; the channel count of sim_channels_create,
 * extra control channels bounded above). */
void server_output_size(const api_scenario *sc, double *rows, double *values_per_row);

/* Adds an error to errs per bound sc exceeds. Returns the number added. */
int server_limits_check(const server_limits *l, const api_scenario *sc, api_errors *errs);

#endif
