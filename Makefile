# Two commands do everything on a fresh machine (Python, pip and gcc are all it needs).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)

.PHONY: run test test-slow bench install derive clean wheel readme

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test,dask,parquet]"
	rm -f $(VENV)/.installed-* && touch $(STAMP)

install: $(STAMP)

# the paper as a report: reproduction/report.md, its figures and the CSV behind each
run: $(STAMP)
	$(BIN)/impactdamper reproduce --out reproduction

# two workers, a test file each (a file's module-level fixtures are built once)
PYTEST_WORKERS ?= 2
test: $(STAMP)
	$(BIN)/impactdamper derive --check
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile -m "not slow"

# the tests left out of `make test` (tests/conftest.py: SLOW), half a minute or more each
test-slow: $(STAMP)
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile -m slow

# numbalsoda (the compiled peer) needs gfortran to build; without it the benchmark says the peer is missing
bench: $(STAMP)
	$(BIN)/python -c "import numbalsoda" 2>/dev/null || $(BIN)/python -m pip install --quiet "numbalsoda>=0.3.4" || \
		echo "numbalsoda could not be installed (needs gfortran): benchmarking without it"
	$(BIN)/python benchmarks/bench.py --out benchmarks/RESULTS.md
	$(BIN)/python benchmarks/bench_design.py --out benchmarks/RESULTS_design.md
	$(BIN)/python benchmarks/bench_diagnose.py --out benchmarks/RESULTS_diagnose.md
	$(BIN)/python benchmarks/catalogue_detection.py --seeds 2054 2058 2072 2084 2132 \
		--json benchmarks/RESULTS_catalogue_detection.json --out docs/catalogue_detection.md

# the README's measured numbers (markers <!--n:KEY-->) from one run, the test suite included
readme: $(STAMP)
	$(BIN)/python scripts/readme_numbers.py README.md

# a wheel for dask workers (and any machine without the repository): dist/impactdamper-VERSION-py3-none-any.whl
wheel: $(STAMP)
	rm -f dist/impactdamper-*.whl
	$(BIN)/python -m pip wheel --quiet --no-deps -w dist .

derive: $(STAMP)
	$(BIN)/impactdamper derive

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache

# the blind catalogue (tests/blind_catalogue.py), scored by tests/blind_evaluate.py: the two tune halves the
# thresholds were chosen on (seeds 0-124 and 2016-2140 even) and a held-out half nobody had seen before it
# was scored here (seeds 6805-6929 odd)
# and whether each friction_higher_order recording is visible against the best refitted cubic (the label's premise)
.PHONY: catalogue
catalogue: $(STAMP)
	nice -n 10 $(BIN)/python tests/blind_catalogue.py --out catalogue/tune --half tune --jobs 2
	nice -n 10 $(BIN)/python tests/blind_catalogue.py --out catalogue/tune-2016 --half tune --first-seed 2016 --jobs 2
	nice -n 10 $(BIN)/python tests/blind_catalogue.py --out catalogue/holdout-6804 --half holdout --first-seed 6804 --jobs 2
	$(BIN)/python tests/blind_evaluate.py catalogue/tune --jobs 2 --keep catalogue/tune-diagnoses --out catalogue/tune-report.md --json catalogue/tune-scores.json
	$(BIN)/python tests/blind_evaluate.py catalogue/tune-2016 --jobs 2 --keep catalogue/tune2-diagnoses --out catalogue/tune2-report.md --json catalogue/tune2-scores.json
	$(BIN)/python tests/blind_evaluate.py catalogue/holdout-6804 --jobs 2 --keep catalogue/holdout-diagnoses --out docs/blind_catalogue.md --json catalogue/holdout-scores.json
	$(BIN)/python tests/blind_flight_gains.py catalogue/tune:catalogue/tune-diagnoses catalogue/tune-2016:catalogue/tune2-diagnoses --json catalogue/tune-flight-gains.json
	$(BIN)/python tests/blind_flight_gains.py catalogue/holdout-6804:catalogue/holdout-diagnoses --json catalogue/holdout-flight-gains.json
	$(BIN)/python tests/blind_friction_premise.py catalogue/tune catalogue/tune-2016 --out docs/blind_friction_premise.json --jobs 2
