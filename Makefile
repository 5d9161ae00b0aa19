# pointlift — `make demo` and `make test` do all the set-up they need (idempotent).
SHELL := /bin/bash
PY    := .venv/bin/python
PIP   := .venv/bin/pip
APT_PKGS := libegl1 libgl1-mesa-dri libegl-mesa0 libgbm1 chromium chromium-driver openssl
export ANNY_CACHE_DIR ?= $(CURDIR)/.cache/anny
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: setup setup-system setup-py setup-web demo lint test test-py test-web bench bench-gpu bench-gpu-dry gpu-wheels gpu-pack gpu-collect fuzz clean help

help:  ## list targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed 's/:.*## /\t/'

setup: setup-system setup-py setup-web  ## install everything `demo` and `test` need

# Debian packages for headless EGL and the browser tests (apt only as root)
setup-system: .cache/system.stamp
.cache/system.stamp:
	@mkdir -p .cache
	@missing=$$(for p in $(APT_PKGS); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q $$missing; \
	  else echo "please install (as root): apt-get install $$missing" >&2; exit 1; fi; \
	fi
	@python3 -c 'import sys, venv; assert sys.version_info >= (3, 10)' 2>/dev/null || \
	  { echo "please install Python >= 3.10 with venv (Debian: apt-get install python3 python3-venv)" >&2; exit 1; }
	@node -e 'const [a,b]=process.versions.node.split(".").map(Number); process.exit(a>22||(a==22&&b>=12)||(a==20&&b>=19)?0:1)' 2>/dev/null || \
	  { echo "please install Node.js 20.19+ or 22.12+ with npm (https://nodejs.org; Vite 8 needs it)" >&2; exit 1; }
	@touch $@

setup-py: .venv/.stamp
.venv/.stamp: requirements.lock pyproject.toml
	@test -x $(PY) || python3 -m venv .venv
	@# torch and its CUDA libraries take about 6.5 GiB once installed, and pip holds ~3 GB of wheels
	@# beside them while it installs: say so up front rather than fail half-way with ENOSPC
	@$(PY) -c 'import torch' 2>/dev/null || { free=$$(df -Pk .venv | awk 'NR==2 {print int($$4 / 1048576)}'); \
	  [ "$$free" -ge 10 ] || { echo "setup: .venv needs about 10 GiB free while it installs (6.5 GiB stay); $(CURDIR) has $$free GiB" >&2; exit 1; }; }
	$(PIP) install -q --disable-pip-version-check -r requirements.lock
	$(PIP) install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

setup-web: web/node_modules/.stamp
web/node_modules/.stamp: web/package.json web/package-lock.json
	cd web && npm ci --no-audit --no-fund --loglevel=error
	cd web && npm run build --silent
	@touch $@

demo: setup  ## build a person from PyPI anny and open the viewer on it
	$(PY) -m pointlift.demo

lint: setup  ## quality gates: ruff (lint + format), mypy on src/, biome (lint + format) on web/
	$(PY) -m ruff check src tests bench
	$(PY) -m ruff format --check src tests bench
	$(PY) -m mypy
	cd web && npx biome lint . && npx biome format .

test: setup lint test-py test-web  ## every suite (Python, web units, browser e2e), after the gates

test-py:
	$(PY) -m pytest -q

test-web:
	cd web && npm test --silent

# minutes per reader (ply pcd obj mtl gltf glb); failures land in tests/regressions/
FUZZ_MINUTES ?= 30
fuzz: setup-py setup-web  ## fuzz every file reader for FUZZ_MINUTES each (hypothesis); new crashes -> tests/regressions/
	PYTHONPATH=src $(PY) tests/fuzz_readers.py --minutes $(FUZZ_MINUTES)
	cd web && POINTLIFT_FUZZ_MINUTES=$(FUZZ_MINUTES) npx vitest run --config vitest.config.ts tests/unit/ply-hostile.test.ts tests/unit/pcd-hostile.test.ts

bench: setup  ## run every benchmark in bench/, write bench/results/
	$(PY) bench/run.py

# The GPU measurements (issue 15; bench/README.md "GPU script"). bench-gpu needs no setup:
# on the GPU machine it runs on that machine's own python3 with what .gpu/ carries.
bench-gpu:  ## GPU measurements in one go (on the GPU machine; results into OUT or .cache/gpu-out)
	bash bench/gpu.sh

bench-gpu-dry: setup-py  ## the GPU script's dry run on this CPU (tiny sizes; also in make test)
	bash bench/gpu.sh --dry-run

gpu-wheels:  ## cp312 wheels the GPU machine lacks, unpacked into .gpu/site (to carry)
	bash bench/gpu/pack.sh wheels

gpu-pack:  ## all of .gpu/ to carry: wheels, people, EGL loader debs (checks the 64 MiB limit)
	bash bench/gpu/pack.sh

gpu-collect:  ## DIR=folder-of-a-GPU-run: into bench/results/gpu/ + the results README; run to .gpu/run
	@test -n "$(DIR)" || { echo "usage: make gpu-collect DIR=folder the run's files came back to" >&2; exit 2; }
	$(PY) bench/gpu/collect.py $(DIR)

clean:
	rm -rf .venv web/node_modules web/dist .cache
