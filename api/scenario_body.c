/* api/scenario_body.c - "/points": a point (name, kind, position, mass, role) and its body,
 * a sphere (drag law, lift) or a streamlined 6-DOF body (sim/rigid.h: hull, aerodynamics,
 * fins, inertia, attitude, harness attachment points, measured coefficients). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/scenario_in.h"
#include "sim/consts.h"

_Static_assert(sizeof(sim_point_kind) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(sim_drag_model) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(api_role) == sizeof(int), "enums are stored as int");

/* Staging target of a point: the sim definition plus the JSON-only values. */
typedef struct point_in {
  sim_point_def p;
  double net_buoyancy_N; /* NAN when absent */
  int role;
  int body_type;         /* BODY_SPHERE or BODY_STREAMLINED */
  sim_rigid_def r;       /* the streamlined body */
  double trim_pitch;     /* rad, NAN when absent */
  sim_coef_table *table; /* "coefficients" (heap, only when given), or NULL */
} point_in;

enum { BODY_SPHERE, BODY_STREAMLINED, BODY_TYPE_COUNT };
static const char *const body_type_names[BODY_TYPE_COUNT] = {"sphere", "streamlined"};

/* ---- vectors ---- */

static const api_row pos_rows[3] = {
    {.key = "", .type = API_T_NUM, .lo = -1e5, .hi = 1e5, .unit = "m"},
    {.key = "", .type = API_T_NUM, .lo = -1e5, .hi = 1e5, .unit = "m"},
    {.key = "", .type = API_T_NUM, .lo = -1000, .hi = 20000, .unit = "m"},
};

static void position(api_errors *e, const cJSON *arr, const char *ptr, double pos[3]) {
  api_fields_vec(e, arr, ptr, 3, pos_rows,
                 "an array of 3 numbers [x, y, z] (m), |x|, |y| <= 1e5, z >= -1000 and <= 20000",
                 pos);
}

void scn_position(scn_ctx *c, const cJSON *arr, const char *ptr, double pos[3]) {
  position(c->errs, arr, ptr, pos);
}

/* An array of 3 numbers in [lo, hi] (unit) at ptr into v; what names the components. */
static void vec3(api_errors *e, const cJSON *arr, const char *ptr, double lo, int lo_open,
                 double hi, const char *unit, const char *what, double v[3]) {
  const api_row r = {.key = "",
                     .type = API_T_NUM,
                     .flags = lo_open ? API_LO_OPEN : 0,
                     .lo = lo,
                     .hi = hi,
                     .unit = unit};
  const api_row rows[3] = {r, r, r};
  char shape[200];
  snprintf(shape, sizeof shape, "an array of 3 numbers %s (%s), each %s %g and <= %g", what, unit,
           lo_open ? ">" : ">=", lo, hi);
  api_fields_vec(e, arr, ptr, 3, rows, shape, v);
}

#define FROM_B "[x, y, z] from the centre of buoyancy"

static void point_position(api_errors *e, const cJSON *arr, const char *ptr, void *pin) {
  position(e, arr, ptr, ((point_in *)pin)->p.pos_m);
}
static void inertia(api_errors *e, const cJSON *arr, const char *ptr, void *pin) {
  vec3(e, arr, ptr, 0, 1, 1e12, "kg m^2", "[Ixx, Iyy, Izz] about the centre of mass",
       ((point_in *)pin)->r.inertia_kg_m2);
}
static void cg(api_errors *e, const cJSON *arr, const char *ptr, void *pin) {
  vec3(e, arr, ptr, -1000, 0, 1000, "m", FROM_B, ((point_in *)pin)->r.cg_m);
}
static void attach_m(api_errors *e, const cJSON *arr, const char *ptr, void *pin) {
  vec3(e, arr, ptr, -1000, 0, 1000, "m", FROM_B, ((point_in *)pin)->r.attach_m);
}
static void attach_position(api_errors *e, const cJSON *arr, const char *ptr, void *a) {
  vec3(e, arr, ptr, -1000, 0, 1000, "m", FROM_B, ((sim_attach_def *)a)->pos_m);
}
static void fins(api_errors *e, const cJSON *arr, const char *ptr, void *pin) {
  api_fields_fins(e, arr, ptr, &((point_in *)pin)->r.aero);
}
static void coefficients(api_errors *e, const cJSON *obj, const char *ptr, void *target) {
  point_in *pin = target;
  pin->table = calloc(1, sizeof *pin->table); /* ~107 KB: only for a body that has one */
  if (!pin->table) {
    api_errors_add(e, ptr, "out of memory");
    return;
  }
  scn_ctx c = {e, 0.0};
  scn_coefficients(&c, obj, ptr, pin->table);
}
static void attachments(api_errors *e, const cJSON *arr, const char *ptr, void *pin);

