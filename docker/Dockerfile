# vaora-service: the HTTP reward server (CPU only), run as a non-root user.
# Build from the repository root:  docker build -f docker/Dockerfile -t vaora-service .
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    VAORA_HOST=0.0.0.0 \
    VAORA_PORT=8000

WORKDIR /app
# Node.js runs Virtual Tools on the original game's engine (chipmunk-js; VAORA_VTOOLS_ENGINE).
RUN apt-get update && apt-get install -y --no-install-recommends nodejs && rm -rf /var/lib/apt/lists/*
# CPU build of torch first, so the package install does not pull a CUDA build.
RUN pip install --index-url https://download.pytorch.org/whl/cpu "torch>=2.13,<2.15"
COPY pyproject.toml README.md ./
COPY sim ./sim
COPY service ./service
COPY expert ./expert
RUN pip install . && useradd --create-home --uid 10001 vaora
USER vaora

EXPOSE 8000
# Ready = pool warm, tasks and expert loaded; the first start preloads every worker.
HEALTHCHECK --interval=10s --timeout=5s --start-period=120s --retries=3 \
    CMD python -c "import os, urllib.request; urllib.request.urlopen(f'http://127.0.0.1:{os.environ[\"VAORA_PORT\"]}/readyz', timeout=4)"
STOPSIGNAL SIGTERM
CMD ["vaora", "serve"]
