# Set-up and the two commands of the README. Everything installs into .venv on first use.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: install run test lint bench clean system-deps

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,dev]'
	touch $@

install: $(BIN)/.installed       ## the virtual environment only (.venv, with the test and dev extras)

run: $(BIN)/.installed           ## every shipped experiment end to end, into runs/
	$(BIN)/pipeline run

# the independent MCAP reader of a test; without Node.js/npm that test is skipped (with its reason)
tools/mcap-js/node_modules/.installed: tools/mcap-js/package-lock.json
	@if command -v npm >/dev/null 2>&1; then \
	  (cd tools/mcap-js && npm ci --no-audit --no-fund --silent) && touch $@ \
	  || echo "warning: npm ci failed; the @mcap/core test will be skipped"; \
	else echo "warning: npm not found; the @mcap/core test will be skipped"; fi

# Debian's chromium renders the report in a test, and mesa-vulkan-drivers lets the headless
# Rerun viewer render (the screenshot test); installed when missing and we are root (on other
# machines those tests are skipped with their reason)
system-deps:
	@if ! command -v chromium >/dev/null 2>&1 && [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
	  || echo "warning: could not install chromium; the report-rendering test will be skipped"; fi
	@if ! ls /usr/share/vulkan/icd.d/*.json >/dev/null 2>&1 && [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers >/dev/null) \
	  || echo "warning: could not install mesa-vulkan-drivers; the screenshot test will be skipped"; fi

# one OpenBLAS thread in every test process, as the `pipeline` command runs (pipeline/__init__.py):
# the test workers already fill the cores, and BLAS threads on top of them only wait. Bytecode is
# cached even where the environment says not to (PYTHONDONTWRITEBYTECODE): otherwise each of the
# suite's `pipeline` processes compiles the package again (~0.3 s of its import) and pytest
# rewrites every test module again in each worker; __pycache__/ is ignored by git
test: lint tools/mcap-js/node_modules/.installed system-deps   ## the linters and the whole test suite
	PYTHONDONTWRITEBYTECODE= OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -q -n auto --maxprocesses 4

lint: $(BIN)/.installed
	$(BIN)/ruff check pipeline tests benchmarks
	$(BIN)/mypy

bench: $(BIN)/.installed         ## speed and accuracy figures (not asserted)
	$(BIN)/python benchmarks/bench_solver.py
	$(BIN)/python benchmarks/bench_pipeline.py
	$(BIN)/python benchmarks/bench_sweep.py
	$(BIN)/python benchmarks/bench_periodic.py
	$(BIN)/python benchmarks/bench_free_boundary.py
	$(BIN)/python benchmarks/bench_output.py
	$(BIN)/python benchmarks/bench_startup.py
	$(BIN)/python benchmarks/bench_shooting.py

clean:
	rm -rf $(VENV) runs
