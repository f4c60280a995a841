/* render/render.h - off-screen PNG images of a tethered system at one instant.
 *
 * DESIGN
 * render_png() turns a compiled model plus a copy of the node positions at a time t
 * into PNG bytes in memory, in four steps, each in its own file:
 *   1. render/scene.c   builds a plain-C scene (coloured triangles and lines in world
 *                       metres, 2-D overlay shapes and text labels in pixels, one camera)
 *                       from (model, state, opts). No GL: tests check it directly.
 *   2. render/gl_osmesa.c draws the scene's triangles and lines off-screen (the only
 *                       file that touches GL; it sits behind render/backend.h so an EGL
 *                       surfaceless back end can replace OSMesa) at `supersample` times
 *                       the size, reads the pixels back and box-filters them down:
 *                       that is the anti-aliasing (OSMesa has no multisampling).
 *   3. render/text.c    rasterises the labels with FreeType (DejaVu Sans, anti-aliased
 *                       grey levels) straight into the final RGBA buffer.
 *   4. render/png.c     encodes RGB 8-bit with libpng into a growing memory buffer.
 * A render_ctx owns everything reusable: the GL context and its pixel buffer, the
 * FreeType library and glyph caches, the scene's arrays. Create one per worker thread,
 * once, and reuse it; a ctx is used by one thread at a time (it makes its GL context
 * current in the calling thread on every render). Different ctxs may render in
 * parallel. No globals but const tables (colour map, view names).
 *
 * Frames and units: inertial X Y Z, Z up, metres, as in sim/. Angles in the public
 * structs are radians; degrees appear only in the labels and the CLI.
 * Body attitude (the 6-DOF aerostat of a later issue; a point-mass aerostat has none):
 *   body axes x forward, y left, z up (at zero angles aligned with inertial X Y Z);
 *   R_body->inertial = Rz(psi) Ry(-theta) Rx(phi): psi heading counter-clockwise from +X
 *   (the wind-direction convention of sim/wind.h), theta pitch (nose up > 0), phi roll
 *   (right side down > 0). With v = R^T (v_body - v_wind) = (u, v, w) in body axes:
 *   alpha = atan2(-w, u) (nose up into a level wind > 0), beta = asin(-v / |v|).
 */
#ifndef RENDER_RENDER_H
#define RENDER_RENDER_H

#include <stddef.h>

#include "sim/run.h"
#include "sim/system.h"

typedef enum {
  RENDER_VIEW_SYSTEM,   /* 3-D perspective of the whole system, configurable camera */
  RENDER_VIEW_PROFILE,  /* side projection on a vertical plane (seed 003 Fig. 13) */
  RENDER_VIEW_TRACK,    /* top view, aerostat trace with heading marks (seed 002 Fig. 12) */
  RENDER_VIEW_ATTITUDE, /* close-up of the aerostat with attitude and load readouts */
  RENDER_VIEW_ERROR,    /* the controlled receiver's focal-plane error in cm: x-y scatter
                           coloured by time, E(t) strip with E_max (seed 000 Fig. 7) */
  RENDER_VIEW_COUNT
} render_view;
extern const char *const render_view_names[RENDER_VIEW_COUNT];

/* Looks a view up by name; -1 when unknown. */
int render_view_find(const char *name);

/* An earlier instant superimposed on the profile view. */
typedef struct render_frame {
  double t;                         /* time of the frame (s) */
  const double *pos;                /* all node positions (m) (n_nodes x 3), inertial */
  const unsigned char *elem_broken; /* 1 = element removed by then (see render_state); NULL */
} render_frame;

/* A run event marked on the track view (a tether break, sim/break.h). */
#define RENDER_MARKS_MAX 8
typedef struct render_mark {
  double t;       /* time of the event (s) */
  double pos[3];  /* the aerostat's position then (m), inertial */
  char label[64]; /* e.g. "tether broke" */
} render_mark;

