/* api/scenario.c - scenario JSON -> sim definitions, every bad field reported: the entry
 * point, the root and "simulation" tables, the order of the sections, the whole-scenario
 * limits and the field introspection.
 *
 * The contract is api/scenario.schema.json (docs/api.md the prose); the tables that drive
 * the parser are next to the code of their JSON section (api/scenario_in.h lists the
 * files), the rows shared with the design request are api/fields_sim.c's and the engine
 * that walks them is api/fields.c. Sections are parsed in an order that lets the later
 * ones use the earlier: environment (gravity enters the net buoyancy of the points),
 * materials, points, lines (their ends name points), simulation, control (names points
 * and lines). Targets start from the sim default constructors, so a missing key keeps the
 * sim default; a table's default column documents it (checked against the schema and the
 * constructors by the tests). No globals; cJSON_GetErrorPtr is never used.
 */
#include "api/scenario.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "api/provenance.h"
#include "api/scenario_in.h"
#include "sim/integrate.h"

const char *const api_initial_names[API_INITIAL_COUNT] = {"static_equilibrium", "as_given"};
const char *const api_role_names[API_ROLE_COUNT] = {"", "aerostat", "receiver", "anchor", "node"};

_Static_assert(sizeof(api_initial) == sizeof(int), "enums are stored as int");

#define DESC_MAX 4096               /* longest description (characters) */
#define SEED_MAX 9007199254740991.0 /* 2^53 - 1: every integer up to it is exact */

enum {
  R_NAME,
  R_DESC,
  R_SEED,
  R_ENV,
  R_MATS,
  R_POINTS,
  R_LINES,
  R_SIM,
  R_CTRL,
  R_EVENTS,
  R_SAFETY,
  R_N
};
static const api_row root_rows[R_N] = {
    {.key = "name",
     .type = API_T_STR,
     .sdef = "",
     .unit = "",
     .off = offsetof(api_scenario, name),
     .size = sizeof(((api_scenario *)0)->name)},
    API_STRF("description", 0, DESC_MAX + 1),
    API_INTR("seed", API_T_U64, api_scenario, seed, API_HAS_DEF, 0, SEED_MAX, 0),
    API_SUB("environment", 0),
    API_SUB("materials", 0),
    API_SUB("points", API_REQ),
    API_SUB("lines", API_REQ),
    API_SUB("simulation", 0),
    API_SUB("control", 0),
    API_SUB("events", 0),
    API_SUB("safety", 0),
};
static const api_table root_table = API_TABLE(root_rows);

/* "safety": the thresholds of the result's safety block (api/safety.h) */
static const api_row safety_rows[] = {
    API_NUM("fos_warn", api_safety_limits, fos_warn, API_HAS_DEF, 0, 100, 2, "-"),
    /* absent: the run never fails on its factor of safety */
    API_NUM("fos_fail", api_safety_limits, fos_fail, API_LO_OPEN, 0, 100, 0, "-"),
    API_NUM("clearance_m", api_safety_limits, clearance_m, API_HAS_DEF, -1e4, 1e5, 0, "m"),
    API_NUM("saturation_fraction", api_safety_limits, saturation_fraction, API_HAS_DEF, 0, 1, 0.05,
            "-"),
    API_NUM("pressure_height_margin_m", api_safety_limits, pressure_height_margin_m, API_HAS_DEF,
            -1e5, 1e5, 0, "m"),
};
static const api_table safety_table = API_TABLE(safety_rows);

typedef struct sim_in {
  sim_run_config run;
  sim_relax_config relax;
  int initial;
  int trajectory;
} sim_in;

enum { S_DUR, S_DT, S_OUT, S_INTEG, S_INIT, S_CHECK, S_TOL, S_ITER, S_STATS, S_TRAJ, S_N };
static const api_row sim_rows[S_N] = {
    API_NUM("duration_s", sim_in, run.duration_s, API_HAS_DEF | API_LO_OPEN, 0, 1e6, 100, "s"),
    /* a number or "auto" (the default, handled before the walk: api_scenario_parse) */
    API_NUM("dt_s", sim_in, run.dt_s, API_LO_OPEN, 0, 1, 0, "s"),
    API_NUM("output_dt_s", sim_in, run.output_dt_s, API_HAS_DEF, 0, 1e4, 0.1, "s"),
    {.key = "integrator",
     .type = API_T_INTEGRATOR,
     .sdef = "rk4",
     .unit = "",
     .off = offsetof(sim_in, run.integrator)},
    API_ENUM("initial", sim_in, initial, 0, api_initial_names, API_INITIAL_COUNT,
             "static_equilibrium"),
    API_INTR("check_every", API_T_INT, sim_in, run.check_every, API_HAS_DEF, 1, 1e6, 100),
    API_NUM("statics_tolerance", sim_in, relax.tol_rel, API_HAS_DEF | API_LO_OPEN, 0, 1e-2, 1e-9,
            "-"),
    API_INTR("statics_max_iterations", API_T_LONG, sim_in, relax.max_iter, API_HAS_DEF, 1, 1e8,
             2e6),
    /* absent: sim_run's default, the end of the turbulence ramp (issue 16) */
    API_NUM("stats_start_s", sim_in, run.stats_start_s, 0, 0, 1e6, 0, "s"),
    API_BOOL("trajectory", sim_in, trajectory, API_HAS_DEF, 1),
};
static const api_table sim_table = API_TABLE(sim_rows);

