#!/usr/bin/env bash
# Build the image on BASE, run it, wait for /readyz, score one completion with /reward, clean up.
# Usage: [TORCH_WHEEL=torch-2.13.0+cpu-....whl] [PIP_CA=ca.pem] docker/smoke.sh [BASE]
#        (make docker-smoke BASE=... TORCH_WHEEL=... PIP_CA=...)
set -euo pipefail
BASE="${1:-python:3.11-slim}"
TAG="vaora-service:smoke"
PORT="${SMOKE_PORT:-18000}"
cd "$(dirname "$0")/.."
# TORCH_WHEEL: a local CPU torch 2.13.0 wheel; the build then needs PyPI only, not download.pytorch.org.
index="https://download.pytorch.org/whl/cpu"
if [ -n "${TORCH_WHEEL:-}" ]; then cp -n "${TORCH_WHEEL}" docker/wheels/ && index="https://pypi.org/simple"; fi
# PIP_CA: the CA bundle pip should trust in the build (behind a TLS-inspecting proxy).
if [ -n "${PIP_CA:-}" ]; then cp "${PIP_CA}" docker/wheels/ca.crt; fi
docker build -f docker/Dockerfile --build-arg "BASE=${BASE}" --build-arg "TORCH_INDEX=${index}" -t "${TAG}" .
# The Virtual Tools levels (not in the image): the shared/ folder beside the checkout, else PHYRE alone.
levels="${VTOOLS_LEVELS:-$(pwd)/../shared/reference/vtools/levels}"
if [ -d "${levels}" ]; then data=(-v "${levels}:/data/vtools/levels:ro"); else data=(-e VAORA_ENVS=phyre); fi
cid="$(docker run -d --cpus 2 -e VAORA_API_KEY=smoke-key "${data[@]}" -p "127.0.0.1:${PORT}:8000" "${TAG}")"
trap 'docker logs "${cid}" 2>&1 | tail -20; docker rm -f "${cid}" >/dev/null' EXIT
for _ in $(seq 120); do
    if curl -fsS "http://127.0.0.1:${PORT}/readyz" >/dev/null 2>&1; then break; fi
    sleep 2
done
curl -fsS "http://127.0.0.1:${PORT}/readyz"; echo
curl -fsS -H "Authorization: Bearer smoke-key" -H "Content-Type: application/json" \
    -d '{"task_id": "00000:000", "completion": "<action>[80, 120, 12]</action>", "expert": "dqn"}' \
    "http://127.0.0.1:${PORT}/reward"; echo
echo "docker-smoke: ok (base ${BASE})"
