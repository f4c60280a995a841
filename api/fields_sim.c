/* api/fields_sim.c - the shared rows of the sim definitions (api/fields_sim.h). */
#include "api/fields_sim.h"

#include <math.h>
#include <stddef.h>

#include "sim/consts.h"

_Static_assert(offsetof(api_material_in, m) == 0, "a sim_material_def target takes the m rows");
_Static_assert(sizeof(sim_hull_shape) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(sim_hull_limit) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(sim_aero_model) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(sim_wind_profile) == sizeof(int), "enums are stored as int");

/* ---- hull ---- */

typedef struct hull_points {
  api_errors *e;
  sim_hull_def *h;
  int ok;
} hull_points;

static const api_row pair_rows[2] = {
    {.key = "", .type = API_T_NUM, .lo = 0, .hi = 1000, .unit = "m"},
    {.key = "", .type = API_T_NUM, .lo = 0, .hi = 500, .unit = "m"},
};

static void hull_point(void *user, const cJSON *it, const char *ptr, int i) {
  hull_points *hp = user;
  double xr[2] = {NAN, NAN};
  if (api_fields_vec(hp->e, it, ptr, 2, pair_rows, "a pair [x_m, r_m] (m)", xr) != 0 ||
      !isfinite(xr[0]) || !isfinite(xr[1]))
    hp->ok = 0;
  hp->h->x_m[i] = xr[0];
  hp->h->r_m[i] = xr[1];
}

/* "points": [[x_m, r_m], ...], at most SIM_HULL_MAX_POINTS (sim_hull_build checks the rest:
 * 3 or more, x from 0 and increasing) */
static void hull_points_handler(api_errors *e, const cJSON *arr, const char *ptr, void *target) {
  hull_points hp = {e, target, 1};
  int n = api_fields_array(e, arr, ptr, 0, SIM_HULL_MAX_POINTS, "[x_m, r_m] pairs (m)", hull_point,
                           &hp);
  if (n >= 0 && hp.ok) hp.h->n_points = n;
}

static const api_row hull_rows[API_HULL_N] = {
    API_ENUM("shape", sim_hull_def, shape, 0, sim_hull_shape_names, SIM_HULL_SHAPE_COUNT,
             "ellipsoid"),
    API_NUM("length_m", sim_hull_def, length_m, API_HAS_DEF | API_LO_OPEN, 0, 1000, 33.3, "m"),
    API_NUM("diameter_m", sim_hull_def, diameter_m, API_HAS_DEF | API_LO_OPEN, 0, 500, 11.1, "m"),
    API_NUM("nose_fraction", sim_hull_def, nose_fraction, API_HAS_DEF | API_LO_OPEN | API_HI_OPEN,
            0, 1, 0.3, "-"),
    API_NUM("mid_fraction", sim_hull_def, mid_fraction, API_HAS_DEF | API_HI_OPEN, 0, 1, 0.1, "-"),
    API_NUM("tail_radius_fraction", sim_hull_def, tail_radius_fraction, API_HAS_DEF | API_HI_OPEN,
            0, 1, 0, "-"),
    API_NUM("arc_radius_factor", sim_hull_def, arc_radius_factor, API_HAS_DEF | API_LO_OPEN, 0, 100,
            3, "-"),
    API_NUM("arc_fraction", sim_hull_def, arc_fraction, API_HAS_DEF | API_LO_OPEN | API_HI_OPEN, 0,
            1, 0.25, "-"),
    API_HANDLER("points", 0, hull_points_handler),
    API_ENUM("integration_limit", sim_hull_def, limit, 0, sim_hull_limit_names,
             SIM_HULL_LIMIT_COUNT, "hopkins"),
    API_NUM("limit_fraction", sim_hull_def, limit_fraction, API_HAS_DEF | API_LO_OPEN, 0, 1, 1,
            "-"),
};
const api_table api_hull_table = API_TABLE(hull_rows);

/* ---- aerodynamics and fins ---- */

/* one fin; dihedral_deg is its roll position around the hull from +y (left) toward +z (up)
 * (sim/rigid.c), of which the statics' aerodynamics (sim/aero.c) use cos^2: any angle of a
 * full turn, [-360, 360] deg, so that a fin at the bottom can be 270 or -90 in both contracts */
static const api_row fin_rows[] = {
    API_NUM("area_m2", sim_fin_def, area_m2, API_REQ | API_LO_OPEN, 0, 1e4, 0, "m^2"),
    API_NUM("span_m", sim_fin_def, span_m, API_REQ | API_LO_OPEN, 0, 1000, 0, "m"),
    API_DEG("sweep_deg", sim_fin_def, sweep_rad, API_HAS_DEF | API_LO_OPEN | API_HI_OPEN, -80, 80,
            0),
    API_DEG("dihedral_deg", sim_fin_def, dihedral_rad, API_HAS_DEF, -360, 360, 0),
    API_NUM("x_ac_m", sim_fin_def, x_ac_m, API_REQ, 0, 1000, 0, "m"),
    API_NUM("thickness_ratio", sim_fin_def, thickness_ratio, API_HAS_DEF | API_HI_OPEN, 0, 0.5,
            0.18, "-"),
};
const api_table api_fin_table = API_TABLE(fin_rows);

static void fin(void *user, const cJSON *it, const char *ptr, int i) {
  sim_aero_def *a = ((void **)user)[1];
  const cJSON *found[API_FOUND_MAX];
  a->fins[i] = sim_default_fin_def();
  api_fields_object(((void **)user)[0], it, ptr, &api_fin_table, &a->fins[i], found);
}

