/* sim/model.h - what a tethered system is: definitions, the compiled model, a run's data.
 *
 * DESIGN (after MuJoCo's mjModel / mjData split)
 * Definitions (sim_*_def, plain structs with default constructors) describe what the
 * user asked for. sim_model_create() (sim/compile.c) compiles them once into an immutable
 * sim_model: flat node and element arrays, per-node inverse masses and constant forces, the
 * height table of air density and mean wind. A sim_data (one per run) holds all that
 * changes: time, the state vector, work buffers and the latest derived outputs; its arrays
 * are listed once in SIM_DATA_ARRAYS, which drives their allocation and copying. Every
 * step-loop function reads a const sim_model * and writes a sim_data *; neither
 * allocates. Many sim_data of one model may be stepped in parallel threads. The physics
 * that reads them: sim/line.h (the element law), sim/body.h (point bodies), sim/rigid.h
 * (6-DOF bodies), sim/system.h (the derivative and outputs).
 *
 * Nodes. Each point is one node. Each line of n elements adds n-1 interior nodes
 * between its two end points. Free nodes come first (indices 0..n_free-1, in the
 * state vector), fixed nodes (anchors, winch bases) after them, then the slaved nodes:
 * the harness attachment points of the rigid bodies (sim/rigid.h), body by body, not in
 * the state vector; sim_derivative sets their position p_O + R r_k and velocity
 * v_O + R (omega x r_k) from their body's state, and moves the line forces gathered there
 * to the body (a force at O and the moment r_k x F); their lumped line mass is carried by
 * the body's mass matrix at r_k. n_nodes = n_free + n_fixed + n_slaved.
 *
 * State vector y (length n_state = 6 n_free + 7 n_rigid):
 *   y[0 .. 3 n_free)          node positions, inertial X Y Z, Z up (m)
 *   y[3 n_free .. 6 n_free)   node velocities, inertial (m/s)
 *   y[6 n_free + 7 i ..)      rigid body i (sim/rigid.h): quaternion w x y z (-), then body
 *                             rates p q r in body axes (rad/s); its node (the tether
 *                             attachment point) holds its translation
 *
 * Line lengths are per-run state (winches, inverse statics). The model's element array,
 * node masses, inverse masses and constant forces describe the lines at their defined
 * lengths; sim_data holds its own copies, which sim_derivative reads, and
 * sim_data_set_line_length() rescales one line uniformly: every element of the line gets
 * l_u = L/n, mass mu_l l_u and drag factor 1/2 C_d d l_u, its nodes' masses, weights and
 * inverse masses follow (reeled-in cable leaves the system with the velocity of its node:
 * no thrust). C_v does not depend on l_u (docs/model.md §3), so it is unchanged.
 *
 */
#ifndef SIM_MODEL_H
#define SIM_MODEL_H

#include <stddef.h>

#include "sim/atmosphere.h"
#include "sim/error.h"
#include "sim/gust.h"
#include "sim/wind.h"

#define SIM_NAME_MAX 48

typedef enum { SIM_POINT_FIXED, SIM_POINT_FREE, SIM_POINT_KIND_COUNT } sim_point_kind;
extern const char *const sim_point_kind_names[SIM_POINT_KIND_COUNT];

/* How a point's body resists the air. */
typedef enum {
  SIM_DRAG_NONE,      /* no body drag */
  SIM_DRAG_CONSTANT,  /* 1/2 rho C_d A |v|v with a fixed C_d */
  SIM_DRAG_SPHERE_RE, /* sphere: C_d(Re) from 0.4 (subcritical) to 0.15 (supercritical) */
  SIM_DRAG_MODEL_COUNT
} sim_drag_model;
extern const char *const sim_drag_model_names[SIM_DRAG_MODEL_COUNT];

