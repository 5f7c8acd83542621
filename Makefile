# screwgrasp: the two commands a newcomer runs are `make demo` and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PYTEST_ARGS ?=

.PHONY: demo test test-all lint bench compose-config client-check install clean help numbers

help:
	@echo "make demo            install (when needed) and run the simulated end-to-end demo"
	@echo "make test            install (when needed) and run the tests (slow ones skipped)"
	@echo "make test-all        the tests, slow ones included"
	@echo "make lint            ruff and mypy"
	@echo "make bench           the SOCP benchmark (fast path vs cvxpy reference)"
	@echo "make compose-config  validate docker-compose.yml"
	@echo "make client-check    install the client alone in a fresh venv (no torch/open3d/pybullet/cvxpy)"
	@echo "make numbers         rerun every measurement the README quotes (docs/numbers.json), then render its figures"

$(STAMP): pyproject.toml constraints.txt scripts/install.sh scripts/gen_proto.sh proto/screwgrasp/v1/planner.proto proto/screwgrasp/v1/wire_codec.py
	scripts/install.sh $(VENV)
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/screwgrasp demo

test: $(STAMP)
	$(PY) -m pytest $(PYTEST_ARGS)

test-all: $(STAMP)
	$(PY) -m pytest -m "slow or not slow" $(PYTEST_ARGS)

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy screwmetric screwgrasp service models sim_harness client/screwgrasp_client

bench: $(STAMP)
	$(VENV)/bin/screwgrasp bench socp --n 200 --json

client-check:
	scripts/check_client_install.sh

# Every measurement README.md quotes, as its own command (screwgrasp numbers list), into docs/numbers.json;
# then README's marked regions from that file. NUMBERS_ARGS="--only plan --only socp" reruns a few.
# A failed measurement keeps its old entry: the README is rendered anyway and make exits non-zero.
NUMBERS_ARGS ?=
numbers: $(STAMP)
	@status=0; $(PY) -m screwgrasp numbers run $(NUMBERS_ARGS) || status=$$?; \
	$(PY) -m screwgrasp numbers render && exit $$status

compose-config:
	@if command -v docker-compose >/dev/null 2>&1; then docker-compose -f docker-compose.yml config -q; \
	elif docker compose version >/dev/null 2>&1; then docker compose -f docker-compose.yml config -q; \
	else echo "no docker-compose: apt-get install docker-compose (Debian) to validate the file" >&2; exit 1; fi
	@echo "docker-compose.yml: valid"

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
