# The two commands of README.md: `make test` (the test command) and `make demo` (workflow issue).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: test install clean demo

$(BIN)/.installed: pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[test]'
	touch $@

install: $(BIN)/.installed

test: $(BIN)/.installed
	OMP_NUM_THREADS=2 $(BIN)/python -m pytest tests

# the default study (config/config.yaml): simulate, analyse, tables, state diagram, HTML report
demo: $(BIN)/.installed
	PATH=$(abspath $(BIN)):$$PATH OMP_NUM_THREADS=1 $(BIN)/snakemake --cores 2 --workflow-profile workflow/profiles/default
	PATH=$(abspath $(BIN)):$$PATH $(BIN)/snakemake --cores 2 --workflow-profile workflow/profiles/default --report results/report.html

clean:
	rm -rf $(VENV) build *.egg-info
