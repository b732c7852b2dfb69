# Two commands on a fresh machine: `make run` (main job) and `make test` (test suite).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run quick simulate test chromium lint clean

# uv resolves and installs the same versions as pip in a fraction of the time; pip is the
# fallback where uv cannot be installed.  --compile-bytecode as pip does: where
# PYTHONDONTWRITEBYTECODE is set, every process would otherwise compile its imports anew.
# Then the eq-28 fit's numba kernels are compiled once into their cache, so that parallel
# sweep workers and test processes load them instead of each compiling them.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	($(BIN)/pip install --quiet uv && \
	  $(BIN)/uv pip install --quiet --compile-bytecode --python $(BIN)/python -e ".[test]") || \
	  $(BIN)/pip install --quiet -e ".[test]"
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

test: $(STAMP) chromium
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/python -m pytest -n 2 --dist loadfile -q

lint: $(STAMP)
	$(BIN)/ruff check src tests

clean:
	rm -rf $(VENV) out