/* ---- the tables ---- */

enum { P_NAME, P_KIND, P_POS, P_MASS, P_ROLE, P_BODY, P_N };
static const api_row point_rows[P_N] = {
    API_NAMEF("name", point_in, p.name, API_REQ),
    API_ENUM("kind", point_in, p.kind, 0, sim_point_kind_names, SIM_POINT_KIND_COUNT, "free"),
    API_HANDLER("position_m", API_REQ, point_position),
    API_NUM("mass_kg", point_in, p.mass_kg, API_HAS_DEF, 0, 1e7, 0, "kg"),
    API_ENUM("role", point_in, role, 0, api_role_names, API_ROLE_COUNT, NULL),
    API_SUB("body", 0),
};
const api_table scn_point_table = API_TABLE(point_rows);

/* the Jones-DeLaurier settings of api/fields_sim.c's aero rows */
static const unsigned char aero_mask[API_AERO_N] = {[API_AERO_SECTION_LIFT_SLOPE] = API_IN,
                                                    [API_AERO_ASPECT_FACTOR] = API_IN,
                                                    [API_AERO_HULL_CROSSFLOW_CD] = API_IN,
                                                    [API_AERO_FIN_CROSSFLOW_CD] = API_IN,
                                                    [API_AERO_ETA_K] = API_IN,
                                                    [API_AERO_ETA_F] = API_IN,
                                                    [API_AERO_HULL_CD0] = API_IN,
                                                    [API_AERO_FIN_CD0] = API_IN,
                                                    [API_AERO_FIN_SPAN_EFFICIENCY] = API_IN,
                                                    [API_AERO_FIN_STALL] = API_IN,
                                                    [API_AERO_FIN_STALL_WIDTH] = API_IN};
const api_table scn_aero_table = {.base = &api_aero_table, .base_mask = aero_mask};