/* Past aerostat positions, oldest first, for the track and profile views. */
typedef struct render_trace {
  int n;             /* number of samples; 0 = no trace */
  const double *pos; /* aerostat position (m) (n x 3), inertial */
  const double *t;   /* sample times (s) (n); NULL = no time labels */
  const double *psi; /* heading of each sample (rad) (n); NULL = into the relative wind */
} render_trace;

/* The controlled point's (receiver's) error from its target over the run, for the error
 * view. Focal plane (seed 000 Fig. 7): through the target p_d, normal to
 * n = (p_d - c) / |p_d - c| (c the target hemisphere's centre); u = unit(Z x n) is its
 * horizontal axis (X when n is vertical), v = n x u the one up the plane. */
typedef struct render_focal {
  int n;            /* samples; 0 = no control target */
  const double *t;  /* sample times (s) (n) */
  const double *uv; /* (p - p_d).u, (p - p_d).v (m) (n x 2) */
  const double *e;  /* |p - p_d| (m) (n) */
  double e_max_m;   /* largest |p - p_d| over every row seen (m) */
  double t_e_max_s; /* its time (s) */
} render_focal;

/* What changes with time: a copy (or borrowed pointers) of the state at t. */
typedef struct render_state {
  double t;                         /* simulated time (s) */
  const double *pos;                /* all node positions (m) (n_nodes x 3), inertial; required */
  const double *elem_tension;       /* axial force of each element (N) (n_elements), as the
                                       simulator computed it (render/state.h builds it from a
                                       run's rows); NULL = a preview of the defined geometry:
                                       sim_line_element_tensions at the defined lengths, at rest */
  const unsigned char *elem_broken; /* 1 = the element was removed by a break (sim/break.h):
                                 not drawn, the line's two parts are (n_elements); NULL =
                                 every element intact */
  int n_marks;                      /* events to mark on the track view (0..RENDER_MARKS_MAX) */
  const render_mark *marks;         /* n_marks, in time order */
  int has_wind;                     /* 1: wind below is given; 0: the model's mean wind at the
                                       aerostat height */
  double wind[3];                   /* air velocity at the aerostat (m/s), inertial */
  int has_velocity;                 /* 1: aerostat_vel is given; 0: at rest */
  double aerostat_vel[3];           /* aerostat velocity (m/s), inertial */
  int has_attitude;           /* 1: euler is given; 0: heading into the relative wind, level */
  double euler[3];            /* psi, theta, phi (rad), see the convention above */
  int n_frames;               /* earlier instants for the profile view (0 = none) */
  const render_frame *frames; /* n_frames, oldest first */
  render_trace trace;         /* aerostat trace for the track and profile views */
  render_focal focal;         /* the controlled point's error, for the error view */
} render_state;

/* Aerostat shape. The mesh builder is chosen by kind (render/mesh.h). */
typedef enum {
  RENDER_BODY_SPHERE,     /* sphere of the aerostat point's diameter_m */
  RENDER_BODY_REVOLUTION, /* hull of revolution r(x) with fins */
  RENDER_BODY_KIND_COUNT
} render_body_kind;

#define RENDER_HULL_MAX 64
typedef struct render_body {
  render_body_kind kind;
  double diameter;           /* SPHERE: diameter (m); 0 = the aerostat point's diameter_m */
  int n;                     /* profile stations (2..RENDER_HULL_MAX) for REVOLUTION */
  double x[RENDER_HULL_MAX]; /* station along the body x axis, nose first, decreasing (m) */
  double r[RENDER_HULL_MAX]; /* hull radius at the station (m), >= 0 */
  int n_fins;                /* fins, evenly spaced in roll from the top (0..8) */
  double fin_root_x;         /* body x of the fin root's leading edge (m) */
  double fin_root_chord;     /* root chord (m) */
  double fin_tip_chord;      /* tip chord (m) */
  double fin_span;           /* span outward from the hull surface at the root (m) */
  double fin_roll0;          /* roll of the first fin from the top toward -y (rad); 0 = top */
  double axis_offset[2];     /* body y, z of the hull axis relative to the node (m): a
                                streamlined aerostat's node is its tether attachment point */
} render_body;

