/* api/scenario.h - the scenario JSON contract: parse and validate into sim definitions.
 *
 * The JSON format (api/scenario.schema.json is the source of truth; docs/api.md the
 * prose) uses SI units in key names (length_m, direction_deg, ...), degrees only at
 * this edge. Parsing starts from the sim default constructors and overwrites only the
 * keys present, so every default lives in one place. Validation collects every error,
 * each with its JSON pointer (RFC 6901), the bound and the unit; unknown keys, wrong
 * types, non-finite numbers and out-of-range values are all rejected.
 */
#ifndef API_SCENARIO_H
#define API_SCENARIO_H

#include <stddef.h>

#include "api/fields.h"
#include "api/safety.h"
#include "sim/control.h"
#include "sim/run.h"
#include "sim/statics.h"
#include "sim/system.h"

#define API_MAX_POINTS    1024
#define API_MAX_LINES     1024
#define API_MAX_NODES     20000   /* total nodes per scenario (limit) */
#define API_MAX_STEPS     2.0e8   /* duration_s / dt_s per scenario (limit) */
#define API_MAX_MATERIALS 256     /* named materials per scenario (limit) */
#define API_MAX_SERIES    1000000 /* samples of a measured wind series (limit) */

typedef enum {
  API_INITIAL_STATIC_EQUILIBRIUM, /* relax to static equilibrium in the steady wind first */
  API_INITIAL_AS_GIVEN,           /* start from the given positions at rest */
  API_INITIAL_COUNT
} api_initial;
extern const char *const api_initial_names[API_INITIAL_COUNT];

/* What a point stands for ("role" in the JSON; informational except is_aerostat). */
typedef enum {
  API_ROLE_NONE,     /* no role given */
  API_ROLE_AEROSTAT, /* the lifting body (sets sim_point_def.is_aerostat) */
  API_ROLE_RECEIVER, /* the suspended payload, e.g. the LAR receiver */
  API_ROLE_ANCHOR,   /* a ground anchor or winch */
  API_ROLE_NODE,     /* a plain junction */
  API_ROLE_COUNT
} api_role;
extern const char *const api_role_names[API_ROLE_COUNT]; /* "" for API_ROLE_NONE */

typedef struct api_scenario {
  char name[96];                       /* scenario name (free text, optional) */
  unsigned long long seed;             /* random seed for stochastic inputs */
  char hash[72];                       /* "sha256:<hex>" of the scenario's bytes as parsed
                                          (api/provenance.h), for provenance */
  sim_system_def system;               /* points and lines point into this scenario's arrays */
  sim_point_def *points;               /* owned (system.n_points) */
  sim_line_def *lines;                 /* owned (system.n_lines) */
  api_role *roles;                     /* owned, role of each point (system.n_points) */
  struct sim_rigid_def **rigid_defs;   /* owned, n_rigid_defs entries: the streamlined body of
                                          point i (points[i].rigid points here) or NULL */
  struct sim_coef_table **coef_tables; /* owned, n_rigid_defs entries: the measured
                                          coefficient table of point i's body ("coefficients";
                                          rigid_defs[i]->coef_table points here) or NULL; only
                                          points with a table have one (~50 KB each) */
  int n_rigid_defs;
  sim_gust_event_def *gusts; /* owned, system.wind.gusts points here (system.wind.n_gusts) */
  double *series;            /* owned: t, u, v, w of the wind series, system.wind.series
                                points here (4 x system.wind.series.n) */
  sim_event_def *events;     /* owned, system.events points here (system.n_events) */
  api_safety_limits safety;  /* "safety": the thresholds of the result's safety block */
  int has_control;           /* 1 when "control" is present */
  sim_control_def control;   /* winches, controller, target, moves (sim/control.h); line and
                                point indices resolved */
  sim_run_config run;        /* duration, dt, output interval, integrator */
  api_initial initial;
  int trajectory; /* simulation.trajectory: 1 (the default) the run stores its trajectory; 0
                     it keeps only its summary (statistics, metrics): batches of many runs */
  sim_relax_config relax;
  long total_nodes;   /* nodes the model will have (attachment nodes included) */
  double total_steps; /* duration_s / dt_s */
} api_scenario;

/* Parses and validates text (len bytes, need not be NUL-terminated). On success
 * returns 0 and *out (free with api_scenario_free). On failure returns -1, *out is
 * NULL and errs holds every problem found. Never crashes on any input. */
int api_scenario_parse(const char *text, size_t len, api_scenario **out, api_errors *errs);
void api_scenario_free(api_scenario *s);

/* Introspection of the field table that drives the parser (for tests and docs). */
typedef enum {
  API_FIELD_NUMBER,  /* finite double */
  API_FIELD_INTEGER, /* integral number */
  API_FIELD_BOOLEAN,
  API_FIELD_STRING, /* free text or a name */
  API_FIELD_ENUM,   /* one of a fixed set of strings */
  API_FIELD_OBJECT, /* nested object, array or a value with its own rules */
  API_FIELD_TYPE_COUNT
} api_field_type;

typedef struct api_field_info {
  const char *object; /* JSON pointer pattern of the enclosing object, "" for the top level;
                         a '*' segment stands for any array index or material name (the
                         body of point N is "/points/N/body" with '*' for N) */
  const char *key;    /* member name, e.g. "diameter_m" */
  api_field_type type;
  double min, max;                  /* bounds of numbers and integers (unit of the key) */
  int min_exclusive, max_exclusive; /* 1 when the bound itself is outside */
  int required;                     /* 1 when the key must be present */
  int has_default;                  /* 1 when default_value is the documented default */
  double default_value;             /* in the JSON unit (degrees for direction_deg) */
  const char *default_string;       /* documented default of a string or enum, or NULL */
  const char *unit;                 /* unit symbol, "-" for dimensionless, "" for non-numbers */
} api_field_info;

/* Number of fields in the table; api_scenario_field fills *out for 0 <= i < count and
 * returns 0 (-1 when i is out of range). */
int api_scenario_field_count(void);
int api_scenario_field(int i, api_field_info *out);

#endif