enum {
  B_D,
  B_DRAG,
  B_CD,
  B_AREA,
  B_ADDED,
  B_LIFT,
  B_NET,
  B_SCALE,
  B_TYPE,
  B_HULL,
  B_AERO,
  B_FINS,
  B_INERTIA,
  B_CG,
  B_ATTACH,
  B_HARNESS_PTS, /* harness attachment points and drag (sim/rigid.h) */
  B_HARNESS_CDA,
  B_PSI,
  B_THETA,
  B_PHI,
  B_YAW,
  B_TRIM,
  B_AMASS,
  B_AIR,
  B_COEF,
  B_BALLONET,
  B_GAS,
  B_N
};
/* "gas" of a streamlined body (sim/gas.h) */
static void superheat_point(void *user, const cJSON *it, const char *p, int i) {
  static const api_row rows[2] = {{.type = API_T_NUM, .lo = 0, .hi = 1e7, .unit = "s"},
                                  {.type = API_T_NUM, .lo = -100, .hi = 100, .unit = "K"}};
  void **u = user;
  sim_gas_def *g = u[1];
  double v[2] = {0, 0};
  api_fields_vec(u[0], it, p, 2, rows,
                 "[t_s, K]: a time (s, 0..1e7) and a superheat (K, -100..100)", v);
  g->series_t_s[i] = v[0];
  g->series_K[i] = v[1];
  if (i > 0 && !(v[0] > g->series_t_s[i - 1]))
    api_errors_add(u[0], p, "times must increase: %g s follows %g s", v[0], g->series_t_s[i - 1]);
}
static void superheat_series(api_errors *e, const cJSON *arr, const char *ptr, void *g) {
  void *u[2] = {e, g};
  int n =
      api_fields_array(e, arr, ptr, 0, SIM_GAS_SERIES_MAX, "[t_s, K] points", superheat_point, u);
  if (n > 0) ((sim_gas_def *)g)->n_series = n;
}
static const api_row gas_rows[] = {
    API_NUM("superheat_K", sim_gas_def, superheat_K, API_HAS_DEF, -100, 100, 0, "K"),
    /* absent: the constant superheat_K */
    API_HANDLER("superheat_series", 0, superheat_series),
    API_NUM("gas_density_stp_kg_m3", sim_gas_def, gas_density_stp_kg_m3, API_HAS_DEF | API_LO_OPEN,
            0, 1.3, SIM_GAS_HELIUM_STP, "kg/m^3"),
    API_NUM("purity", sim_gas_def, purity, API_HAS_DEF | API_LO_OPEN, 0, 1, 1, "-"),
};
const api_table scn_gas_table = API_TABLE(gas_rows);
/* "ballonet" of a streamlined body (sim/ballonet.h) */
static void ballonet_extent(api_errors *e, const cJSON *arr, const char *ptr, void *b) {
  static const api_row r = {.type = API_T_NUM, .lo = 0, .hi = 1000, .unit = "m"};
  const api_row rows[2] = {r, r};
  api_fields_vec(e, arr, ptr, 2, rows,
                 "an array of 2 numbers [fore, aft], stations from the nose (m), each >= 0 and "
                 "<= 1000",
                 ((sim_ballonet_def *)b)->extent_m);
}
enum { BL_FRAC, BL_MASS, BL_GAS, BL_FREQ, BL_SPRING, BL_DAMP, BL_EXT, BL_N };
static const api_row ballonet_rows[BL_N] = {
    /* exactly one of the air volume fraction and the air mass */
    API_NUM("air_fraction", sim_ballonet_def, air_fraction, API_LO_OPEN, 0, 0.9, 0, "-"),
    API_NUM("air_mass_kg", sim_ballonet_def, air_mass_kg, API_LO_OPEN, 0, 1e6, 0, "kg"),
    API_NUM("gas_density_ratio", sim_ballonet_def, gas_density_ratio, API_HAS_DEF | API_HI_OPEN, 0,
            1, SIM_HELIUM_AIR_RATIO, "-"),
    /* at most one of the frequency and the spring; neither: k = m_s g / BM (the geometry) */
    API_NUM("frequency_hz", sim_ballonet_def, frequency_hz, API_LO_OPEN, 0, 10, 0, "Hz"),
    API_NUM("spring_N_m", sim_ballonet_def, spring_N_m, API_LO_OPEN, 0, 1e9, 0, "N/m"),
    API_NUM("damping_ratio", sim_ballonet_def, damping_ratio, API_HAS_DEF, 0, 10, 0.1, "-"),
    /* absent: the middle half of the hull; checked against the hull by sim_model_create */
    API_HANDLER("extent_m", 0, ballonet_extent),
};
const api_table scn_ballonet_table = API_TABLE(ballonet_rows);
static const api_row body_rows[B_N] = {
    API_NUM("diameter_m", point_in, p.diameter_m, API_LO_OPEN, 0, 1000, 0, "m"),
    API_ENUM("drag", point_in, p.drag, 0, sim_drag_model_names, SIM_DRAG_MODEL_COUNT,
             "sphere_reynolds"),
    API_NUM("cd", point_in, p.cd, API_HAS_DEF, 0, 10, 1, "-"),
    API_NUM("area_m2", point_in, p.drag_area_m2, API_LO_OPEN, 0, 1e6, 0, "m^2"),
    API_NUM("added_mass_kg", point_in, p.added_mass_kg, 0, 0, 1e8, 0, "kg"),
    API_NUM("lift_N", point_in, p.lift_N, API_HAS_DEF, -1e8, 1e8, 0, "N"),
    API_NUM("net_buoyancy_N", point_in, net_buoyancy_N, 0, -1e8, 1e8, 0, "N"),
    API_BOOL("lift_scales_with_density", point_in, p.lift_scales_with_density, API_HAS_DEF, 0),
    API_ENUM("type", point_in, body_type, 0, body_type_names, BODY_TYPE_COUNT, NULL),
    API_CHILD("hull", 0, point_in, r.hull, api_hull_table),
    API_CHILD("aero", 0, point_in, r.aero, scn_aero_table),
    API_HANDLER("fins", 0, fins),
    API_HANDLER("inertia_kg_m2", 0, inertia),
    API_HANDLER("cg_m", 0, cg),
    API_HANDLER("attach_m", 0, attach_m),
    API_HANDLER("attachments", 0, attachments),
    API_NUM("harness_drag_area_m2", point_in, r.harness_cda_m2, API_HAS_DEF, 0, 1e4, 0, "m^2"),
    API_DEG("psi_deg", point_in, r.euler0_rad[0], 0, -360, 360, 0),
    API_DEG("theta_deg", point_in, r.euler0_rad[1], API_HAS_DEF, -90, 90, 0),
    API_DEG("phi_deg", point_in, r.euler0_rad[2], API_HAS_DEF, -180, 180, 0),
    API_BOOL("yaw_into_wind", point_in, r.yaw_into_wind, 0, 1),
    API_DEG("trim_pitch_deg", point_in, trim_pitch, 0, -45, 45, 0),
    API_BOOL("added_mass", point_in, r.added_mass, API_HAS_DEF, 1),
    API_BOOL("aerodynamics", point_in, r.aerodynamics, API_HAS_DEF, 1),
    API_HANDLER("coefficients", 0, coefficients),
    API_CHILD("ballonet", 0, point_in, r.ballonet, scn_ballonet_table),
    API_CHILD("gas", 0, point_in, r.gas, scn_gas_table),
};
const api_table scn_body_table = API_TABLE(body_rows);
/* the sphere-only and streamlined-only keys of a body */
static const int body_sphere_keys[] = {B_D, B_DRAG, B_CD, B_AREA, B_ADDED};
static const int body_stream_keys[] = {
    B_HULL, B_AERO, B_FINS,  B_INERTIA, B_CG,   B_ATTACH,      B_PSI,         B_THETA,    B_PHI,
    B_YAW,  B_TRIM, B_AMASS, B_AIR,     B_COEF, B_HARNESS_PTS, B_HARNESS_CDA, B_BALLONET, B_GAS};