typedef struct sim_point_def {
  char name[SIM_NAME_MAX]; /* unique among points, used in channel names */
  sim_point_kind kind;
  double pos_m[3];      /* initial position, inertial, Z up (m) */
  double mass_kg;       /* real mass lumped at the point, excluding line mass (kg) */
  double diameter_m;    /* body diameter: drag reference and displaced volume (m); 0 = none */
  sim_drag_model drag;  /* body drag model */
  double cd;            /* drag coefficient for SIM_DRAG_CONSTANT (-) */
  double drag_area_m2;  /* reference area; < 0 = pi d^2 / 4 (m^2) */
  double added_mass_kg; /* added (apparent) mass; < 0 = half the displaced air of a
                           sphere of diameter_m at the initial height (kg) */
  double lift_N;        /* gross static lift: buoyancy less lifting-gas weight, upward (N);
                           the body's weight m g is applied separately */
  int lift_scales_with_density;      /* 1: lift(z) = lift_N rho(z)/rho(z_initial); 0: constant
                                        (seed 000: "weight and buoyancy ... considered constant") */
  int is_aerostat;                   /* 1 marks the lifting body (for channels and summaries) */
  const struct sim_rigid_def *rigid; /* NULL: a point mass; else a 6-DOF rigid body (free
                                        points only; sim/rigid.h), owned by the caller */
} sim_point_def;

/* Tether material and cross-section. */
typedef struct sim_material_def {
  double diameter_m;           /* d_c: drag diameter (m) */
  double axial_stiffness_N;    /* EA (N) */
  double mass_per_length_kg_m; /* rho_c pi d^2/4 (kg/m) */
  double cd_normal;            /* C_d normal drag coefficient (-), 1.2 for Plasma rope (000) */
  double cd_tangential_ratio;  /* mu: tangential/normal coefficient ratio (-) */
  double damping_ratio;        /* zeta of one element's axial mode (-), 0.017 (001) */
  double breaking_load_N;      /* minimum breaking load of the rope (N); 0 = not given: the
                                  line cannot break by load unless it gives its own */
} sim_material_def;

typedef struct sim_line_def {
  char name[SIM_NAME_MAX];     /* unique among lines, used in channel names */
  int point_a;                 /* index of the first end point (the ground / winch end) */
  int point_b;                 /* index of the second end point */
  char attach_a[SIM_NAME_MAX]; /* "" (default): end a is point_a's node (for a rigid body its
                                  attachment point O); else the name of one of point_a's
                                  harness attachment points (sim_rigid_def.attach) */
  char attach_b[SIM_NAME_MAX]; /* the same for end b and point_b. Both ends may be on one body
                                  when they name two different attachment points */
  int n_elements;              /* number of elements, >= 1 */
  double length_m;             /* unstretched length (m) */
  sim_material_def material;
  double breaking_load_N; /* breaking load of this line (N), > 0 replaces the material's;
                             0 = the material's (sim/break.h) */
} sim_line_def;

/* A scheduled break (sim/break.h): element `element` of line `line` is removed at t_s. */
typedef struct sim_event_def {
  double t_s;  /* time of the break (s), >= 0 */
  int line;    /* line index */
  int element; /* element index within the line, 0 at end a */
} sim_event_def;

/* A break that happened (sim/break.h). */
typedef struct sim_break_record {
  double t_s;       /* time (s) */
  int line;         /* line index */
  int element;      /* element index within the line, 0 at end a */
  double tension_N; /* axial force of the element when it broke (N) */
  int scheduled;    /* 1: a scheduled break, 0: the tension exceeded the breaking load */
} sim_break_record;

typedef struct sim_system_def {
  int n_points;
  sim_point_def *points; /* n_points, owned by the caller */
  int n_lines;
  sim_line_def *lines; /* n_lines, owned by the caller */
  double gravity_m_s2; /* g, downward along -Z (m/s^2) */
  sim_atmosphere_def atmosphere;
  sim_wind_def wind;
  double ceiling_m;            /* top of the air table, height above ground (m); <= 0 = automatic */
  unsigned long long seed;     /* seed of every random draw (turbulence wavenumbers and phases);
                                  same definition and seed = bit-identical run; default 0 */
  int n_events;                /* scheduled breaks (sim/break.h), at most one per line */
  const sim_event_def *events; /* n_events, owned by the caller */
} sim_system_def;

