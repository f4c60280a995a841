/* api/batch.h - batches: parameter sweeps, Monte Carlo over seeds, derivative-free search.
 *
 * DESIGN
 * A batch definition (api/batch.schema.json, docs/api.md) names a base scenario (inline or
 * an example), fixed overrides, and one of: a sweep (axes = JSON pointers into the scenario
 * with value lists or ranges, combined as a grid or zipped), a Monte Carlo (N seeds derived
 * from a base seed, optionally N per sweep cell), or a search (Nelder-Mead with restarts over
 * bounded pointers, common random numbers: every candidate runs on the same K seeds).
 *
 * Runs are numbered 0, 1, ... A sweep/Monte Carlo batch knows every run at parse time:
 * run = cell * realisations + r, cells in row-major order of the axes (last axis fastest;
 * zipped axes share one index). A search knows its runs as results come in: candidate c
 * has runs c*K .. c*K+K-1; the planner replays the whole search from the results so far
 * (api_batch_plan), so the state of a batch is only its definition and its runs' results:
 * a service that restarts replays and carries on, with no search state to store.
 *
 * Parsing validates the definition and every scenario it can generate before anything
 * runs (each axis value alone, then every cell; for a search the bounds' corners), with
 * errors naming the batch pointer of the axis and the scenario pointer. The product of
 * the axes is checked against the run limit before anything is expanded.
 *
 * Everything here is pure (no I/O, no threads) except api_batch_parse's example loading,
 * which reads <examples_dir>/<name>.json.
 */
#ifndef API_BATCH_H
#define API_BATCH_H

#include <cjson/cJSON.h>

#include "api/scenario.h"

#define API_BATCH_MAX_AXES      8
#define API_BATCH_MAX_PARAMS    8
#define API_BATCH_MAX_METRICS   48
#define API_BATCH_MAX_CONSTR    8
#define API_BATCH_NAME_MAX      96
#define API_BATCH_DEFAULT_LIMIT 10000 /* runs per batch unless configured */
#define API_BATCH_MAX_LIMIT     1000000

typedef enum { API_BATCH_SWEEP, API_BATCH_MONTE_CARLO, API_BATCH_SEARCH } api_batch_kind;
extern const char *const api_batch_kind_names[3];

typedef struct api_batch_axis {
  char name[API_BATCH_NAME_MAX];     /* column name (default: the pointer) */
  char pointer[API_POINTER_MAX];     /* where the value goes in the scenario */
  char def_pointer[API_POINTER_MAX]; /* this axis in the batch definition, "/sweep/axes/i" */
  int n;                             /* number of values */
  cJSON *values;                     /* array of n values (owned) */
} api_batch_axis;

typedef struct api_batch_param {
  char name[API_BATCH_NAME_MAX];
  char pointer[API_POINTER_MAX];
  double min, max; /* bounds, in the unit of the scenario key */
  double initial;  /* start point (default: the middle) */
} api_batch_param;

typedef struct api_batch_constraint {
  char metric[API_BATCH_NAME_MAX];
  int upper; /* 1: metric <= limit; 0: metric >= limit */
  double limit;
} api_batch_constraint;

typedef struct api_batch {
  char name[API_BATCH_NAME_MAX];
  api_batch_kind kind;
  int has_sweep, has_mc;
  cJSON *base; /* the base scenario with the overrides applied (owned) */
  /* sweep */
  int zip; /* 1: axes zipped (equal lengths), 0: full grid */
  int n_axes;
  api_batch_axis axes[API_BATCH_MAX_AXES];
  int n_cells; /* grid product or zipped length; 1 without a sweep */
  /* Monte Carlo, and the seeds of a search */
  int realisations;             /* runs per cell (1 without Monte Carlo) / K of a search */
  unsigned long long base_seed; /* seeds derive from it (api_batch_seed) */
  /* search */
  int n_params;
  api_batch_param params[API_BATCH_MAX_PARAMS];
  char objective[API_BATCH_NAME_MAX];
  int maximise;
  int n_constraints;
  api_batch_constraint constraints[API_BATCH_MAX_CONSTR];
  int budget_runs;     /* at most this many runs */
  double initial_step; /* simplex edge, fraction of each parameter's range */
  double tolerance;    /* simplex size (fraction of the range) that ends a descent */
  /* table */
  int n_metrics;
  char metrics[API_BATCH_MAX_METRICS][API_BATCH_NAME_MAX];
  int n_runs; /* sweep/MC: every run; search: the budget */
} api_batch;

/* Parses and validates a batch definition. examples_dir holds <name>.json for a base given
 * as {"example": name} (NULL: examples refused). max_runs is the service's (or CLI's) limit
 * on runs per batch; the definition may ask for fewer. 0 and *out, or -1 with errs. */
int api_batch_parse(const char *text, size_t len, const char *examples_dir, int max_runs,
                    api_batch **out, api_errors *errs);
/* The same; validate 0 skips the scenarios' validation (a stored batch that passed it). */
int api_batch_parse_ex(const char *text, size_t len, const char *examples_dir, int max_runs,
                       int validate, api_batch **out, api_errors *errs);
void api_batch_free(api_batch *b);