/* one harness attachment point of a streamlined body (sim_attach_def) */
enum { AT_NAME, AT_POS, AT_N };
static const api_row attach_rows[AT_N] = {
    API_NAMEF("name", sim_attach_def, name, API_REQ),
    API_HANDLER("position_m", API_REQ, attach_position),
};
const api_table scn_attach_table = API_TABLE(attach_rows);

/* ---- harness attachment points ---- */

typedef struct attach_in {
  api_errors *e;
  sim_rigid_def *r;
  const char *ptr;
} attach_in;

static void attachment(void *user, const cJSON *it, const char *p, int i) {
  attach_in *in = user;
  const cJSON *af[AT_N];
  sim_attach_def *a = &in->r->attach[i];
  memset(a, 0, sizeof *a);
  if (api_fields_object(in->e, it, p, &scn_attach_table, a, af) != 0) return;
  for (int j = 0; j < i && a->name[0]; j++)
    if (strcmp(a->name, in->r->attach[j].name) == 0) {
      char q[PTR_MAX];
      api_pointer_key(q, p, "name");
      api_errors_add(in->e, q, "duplicate attachment name \"%s\" (also %s/%d/name)", a->name,
                     in->ptr, j);
      break;
    }
}

/* "attachments": [{"name", "position_m"}, ...] of a streamlined body into r (names unique;
 * the distance from B is checked against the hull length once the hull is built). */
static void attachments(api_errors *e, const cJSON *arr, const char *ptr, void *pin) {
  attach_in in = {e, &((point_in *)pin)->r, ptr};
  int n = api_fields_array(e, arr, ptr, 0, SIM_RIGID_MAX_ATTACH, "attachment point objects",
                           attachment, &in);
  if (n >= 0) in.r->n_attach = n;
}

/* ---- a streamlined body ---- */

/* The streamlined parts of a body (sim/rigid.h) at ptr; pin->r starts from the defaults;
 * n0 is the error count before this point. */
