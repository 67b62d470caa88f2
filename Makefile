# Two commands do everything on a fresh machine (Python, pip and gcc are all it needs).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)

.PHONY: run test bench install derive clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test,dask]"
	rm -f $(VENV)/.installed-* && touch $(STAMP)

install: $(STAMP)

# the paper as a report: reproduction/report.md, its figures and the CSV behind each
run: $(STAMP)
	$(BIN)/impactdamper reproduce --out reproduction

test: $(STAMP)
	$(BIN)/impactdamper derive --check
	$(BIN)/python -m pytest

# numbalsoda (the compiled peer) needs gfortran to build; without it the benchmark says the peer is missing
bench: $(STAMP)
	$(BIN)/python -c "import numbalsoda" 2>/dev/null || $(BIN)/python -m pip install --quiet "numbalsoda>=0.3.4" || \
		echo "numbalsoda could not be installed (needs gfortran): benchmarking without it"
	$(BIN)/python benchmarks/bench.py --out benchmarks/RESULTS.md

derive: $(STAMP)
	$(BIN)/impactdamper derive

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
