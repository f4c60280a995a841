/* api/design.c - design and statics requests: JSON -> sim definitions; the design answer.
 *
 * The contract is api/design.schema.json (docs/model.md §14 the prose, docs/api.md the
 * keys). The tables below hold the request's own keys (kind, environment, gas, mass,
 * operation, sizing, payload_curve, stress, aerostat, the tether's elements, sweep); the
 * hull, aero (with its fins), wind and tether material rows are api/fields_sim.c's, the
 * same rows (and bounds) as in a scenario; the engine is api/fields.c. Which root and
 * operation keys a request accepts depends on its kind (design or statics): one table of
 * them, a mask per kind. Targets start from the sim default constructors and the defaults
 * below (req_defaults). The statics answer is api/design_statics.c.
 */
#include "api/design.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/design_in.h"
#include "api/fields_sim.h"
#include "sim/consts.h"

static const char *const kind_names[] = {"design", "statics"};
const char *const api_design_confluence_names[2] = {"given", "wind_independent"};
static const char *const mode_names[] = {"fixed_height", "fixed_length"};

/* ---- the tables ---- */

static const api_row gas_rows[] = {
    API_NUM("density_stp_kg_m3", req, design.gas_density_stp_kg_m3, API_LO_OPEN | API_HI_OPEN, 0,
            1.29, 0, "kg/m^3"),
    API_NUM("purity", req, design.gas_purity, API_LO_OPEN, 0, 1, 0, "-"),
    API_NUM("superheat_K", req, design.gas_superheat_K, 0, -100, 100, 0, "K"),
    API_NUM("ballonet_fraction", req, design.ballonet_fraction, API_HI_OPEN, 0, 1, 0, "-"),
};
static const api_table gas_table = API_TABLE(gas_rows);

static const api_row mass_rows[] = {
    API_NUM("envelope_fixed_kg", req, design.envelope_fixed_mass_kg, 0, 0, 1e7, 0, "kg"),
    API_NUM("envelope_areal_kg_m2", req, design.envelope_areal_mass_kg_m2, 0, 0, 100, 0, "kg/m^2"),
};
static const api_table mass_table = API_TABLE(mass_rows);

static const api_row sizing_rows[] = {
    API_NUM("payload_kg", req, payload_kg, API_REQ, 0, 1e7, 0, "kg")};
static const api_table sizing_table = API_TABLE(sizing_rows);

static const api_row curve_rows[] = {
    API_NUM("from_m", req, curve_from, 0, 0, 20000, 0, "m"),
    API_NUM("to_m", req, curve_to, 0, 0, 20000, 0, "m"),
    API_NUM("step_m", req, curve_step, API_LO_OPEN, 0, 20000, 0, "m"),
};
static const api_table curve_table = API_TABLE(curve_rows);

static const api_row stress_rows[] = {
    API_NUM("internal_pressure_Pa", req, design.internal_pressure_Pa, 0, 0, 1e5, 0, "Pa"),
    API_NUM("design_wind_m_s", req, design.design_wind_m_s, 0, 0, 100, 0, "m/s"),
    API_DEG("design_alpha_deg", req, design.design_alpha_rad, 0, -90, 90, 0),
    API_NUM("safety_factor", req, design.safety_factor, 0, 1, 100, 0, "-"),
    API_NUM("fabric_thickness_m", req, design.fabric_thickness_m, 0, 0, 0.1, 0, "m"),
};
static const api_table stress_table = API_TABLE(stress_rows);

static const api_row aerostat_rows[] = {
    API_NUM("mass_kg", req, mass_kg, 0, 0, 1e8, 0, "kg"),
    API_NUM("envelope_areal_mass_kg_m2", req, areal_kg_m2, 0, 0, 100, 0, "kg/m^2"),
    API_NUM("payload_kg", req, payload_add_kg, 0, 0, 1e8, 0, "kg"),
    API_NUM("payload_fraction", req, payload_fraction, API_HI_OPEN, 0, 1, 0, "-"),
    API_NUM("buoyancy_N", req, buoyancy_N, 0, 0, 1e9, 0, "N"),
    API_NUM("x_cg_m", req, x_cg_m, 0, -1000, 1000, 0, "m"),
    API_ENUM("confluence", req, confluence_mode, 0, api_design_confluence_names, 2, NULL),
    API_NUM("confluence_x_m", req, conf_x, 0, -1000, 1000, 0, "m"),
    API_NUM("confluence_z_m", req, conf_z, 0, -1000, 1000, 0, "m"),
    API_DEG("design_alpha_deg", req, design_alpha, 0, -30, 30, 0),
    API_DEG("alpha_min_deg", req, alpha_min, API_HI_OPEN, -180, 180, 0),
    API_DEG("alpha_max_deg", req, alpha_max, API_LO_OPEN, -180, 180, 0),
};
static const api_table aerostat_table = API_TABLE(aerostat_rows);

