PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DOCS_STAMP := $(VENV)/.installed-docs
# docs/'s Python files by name: ruff would also reformat the chapters' code blocks
LINTED := src tests benchmarks studies docs/conf.py docs/public_api.py docs/_ext
SPHINX = MPLBACKEND=Agg $(BIN)/python -m sphinx -b html -W --keep-going -d docs/_build/doctrees docs docs/_build/html

.PHONY: demo test lint typecheck bench docs docs-fast clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

# the docs extra (Sphinx, furo, MyST, sphinx-gallery), installed once per change of pyproject
$(DOCS_STAMP): pyproject.toml $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[docs]"
	touch $(DOCS_STAMP)

demo: $(STAMP)
	MPLBACKEND=Agg $(BIN)/ndob reproduce --out out/paper

test: $(STAMP)
	$(BIN)/ruff check $(LINTED)
	$(BIN)/ruff format --check $(LINTED)
	$(BIN)/mypy
	# one worker per core, each test file in one worker (its loops compile once there)
	MPLBACKEND=Agg $(BIN)/python -m pytest -q -n auto --dist loadfile

lint: $(STAMP)
	$(BIN)/ruff check --fix $(LINTED)
	$(BIN)/ruff format $(LINTED)

typecheck: $(STAMP)
	$(BIN)/mypy

# make bench: every benchmarks/bench_*.py; a subset and options: make bench BENCH="issue19 -- --quick"
BENCH ?=
bench: $(STAMP)
	$(BIN)/python benchmarks/run.py $(BENCH)

# make docs: the site into docs/_build/html, offline, warnings as errors, the gallery executed
# (only the scripts changed since the last build run again); make docs-fast: not executed
docs: $(DOCS_STAMP)
	$(SPHINX)

docs-fast: $(DOCS_STAMP)
	$(SPHINX) -D plot_gallery=0

clean:
	rm -rf $(VENV) out docs/_build docs/gallery docs/reference/api
