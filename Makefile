# The two commands a newcomer needs: `make run` and `make test`. Both install what they need.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
NODE_STAMP := frontend/node_modules/.installed
DIST := frontend/dist/index.html
FRONTEND_SOURCES := $(shell find frontend/src -type f) frontend/index.html frontend/vite.config.ts

.PHONY: run test test-fast test-fast-loaded lint api-types chromium format bench docs clean wheel image

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

$(NODE_STAMP): frontend/package.json frontend/package-lock.json
	cd frontend && npm ci --no-audit --no-fund
	touch $(NODE_STAMP)

$(DIST): $(NODE_STAMP) $(FRONTEND_SOURCES)
	cd frontend && npm run build

# The server on the simulated rig, with the UI at http://127.0.0.1:8000/; a developer's data
# stays in the checkout's data/ (an installed gyre keeps it in the user's data directory).
run: $(STAMP) $(DIST)
	$(BIN)/gyre serve --data-dir data

# The whole product as one wheel in dist/ (the code, the built UI and the example files), built
# from the sdist beside it, as pip would build it from that.
wheel: $(STAMP) $(DIST)
	rm -rf dist
	$(BIN)/python -m build

# The Docker image, told the version and commit that its build context (without .git) lacks.
image: $(STAMP)
	GYRE_VERSION="$$($(BIN)/python -m setuptools_scm)" \
	GYRE_COMMIT="$$(git rev-parse HEAD)" docker compose -f docker/compose.yaml build

lint: $(STAMP) $(NODE_STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m app.api.openapi_dump | (cd frontend && npm run --silent api-types:check) \
		|| { echo "frontend/src/api-schema.d.ts is stale: run make api-types" >&2; exit 1; }
	cd frontend && npm run typecheck && npm run format:check

# The UI's API types (frontend/src/api-schema.d.ts), generated from the app's OpenAPI schema.
api-types: $(STAMP) $(NODE_STAMP)
	$(BIN)/python -m app.api.openapi_dump | (cd frontend && npm run --silent api-types)

# Debian's Chromium for the browser tests (never a downloaded browser build).
chromium:
	bash .ci/chromium.sh

test: lint chromium $(DIST)
	$(BIN)/pytest

# Everything but the slow statistical and end-to-end tests.
test-fast: lint
	$(BIN)/pytest -m "not slow"

# The fast suite while two busy loops hold both cores: no test may depend on the machine's speed.
test-fast-loaded: $(STAMP)
	$(PYTHON) -c 'while True: pass' & one=$$!; $(PYTHON) -c 'while True: pass' & two=$$!; \
	trap 'kill $$one $$two' EXIT; $(BIN)/pytest -m "not slow" -q -x

format: $(STAMP) $(NODE_STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .
	cd frontend && npm run format

# Every benchmark once, into benchmarks/results.json; the README's speed table and the numbers of
# the docs that quote it are then written from it (make docs). GYRE_BENCH_POSTGRES_URL, an empty
# PostgreSQL database, adds the fit of stored data on it.
bench: $(STAMP)
	rm -f benchmarks/results.json
	$(BIN)/python benchmarks/sim_speed.py
	$(BIN)/python benchmarks/vision_speed.py
	$(BIN)/python benchmarks/fit_speed.py
	$(BIN)/python benchmarks/env_speed.py
	$(BIN)/python benchmarks/reproduce_time.py
	$(BIN)/python benchmarks/api_fit.py
	$(BIN)/python benchmarks/service_timing.py --video on --clients 100 --mjpeg 20 --pollers 10 \
		--repeat 3
	$(BIN)/python benchmarks/service_timing.py --video both
	$(BIN)/python benchmarks/service_timing.py --video both --sim-speed 20 --clients 0 --mjpeg 0 \
		--pollers 1 --poll-hz 1 --duration 20 --rounds 24
	$(BIN)/python benchmarks/db_growth.py
	$(BIN)/python benchmarks/export_speed.py
	$(BIN)/python benchmarks/video_codecs.py
	$(BIN)/python benchmarks/fit_scale.py
	if [ -n "$$GYRE_BENCH_POSTGRES_URL" ]; then \
		$(BIN)/python benchmarks/fit_scale.py --db-url "$$GYRE_BENCH_POSTGRES_URL"; fi
	$(BIN)/python benchmarks/fit_load.py
	$(BIN)/python benchmarks/settle.py
	$(BIN)/python -m doc_numbers

# Every generated number of README.md and docs/*.md rewritten from its committed artifact
# (tests/test_docs_numbers.py fails while one differs).
docs: $(STAMP)
	$(BIN)/python -m doc_numbers

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache frontend/node_modules frontend/dist build dist