/* The seed of realisation r: splitmix64 of base_seed and r, kept to 49 bits (below 1e15, so
 * that JSON printing with 15 digits carries it exactly). The same for every cell of a sweep and
 * every candidate of a search. */
unsigned long long api_batch_seed(unsigned long long base_seed, int r);

/* Sets the value at an RFC 6901 pointer (the last member is added when missing; array
 * indices must exist). Takes ownership of value. 0, or -1 with a reason in why. */
int api_json_pointer_set(cJSON *doc, const char *pointer, cJSON *value, char *why, size_t n);
/* The value at a pointer, or NULL. */
cJSON *api_json_pointer_get(const cJSON *doc, const char *pointer);

/* The outcome of one run, as the executor (CLI threads or the service's workers) keeps it. */
typedef enum {
  API_BATCH_PENDING,
  API_BATCH_RUNNING,
  API_BATCH_SUCCEEDED,
  API_BATCH_FAILED,
  API_BATCH_CANCELLED
} api_batch_state;
extern const char *const api_batch_state_names[5];

typedef struct api_batch_result {
  api_batch_state state;
  char run_id[40];      /* the service's run id ("" in the CLI) */
  const cJSON *summary; /* the run's summary when succeeded (borrowed), else NULL */
  double wall_s;        /* the run's wall time (s), 0 if unknown */
} api_batch_result;

/* The search's candidate points and best so far (api_batch_plan fills it). */
typedef struct api_batch_plan_info {
  int planned;      /* runs whose scenarios are known (<= n_runs) */
  int finished;     /* 1: nothing more will be planned */
  int converged;    /* search: ended because restarts stopped improving */
  int restarts;     /* search: descents begun after the first */
  int best;         /* search: best feasible candidate, -1 if none yet */
  double best_f;    /* its objective (as given, not negated) */
  int n_candidates; /* search: candidates planned */
  double *x;        /* search: n_candidates x n_params points (owned, api_batch_plan_clear) */
  double *f;        /* search: objective of each complete candidate (NAN if not yet) */
  int *feasible;    /* search: 1 when every constraint held */
} api_batch_plan_info;

/* Which runs are known given the results of runs 0..n_res-1 (the others pending). For a
 * sweep/Monte Carlo every run; for a search the replay of Nelder-Mead. 0, or -1 (ENOMEM). */
int api_batch_plan(const api_batch *b, const api_batch_result *res, int n_res,
                   api_batch_plan_info *plan);
void api_batch_plan_clear(api_batch_plan_info *plan);

/* The scenario of run i (i < plan->planned): a new JSON document (caller frees). *seed gets
 * the seed written at /seed for Monte Carlo and search runs (else the base's). */
cJSON *api_batch_scenario(const api_batch *b, const api_batch_plan_info *plan, int i,
                          unsigned long long *seed);

/* A metric of a run summary by name: a member of that exact name (a table row's metrics
 * object), a dotted path ("control.E_max_m",
 * "channels.receiver.z.std": keys may contain dots, the longest matching key wins), a JSON
 * pointer ("/control/E_max_m"), or "tension_max.LINE" (the larger of LINE.tension_a's and
 * LINE.tension_b's max). 0 and *v, or -1 when absent or not a number. */
int api_batch_metric(const cJSON *summary, const char *name, double *v);

/* The table: {"batch", "kind", "columns", "rows": [{"run", "run_id", "state", "cell",
 * "realisation", "axes": {name: value}, "seed", "metrics": {name: number|null}}]}. */
cJSON *api_batch_table(const api_batch *b, const api_batch_plan_info *plan,
                       const api_batch_result *res, int n_res);
/* The same as CSV (header row, then one row per run; numbers as their shortest
 * round-trip text, api/numtext.h). Caller frees. */
char *api_batch_table_csv(const api_batch *b, const api_batch_plan_info *plan,
                          const api_batch_result *res, int n_res);
/* Monte Carlo statistics per cell and metric: n, mean, std, min, max, p5, p50, p95, p99 and
 * the empirical CDF; for a search the best point, its metrics and the history. */
cJSON *api_batch_stats(const api_batch *b, const api_batch_plan_info *plan,
                       const api_batch_result *res, int n_res);

/* Percentile p (0..100) of sorted values v[0..n-1], linear between order statistics
 * (Hyndman-Fan type 7). */
double api_batch_percentile(const double *v, int n, double p);

/* A metric over cells for a chart: the mean over realisations of each cell (NAN when no
 * run of the cell succeeded) and, when lo/hi are given, the p5 and p95 over realisations.
 * out/lo/hi have b->n_cells entries. */
void api_batch_cell_values(const api_batch *b, const api_batch_result *res, int n_res,
                           const char *metric, double *out, double *lo, double *hi);

/* A JSON number item, null when v is not finite. */
cJSON *api_batch_number(double v);
/* j as JSON text whose numbers parse back to exactly the same doubles (cJSON's printing
 * alone may drop the last bit: it keeps 15 digits when they come back within DBL_EPSILON).
 * formatted: indented. NULL on allocation failure; free(). */
char *api_batch_print(const cJSON *j, int formatted);

/* Counts of runs by state among n_res results. */
void api_batch_counts(const api_batch_result *res, int n_res, int counts[5]);

#endif