sim_point_def sim_default_point_def(void);
sim_material_def sim_default_material_def(void); /* 1.85 cm Plasma rope, seed 000 */
sim_line_def sim_default_line_def(void);
sim_system_def sim_default_system_def(void);

/* One lumped-mass element, as compiled. */
typedef struct sim_element {
  int a, b;      /* node indices of its ends (a toward the line's point_a) */
  double lu;     /* unstretched length l_u (m) */
  double inv_lu; /* 1 / l_u (1/m) */
  double ea;     /* EA (N) */
  double cv;     /* internal damping C_v, force per unit rate of extension (N s/m) */
  double kd;     /* 1/2 C_d d l_u (m^2): drag factor, times rho |v_p| v_p */
  double mu;     /* tangential/normal drag ratio (-) */
  double mass;   /* element mass (kg) */
} sim_element;

/* A point body with drag or density-dependent lift, evaluated each derivative call. */
typedef struct sim_body {
  int node; /* node index */
  sim_drag_model drag;
  double cd;       /* constant C_d (-) */
  double area;     /* drag reference area (m^2) */
  double diameter; /* for the Reynolds number (m) */
  double lift;     /* gross lift at rho_ref (N) */
  double rho_ref;  /* density at which lift applies (kg/m^3); 0 = constant lift */
} sim_body;

/* Compiled, immutable model. */
typedef struct sim_model {
  int n_points, n_lines;
  int n_nodes, n_free, n_fixed; /* all nodes = free + fixed */
  int n_elements;
  int n_bodies;
  int n_rigid;              /* 6-DOF rigid bodies (sim/rigid.h) */
  int n_slaved;             /* attachment (slaved) nodes of the rigid bodies, numbered from
                               n_free + n_fixed; 0 when no body has attachment points */
  int n_state;              /* length of the state vector (6 n_free + 7 n_rigid) */
  sim_point_def *points;    /* copy of the definitions (n_points) */
  sim_line_def *lines;      /* copy of the definitions (n_lines) */
  int *point_node;          /* node of each point (n_points) */
  int *line_elem0;          /* first element of each line (n_lines); elements of line l are
                               line_elem0[l] .. line_elem0[l] + n_elements - 1, a to b */
  sim_element *elements;    /* n_elements */
  sim_body *bodies;         /* n_bodies */
  struct sim_rigid *rigids; /* n_rigid, in point order; m->points[i].rigid points into
                               the model's own copies of the definitions */
  double *inv_mass;         /* 1 / (lumped + point + added mass) per free node, lines at
                               their defined lengths (sim_data holds the current ones) (1/kg) */
  double *node_mass;        /* real lumped mass per node, incl. fixed nodes (kg) */
  double *f_const; /* constant force per node: weight (+ constant lift) (N) (n_nodes x 3) */
  double *pos0;    /* initial node positions (m) (n_nodes x 3) */
  int *node_line;  /* line owning each interior node, -1 for point nodes (n_nodes) */
  int *node_point; /* point of each point node, -1 for interior and slaved nodes (n_nodes) */
  double gravity;  /* g (m/s^2) */
  sim_atmosphere_def atmosphere;
  sim_wind_def wind;
  double wind_dir[3]; /* unit mean-wind direction (3) */
  /* Height table of the air column, z above ground from table_z0 in steps of 1/table_inv_dz. */
  int table_n;
  double table_z0;      /* height of the first entry (m) */
  double table_inv_dz;  /* 1 / spacing (1/m) */
  double *table_rho;    /* air density (kg/m^3) (table_n) */
  double *table_u;      /* mean wind speed (m/s) (table_n) */
  double *table_nu;     /* kinematic viscosity (m^2/s) (table_n) */
  sim_gust *gust;       /* turbulence, gusts, series added to the mean wind (sim/gust.h),
                           its own allocation owned by the model; NULL when none */
  int gust_nodes;       /* nodes 0 .. gust_nodes - 1 get the perturbations (-): all but the
                           trailing fixed nodes where they are zero at all times (anchors on
                           the ground, sim_gust_calm_at) */
  int simd;             /* element kernel: 1 AVX2, 4 elements at a time; 0 scalar (sim/line.h;
                           chosen by sim_model_create from the CPU, sim_model_set_simd); the
                           rigid bodies' kernel too (sim/rigid.c, bit-identical either way) */
  double dt_stable;     /* estimated largest stable RK4 step (s) */
  int stiffest_element; /* element that sets dt_stable */
  /* breaks (sim/break.h) */
  int n_gas;             /* rigid bodies whose lift follows their gas (sim/gas.h) */
  int breakable;         /* 1 when a line has a breaking load or a scheduled break */
  int ground;            /* 1: free nodes below z = 0 meet the ground (breakable models) */
  double *elem_break;    /* breaking load of each element's line (N), 0 = none (n_elements) */
  int *line_breakable;   /* 1 when line l can break (load or schedule) (n_lines) */
  int n_events;          /* scheduled breaks */
  sim_event_def *events; /* n_events, in time order */
  /* the linearly implicit integrator's structure (sim/implicit.h) */
  int n_hubs;     /* free points: the nodes where lines meet, solved densely (-) */
  int *hub_of;    /* hub index of each free node, -1 for a line's interior node (n_free) */
  int *hub_node;  /* free node of each hub (n_hubs; allocated n_free) */
  int *hub_rigid; /* rigid body of each hub, -1 for a point mass (n_hubs; allocated n_free) */
  int *hub_off;   /* first unknown of each hub in the hubs' system: 3 per point mass, 6 per
                     rigid body (translation of O, then its rotation) (n_hubs + 1; allocated
                     n_free + 1) */
  int *line_hub;  /* hub index of each line's ends a, b (the carrier of an attachment point), -1
                     for a fixed end (2 n_lines) */
  int *line_att;  /* the attachment point (sim_rigid.attach_r index) of each line end on a rigid
                     body, -1 at the node O or elsewhere (2 n_lines) */
} sim_model;