/* the tether: api/fields_sim.c's material rows but E, rho and the damping, and elements */
static const api_row tether_rows[] = {
    API_INTR("elements", API_T_INT, req, elements, 0, 1, API_DESIGN_MAX_ELEMENTS, 0),
};
static const unsigned char tether_mask[API_MAT_N] = {[API_MAT_DIAMETER] = API_IN,
                                                     [API_MAT_AXIAL_STIFFNESS] = API_IN,
                                                     [API_MAT_MASS_PER_LENGTH] = API_IN,
                                                     [API_MAT_CD_NORMAL] = API_IN,
                                                     [API_MAT_CD_TANGENTIAL] = API_IN};
static const api_table tether_table = {.rows = tether_rows,
                                       .n = 1,
                                       .base = &api_material_table,
                                       .base_off = offsetof(req, tether),
                                       .base_mask = tether_mask};

static void speed(void *user, const cJSON *it, const char *p, int i) {
  static const api_row f = {.key = "", .type = API_T_NUM, .lo = 0, .hi = 100, .unit = "m/s"};
  api_fields_value(((void **)user)[0], &f, it, p, &((req *)((void **)user)[1])->speeds[i]);
}
static void speeds(api_errors *e, const cJSON *arr, const char *ptr, void *target) {
  void *user[2] = {e, target};
  int n = api_fields_array(e, arr, ptr, 1, API_DESIGN_MAX_SPEEDS, "speeds (m/s)", speed, user);
  if (n >= 0) ((req *)target)->n_speeds = n;
}

enum { W_SPEEDS, W_FROM, W_TO, W_STEP, W_PROF, W_N };
static const api_row sweep_rows[W_N] = {
    API_HANDLER("speeds_m_s", 0, speeds),
    API_NUM("from_m_s", req, sw_from, 0, 0, 100, 0, "m/s"),
    API_NUM("to_m_s", req, sw_to, 0, 0, 100, 0, "m/s"),
    API_NUM("step_m_s", req, sw_step, API_LO_OPEN, 0, 100, 0, "m/s"),
    API_BOOL("profiles", req, profiles, 0, 0),
};
static const api_table sweep_table = API_TABLE(sweep_rows);

/* the statics' mean wind: api/fields_sim.c's rows but the direction */
static const unsigned char wind_mask[API_WIND_N] = {API_IN, API_IN, API_IN, API_IN, API_IN, 0};
static const api_table wind_table = {.base = &api_wind_table, .base_mask = wind_mask};

/* The root, environment and operation keys of both kinds; a mask per kind below. */
enum { EN_ALT, EN_DT, EN_G, EN_WIND, EN_N };
static const api_row env_rows[EN_N] = {
    API_NUM("site_altitude_m", req, design.atmosphere.site_altitude_m, 0, -500, 8000, 0, "m"),
    API_NUM("temperature_offset_K", req, design.atmosphere.temperature_offset_K, 0, -60, 60, 0,
            "K"),
    API_NUM("gravity_m_s2", req, design.gravity_m_s2, API_LO_OPEN | API_HI_OPEN, 0, 30, 0, "m/s^2"),
    API_CHILD("wind", 0, req, wind, wind_table),
};
static const api_table env_all = API_TABLE(env_rows);

enum { O_H, O_FL, O_KT, O_MT, O_MODE, O_LEN, O_N };
static const api_row op_rows[O_N] = {
    API_NUM("height_m", req, op_height, 0, 0, 20000, 0, "m"),
    API_NUM("free_lift_fraction", req, design.free_lift_fraction, API_HI_OPEN, 0, 1, 0, "-"),
    API_NUM("tether_length_factor", req, design.tether_length_factor, 0, 0, 10, 0, "-"),
    API_NUM("tether_mass_per_length_kg_m", req, design.tether_mass_per_length_kg_m, 0, 0, 1000, 0,
            "kg/m"),
    API_ENUM("mode", req, mode, 0, mode_names, 2, NULL),
    API_NUM("length_m", req, op_length, API_LO_OPEN, 0, 1e5, 0, "m"),
};
static const api_table op_all = API_TABLE(op_rows);

