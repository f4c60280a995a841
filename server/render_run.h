/* server/render_run.h - one picture of a run: its rows -> the render state -> PNG.
 *
 * DESIGN
 * The service (server/render_http.c), `aerotether render --from DIR` and `aerotether
 * render SCENARIO.json` (server/render_cli.c) draw through these functions, with the
 * same rhttp_params (the CLI's flags parse into them), the same render options, titles
 * and footer, and the same render state builder (render/state.h):
 *   recorded: the run's trajectory file, read by the one trajectory reader
 *             (api/trajectory.h), rows up to the cut-off;
 *   live:     the scenario's session (api/session.h: the run's model, controller and
 *             initial state) stepped until the first row past the cut-off, each row fed
 *             to the builder by the session's sample hook.
 * The file holds the rows bit for bit (doubles, or text that reads back exactly), so both
 * give the same state and the same pixels for the same scenario and cut-off.
 * The state drawn is the latest row with t_row <= cutoff (the service's t + output_dt/2,
 * see render_http.h); the track/profile/error views' past comes from every row up to it.
 */
#ifndef SERVER_RENDER_RUN_H
#define SERVER_RENDER_RUN_H

#include <stddef.h>

#include "api/scenario.h"
#include "render/render.h"
#include "render/state.h"
#include "server/render_http.h"
#include "sim/error.h"

/* What was drawn, for the caller's messages and for tests (optional out-parameter). */
typedef struct rrun_drawn {
  double t_s;                   /* time of the state drawn (s) */
  int has_aerostat;             /* aerostat below is set */
  double aerostat[3];           /* its position (m) */
  int n_elements;               /* length of tension */
  double *tension;              /* element axial forces drawn (N) (malloc'd; free it) */
  render_tension_source source; /* where they came from */
  long rows;                    /* rows read up to the cut-off */
} rrun_drawn;

void rrun_drawn_free(rrun_drawn *d);

/* The render options of a request: view, size, camera, tension scale, the title
 * ("<scenario> - <view> view") and the provenance footer "aerotether <version> . scenario
 * sha256:<12 hex> . seed <n>" (into the title/footer buffers). */
void rrun_opts(const rhttp_params *p, const api_scenario *sc, render_opts *o, char *title,
               size_t tlen, char *footer, size_t flen);

/* 1 when view can be drawn for sc; else 0 with the reason in msg (the error view needs a
 * control target). */
int rrun_view_usable(const api_scenario *sc, int view, char *msg, size_t msglen);

/* The half-sample tolerance of a scenario's rows (s): output_dt/2 (dt/2 if every step). */
double rrun_half_sample(const api_scenario *sc);

enum { RRUN_OK = 0, RRUN_NO_ROW = 1, RRUN_ERROR = -1 };

/* From the trajectory file at csv_path of scenario sc: the latest row with t <= cutoff_t_s
 * (INFINITY: the last complete row). RRUN_NO_ROW when the file has no complete row yet;
 * RRUN_ERROR with msg. On RRUN_OK *png (free it) of *len bytes; drawn (may be NULL) is
 * filled. */
int rrun_recorded(render_ctx *ctx, const api_scenario *sc, const char *csv_path,
                  const rhttp_params *p, double cutoff_t_s, unsigned char **png, size_t *len,
                  rrun_drawn *drawn, char *msg, size_t msglen);

/* Live: opens sc's session and steps it until the first row past cutoff_t_s (INFINITY:
 * the whole run). RRUN_ERROR with msg (and err filled when the simulation failed). */
int rrun_live(render_ctx *ctx, const api_scenario *sc, const rhttp_params *p, double cutoff_t_s,
              unsigned char **png, size_t *len, rrun_drawn *drawn, sim_error *err, char *msg,
              size_t msglen);

#endif