/* ---- introspection ---- */

typedef struct group {
  const char *object; /* pointer pattern of the object */
  const api_table *table;
} group;

static const group groups[] = {
    {"", &root_table},
    {"/environment", &scn_env_table},
    {"/environment/wind", &scn_wind_table},
    {"/environment/wind/turbulence", &scn_turbulence_table},
    {"/environment/wind/gusts/*", &scn_gust_table},
    {"/environment/wind/series", &scn_series_table},
    {"/materials/*", &scn_material_table},
    {"/points/*", &scn_point_table},
    {"/points/*/body", &scn_body_table},
    {"/points/*/body/hull", &api_hull_table},
    {"/points/*/body/aero", &scn_aero_table},
    {"/points/*/body/fins/*", &api_fin_table},
    {"/points/*/body/coefficients", &scn_coef_table},
    {"/points/*/body/attachments/*", &scn_attach_table},
    {"/points/*/body/ballonet", &scn_ballonet_table},
    {"/points/*/body/gas", &scn_gas_table},
    {"/lines/*", &scn_line_table},
    {"/lines/*/material", &scn_material_table},
    {"/simulation", &sim_table},
    {"/control", &scn_control_table},
    {"/control/gains", &scn_gain_table},
    {"/control/winches/*", &scn_winch_table},
    {"/control/target", &scn_target_table},
    {"/control/moves/*", &scn_move_table},
    {"/control/moves/*/target", &scn_target_table},
    {"/events/*", &scn_event_table},
    {"/safety", &safety_table},
};
#define N_GROUPS ((int)(sizeof groups / sizeof groups[0]))

/* The i-th row that is in its table (masked rows skipped), with its group and index. */
static const api_row *nth_row(int i, int *g_out, int *k_out) {
  for (int g = 0; g < N_GROUPS; g++) {
    const int n = api_table_size(groups[g].table);
    for (int k = 0; k < n; k++) {
      size_t off;
      const api_row *r = api_table_row(groups[g].table, k, &off);
      if (!r) continue;
      if (i-- == 0) {
        *g_out = g;
        *k_out = k;
        return r;
      }
    }
  }
  return NULL;
}

int api_scenario_field_count(void) {
  int n = 0;
  for (int g = 0; g < N_GROUPS; g++) {
    const int m = api_table_size(groups[g].table);
    for (int k = 0; k < m; k++) {
      size_t off;
      n += api_table_row(groups[g].table, k, &off) != NULL;
    }
  }
  return n;
}

int api_scenario_field(int i, api_field_info *out) {
  int g, k;
  const api_row *f = i >= 0 && out ? nth_row(i, &g, &k) : NULL;
  if (!f) return -1;
  memset(out, 0, sizeof *out);
  out->object = groups[g].object;
  out->key = f->key;
  switch (f->type) {
  case API_T_NUM:
    out->type = API_FIELD_NUMBER;
    break;
  case API_T_INT:
  case API_T_LONG:
  case API_T_U64:
    out->type = API_FIELD_INTEGER;
    break;
  case API_T_BOOL:
    out->type = API_FIELD_BOOLEAN;
    break;
  case API_T_STR:
  case API_T_NAME:
    out->type = API_FIELD_STRING;
    break;
  case API_T_ENUM:
  case API_T_INTEGRATOR:
    out->type = API_FIELD_ENUM;
    break;
  case API_T_OBJECT:
    out->type = API_FIELD_OBJECT;
    break;
  }
  out->min = f->lo;
  out->max = f->hi;
  out->min_exclusive = (f->flags & API_LO_OPEN) != 0;
  out->max_exclusive = (f->flags & API_HI_OPEN) != 0;
  out->required = api_table_required(groups[g].table, k);
  out->has_default = (f->flags & API_HAS_DEF) != 0;
  out->default_value = f->def;
  out->default_string = f->sdef;
  out->unit = f->unit;
  return 0;
}

/* ---- the entry points ---- */

void api_scenario_free(api_scenario *s) {
  if (!s) return;
  free(s->points);
  free(s->lines);
  free(s->roles);
  for (int i = 0; i < s->n_rigid_defs; i++) {
    free(s->rigid_defs[i]);
    free(s->coef_tables[i]);
  }
  free(s->rigid_defs);
  free(s->coef_tables);
  free(s->gusts);
  free(s->series);
  free(s->events);
  free(s);
}

