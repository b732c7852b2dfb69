# Two commands on a fresh machine: `make run` (main job) and `make test` (test suite).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run quick simulate test test-portable chromium lint clean

# Python writes the bytecode of what it imports into .venv and the checkout's __pycache__
# folders, even where PYTHONDONTWRITEBYTECODE is set: else every process (each sweep worker,
# each test process) compiles jax, scipy and the rest from source again, ~10 s each.
# Written as first imported, rather than all of site-packages at install (uv's
# --compile-bytecode: 49 s of the install on a 2-core machine, against 4 s without).
unexport PYTHONDONTWRITEBYTECODE

# uv resolves and installs the same versions as pip in a fraction of the time; pip is the
# fallback where uv cannot be installed.  The venv is made without pip (ensurepip: ~10 s)
# unless the fallback needs it.  Then the eq-28 fit's numba kernels are compiled once into
# their cache, so that parallel sweep workers and test processes load them instead of each
# compiling them.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv --without-pip $(VENV)
	($(PYTHON) -m pip install --quiet --root-user-action=ignore --target $(VENV)/uv uv && \
	  $(VENV)/uv/bin/uv pip install --quiet --python $(BIN)/python -e ".[test]") || \
	  ($(BIN)/python -m ensurepip --upgrade && $(BIN)/python -m pip install --quiet -e ".[test]")
	$(BIN)/python -c "from iadsim.analysis.fast_fit import compile_kernels; compile_kernels()"
	touch $(STAMP)

run: $(STAMP)
	OPENBLAS_NUM_THREADS=1 $(BIN)/iadsim reproduce -o out/reproduce

quick: $(STAMP)
	OPENBLAS_NUM_THREADS=1 $(BIN)/iadsim reproduce --quick -o out/reproduce-quick

simulate: $(STAMP)
	$(BIN)/iadsim simulate --case free-flight --kappa-hat 3 --eta-hat 2 --cmq neutral -o out/free-flight-k3-e2.csv

# The browser tests of the interactive reports need Debian's headless Chromium.
chromium:
	command -v chromium >/dev/null || (apt-get update -qq && apt-get install -y -qq chromium)

# The suite, then its physics (tests/validation) again under numeric kernels that are not
# this machine's: another OpenBLAS core type and XLA's CPU code one instruction set lower
# (tools/other_kernels.py says which it chose).  Kernels round differently, and the answers
# must not depend on the machine's.
PYTEST := env OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/python -m pytest -n 2 --dist loadfile -q
OTHER_KERNELS := $(BIN)/python tools/other_kernels.py

test: $(STAMP) chromium
	$(PYTEST)
	$(OTHER_KERNELS) -- $(PYTEST) tests/validation

# The whole suite under each of the other kernel settings, one at a time.
test-portable: $(STAMP) chromium
	$(PYTEST)
	$(OTHER_KERNELS) --blas -- $(PYTEST)
	$(OTHER_KERNELS) --xla -- $(PYTEST)

lint: $(STAMP)
	$(BIN)/ruff check src tests

clean:
	rm -rf $(VENV) out
