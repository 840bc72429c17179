# OpenEnv manifest (docs/openenv.md). `vaora serve` answers OpenEnv's routes at its root; the image is
# docker/Dockerfile's `openenv` target. The app is a factory (settings and the worker pool are built at
# start-up, never at import): `vaora serve`, or `uvicorn --factory service.http.app:create_app`.
spec_version: 1
name: vaora
type: space
runtime: fastapi
app: service.http.app:create_app
port: 8000