enum {
  R_KIND,
  R_NAME,
  R_DESC,
  R_ENV,
  R_HULL,
  R_GAS,
  R_MASS,
  R_OP,
  R_SIZING,
  R_CURVE,
  R_STRESS,
  R_AERO,
  R_AEROSTAT,
  R_TETHER,
  R_SWEEP,
  R_N
};
static const api_row root_rows[R_N] = {
    {.key = "kind",
     .type = API_T_STR,
     .flags = API_REQ,
     .unit = "",
     .off = offsetof(req, kind),
     .size = sizeof(((req *)0)->kind)},
    {.key = "name", .type = API_T_STR, .unit = "", .off = offsetof(req, name), .size = 96},
    API_STRF("description", 0, 4097),
    API_SUB("environment", 0),
    API_CHILD("hull", 0, req, hull, api_hull_table),
    API_CHILD_SAME("gas", 0, gas_table),
    API_CHILD_SAME("mass", 0, mass_table),
    API_SUB("operation", 0),
    API_CHILD_SAME("sizing", 0, sizing_table),
    API_CHILD_SAME("payload_curve", 0, curve_table),
    API_CHILD_SAME("stress", 0, stress_table),
    API_CHILD("aero", 0, req, aero, api_aero_table),
    API_CHILD_SAME("aerostat", 0, aerostat_table),
    API_CHILD_SAME("tether", 0, tether_table),
    API_SUB("sweep", 0),
};
static const api_table root_all = API_TABLE(root_rows);

/* per kind: the root, environment and operation keys it takes */
static const unsigned char root_mask[2][R_N] = {{1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0},
                                                {1, 1, 1, 1, 1, 1, 0, 1, 0, 0, 0, 1, 1, 1, 1}};
static const unsigned char env_mask[2][EN_N] = {{1, 1, 1, 0}, {1, 1, 1, 1}};
static const unsigned char op_mask[2][O_N] = {{1, 1, 1, 1, 0, 0}, {1, 0, 0, 0, 1, 1}};
static const api_table root_table[2] = {{.base = &root_all, .base_mask = root_mask[0]},
                                        {.base = &root_all, .base_mask = root_mask[1]}};
static const api_table env_table[2] = {{.base = &env_all, .base_mask = env_mask[0]},
                                       {.base = &env_all, .base_mask = env_mask[1]}};
static const api_table op_table[2] = {{.base = &op_all, .base_mask = op_mask[0]},
                                      {.base = &op_all, .base_mask = op_mask[1]}};

/* ---- request parsing ---- */

static void req_defaults(req *r) {
  memset(r, 0, sizeof *r);
  r->design = sim_default_design_def();
  r->hull = sim_default_hull_def();
  r->hull.shape = SIM_HULL_ELLIPSE_PARABOLA;
  r->aero = sim_default_aero_def();
  r->aero.model = SIM_AERO_JONES_DELAURIER;
  r->aero.x_ac_m = NAN;
  r->wind = sim_default_wind_def();
  r->wind.speed_m_s = 10.0;
  r->payload_kg = NAN;
  r->curve_from = r->curve_to = r->curve_step = NAN;
  r->mass_kg = r->areal_kg_m2 = r->buoyancy_N = r->x_cg_m = NAN;
  r->conf_x = r->conf_z = NAN;
  r->design_alpha = 2.5 * SIM_DEG;
  r->alpha_min = -30.0 * SIM_DEG;
  r->alpha_max = 30.0 * SIM_DEG;
  r->tether = sim_default_material_def();
  r->elements = 50;
  r->op_height = 1000.0;
  r->op_length = NAN;
  r->sw_from = 0.0;
  r->sw_to = 30.0;
  r->sw_step = 5.0;
  r->profiles = 1;
}