/* Mutable per-run data; one allocation sized from the model. */
typedef struct sim_data {
  double t;          /* simulated time (s) */
  double *y;         /* state vector (n_state) */
  double *fixed_pos; /* positions of the fixed nodes, may be driven (m) (n_fixed x 3) */
  double *fixed_vel; /* their velocities (m/s) (n_fixed x 3) */
  /* per-run line state, changed only by sim_data_set_line_length (winches, inverse statics) */
  double *line_length;      /* current unstretched length of each line (m) (n_lines) */
  double *line_mass_length; /* length each line's masses were last updated for (m) (n_lines):
                               the lumped masses lag line_length by at most SIM_MASS_LAG_REL */
  sim_element *elements;    /* the model's elements with l_u, 1/l_u, kd and mass of the current
                               line lengths; sim_derivative reads these (n_elements) */
  double *node_mass;        /* real lumped mass per node with the current lengths (kg) (n_nodes) */
  double *inv_mass;         /* 1 / (lumped + point + added mass) per free node (1/kg) (n_free) */
  double *f_const; /* constant force per node with the current line weights (N) (n_nodes x 3) */
  int steady_air;  /* 1: sim_derivative ignores the model's gusts and turbulence (mean wind
                      only; the statics set it while they solve), 0 otherwise */
  /* work, filled by sim_derivative */
  double *pos;          /* all node positions (m) (n_nodes x 3; padded to SIM_PAD4(n_nodes)
                           nodes at 0 for the vector air lookup, as air_vel and rho) */
  double *vel;          /* all node velocities (m/s) (n_nodes x 3) */
  double *force;        /* total force per node (N) (n_nodes x 3, and one padding double) */
  double *air_vel;      /* air velocity at each node (m/s) (n_nodes x 3) */
  double *rho;          /* air density at each node (kg/m^3) (n_nodes) */
  double *elem_tension; /* axial force of each element at the last evaluation (N) (n_elements) */
  double *elem_strain;  /* strain of each element at the last evaluation (-) (n_elements) */
  double *elem_force;   /* per element: force on end a from tension+damping+half drag+half weight,
                           then the same on end b (N) (n_elements x 6) */
  /* integrator stages (n_state each) */
  double *k[5];
  double *ytmp;
  int n_slack;          /* elements with strain <= 0 at the last evaluation */
  double *rigid_minv;   /* per rigid body (SIM_RIGID_CACHE each, layout in sim/rigid.h): inverse
                           of its 6x6 mass matrix about O (36, SI), then the lumped line masses
                           at O and at its attachment points it was computed for (kg);
                           recomputed by sim_rigid_derivative when one changes (NAN: not yet) */
  double *gas_mass;     /* per rigid body: the mass of its lifting gas, less what vented (kg)
                           (sim/gas.h; unused without a gas) */
  double *bal_minv;     /* per rigid body: its ballonet's cache (SIM_BALLONET_CACHE each,
                           sim/rigid.h): the inverse coupled mass matrix and its line masses */
  double *rigid_out;    /* per rigid body: psi theta phi alpha beta (rad), airspeed (m/s)
                           (SIM_RIGID_NOUT each), set by sim_update_outputs */
  double *rigid_moment; /* per rigid body: net moment about O of lines, weight, lift and air
                           loads, inertial axes (N m) (3 each), set by sim_derivative (the
                           statics' attitude residual) */
  double *gust_cache;   /* per-run turbulence on the wind time step (sim_gust_add_cached);
                           NULL without turbulence */
  /* the elements as structure of arrays for the vector kernel (sim/line.h), kept equal to
     elements by sim_data_sync_elements (n_elements each) */
  int *el_a, *el_b;          /* end nodes */
  double *el_lu, *el_inv_lu; /* l_u (m), 1/l_u (1/m) */
  double *el_ea, *el_cv;     /* EA (N), C_v (N s/m) */
  double *el_kd, *el_mu;     /* drag factor (m^2), tangential ratio (-) */
  double *el_f; /* the kernel's forces on the ends, 8 per element (SIM_PAD4(n_elements)):
                   end a x y z, -0, end b x y z, -0 (N) */
  /* breaks (sim/break.h) */
  int *elem_broken;         /* 1 when the element is removed (n_elements) */
  int *line_broken;         /* broken element of each line, 1 from end a; 0 = intact (n_lines) */
  sim_break_record *breaks; /* the breaks in time order (n_breaks of n_lines) */
  int n_breaks;             /* breaks so far */
  int next_event;           /* the next scheduled break of m->events */
  /* the linearly implicit integrator's factors (sim/implicit.h), rebuilt every step */
  double *imp_el;   /* per element SIM_IMP_EL: unit vector q (3), EA/l_u - N/l, N/l (N/m),
                       then the matrix block's alpha, beta (kg) */
  double *imp_node; /* per free node SIM_IMP_NODE: D^-1 (1/kg) (9), U, V (-, m) (18 each), the
                       eliminated right-hand side (kg m/s^2) (3), the mass factored (kg) */
  double *imp_hub;  /* the hubs' dense matrix n^2 (kg, kg m, kg m^2; n = hub_off[n_hubs]), its
                       right-hand side and solution (n each); per hub its rotation matrix (9) and
                       mass block (36, a point's mass first); per line its ends' maps T (2 x 18);
                       the factor's time (s), step (s), steps since and breaks (4) */
} sim_data;

