# Every target does its own set-up on a fresh machine with only Python 3.11.
# Installs come from constraints.txt, the exact versions the suite is green with; `make test-latest` installs the
# newest versions pyproject.toml allows into a venv of its own, so a breaking release is seen before it is locked.
PYTHON ?= python3
# Bytecode caches are written (into this checkout's __pycache__ folders and the venv) even where the environment says
# PYTHONDONTWRITEBYTECODE: without them every test process and every `actdesign` a test starts compiles the project
# and pytest rewrites every test module again, about a second per process
unexport PYTHONDONTWRITEBYTECODE
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LATEST := .venv-latest
NB_STAMP := $(VENV)/.notebooks-installed

.PHONY: demo test test-slow test-full lint test-latest lock bench docs notebooks clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade "pip==26.3.1"
	$(BIN)/python -m pip install -q -c constraints.txt -e ".[dev,osim]"
	touch $(STAMP)

demo: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python -m manipulability.paper --out results/paper-figures
	MPLBACKEND=Agg $(BIN)/actdesign run configs/paper_case1_vs_case2.yaml --out results/paper
	@echo "report: results/paper/report.md (figures in results/paper/figures/)"

lint: $(STAMP)
	$(BIN)/ruff check manipulability optimize actdesign_cli.py
	$(BIN)/mypy

PYTEST := MPLBACKEND=Agg $(BIN)/python -m pytest -q -n 2 --dist loadgroup

# lint and the fast tier; `make test-slow` runs the slow one (brute-force and IPOPT references, long real-process
# tests: tests/conftest.py SLOW), `make test-full` both; CI runs both. ruff runs first (a second); mypy (about 30 s
# single-threaded on a fresh clone) runs beside the tests, its output shown after them, and either failing fails the
# target: run before the tests, it left one core idle. Beside mypy, the library's numba kernel is compiled once into
# its cache (about 11 s the first time in a checkout) before the test workers start, so that they load it instead
# of each compiling it
test: $(STAMP)
	$(BIN)/ruff check manipulability optimize actdesign_cli.py
	@typed_out=$$(mktemp); $(BIN)/mypy > $$typed_out 2>&1 & typed=$$!; \
	$(BIN)/python -c "from manipulability.section import compile_kernel; compile_kernel()" && \
	$(PYTEST) -m "not slow" tests; tested=$$?; \
	wait $$typed; typed_rc=$$?; cat $$typed_out; rm -f $$typed_out; \
	test $$typed_rc -eq 0 && test $$tested -eq 0

test-slow: $(STAMP)
	$(PYTEST) -m slow tests

test-full: lint
	$(PYTEST) tests

# the newest allowed versions, unlocked: run it to see whether a new release breaks the fast tier, then `make lock`
test-latest:
	$(PYTHON) -m venv $(LATEST)
	$(LATEST)/bin/python -m pip install -q --upgrade pip
	$(LATEST)/bin/python -m pip install -q --upgrade --upgrade-strategy eager -e ".[dev,notebooks,osim]"
	$(LATEST)/bin/ruff check manipulability optimize actdesign_cli.py
	$(LATEST)/bin/mypy
	MPLBACKEND=Agg $(LATEST)/bin/python -m pytest -q -n 2 --dist loadgroup -m "not slow" tests

# rewrite constraints.txt from the venv of `make test-latest` (after it passed; it holds the notebooks and osim extras)
lock:
	$(LATEST)/bin/python -m pip freeze --exclude-editable | grep -v "^actdesign" > constraints.txt

bench: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python benchmarks/run_all.py

# the notebooks executed into HTML for reading without Jupyter (results/notebooks/*.html); installs the notebooks
# extra (JupyterLab, nbconvert) from the lock: then `.venv/bin/jupyter lab notebooks/` opens them
$(NB_STAMP): $(STAMP)
	$(BIN)/python -m pip install -q -c constraints.txt -e ".[dev,notebooks]"
	touch $(NB_STAMP)

notebooks: $(NB_STAMP)
	mkdir -p results/notebooks
	$(BIN)/jupyter nbconvert --to html --execute --ExecutePreprocessor.timeout=600 \
		--output-dir results/notebooks notebooks/*.ipynb
	@echo "notebooks: results/notebooks/*.html"

# docs/STUDY_FILE.md, generated from the study schema (tests/test_cli_docs.py fails when it is stale)
docs: $(STAMP)
	$(BIN)/python -m optimize.study.docs > docs/STUDY_FILE.md.tmp && mv docs/STUDY_FILE.md.tmp docs/STUDY_FILE.md

clean:
	rm -rf $(VENV) $(LATEST) results .pytest_cache