/* Camera of the system and attitude views. Zero fields mean "automatic". */
typedef struct render_camera {
  double azimuth_rad;   /* direction FROM the target TO the camera, CCW from +X (rad) */
  double elevation_rad; /* above the horizontal (rad), -pi/2 < e < pi/2 */
  double distance_m;    /* from the target (m); 0 = fit everything in view */
  double fov_rad;       /* vertical field of view (rad); 0 = 35 deg */
  int has_target;       /* 1: look at target; 0: the centre of what is shown */
  double target[3];     /* (m), inertial */
} render_camera;

/* Decorations that can be switched off (bits of render_opts.hide). */
enum {
  RENDER_HIDE_LABELS = 1 << 0,  /* object names */
  RENDER_HIDE_AXES = 1 << 1,    /* body axes of the aerostat */
  RENDER_HIDE_WIND = 1 << 2,    /* wind arrow */
  RENDER_HIDE_TETHERS = 1 << 3, /* lines */
  RENDER_HIDE_GROUND = 1 << 4,  /* ground and grid */
  RENDER_HIDE_OVERLAY = 1 << 5, /* title, colour bar, readouts, legend, chart axes */
  RENDER_HIDE_BODY = 1 << 6     /* the aerostat's body */
};

typedef struct render_opts {
  render_view view;
  int width, height;          /* image size (pixels), 64..ctx max */
  int supersample;            /* 1..3: render that many times larger and filter down; 0 = 2 */
  render_camera camera;       /* system and attitude views */
  double profile_azimuth_rad; /* profile view: horizontal axis direction, CCW from +X */
  int profile_axis_given;     /* 1: use profile_azimuth_rad; 0: the model's mean wind direction */
  double tension_max_N;       /* top of the colour scale (N); 0 = the largest tension shown */
  const char *title;          /* NULL = "<scenario> - <view> view" style default */
  const char *subtitle;       /* NULL = none */
  const char *footer;         /* provenance line (program version, scenario hash, seed),
                                 drawn small at the top right (bottom right when the title
                                 leaves no room); NULL = none */
  const render_body *body;    /* NULL = a sphere of the aerostat's diameter */
  unsigned hide;              /* RENDER_HIDE_* bits */
  int compression;            /* zlib level 0..9 for the PNG; -1 = the default (1: fast) */
} render_opts;

/* Defaults: system view, 1280 x 720, supersample 2, camera azimuth -60 deg, elevation
 * 22 deg, everything automatic, compression 1. */
render_opts render_default_opts(void);

typedef struct render_ctx render_ctx;

/* A context able to render images up to max_w x max_h. NULL on failure with the reason
 * in err. Creates the GL context and loads the fonts once. */
render_ctx *render_ctx_create(int max_w, int max_h, char *err, size_t errlen);
void render_ctx_free(render_ctx *ctx);

/* Renders to PNG bytes. On success returns 0 and *png (free() it) of *len bytes.
 * On failure returns < 0 and writes the reason into err. */
int render_png(render_ctx *ctx, const sim_model *m, const render_state *st, const render_opts *opts,
               unsigned char **png, size_t *len, char *err, size_t errlen);

/* Renders to RGBA (top row first, width x height x 4 bytes, owned by ctx, valid until
 * the next render). Returns 0 or < 0 with err. */
int render_rgba(render_ctx *ctx, const sim_model *m, const render_state *st,
                const render_opts *opts, const unsigned char **rgba, char *err, size_t errlen);

/* Timings of the last render in ms: scene build, GL draw + read back + filter, text,
 * PNG encoding. */
typedef struct render_timing {
  double scene_ms, gl_ms, text_ms, png_ms;
} render_timing;
render_timing render_last_timing(const render_ctx *ctx);

/* The scene of the last render (its camera, viewport and primitives), for tests and
 * for callers that map pixels back to objects; valid until the next render. */
struct render_scene;
const struct render_scene *render_last_scene(const render_ctx *ctx);

#endif