/* Limits and whole-scenario checks. */
static void check_limits(api_scenario *s, int points_ok, api_errors *errs) {
  long nodes = s->system.n_points, n_free = 0;
  for (int i = 0; i < s->system.n_points; i++) {
    n_free += s->points[i].kind == SIM_POINT_FREE;
    if (s->points[i].rigid) nodes += s->points[i].rigid->n_attach; /* attachment nodes */
  }
  for (int i = 0; i < s->system.n_lines; i++) {
    nodes += s->lines[i].n_elements - 1;
    n_free += s->lines[i].n_elements - 1;
  }
  s->total_nodes = nodes;
  if (nodes > API_MAX_NODES)
    api_errors_add(errs, "/lines",
                   "the scenario has %ld nodes (points + elements - 1 per line); the limit is %d",
                   nodes, API_MAX_NODES);
  if (points_ok && n_free < 1)
    api_errors_add(errs, "/points",
                   "nothing is free to move: add a free point or a line with elements >= 2");
  s->total_steps = s->run.duration_s / s->run.dt_s;
  if (s->total_steps > API_MAX_STEPS) {
    char a[48], b[48];
    api_fmt_num(a, sizeof a, s->total_steps);
    api_fmt_num(b, sizeof b, API_MAX_STEPS);
    api_errors_add(errs, "/simulation",
                   "too many steps: duration_s / dt_s = %s; the limit is %s steps", a, b);
  }
  if (s->run.output_dt_s != 0.0 && s->run.output_dt_s < s->run.dt_s) {
    char a[48], b[48];
    api_fmt_num(a, sizeof a, s->run.output_dt_s);
    api_fmt_num(b, sizeof b, s->run.dt_s);
    api_errors_add(errs, "/simulation",
                   "output_dt_s (%s s) must be 0 (every step) or >= dt_s (%s s)", a, b);
  }
}

int api_scenario_parse(const char *text, size_t len, api_scenario **out, api_errors *errs) {
  api_errors local;
  if (!errs) errs = &local;
  errs->n = 0;
  errs->truncated = 0;
  if (out) *out = NULL;
  cJSON *root = api_fields_parse_json(text, len, errs);
  if (!root) return -1;

  scn_ctx c = {errs, SIM_ISA_G0_M_S2};
  api_scenario *s = calloc(1, sizeof *s);
  scn_material *mats = NULL;
  if (!s) {
    api_errors_add(errs, "", "out of memory");
    cJSON_Delete(root);
    return -1;
  }
  s->system = sim_default_system_def();
  s->run = sim_default_run_config();
  s->relax = sim_default_relax_config();
  s->initial = API_INITIAL_STATIC_EQUILIBRIUM;
  s->trajectory = 1;
  s->safety = api_safety_default_limits();
  api_scenario_hash(text, len, s->hash); /* provenance: the bytes as given */

  const cJSON *rf[R_N];
  if (api_fields_object(errs, root, "", &root_table, s, rf) != 0) goto done;

  /* environment first: gravity enters the net buoyancy of the points */
  if (rf[R_ENV]) scn_environment(&c, rf[R_ENV], s);
  s->system.seed = s->seed; /* every random draw of the run */
  c.g = s->system.gravity_m_s2;

  int n_mats = 0;
  mats = scn_materials(&c, rf[R_MATS], &n_mats);
  const int points_ok = rf[R_POINTS] ? scn_points(&c, rf[R_POINTS], s) : 0;
  if (rf[R_LINES]) scn_lines(&c, rf[R_LINES], s, points_ok, mats, n_mats);
  /* simulation.dt_s: a number, or "auto" (the default: sim_run_config.dt_auto, issue 15) */
  s->run.dt_auto = 1;
  if (rf[R_SIM]) {
    cJSON *so = cJSON_GetObjectItemCaseSensitive(root, "simulation");
    cJSON *dtj = cJSON_GetObjectItemCaseSensitive(so, "dt_s");
    if (dtj && cJSON_IsString(dtj)) {
      if (strcmp(dtj->valuestring, "auto") != 0)
        api_errors_add(errs, "/simulation/dt_s",
                       "must be a number (s) in (0, 1] or \"auto\", not \"%.40s\"",
                       dtj->valuestring);
      cJSON_DeleteItemFromObjectCaseSensitive(so, "dt_s");
    } else if (dtj) {
      s->run.dt_auto = 0;
    }
  }
  if (rf[R_SIM]) {
    sim_in si = {s->run, s->relax, (int)s->initial, s->trajectory};
    const cJSON *sf[S_N];
    api_fields_object(errs, rf[R_SIM], "/simulation", &sim_table, &si, sf);
    s->run = si.run;
    s->relax = si.relax;
    s->initial = (api_initial)si.initial;
    s->trajectory = si.trajectory;
  }
  if (rf[R_CTRL]) scn_control(&c, rf[R_CTRL], s, points_ok);
  if (s->has_control) s->run.period_s = s->control.control_dt_s; /* the automatic step divides it */
  if (rf[R_EVENTS]) scn_events(&c, rf[R_EVENTS], s);
  if (rf[R_SAFETY]) {
    const cJSON *sf[8];
    api_fields_object(errs, rf[R_SAFETY], "/safety", &safety_table, &s->safety, sf);
  }
  check_limits(s, points_ok, errs);

done:
  free(mats);
  cJSON_Delete(root);
  if (errs->n > 0 || errs->truncated) {
    api_scenario_free(s);
    return -1;
  }
  if (out)
    *out = s;
  else
    api_scenario_free(s);
  return 0;
}
