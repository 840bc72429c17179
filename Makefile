# Fresh-machine entry points: each target creates .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# The native PHYRE core (native/: the C++ rollout on Box2D 2.3.2, whose sources the build downloads
# from PyPI by pip, pinned by sha256 in native/box2d/fetch_box2d.py; scikit-build-core + nanobind,
# ~1 min of one core); rebuilt when its sources change.
NATIVE_STAMP := $(VENV)/.native-installed
NATIVE_SOURCES := native/pyproject.toml native/CMakeLists.txt native/craft.cmake \
	$(wildcard native/box2d/* native/src/*.cpp native/src/phyre_native/*.py native/src/craft_native/*.py)

# chipmunk-js 6.1.2, the original Virtual Tools game's physics, from npm: package-lock.json pins it by
# its integrity hash; node_modules/ is git-ignored.
NODE_STAMP := node_modules/.installed

INTEG := .venv-integrations
INTEG_STAMP := $(INTEG)/.installed
OPENENV := .venv-openenv
OPENENV_STAMP := $(OPENENV)/.installed
VERIFIERS := .venv-verifiers
VERIFIERS_STAMP := $(VERIFIERS)/.installed

# The client supports Python 3.10 (many verl/TRL images run it): its own tests in a 3.10 venv (pyenv's
# 3.10.13), against a server run by the main venv's Python (the server needs 3.11).
PY310 := .venv-py310
PY310_STAMP := $(PY310)/.installed
CLIENT_TESTS := tests/test_client_client.py tests/test_client_errors.py tests/test_client_limits.py \
	tests/test_client_passk.py tests/test_client_episode.py tests/test_client_score.py tests/test_client_cli.py \
	tests/test_client_exported_members.py tests/test_cli_jsonl.py

.PHONY: install browser serve test test-integrations test-protocols test-client-py310 bench clean docker-smoke \
	mutation

$(STAMP): pyproject.toml clients/pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# CPU torch from the local wheel first, so no CUDA build is pulled in.
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[dev]' -e './clients[datasets]'
	touch $(STAMP)

$(NATIVE_STAMP): $(STAMP) $(NATIVE_SOURCES)
	$(BIN)/pip install -q ./native
	touch $(NATIVE_STAMP)

$(NODE_STAMP): package.json package-lock.json
	npm ci --ignore-scripts --no-audit --no-fund --loglevel=error
	touch $(NODE_STAMP)

# Byte-compiled once here: an editable install leaves our modules as source, and with
# PYTHONDONTWRITEBYTECODE set every `vaora` command and worker would compile them again (~0.2 s each).
install: $(STAMP) $(NATIVE_STAMP) $(NODE_STAMP)
	$(BIN)/python -m compileall -q sim service expert

serve: install
	$(BIN)/vaora serve

# Page tests drive a real headless Chromium: Debian's browser and its driver, installed when missing.
browser:
	@command -v chromium >/dev/null && command -v chromedriver >/dev/null || \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver)

# Tests run in a random order (pytest-randomly), a new seed each run unless SEED=N is given; the seed
# is printed first, so `make test SEED=N` reruns a failure in the same order.
# (`:=`, so it is drawn once: the seed printed is the seed the run uses)
ifeq ($(origin SEED), undefined)
SEED := $(shell $(PYTHON) -c 'import random; print(random.randrange(10**6))')
endif
test: install browser
	@echo "test order: --randomly-seed=$(SEED)  (rerun this order: make test SEED=$(SEED))"
	$(BIN)/python -m pytest -q -m 'not slow' -p randomly --randomly-seed=$(SEED)

# verl's and TRL's own code driving vaora-client against a real server, and the Ray backend on a
# two-node loopback cluster (a separate venv: ~2 GB).
$(INTEG_STAMP): pyproject.toml clients/pyproject.toml
	test -x $(INTEG)/bin/python || $(PYTHON) -m venv $(INTEG)
	$(INTEG)/bin/pip install -q --upgrade pip
	$(INTEG)/bin/pip install -q torch==2.13.0
	# cachetools: imported by verl 0.9.1's agent loop (verl/workers/rollout/router.py), not declared by it.
	# jmespath: TRL's tool-call parser (the multi-turn adapter) needs it on transformers < 5.13.
	$(INTEG)/bin/pip install -q -e '.[dev,ray]' -e './clients[datasets]' ./native verl==0.9.1 trl==1.20.0 \
		transformers==5.10.4 cachetools==8.0.5 jmespath==1.1.0
	touch $(INTEG_STAMP)

test-integrations: $(INTEG_STAMP)
	# In file order (-p no:randomly): these drive trainers and clusters; `make test` is the randomised suite.
	$(INTEG)/bin/python -m pytest -q -p no:cacheprovider -p no:randomly tests/test_client_integrations.py \
		tests/test_client_verl.py tests/test_client_verl_multiturn.py tests/test_client_trl.py \
		tests/test_client_trl_multiturn.py tests/test_client_datasets.py tests/test_client_live.py \
		tests/test_ray_batch.py tests/test_ray_service.py tests/test_ray_service_faults.py tests/test_ray_service_cancel.py
	# The long search over the reward grammar (docs/reward.md): minutes, so here rather than in `make test`.
	$(INTEG)/bin/python -m pytest -q -p no:cacheprovider -m slow tests/test_vaora_honest.py
	$(MAKE) test-protocols

# The environment protocols' own clients against the server, which runs from .venv: openenv-core's
# GenericEnvClient, HTTP models, harness session and validator; verifiers 0.4 scoring
# vaora_client.verifiers. Two venvs of their own: verifiers 0.4.0 pins mcp==2.0.0, which the fastmcp that
# openenv-core pulls cannot import (and the server pins mcp==2.3.0).
$(OPENENV_STAMP):
	test -x $(OPENENV)/bin/python || $(PYTHON) -m venv $(OPENENV)
	$(OPENENV)/bin/pip install -q --upgrade pip
	$(OPENENV)/bin/pip install -q openenv-core==0.3.0 httpx pytest pytest-timeout
	touch $(OPENENV_STAMP)

$(VERIFIERS_STAMP): clients/pyproject.toml
	test -x $(VERIFIERS)/bin/python || $(PYTHON) -m venv $(VERIFIERS)
	$(VERIFIERS)/bin/pip install -q --upgrade pip
	$(VERIFIERS)/bin/pip install -q -e './clients[verifiers]' pytest pytest-timeout
	touch $(VERIFIERS_STAMP)

test-protocols: install $(OPENENV_STAMP) $(VERIFIERS_STAMP)
	VAORA_TEST_SERVER_PYTHON=$(abspath $(BIN)/python) $(OPENENV)/bin/python -m pytest -q -p no:cacheprovider \
		tests/test_openenv_client.py
	VAORA_TEST_SERVER_PYTHON=$(abspath $(BIN)/python) $(VERIFIERS)/bin/python -m pytest -q -p no:cacheprovider \
		tests/test_client_verifiers.py

# Mutation testing of the reward's pure code and the claims (mutmut; [tool.mutmut] in pyproject.toml):
# each mutant is a small change the tests must notice. Long (tens of minutes on 2 cores): not in CI.
# The score and every survivor's reason are in benchmarks/mutation.md.
# mutmut runs the tests in a copy of the checkout (mutants/), so the reference data the tests read beside
# the checkout is named by its settings (their defaults: shared/ beside the checkout).
MUTATION_DATA := VAORA_PHYRE_DEV=$${VAORA_PHYRE_DEV:-$(CURDIR)/../shared/reference/phyre_dev.jsonl} \
	VAORA_VTOOLS_DEV=$${VAORA_VTOOLS_DEV:-$(CURDIR)/../shared/reference/vtools_dev.jsonl} \
	VAORA_PAPER_TEX=$${VAORA_PAPER_TEX:-$(CURDIR)/../shared/paper/vaora-paper.tex} \
	VAORA_VTOOLS_LEVELS=$${VAORA_VTOOLS_LEVELS:-$(CURDIR)/../shared/reference/vtools/levels} \
	VAORA_CRAFT_REFERENCE=$${VAORA_CRAFT_REFERENCE:-$(CURDIR)/../shared/reference/craft}

mutation: install
	$(MUTATION_DATA) $(BIN)/mutmut run --max-children 1 $(MUTANTS) || true
	$(BIN)/python benchmarks/mutation_summary.py

$(PY310_STAMP): clients/pyproject.toml
	test -x $(PY310)/bin/python || PYENV_VERSION=3.10.13 python3.10 -m venv $(PY310)
	$(PY310)/bin/pip install -q 'pytest>=8' 'pytest-timeout>=2.3' 'hypothesis>=6.100' 'tqdm>=4.66' -e ./clients
	touch $(PY310_STAMP)

test-client-py310: install $(PY310_STAMP)
	VAORA_TEST_SERVER_PYTHON=$(abspath $(BIN)/python) $(PY310)/bin/python -m pytest -q -p no:cacheprovider \
		$(CLIENT_TESTS)

bench: install
	$(BIN)/python benchmarks/speed_phyre.py
	$(BIN)/python benchmarks/fidelity_phyre.py

# Build and run the Docker image on a base image (default python:3.11-slim), check /readyz and one /reward.
# TORCH_WHEEL=<a local CPU torch 2.13.0 wheel> builds without download.pytorch.org; PIP_CA=<CA bundle>
# for a network behind a TLS-inspecting proxy.
BASE ?= python:3.11-slim
docker-smoke:
	TORCH_WHEEL="$(TORCH_WHEEL)" PIP_CA="$(PIP_CA)" docker/smoke.sh $(BASE)

clean:
	rm -rf $(VENV) $(INTEG) $(OPENENV) $(VERIFIERS) $(PY310) node_modules native/.box2d