/* Sizes of the implicit integrator's arrays (doubles): per element, per free node, hubs. */
#define SIM_IMP_EL              8
#define SIM_IMP_NODE            52
#define SIM_IMP_HUB(nd, nh, nl) ((nd) * (nd) + 2 * (nd) + 45 * (nh) + 36 * (nl) + 4)

/* Compiles a definition. On error returns < 0 and fills err; *out is NULL. */
int sim_model_create(const sim_system_def *def, sim_model **out, sim_error *err);
void sim_model_free(sim_model *m);
/* Chooses the element kernel: on = 1 the AVX2 one when the CPU has it, 0 the scalar one (both
 * give bit-identical results; for tests and benchmarks). Returns the kernel now in use. */
int sim_model_set_simd(sim_model *m, int on);

/* Carving 64-byte aligned arrays out of one block (sim/compile.c, sim/model.c): a first pass
 * with base NULL measures (off = bytes needed), a second with the block hands them out. */
typedef struct sim_carve {
  char *base; /* the block, NULL while measuring */
  size_t off; /* bytes taken so far (B) */
} sim_carve;

static inline void *sim_carve_take(sim_carve *c, size_t bytes) {
  size_t off = (c->off + 63u) & ~(size_t)63u;
  c->off = off + bytes;
  return c->base ? c->base + off : NULL;
}