static void parse_streamlined(scn_ctx *c, const char *ptr, const cJSON **bf, point_in *pin,
                              int n0) {
  char p[PTR_MAX];
  sim_rigid_def *r = &pin->r;
  for (size_t k = 0; k < sizeof body_sphere_keys / sizeof body_sphere_keys[0]; k++)
    if (bf[body_sphere_keys[k]])
      api_errors_add(c->errs, ptr,
                     "%s is for a sphere body; a streamlined body (type "
                     "\"streamlined\") has a hull instead",
                     body_rows[body_sphere_keys[k]].key);
  if (bf[B_GAS] && cJSON_IsObject(bf[B_GAS])) {
    r->gas.enabled = 1;
    if (bf[B_SCALE]) {
      api_pointer_key(p, ptr, "gas");
      api_errors_add(c->errs, p,
                     "the lift follows the gas: lift_scales_with_density does not apply");
    }
  }
  if (bf[B_BALLONET] && cJSON_IsObject(bf[B_BALLONET])) {
    const sim_ballonet_def *b = &r->ballonet;
    const int has_f = cJSON_GetObjectItemCaseSensitive(bf[B_BALLONET], "air_fraction") != NULL,
              has_m = cJSON_GetObjectItemCaseSensitive(bf[B_BALLONET], "air_mass_kg") != NULL;
    api_pointer_key(p, ptr, "ballonet");
    if (has_f == has_m)
      api_errors_add(c->errs, p, "give exactly one of air_fraction (-) and air_mass_kg (kg); %s",
                     has_f ? "both are given" : "neither is given");
    if (b->frequency_hz > 0.0 && b->spring_N_m > 0.0)
      api_errors_add(c->errs, p, "give at most one of frequency_hz (Hz) and spring_N_m (N/m)");
  }
  if (!bf[B_HULL]) {
    api_pointer_key(p, ptr, "hull");
    api_errors_add(c->errs, p, "is required for a streamlined body");
    return;
  }
  if (!bf[B_YAW]) r->yaw_into_wind = bf[B_PSI] == NULL;
  if (bf[B_TRIM] && bf[B_THETA])
    api_errors_add(c->errs, ptr, "give at most one of theta_deg and trim_pitch_deg (deg)");
  if (bf[B_COEF] && bf[B_AERO])
    api_errors_add(c->errs, ptr,
                   "give at most one of aero (the settings of the hull + fin estimate) and "
                   "coefficients (measured coefficients, which replace that estimate)");
  if (!(pin->p.mass_kg > 0.0))
    api_errors_add(c->errs, ptr, "a streamlined body needs the point's mass_kg > 0 (kg)");
  if (c->errs->n > n0 || c->errs->truncated) return; /* the builds need valid numbers */
  sim_error err;
  sim_hull h;
  if (sim_hull_build(&r->hull, &h, &err) != 0) {
    api_pointer_key(p, ptr, "hull");
    api_errors_add(c->errs, p, "%s: %s", err.where, err.message);
    return;
  }
  sim_aero a;
  if (sim_aero_build(&r->aero, &h, &a, &err) != 0) {
    api_pointer_key(p, ptr, r->aero.n_fins ? "fins" : "aero");
    api_errors_add(c->errs, p, "%s: %s", err.where, err.message);
    return;
  }
  for (int i = 0; i < r->aero.n_fins; i++)
    if (r->aero.fins[i].x_ac_m > h.length_m) {
      char q[PTR_MAX];
      api_pointer_key(p, ptr, "fins");
      api_pointer_index(q, p, i);
      api_errors_add(c->errs, q, "x_ac_m must be on the hull, <= its length %g m; got %g m",
                     h.length_m, r->aero.fins[i].x_ac_m);
    }
  for (int i = 0; i < r->n_attach; i++) {
    const double *ap = r->attach[i].pos_m, reach = SIM_RIGID_ATTACH_REACH * h.length_m;
    double dist = sqrt(ap[0] * ap[0] + ap[1] * ap[1] + ap[2] * ap[2]);
    if (!(dist <= reach)) {
      char q[PTR_MAX], v[PTR_MAX];
      api_pointer_key(p, ptr, "attachments");
      api_pointer_index(q, p, i);
      api_pointer_key(v, q, "position_m");
      api_errors_add(c->errs, v,
                     "must be within %g hull lengths (%g m) of the centre of buoyancy; got %g m",
                     SIM_RIGID_ATTACH_REACH, reach, dist);
    }
  }
  if (isfinite(pin->trim_pitch)) {
    double w = pin->p.mass_kg * c->g;
    r->cg_m[0] = sim_rigid_trim_cg_x(w, pin->p.lift_N, r->attach_m, r->cg_m[2], pin->trim_pitch);
    r->euler0_rad[1] = pin->trim_pitch;
  }
  pin->p.drag = SIM_DRAG_NONE;
  pin->p.diameter_m = 2.0 * h.max_radius_m;
}

