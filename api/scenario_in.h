/* api/scenario_in.h - inside the scenario parser (api/scenario*.c), not a public header.
 *
 * api/scenario.c is the entry point (the root and simulation tables, the order of the
 * sections, the limits, the field introspection); each JSON section has its file and its
 * tables: scenario_wind.c (environment, wind, turbulence, gusts, series), scenario_lines.c
 * (materials, lines), scenario_body.c (points and their bodies), scenario_coef.c (a
 * streamlined body's measured coefficients), scenario_control.c (control). The rows of the
 * sim structs the design request shares are api/fields_sim.c's; the engine is api/fields.c.
 * Adding a key: a row in its section's table (and its enum index when code reads it), the
 * schema (api/scenario.schema.json), docs/api.md; the table-vs-schema test checks the pair.
 */
#ifndef API_SCENARIO_IN_H
#define API_SCENARIO_IN_H

#include <cjson/cJSON.h>

#include "api/fields.h"
#include "api/fields_sim.h"
#include "api/scenario.h"
#include "sim/rigid.h"

#define PTR_MAX API_POINTER_MAX

/* what every section parser gets */
typedef struct scn_ctx {
  api_errors *errs;
  double g; /* gravity for net buoyancy (m/s^2) */
} scn_ctx;

/* a named material of /materials */
typedef struct scn_material {
  const char *name; /* the key, owned by the cJSON tree */
  sim_material_def m;
} scn_material;

/* ---- scenario_wind.c ---- */
/* "/environment" into s->system (wind, turbulence, gusts, series included) */
void scn_environment(scn_ctx *c, const cJSON *obj, api_scenario *s);
extern const api_table scn_env_table, scn_wind_table, scn_turbulence_table, scn_gust_table,
    scn_series_table;

/* ---- scenario_lines.c ---- */
/* "/materials" into a new array (*n entries; NULL when none) */
scn_material *scn_materials(scn_ctx *c, const cJSON *obj, int *n);
/* "/lines" into s->lines; points_ok: the points parsed (the line ends can be resolved) */
void scn_lines(scn_ctx *c, const cJSON *arr, api_scenario *s, int points_ok,
               const scn_material *mats, int n_mats);
/* a material object at ptr into *out */
void scn_material_object(scn_ctx *c, const cJSON *obj, const char *ptr, sim_material_def *out);
/* index of the point named name, or -1 */
int scn_find_point(const api_scenario *s, const char *name);
/* the point names (mats NULL) or the material names, ", "-separated, "(none)" if none */
void scn_list_names(char *buf, size_t len, const api_scenario *s, const scn_material *mats,
                    int n_mats);
extern const api_table scn_material_table, scn_line_table;

/* ---- scenario_body.c ---- */
/* "/points" into s->points, s->roles, s->rigid_defs, s->coef_tables; returns 1 when the
 * array itself is usable (the lines may look up point names) */
int scn_points(scn_ctx *c, const cJSON *arr, api_scenario *s);
/* an array [x, y, z] of a position (m) at ptr into pos */
void scn_position(scn_ctx *c, const cJSON *arr, const char *ptr, double pos[3]);
extern const api_table scn_point_table, scn_body_table, scn_aero_table, scn_attach_table,
    scn_ballonet_table, scn_gas_table;

/* ---- scenario_coef.c ---- */
/* "coefficients" of a streamlined body at ptr into t (sim_coef_table, sim/rigid.h) */
void scn_coefficients(scn_ctx *c, const cJSON *obj, const char *ptr, sim_coef_table *t);
extern const api_table scn_coef_table;

/* ---- scenario_events.c ---- */
/* "/events" (scheduled breaks) into s->events; after the lines and the simulation */
void scn_events(scn_ctx *c, const cJSON *arr, api_scenario *s);
extern const api_table scn_event_table;

/* ---- scenario_control.c ---- */
/* "/control" into s->control, s->has_control */
void scn_control(scn_ctx *c, const cJSON *obj, api_scenario *s, int points_ok);
extern const api_table scn_control_table, scn_gain_table, scn_winch_table, scn_target_table,
    scn_move_table;

#endif
