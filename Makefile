# radarloc: every target sets up its own virtual environment from the pinned constraints.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
CONSTRAINTS := requirements/constraints.txt
PIP := $(BIN)/python -m pip --disable-pip-version-check
# The compiled-kernel tests run again for these CPUs (numba generates their code on any x86
# machine), each from an empty cache: code generation differs between CPUs.
KERNEL_CPUS ?= generic znver1

.PHONY: demo test test-kernels lint venv clean bench bench-quick fuzz

venv: $(STAMP)

$(STAMP): pyproject.toml $(CONSTRAINTS)
	@echo "==> creating $(VENV) with $(PYTHON)"
	$(PYTHON) -m venv $(VENV)
	@echo "==> installing radarloc and its pinned dependencies (a few minutes on a fresh machine)"
	@{ PYTHONUNBUFFERED=1 $(PIP) install --progress-bar off -c $(CONSTRAINTS) -e '.[test]' 2>&1; echo $$? > $(VENV)/.pip-rc; } \
	  | grep --line-buffered -E '^(Collecting|Successfully|ERROR|error)' | sed 's/^/    /'; \
	  exit $$(cat $(VENV)/.pip-rc)
	@echo "==> compiling and self-testing the numba kernels (radarloc compile, once: 1-2 minutes)"
	$(BIN)/radarloc compile || echo "    (radarloc will use its numpy paths on this machine)"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/radarloc demo

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks fuzz

test: $(STAMP)
	$(BIN)/ruff check src tests benchmarks fuzz
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest
	$(MAKE) --no-print-directory test-kernels

# The kernel tests under each of KERNEL_CPUS from a cold cache, side by side (one a core).
test-kernels: $(STAMP)
	@echo "==> kernel tests for CPUs $(KERNEL_CPUS), each from an empty numba cache"
	@pids=""; for cpu in $(KERNEL_CPUS); do \
	  dir=$$(mktemp -d); \
	  ( RADARLOC_CACHE_DIR=$$dir NUMBA_CPU_NAME=$$cpu NUMBA_CPU_FEATURES= RADARLOC_NUMBA=on \
	    OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -q -p no:cacheprovider tests/test_accel.py \
	    > $$dir.log 2>&1; rc=$$?; echo "    $$cpu: $$(tail -n 1 $$dir.log)"; \
	    [ $$rc -eq 0 ] || cat $$dir.log; rm -rf $$dir $$dir.log; exit $$rc ) & pids="$$pids $$!"; \
	done; rc=0; for p in $$pids; do wait $$p || rc=1; done; exit $$rc

BENCH_STAMP := $(VENV)/.bench-stamp

$(BENCH_STAMP): $(STAMP) requirements/bench.txt
	$(PIP) install --quiet -c $(CONSTRAINTS) -r requirements/bench.txt
	touch $(BENCH_STAMP)

# (compile: the kernels' cache may be another folder's, RADARLOC_CACHE_DIR; a no-op once built)
bench: $(BENCH_STAMP)
	$(BIN)/radarloc compile
	OPENBLAS_NUM_THREADS=1 $(BIN)/python benchmarks/run.py $(BENCH_ARGS)

bench-quick: $(BENCH_STAMP)
	$(BIN)/radarloc compile
	OPENBLAS_NUM_THREADS=1 $(BIN)/python benchmarks/run.py --quick

fuzz: $(STAMP)
	OPENBLAS_NUM_THREADS=1 $(BIN)/python fuzz/run.py --examples $(or $(FUZZ_EXAMPLES),1000)

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache .ruff_cache .hypothesis