/* Allocates data for a model (every SIM_DATA_ARRAYS array in one block) with the model's
 * per-run arrays copied, the lines at their defined lengths and the state at the initial
 * positions at rest (sim_data_rewind); the derived outputs are not evaluated yet
 * (sim_data_create in sim/system.h does that). NULL when out of memory. */
sim_data *sim_data_alloc(const sim_model *m);
void sim_data_free(sim_data *d);
/* Back to the initial positions at rest, t = 0; the line lengths are kept; outputs untouched. */
void sim_data_rewind(const sim_model *m, sim_data *d);
/* Copies elements [k0, k1) of d->elements into the structure of arrays d->el_* (after any
 * change of d->elements; sim_data_set_line_length does it). */
void sim_data_sync_elements(sim_data *d, int k0, int k1);
/* Copies everything of src into dst (both of model m): scalars and every array. */
void sim_data_copy(const sim_model *m, sim_data *dst, const sim_data *src);

/* n rounded up to a multiple of 4: the element arrays the vector kernel reads and writes are
 * padded with zero elements (ends at node 0, no stiffness, no drag; never gathered). */
#define SIM_PAD4(n) (((n) + 3) & ~3)

/* The arrays of sim_data: X(element type, member, element count for model m). Allocation
 * (sim_data_alloc) and copying (sim_data_copy) walk this list; tests/test_model.c checks
 * that it and the struct agree (every member listed once, no member missing). A count of 0
 * still gets one element (the pointer is valid); gust_cache is then set to NULL. */
#define SIM_DATA_ARRAYS(X)                                                                         \
  X(double, y, m->n_state)                                                                         \
  X(double, fixed_pos, 3 * m->n_fixed)                                                             \
  X(double, fixed_vel, 3 * m->n_fixed)                                                             \
  X(double, line_length, m->n_lines)                                                               \
  X(double, line_mass_length, m->n_lines)                                                          \
  X(double, rigid_minv, SIM_RIGID_CACHE * m->n_rigid)                                              \
  X(double, bal_minv, SIM_BALLONET_CACHE * m->n_rigid)                                             \
  X(double, gas_mass, m->n_rigid)                                                                  \
  X(sim_element, elements, m->n_elements)                                                          \
  X(double, node_mass, m->n_nodes)                                                                 \
  X(double, inv_mass, m->n_free)                                                                   \
  X(double, f_const, 3 * m->n_nodes)                                                               \
  X(double, pos, 3 * SIM_PAD4(m->n_nodes))                                                         \
  X(double, vel, 3 * m->n_nodes)                                                                   \
  X(double, force, 3 * m->n_nodes + 1)                                                             \
  X(double, air_vel, 3 * SIM_PAD4(m->n_nodes))                                                     \
  X(double, rho, SIM_PAD4(m->n_nodes))                                                             \
  X(double, elem_tension, SIM_PAD4(m->n_elements))                                                 \
  X(double, elem_strain, SIM_PAD4(m->n_elements))                                                  \
  X(double, elem_force, 6 * m->n_elements)                                                         \
  X(double, rigid_out, SIM_RIGID_NOUT * m->n_rigid)                                                \
  X(double, rigid_moment, 3 * m->n_rigid)                                                          \
  X(double, k[0], m->n_state)                                                                      \
  X(double, k[1], m->n_state)                                                                      \
  X(double, k[2], m->n_state)                                                                      \
  X(double, k[3], m->n_state)                                                                      \
  X(double, k[4], m->n_state)                                                                      \
  X(double, ytmp, m->n_state)                                                                      \
  X(double, gust_cache, sim_gust_cache_size(m->gust, m->n_nodes))                                  \
  X(int, el_a, SIM_PAD4(m->n_elements))                                                            \
  X(int, el_b, SIM_PAD4(m->n_elements))                                                            \
  X(double, el_lu, SIM_PAD4(m->n_elements))                                                        \
  X(double, el_inv_lu, SIM_PAD4(m->n_elements))                                                    \
  X(double, el_ea, SIM_PAD4(m->n_elements))                                                        \
  X(double, el_cv, SIM_PAD4(m->n_elements))                                                        \
  X(double, el_kd, SIM_PAD4(m->n_elements))                                                        \
  X(double, el_mu, SIM_PAD4(m->n_elements))                                                        \
  X(double, el_f, 8 * SIM_PAD4(m->n_elements))                                                     \
  X(int, elem_broken, m->n_elements)                                                               \
  X(int, line_broken, m->n_lines)                                                                  \
  X(sim_break_record, breaks, m->n_lines)                                                          \
  X(double, imp_el, SIM_IMP_EL * m->n_elements)                                                    \
  X(double, imp_node, SIM_IMP_NODE * m->n_free)                                                    \
  X(double, imp_hub, SIM_IMP_HUB(m->hub_off[m->n_hubs], m->n_hubs, m->n_lines))
