# camtrack: `make run` starts the service on embedded defaults; `make test` runs the suite.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)

.PHONY: install install-run kernels run test bench plan scenes clean fuzz audit load docker

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	@rm -f $(VENV)/.installed-*
	@touch $@

install: $(STAMP)

# `make run` needs only what running needs (no dev or bench extras); it prints the page's
# address once the server answers, with the viewer's real port (viser moves on when its port is taken)
RUN_STAMP := $(VENV)/.run-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)

$(RUN_STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e .
	@rm -f $(VENV)/.run-*
	@touch $@

install-run: $(RUN_STAMP)

# the planning kernels compiled ahead of time for this machine (numba's pycc, ~30 s), when the
# sources, numba, Python or the CPU changed; if it fails, they run under numba's JIT. And the
# sources' bytecode, written here because Python does not write it itself under
# PYTHONDONTWRITEBYTECODE (set on these machines and in many containers): without it every
# `camtrack` command compiles camtrack's modules again (~0.25 s of each CLI run)
kernels:
	-@$(BIN)/python -m compileall -q camtrack app
	-@$(BIN)/python -m camtrack.build_kernels --if-stale

run: install-run kernels
	@$(BIN)/python -m app & pid=$$!; trap 'kill $$pid 2>/dev/null; wait $$pid' INT TERM; \
	$(BIN)/python -m app.viewer.ready --pid $$pid; wait $$pid

plan: install kernels
	$(BIN)/camtrack plan factory --out /tmp/camtrack-factory-plan.json

test: install kernels
	bash scripts/ensure_chromium.sh
	bash scripts/ensure_nginx.sh >/dev/null
	CAMTRACK_TEST_POSTGRES_URL="$$(bash scripts/ensure_postgres.sh)" $(BIN)/python -m pytest -q

# longer fuzzing: schemathesis and the importer fuzzers with a larger, random budget
FUZZ_EXAMPLES ?= 500
fuzz: install
	HYPOTHESIS_PROFILE=explore CAMTRACK_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) CAMTRACK_FUZZ_RANDOM=1 $(BIN)/python -m pytest -q -s \
		tests/test_fuzz_api.py tests/test_fuzz_importers.py

# vulnerability audit of the installed, pinned dependencies (needs PyPI's JSON API or OSV)
audit: install
	$(BIN)/pip-audit --strict --progress-spinner off --skip-editable

# 50 clients for 60 s against a real uvicorn; writes benchmarks/results/load.json
load: install
	$(BIN)/python benchmarks/load_test.py

bench: install kernels
	bash scripts/ensure_chromium.sh
	$(BIN)/python benchmarks/bench_planners.py
	$(BIN)/python benchmarks/bench_quality.py
	$(BIN)/python benchmarks/bench_api.py
	$(BIN)/python benchmarks/bench_cli.py
	$(BIN)/python benchmarks/bench_page.py
	$(BIN)/python benchmarks/bench_storm.py
	$(BIN)/python benchmarks/bench_burst.py
	$(BIN)/python benchmarks/bench_maps.py
	$(BIN)/python benchmarks/bench_validate.py
	$(BIN)/python benchmarks/load_test.py

# build the image (on a local Debian base when no registry answers), run it, check health, a plan,
# a restart keeping the data volume, non-root (~4 min the first time; not part of `make test`)
docker:
	bash scripts/docker_check.sh

scenes: install
	$(BIN)/python scripts/make_scenes.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis
