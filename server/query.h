/* server/query.h - values of query parameters (the routes of server/http.c and the render
 * parameters of server/render_http.c). */
#ifndef SERVER_QUERY_H
#define SERVER_QUERY_H

/* A whole decimal integer in [lo, hi], nothing else: 0 with *out set, or -1. */
int query_long(const char *t, long lo, long hi, long *out);

#endif
