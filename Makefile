# Every target does its own set-up on a fresh machine with only Python 3.11.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python -m manipulability.paper --out results/paper-figures
	MPLBACKEND=Agg $(BIN)/actdesign run configs/paper_case1_vs_case2.yaml --out results/paper
	@echo "report: results/paper/report.md (figures in results/paper/figures/)"

test: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python -m pytest -q -n 2 tests

bench: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python benchmarks/run_all.py

clean:
	rm -rf $(VENV) results .pytest_cache