static void parse_point(scn_ctx *c, const cJSON *obj, const char *ptr, sim_point_def *out,
                        api_role *role, sim_rigid_def **rigid, sim_coef_table **table) {
  point_in *pin = malloc(sizeof *pin);
  if (!pin) {
    api_errors_add(c->errs, ptr, "out of memory");
    return;
  }
  pin->p = sim_default_point_def();
  pin->net_buoyancy_N = NAN;
  pin->role = API_ROLE_NONE;
  pin->body_type = BODY_SPHERE;
  pin->r = sim_default_rigid_def();
  pin->trim_pitch = NAN;
  pin->table = NULL;
  const cJSON *pf[P_N], *bf[B_N];
  const int n0 = c->errs->n;
  if (api_fields_object(c->errs, obj, ptr, &scn_point_table, pin, pf) != 0) {
    free(pin);
    return;
  }
  if (pf[P_BODY]) {
    char p[PTR_MAX];
    api_pointer_key(p, ptr, "body");
    if (pin->p.kind == SIM_POINT_FIXED)
      api_errors_add(c->errs, p, "fixed points may not have a body (kind is \"fixed\")");
    pin->p.drag = SIM_DRAG_SPHERE_RE;
    if (api_fields_object(c->errs, pf[P_BODY], p, &scn_body_table, pin, bf) == 0) {
      if (!bf[B_TYPE] && bf[B_HULL]) pin->body_type = BODY_STREAMLINED;
      if (bf[B_LIFT] && bf[B_NET])
        api_errors_add(c->errs, p, "give at most one of lift_N and net_buoyancy_N (N)");
      else if (bf[B_NET] && isfinite(pin->net_buoyancy_N))
        pin->p.lift_N = pin->net_buoyancy_N + pin->p.mass_kg * c->g;
      if (pin->body_type == BODY_STREAMLINED) {
        parse_streamlined(c, p, bf, pin, n0);
        if (*rigid == NULL && pin->p.kind == SIM_POINT_FREE) {
          *rigid = malloc(sizeof **rigid);
          if (!*rigid)
            api_errors_add(c->errs, p, "out of memory");
          else {
            **rigid = pin->r;
            (*rigid)->coef_table = pin->table; /* the scenario owns it from here */
            *table = pin->table;
            pin->table = NULL;
          }
        }
        if (*rigid) pin->p.rigid = *rigid;
      } else {
        for (size_t k = 0; k < sizeof body_stream_keys / sizeof body_stream_keys[0]; k++)
          if (bf[body_stream_keys[k]])
            api_errors_add(c->errs, p,
                           "%s is for a streamlined body (type \"streamlined\" with a hull)",
                           body_rows[body_stream_keys[k]].key);
        if (!bf[B_D]) {
          char q[PTR_MAX];
          api_pointer_key(q, p, "diameter_m");
          api_errors_add(c->errs, q, "is required for a sphere body");
        }
      }
    }
  }
  pin->p.is_aerostat = pin->role == API_ROLE_AEROSTAT;
  *out = pin->p;
  *role = (api_role)pin->role;
  free(pin->table); /* not handed over: a sphere, a fixed point or out of memory */
  free(pin);
}

typedef struct points_in {
  scn_ctx *c;
  api_scenario *s;
} points_in;

static void point(void *user, const cJSON *it, const char *p, int i) {
  points_in *in = user;
  api_scenario *s = in->s;
  s->points[i] = sim_default_point_def();
  parse_point(in->c, it, p, &s->points[i], &s->roles[i], &s->rigid_defs[i], &s->coef_tables[i]);
  for (int j = 0; j < i && s->points[i].name[0]; j++)
    if (strcmp(s->points[i].name, s->points[j].name) == 0) {
      char q[PTR_MAX];
      api_pointer_key(q, p, "name");
      api_errors_add(in->c->errs, q, "duplicate point name \"%s\" (also /points/%d/name)",
                     s->points[i].name, j);
      break;
    }
}

int scn_points(scn_ctx *c, const cJSON *arr, api_scenario *s) {
  int n = api_fields_array(c->errs, arr, "/points", 1, API_MAX_POINTS, "point objects", NULL, NULL);
  if (n < 0) return 0;
  s->points = calloc((size_t)n, sizeof *s->points);
  s->roles = calloc((size_t)n, sizeof *s->roles);
  s->rigid_defs = calloc((size_t)n, sizeof *s->rigid_defs);
  s->coef_tables = calloc((size_t)n, sizeof *s->coef_tables);
  s->n_rigid_defs = s->rigid_defs && s->coef_tables ? n : 0;
  if (!s->points || !s->roles || !s->rigid_defs || !s->coef_tables) {
    api_errors_add(c->errs, "/points", "out of memory");
    return 0;
  }
  points_in in = {c, s};
  api_fields_each(arr, "/points", n, point, &in);
  s->system.n_points = n;
  s->system.points = s->points;
  return 1;
}
