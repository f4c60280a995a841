/* server/outcome.h - what a task of the pool leaves for the HTTP request that waits on it,
 * suspended: 200 (or 304), or a problem (status, slug, title, detail, Retry-After), and how
 * the request is resumed. The analyses (server/analysis.h) and the renders
 * (server/render_http.h) carry one each; http.c suspends the connection on it and replies
 * from it through its one error path.
 *
 * Threads: set by the one thread that has the task (a pool thread, or the HTTP thread when
 * the task is refused or answered at once); done is its last touch. */
#ifndef SERVER_OUTCOME_H
#define SERVER_OUTCOME_H

typedef struct task_outcome {
  int status;        /* HTTP status: 200 or 304, or the problem's */
  const char *slug;  /* problem type slug (static) */
  const char *title; /* problem title (static) */
  char detail[640];  /* problem detail, "" = none */
  int retry_after_s; /* > 0: send Retry-After */
  /* completion: called once, by the pool thread or, on refusal, by the submitter */
  void (*done)(void *arg);
  void *done_arg;
} task_outcome;

/* Sets a problem: status, slug and title (static strings), detail from fmt. */
void outcome_problem(task_outcome *o, int status, const char *slug, const char *title,
                     const char *fmt, ...) __attribute__((format(printf, 5, 6)));

/* Calls done (the last touch of the task: the request may free it at once). */
void outcome_done(task_outcome *o);

#endif