void api_design_parse(const char *text, size_t len, req *r, int kind, api_errors *e) {
  e->n = 0;
  e->truncated = 0;
  req_defaults(r);
  cJSON *root = api_fields_parse_json(text, len, e);
  const cJSON *rf[R_N], *f[API_FOUND_MAX];
  if (!root || api_fields_object(e, root, "", &root_table[kind], r, rf) != 0) {
    cJSON_Delete(root);
    return;
  }
  if (rf[R_KIND] && strcmp(r->kind, kind_names[kind]) != 0)
    api_errors_add(e, "/kind", "must be \"%s\" for this request; got \"%.20s\"", kind_names[kind],
                   r->kind);
  if (rf[R_ENV]) api_fields_object(e, rf[R_ENV], "/environment", &env_table[kind], r, f);
  if (rf[R_OP]) api_fields_object(e, rf[R_OP], "/operation", &op_table[kind], r, f);
  if (rf[R_SWEEP] && api_fields_object(e, rf[R_SWEEP], "/sweep", &sweep_table, r, f) == 0 &&
      f[W_SPEEDS] && (f[W_FROM] || f[W_TO] || f[W_STEP]))
    api_errors_add(e, "/sweep", "give either speeds_m_s or from_m_s/to_m_s/step_m_s, not both");
  cJSON_Delete(root);
}

int api_design_build_hull(const req *r, sim_hull *h, api_errors *e) {
  sim_error err;
  if (sim_hull_build(&r->hull, h, &err) != 0) {
    char p[PTR_MAX];
    const char *w = strncmp(err.where, "hull ", 5) == 0 ? err.where + 5 : "";
    if (strcmp(w, "points") == 0 || strncmp(w, "points/", 7) == 0)
      api_pointer_key(p, "/hull", "points");
    else
      api_pointer_key(p, "/hull", w[0] ? w : "shape");
    api_errors_add(e, p, "%s", err.message);
    return -1;
  }
  return 0;
}

/* ---- results ---- */

cJSON *api_design_emit(cJSON *o, const api_out *rows, size_t n, const void *src) {
  for (size_t i = 0; i < n; i++) {
    const char *p = (const char *)src + rows[i].off;
    if (rows[i].is_bool) {
      int b;
      memcpy(&b, p, sizeof b);
      cJSON_AddBoolToObject(o, rows[i].key, b);
      continue;
    }
    double v;
    memcpy(&v, p, sizeof v);
    cJSON_AddNumberToObject(o, rows[i].key, rows[i].div != 0.0 ? v / rows[i].div : v);
  }
  return o;
}

static const api_out hull_rows_out[] = {
    OUT(sim_hull, volume_m3),   OUT(sim_hull, surface_m2), OUT(sim_hull, x_cb_m),
    OUT(sim_hull, ref_area_m2), OUT(sim_hull, fineness),   OUT(sim_hull, prismatic),
    OUT(sim_hull, x_h_m),       OUT(sim_hull, I1_m2),      OUT(sim_hull, I3_m3),
    OUT(sim_hull, J1_m2),       OUT(sim_hull, J2_m3),      OUT(sim_hull, k1),
    OUT(sim_hull, k3),          OUT(sim_hull, k_rot)};
static const api_out air_rows_out[] = {
    OUT(sim_design_air, altitude_m),    OUT(sim_design_air, temperature_K),
    OUT(sim_design_air, pressure_Pa),   OUT(sim_design_air, rho_air_kg_m3),
    OUT(sim_design_air, rho_gas_kg_m3), OUT(sim_design_air, lift_kg_m3)};
static const api_out lift_rows_out[] = {
    OUT(sim_design_lift, height_m),       OUT(sim_design_lift, volume_m3),
    OUT(sim_design_lift, gas_volume_m3),  OUT(sim_design_lift, gross_lift_kg),
    OUT(sim_design_lift, free_lift_kg),   OUT(sim_design_lift, envelope_mass_kg),
    OUT(sim_design_lift, tether_mass_kg), OUT(sim_design_lift, payload_kg)};

cJSON *api_design_hull_json(const sim_hull *h) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "shape", sim_hull_shape_names[h->def.shape]);
  cJSON_AddNumberToObject(o, "length_m", h->length_m);
  cJSON_AddNumberToObject(o, "diameter_m", 2 * h->max_radius_m);
  return EMIT(o, hull_rows_out, h);
}

