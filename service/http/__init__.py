"""The HTTP layer: the app, its middleware and routes, request/response schemas, and the edge (body -> jobs)."""