/* The scalar members of sim_data: X(type, member). */
#define SIM_DATA_SCALARS(X)                                                                        \
  X(double, t) X(int, steady_air) X(int, n_slack) X(int, n_breaks) X(int, next_event)

/* Sets the unstretched length of a line (m, > 0), scaling its elements uniformly: l_u, 1/l_u
 * and the drag factor follow at every call; the element and node masses, the weights and the
 * inverse masses only when the length differs from the one they were last updated for by more
 * than SIM_MASS_LAG_REL relative (winches call this every step: the divisions are skipped,
 * and the lumped mass lags by at most 1e-6 of the line's mass). O(elements of the line), no
 * allocation. Positions and velocities are unchanged. Returns 0 or SIM_EINVAL. */
#define SIM_MASS_LAG_REL 1e-6
int sim_data_set_line_length(const sim_model *m, sim_data *d, int line, double length_m);
/* The same with the masses always updated (no lag): the statics' finite differences. */
int sim_data_set_line_length_exact(const sim_model *m, sim_data *d, int line, double length_m);

/* Air density, mean wind speed and kinematic viscosity at height z (from the table). */
void sim_model_air(const sim_model *m, double z, double *rho, double *u, double *nu);

/* Cell i and weight w (0..1) of height z (m) in the air table (clamped to its ends). */
static inline void sim_model_table_index(const sim_model *m, double z, int *i, double *w) {
  double s = (z - m->table_z0) * m->table_inv_dz;
  if (!(s > 0.0)) s = 0.0; /* also catches NaN */
  if (s > m->table_n - 1.000001) s = m->table_n - 1.000001;
  int k = (int)s;
  *i = k;
  *w = s - k;
}

/* Mean wind speed at height z (m/s), the table's linear interpolation (as sim_model_air). */
static inline double sim_model_wind_u(const sim_model *m, double z) {
  int i;
  double w;
  sim_model_table_index(m, z, &i, &w);
  return m->table_u[i] + w * (m->table_u[i + 1] - m->table_u[i]);
}

/* Position of a point (m) (3): pointer into d->pos (valid after an evaluation). */
const double *sim_point_pos(const sim_model *m, const sim_data *d, int point);

/* Describes node n as "point 'x'", "line 'y' node k" or "point 'x' attachment 'a'". */
void sim_node_name(const sim_model *m, int node, char *buf, size_t len);

/* The free node whose equations carry node n's force: n itself for a free node, the body's
 * node O for an attachment (slaved) node, -1 for a fixed node. */
int sim_node_carrier(const sim_model *m, int node);

#endif