void api_fields_fins(api_errors *e, const cJSON *arr, const char *ptr, sim_aero_def *a) {
  void *user[2] = {e, a};
  int n = api_fields_array(e, arr, ptr, 0, SIM_AERO_MAX_FINS, "fin objects", fin, user);
  if (n >= 0) a->n_fins = n;
}

static void fins_handler(api_errors *e, const cJSON *arr, const char *ptr, void *target) {
  api_fields_fins(e, arr, ptr, target);
}

static const api_row aero_rows[API_AERO_N] = {
    API_ENUM("model", sim_aero_def, model, 0, sim_aero_model_names, SIM_AERO_MODEL_COUNT, NULL),
    API_NUM("lift_slope_per_rad", sim_aero_def, lift_slope, 0, -20, 20, 0, "1/rad"),
    API_NUM("cd0", sim_aero_def, cd0, 0, 0, 10, 0, "-"),
    API_NUM("k_drag_per_rad2", sim_aero_def, k_drag, 0, 0, 100, 0, "1/rad^2"),
    API_NUM("cm0", sim_aero_def, cm0, 0, -10, 10, 0, "-"),
    API_NUM("x_ac_m", sim_aero_def, x_ac_m, 0, -1000, 1000, 0, "m"),
    API_NUM("section_lift_slope_per_rad", sim_aero_def, section_lift_slope,
            API_HAS_DEF | API_LO_OPEN, 0, 10, SIM_AERO_NACA0018_CLA, "1/rad"),
    API_NUM("aspect_factor", sim_aero_def, aspect_factor, API_HAS_DEF | API_LO_OPEN, 0, 10, 2, "-"),
    API_NUM("hull_crossflow_cd", sim_aero_def, hull_crossflow_cd, API_HAS_DEF, 0, 10, 0.32, "-"),
    API_NUM("fin_crossflow_cd", sim_aero_def, fin_crossflow_cd, API_HAS_DEF, 0, 10, 1.2, "-"),
    API_NUM("eta_k", sim_aero_def, eta_k, 0, 0, 5, 0, "-"),
    API_NUM("eta_f", sim_aero_def, eta_f, 0, 0, 5, 0, "-"),
    API_NUM("hull_cd0", sim_aero_def, hull_cd0, 0, 0, 10, 0, "-"),
    API_NUM("fin_cd0", sim_aero_def, fin_cd0, 0, 0, 10, 0, "-"),
    API_NUM("fin_span_efficiency", sim_aero_def, fin_span_eff, API_HAS_DEF | API_LO_OPEN, 0, 1,
            SIM_AERO_FIN_SPAN_EFF, "-"),
    API_DEG("fin_stall_deg", sim_aero_def, fin_stall_rad, API_HAS_DEF | API_LO_OPEN | API_HI_OPEN,
            0, 90, SIM_AERO_FIN_STALL_DEG),
    API_DEG("fin_stall_width_deg", sim_aero_def, fin_fade_rad,
            API_HAS_DEF | API_LO_OPEN | API_HI_OPEN, 0, 90, SIM_AERO_FIN_FADE_DEG),
    API_HANDLER("fins", 0, fins_handler),
};
const api_table api_aero_table = API_TABLE(aero_rows);

/* ---- the mean wind ---- */

static const api_row wind_rows[API_WIND_N] = {
    API_ENUM("profile", sim_wind_def, profile, 0, sim_wind_profile_names, SIM_WIND_PROFILE_COUNT,
             "power"),
    API_NUM("speed_m_s", sim_wind_def, speed_m_s, API_HAS_DEF, 0, 100, 0, "m/s"),
    API_NUM("reference_height_m", sim_wind_def, reference_height_m, API_HAS_DEF | API_LO_OPEN, 0,
            5000, 500, "m"),
    API_NUM("exponent", sim_wind_def, exponent, API_HAS_DEF, 0, 1, 0.19, "-"),
    API_NUM("roughness_m", sim_wind_def, roughness_m, API_HAS_DEF | API_LO_OPEN, 0, 10, 0.03, "m"),
    API_DEG("direction_deg", sim_wind_def, direction_rad, API_HAS_DEF, -360, 360, 0),
};
const api_table api_wind_table = API_TABLE(wind_rows);

/* ---- line material ---- */

static const api_row material_rows[API_MAT_N] = {
    API_NUM("diameter_m", api_material_in, m.diameter_m, API_LO_OPEN, 0, 1, 0, "m"),
    API_NUM("youngs_modulus_Pa", api_material_in, youngs_Pa, API_LO_OPEN, 0, 1e12, 0, "Pa"),
    API_NUM("axial_stiffness_N", api_material_in, m.axial_stiffness_N, API_LO_OPEN, 0, 1e10, 0,
            "N"),
    API_NUM("density_kg_m3", api_material_in, density_kg_m3, API_LO_OPEN, 0, 20000, 0, "kg/m^3"),
    API_NUM("mass_per_length_kg_m", api_material_in, m.mass_per_length_kg_m, API_LO_OPEN, 0, 1000,
            0, "kg/m"),
    API_NUM("cd_normal", api_material_in, m.cd_normal, API_HAS_DEF, 0, 10, 1.2, "-"),
    API_NUM("cd_tangential_ratio", api_material_in, m.cd_tangential_ratio, API_HAS_DEF, 0, 1, 0.02,
            "-"),
    API_NUM("damping_ratio", api_material_in, m.damping_ratio, API_HAS_DEF, 0, 10, 0.017, "-"),
    /* absent: no strength given; such a line breaks only when it gives its own load */
    API_NUM("breaking_load_N", api_material_in, m.breaking_load_N, API_LO_OPEN, 0, 1e9, 0, "N"),
};
const api_table api_material_table = API_TABLE(material_rows);
