# Each target creates its own virtual environment (.venv) from PyPI, so a fresh
# machine with Python 3.11 and pip needs nothing else.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= results

.PHONY: demo test test-fast venv bench clean

$(BIN)/activate: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install -e '.[test]'
	touch $@

venv: $(BIN)/activate

demo: venv
	$(BIN)/dualarm simulate --controller both --out $(OUT)

# The import contracts of pyproject.toml (the architecture), then every test.
test: venv
	bash scripts/system-deps.sh
	$(BIN)/lint-imports
	$(BIN)/python -m pytest

# The contracts and the tests not marked slow (no long co-simulation, no render): a minute or two.
test-fast: venv
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -m "not slow"

# The benchmarks print their figures; bench_cosim.py builds the FMUs of both runtimes (the
# standalone ones need gcc and mingw-w64, which system-deps.sh installs) and a small C host.
bench: venv
	bash scripts/system-deps.sh
	$(BIN)/python benchmarks/bench_core.py
	$(BIN)/python benchmarks/bench_cosim.py

clean:
	rm -rf $(VENV) $(OUT) build fmus-build
