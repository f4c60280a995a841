/* render/state.h - the render state of one instant, built from a run's sampled rows.
 *
 * DESIGN
 * The renderer draws what the simulator computed. A builder is fed the rows of one run
 * in time order, by column name: either live (a session's on_sample hook, `aerotether
 * render SCENARIO.json`) or recorded (the rows of a trajectory file read back, the
 * service and `aerotether render --from DIR`). The columns it needs are the model's
 * channels (sim_channels_create): node positions, the axial force of every element
 * ("<line>.e<k>.tension", recorded as the equations of motion computed it: winch-paid-out
 * lengths and damping included), the air at the aerostat, its attitude; and, when there,
 * the controller's "<line>.length" and "control.*" channels. A file recorded as text
 * (shortest round-trip or "%.17g") reads back bit for bit, so the same rows give the same state and
 * the same pixels whichever way they came. Per row it keeps only what the pictures of the past need
 * (the aerostat's trace and heading, the controlled point's focal-plane error, the profile's
 * earlier frames); the state itself comes from the last row (velocity: the difference with the row
 * before). Element tensions missing from the rows (a file from before they were recorded) are
 * rebuilt with the simulator's element law (sim_line_element_tensions) from the recorded
 * positions and line lengths ("<line>.length" of a winch line, else the defined length),
 * without the damping term; render_builder_tension_source says which.
 */
#ifndef RENDER_STATE_H
#define RENDER_STATE_H

#include <stddef.h>

#include "render/render.h"
#include "sim/system.h"

#define RENDER_FRAMES_MAX 16
#define RENDER_TRACE_MAX  2000 /* rows kept for the trace; decimated by 2 when full */

typedef struct render_builder_config {
  int n_frames;                       /* earlier instants for the profile view (0..16) */
  double frames_s[RENDER_FRAMES_MAX]; /* their times (s): the first row at or after
                                         frames_s - half_sample_s is taken */
  double half_sample_s;               /* half the sampling interval (s) */
  int control_point;                  /* the controlled point (receiver), or -1 */
  double focal_centre[3];             /* the target hemisphere's centre (m): the focal
                                         plane is normal to target - centre */
} render_builder_config;

/* Defaults: no frames, no control point. */
render_builder_config render_builder_default_config(void);

typedef struct render_builder render_builder;

/* A value of column col of one row. */
typedef double (*render_row_get)(const void *user, int col);

/* A builder for model m reading rows with ncol columns named names (e.g. a CSV header
 * with "t_s" first, or a sim_channels' names). NULL on failure (err says why: a model
 * position with no column, out of memory). names is borrowed only during the call. */
render_builder *render_builder_create(const sim_model *m, int ncol, const char *const *names,
                                      const render_builder_config *cfg, char *err, size_t errlen);
void render_builder_free(render_builder *b);

/* One row at t_s (s), in time order. */
void render_builder_add(render_builder *b, double t_s, render_row_get get, const void *user);

/* Rows added so far. */
long render_builder_rows(const render_builder *b);

/* The state at the last row (t_s, read through get/user) with prev_get/prev_user the row
 * before it at prev_t_s (prev_get NULL when there is none: no velocity). Fills *st
 * (pointers into b, valid until the next call or render_builder_free) and *body (a
 * streamlined aerostat's hull, or NULL for the default sphere). 0, or -1 when a position
 * is not finite. */
int render_builder_state(render_builder *b, double t_s, render_row_get get, const void *user,
                         double prev_t_s, render_row_get prev_get, const void *prev_user,
                         render_state *st, const render_body **body);

/* Where the element tensions of the state come from. */
typedef enum {
  RENDER_TENSION_RECORDED,     /* the rows' "<line>.e<k>.tension" columns */
  RENDER_TENSION_LINE_LENGTHS, /* rebuilt with the recorded winch line lengths */
  RENDER_TENSION_DEFINED       /* rebuilt with the defined lengths (no length columns) */
} render_tension_source;
render_tension_source render_builder_tension_source(const render_builder *b);

/* A row held as doubles (the live path): get(row, col) = row[col]. */
double render_row_array(const void *row, int col);

#endif