int api_design_json(const char *text, size_t len, cJSON **result, api_errors *errs) {
  api_errors local;
  if (!errs) errs = &local;
  if (result) *result = NULL;
  req *r = malloc(sizeof *r);
  if (!r) {
    errs->n = 0;
    api_errors_add(errs, "", "out of memory");
    return -1;
  }
  api_design_parse(text, len, r, DESIGN_KIND, errs);
  sim_design_def *d = &r->design;
  d->height_m = r->op_height;
  sim_hull *h = malloc(sizeof *h);
  cJSON *out = NULL;
  sim_error err;
  if (!h) goto fail;
  if (errs->n > 0) goto fail;
  if (sim_design_check(d, &err) != 0) {
    char p[PTR_MAX];
    snprintf(p, sizeof p, "/%s", err.where);
    api_errors_add(errs, p, "%s", err.message);
    goto fail;
  }
  if (api_design_build_hull(r, h, errs) != 0) goto fail;
  sim_design_lift lift;
  int sized = 0;
  if (isfinite(r->payload_kg)) {
    sim_hull_def sd;
    if (sim_design_size(d, &r->hull, r->payload_kg, &sd, h, &lift, &err) != 0) {
      api_errors_add(errs, "/sizing/payload_kg", "%s", err.message);
      goto fail;
    }
    sized = 1;
  } else {
    sim_design_payload(d, h, d->height_m, &lift);
  }
  out = cJSON_CreateObject();
  cJSON_AddStringToObject(out, "kind", "design_result");
  if (r->name[0]) cJSON_AddStringToObject(out, "name", r->name);
  cJSON_AddBoolToObject(out, "sized", sized);
  cJSON_AddItemToObject(out, "hull", api_design_hull_json(h));
  double alt = d->atmosphere.site_altitude_m + d->height_m;
  cJSON_AddNumberToObject(out, "line_of_sight_m",
                          sim_design_line_of_sight(alt, SIM_EARTH_RADIUS_M));
  cJSON_AddItemToObject(out, "air", EMIT(cJSON_CreateObject(), air_rows_out, &lift.air));
  cJSON_AddItemToObject(out, "lift", EMIT(cJSON_CreateObject(), lift_rows_out, &lift));
  double from = isfinite(r->curve_from) ? r->curve_from : 0.0;
  double to = isfinite(r->curve_to) ? r->curve_to : fmax(2.0 * d->height_m, 100.0);
  double step = isfinite(r->curve_step) ? r->curve_step : (to - from) / 20.0;
  if (to + d->atmosphere.site_altitude_m > SIM_ISA_CEILING_M)
    to = SIM_ISA_CEILING_M - d->atmosphere.site_altitude_m;
  cJSON *curve = cJSON_AddArrayToObject(out, "payload_curve");
  for (int i = 0; i < API_DESIGN_MAX_CURVE && step > 0.0 && from + i * step <= to + 1e-9; i++) {
    sim_design_lift l;
    double hh = from + i * step;
    sim_design_payload(d, h, hh, &l);
    cJSON *pt = cJSON_CreateObject();
    cJSON_AddNumberToObject(pt, "height_m", hh);
    cJSON_AddNumberToObject(
        pt, "line_of_sight_m",
        sim_design_line_of_sight(d->atmosphere.site_altitude_m + hh, SIM_EARTH_RADIUS_M));
    cJSON_AddNumberToObject(pt, "gross_lift_kg", l.gross_lift_kg);
    cJSON_AddNumberToObject(pt, "payload_kg", l.payload_kg);
    cJSON_AddItemToArray(curve, pt);
  }
  sim_design_stress st;
  sim_design_stresses(d, 2 * h->max_radius_m, h->volume_m3, &lift.air, &st);
  cJSON *so = cJSON_AddObjectToObject(out, "stress");
  cJSON_AddNumberToObject(so, "q_Pa", st.q_Pa);
  cJSON_AddNumberToObject(so, "p_equator_Pa", st.p_equator_Pa);
  cJSON_AddNumberToObject(so, "pressure_N_m", st.n_pressure_N_m);
  cJSON_AddNumberToObject(so, "buoyancy_N_m", st.n_buoyancy_N_m);
  cJSON_AddNumberToObject(so, "bending_N_m", st.n_bending_N_m);
  cJSON_AddNumberToObject(so, "aerodynamic_N_m", st.n_aero_N_m);
  cJSON_AddNumberToObject(so, "total_N_m", st.n_total_N_m);
  cJSON_AddNumberToObject(so, "safety_factor", d->safety_factor);
  cJSON_AddNumberToObject(so, "required_strength_N_m", st.n_required_N_m);
  if (d->fabric_thickness_m > 0.0) {
    cJSON_AddNumberToObject(so, "total_stress_Pa", st.sigma_total_Pa);
    cJSON_AddNumberToObject(so, "required_stress_Pa", st.sigma_required_Pa);
  }
  free(h);
  free(r);
  if (result)
    *result = out;
  else
    cJSON_Delete(out);
  return 0;
fail:
  if (!h) api_errors_add(errs, "", "out of memory");
  free(h);
  free(r);
  return -1;
}
