# The OpenAPI lint of api/openapi.json (tests/test_openapi.c): Redocly's recommended rules.
extends:
  - recommended
rules:
  # the project has not chosen a licence
  info-license: off
  # the document describes the local service (make serve) on purpose
  no-server-example.com: off
  # the event data schemas (components/schemas/Event*) are referenced from x-sse-events of
  # GET /v1/runs/{id}/events: OpenAPI 3.1 has no object for server-sent events
  no-unused-components: off
