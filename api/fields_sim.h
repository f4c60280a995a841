/* api/fields_sim.h - the rows of the sim definitions both JSON contracts share: hull
 * (sim/hull.h), aerodynamics and fins (sim/aero.h), the mean wind profile (sim/wind.h) and
 * the line material (sim/system.h). One row, one bound per sim field: the scenario
 * (api/scenario*.c) and the design/statics requests (api/design.c) take these tables as the
 * base of theirs, whole or through a mask (api/fields.h). The documented defaults of the rows
 * are the sim constructors' values (tests/test_api_fields.c checks them).
 */
#ifndef API_FIELDS_SIM_H
#define API_FIELDS_SIM_H

#include "api/fields.h"
#include "sim/aero.h"
#include "sim/hull.h"
#include "sim/system.h"
#include "sim/wind.h"

/* A line material as the JSON gives it: the sim definition plus the two keys that are
 * converted (E -> EA, rho -> mass per length). m is first: a sim_material_def target takes
 * every row but youngs_modulus_Pa and density_kg_m3. */
typedef struct api_material_in {
  sim_material_def m;
  double youngs_Pa;     /* E (Pa), NAN when absent */
  double density_kg_m3; /* rho (kg/m^3), NAN when absent */
} api_material_in;

/* hull of a streamlined body / a design (sim_hull_def), "points" [[x_m, r_m], ...] included */
enum {
  API_HULL_SHAPE,
  API_HULL_LENGTH,
  API_HULL_DIAMETER,
  API_HULL_NOSE,
  API_HULL_MID,
  API_HULL_TAIL,
  API_HULL_ARC_RADIUS,
  API_HULL_ARC,
  API_HULL_POINTS,
  API_HULL_LIMIT,
  API_HULL_LIMIT_FRACTION,
  API_HULL_N
};
extern const api_table api_hull_table;

/* aerodynamics (sim_aero_def): the simple model's coefficients, then the Jones-DeLaurier
 * settings, then "fins" (sim_fin_def each, api_fin_table) */
enum {
  API_AERO_MODEL,
  API_AERO_LIFT_SLOPE,
  API_AERO_CD0,
  API_AERO_K_DRAG,
  API_AERO_CM0,
  API_AERO_X_AC,
  API_AERO_SECTION_LIFT_SLOPE, /* first Jones-DeLaurier row */
  API_AERO_ASPECT_FACTOR,
  API_AERO_HULL_CROSSFLOW_CD,
  API_AERO_FIN_CROSSFLOW_CD,
  API_AERO_ETA_K,
  API_AERO_ETA_F,
  API_AERO_HULL_CD0,
  API_AERO_FIN_CD0,
  API_AERO_FIN_SPAN_EFFICIENCY,
  API_AERO_FIN_STALL,
  API_AERO_FIN_STALL_WIDTH, /* last Jones-DeLaurier row */
  API_AERO_FINS,
  API_AERO_N
};
extern const api_table api_aero_table;
extern const api_table api_fin_table;
/* "fins": an array of at most SIM_AERO_MAX_FINS fin objects into a->fins, a->n_fins */
void api_fields_fins(api_errors *e, const cJSON *arr, const char *ptr, sim_aero_def *a);

/* the mean wind (sim_wind_def): profile and its parameters, direction */
enum {
  API_WIND_PROFILE,
  API_WIND_SPEED,
  API_WIND_REFERENCE_HEIGHT,
  API_WIND_EXPONENT,
  API_WIND_ROUGHNESS,
  API_WIND_DIRECTION,
  API_WIND_N
};
extern const api_table api_wind_table;

/* a line material (api_material_in) */
enum {
  API_MAT_DIAMETER,
  API_MAT_YOUNGS,
  API_MAT_AXIAL_STIFFNESS,
  API_MAT_DENSITY,
  API_MAT_MASS_PER_LENGTH,
  API_MAT_CD_NORMAL,
  API_MAT_CD_TANGENTIAL,
  API_MAT_DAMPING,
  API_MAT_BREAK,
  API_MAT_N
};
extern const api_table api_material_table;

#endif
