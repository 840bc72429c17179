# vaora-service: the HTTP reward server (CPU only), run as a non-root user.
# Build from the repository root:  docker build -f docker/Dockerfile -t vaora-service .
# BASE: any Debian-based image with or without Python (python:3.11-slim by default; `make docker-smoke
# BASE=...` takes another, e.g. one made offline with debootstrap + docker import).
ARG BASE=python:3.11-slim

# Builder: the native PHYRE core (native/: the C++ rollout loop on Box2D 2.3.2, whose sources its build
# downloads from PyPI by pip, pinned by sha256 in native/box2d/fetch_box2d.py) as a wheel; only it needs g++.
FROM ${BASE} AS native
RUN apt-get update \
    && apt-get install -y --no-install-recommends g++ \
       $(python3 -c "import venv, ensurepip" 2>/dev/null || echo python3 python3-venv) \
    && rm -rf /var/lib/apt/lists/* \
    && python3 -m venv /opt/build
COPY docker/wheels/ /tmp/wheels/
COPY native /src/native
RUN if [ -f /tmp/wheels/ca.crt ]; then /opt/build/bin/pip config --global set global.cert /tmp/wheels/ca.crt; fi \
    && /opt/build/bin/pip wheel --no-deps -w /native-wheels /src/native

# Builder: chipmunk-js 6.1.2 (Virtual Tools' physics) from npm, pinned by package-lock.json's integrity hash.
FROM ${BASE} AS node
RUN apt-get update && apt-get install -y --no-install-recommends npm && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY docker/wheels/ /tmp/wheels/
COPY package.json package-lock.json ./
RUN if [ -f /tmp/wheels/ca.crt ]; then npm config set cafile /tmp/wheels/ca.crt; fi \
    && npm ci --ignore-scripts --no-audit --no-fund

FROM ${BASE} AS service

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PATH=/opt/venv/bin:$PATH \
    VAORA_HOST=0.0.0.0 \
    VAORA_PORT=8000 \
    NODE_PATH=/app/node_modules \
    VAORA_VTOOLS_LEVELS=/data/vtools/levels

WORKDIR /app
# Node.js runs Virtual Tools on the original game's engine (chipmunk-js; VAORA_VTOOLS_ENGINE); a base
# without Python gets Debian's (and its venv module).
RUN apt-get update \
    && apt-get install -y --no-install-recommends nodejs \
       $(python3 -c "import venv, ensurepip" 2>/dev/null || echo python3 python3-venv) \
    && rm -rf /var/lib/apt/lists/* \
    && python3 -m venv /opt/venv
# CPU build of torch first, pinned as the Makefile pins it, so the package install pulls no CUDA build.
# A CPU wheel in docker/wheels/ is taken first (its `+cpu` local version sorts above the index's).
# docker/wheels/ca.crt, when there, is the CA bundle pip trusts (a network behind a TLS-inspecting proxy).
ARG TORCH_INDEX=https://download.pytorch.org/whl/cpu
COPY docker/wheels/ /tmp/wheels/
RUN if [ -f /tmp/wheels/ca.crt ]; then pip config --global set global.cert /tmp/wheels/ca.crt; fi \
    && pip install --find-links /tmp/wheels --index-url "${TORCH_INDEX}" "torch==2.13.0"
COPY pyproject.toml README.md ./
COPY sim ./sim
COPY service ./service
COPY expert ./expert
COPY --from=native /native-wheels/ /tmp/native-wheels/
COPY --from=node /src/node_modules ./node_modules
RUN pip install /tmp/native-wheels/*.whl . && useradd --create-home --uid 10001 vaora
USER vaora

# The Virtual Tools level files are research data no registry serves: mount them read-only at
# VAORA_VTOOLS_LEVELS (`-v .../shared/reference/vtools/levels:/data/vtools/levels:ro`), or serve PHYRE
# alone with VAORA_ENVS=phyre.
EXPOSE 8000
# Workers: one per CPU the container may use (its cgroup quota, e.g. `--cpus 2`), unless VAORA_WORKERS.
# Bound to 0.0.0.0: set VAORA_API_KEY (the server warns without one).
# Ready = pool warm, tasks and expert loaded; the first start preloads every worker.
HEALTHCHECK --interval=10s --timeout=5s --start-period=120s --retries=3 \
    CMD python -c "import os, urllib.request; urllib.request.urlopen(f'http://127.0.0.1:{os.environ[\"VAORA_PORT\"]}/readyz', timeout=4)"
STOPSIGNAL SIGTERM
CMD ["vaora", "serve"]

# OpenEnv packaging (docs/openenv.md): the same server, which answers OpenEnv's routes (/ws, /reset,
# /step, /state, /health, /schema, /metadata) at its root, with the manifest beside the app and the
# health check on OpenEnv's /health.  docker build -f docker/Dockerfile --target openenv -t vaora-openenv .
FROM service AS openenv
COPY openenv.yaml ./
LABEL org.opencontainers.image.title="vaora (OpenEnv)" \
      org.opencontainers.image.description="PHYRE and Virtual Tools puzzles for VLMs: OpenEnv /ws, MCP /mcp"
HEALTHCHECK --interval=10s --timeout=5s --start-period=120s --retries=3 \
    CMD python -c "import os, urllib.request; urllib.request.urlopen(f'http://127.0.0.1:{os.environ[\"VAORA_PORT\"]}/health', timeout=4)"

# The default target (no --target) stays the plain service.
FROM service
