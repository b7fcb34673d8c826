# camtrack: `make run` starts the service on embedded defaults; `make test` runs the suite.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)

.PHONY: install run test bench plan scenes clean fuzz audit load

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	@rm -f $(VENV)/.installed-*
	@touch $@

install: $(STAMP)

run: install
	@echo "camtrack: open the page at http://localhost:$${CAMTRACK_PORT:-8000}/ (3D viewer on port $${CAMTRACK_VIEWER_PORT:-8080})"
	$(BIN)/python -m app

plan: install
	$(BIN)/camtrack plan factory --out /tmp/camtrack-factory-plan.json

test: install
	bash scripts/ensure_chromium.sh
	CAMTRACK_TEST_POSTGRES_URL="$$(bash scripts/ensure_postgres.sh)" $(BIN)/python -m pytest -q

# longer fuzzing: schemathesis and the importer fuzzers with a larger, random budget
FUZZ_EXAMPLES ?= 500
fuzz: install
	CAMTRACK_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) CAMTRACK_FUZZ_RANDOM=1 $(BIN)/python -m pytest -q -s \
		tests/test_fuzz_api.py tests/test_fuzz_importers.py

# vulnerability audit of the installed, pinned dependencies (needs PyPI's JSON API or OSV)
audit: install
	$(BIN)/pip-audit --strict --progress-spinner off --skip-editable

# 50 clients for 60 s against a real uvicorn; writes benchmarks/results/load.json
load: install
	$(BIN)/python benchmarks/load_test.py

bench: install
	bash scripts/ensure_chromium.sh
	$(BIN)/python benchmarks/bench_planners.py
	$(BIN)/python benchmarks/bench_api.py
	$(BIN)/python benchmarks/bench_page.py
	$(BIN)/python benchmarks/bench_storm.py
	$(BIN)/python benchmarks/load_test.py

scenes: install
	$(BIN)/python scripts/make_scenes.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis
