# The two commands of README.md: `make test` (the test command) and `make demo` (workflow issue).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: test test-long install clean demo slurm-test

$(BIN)/.installed: pyproject.toml setup.py $(wildcard engine/native/*.c)
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[test]'
	touch $@

install: $(BIN)/.installed

# two pytest workers (pytest-xdist): most of the suite's time is torch.compile, which runs on one
# core per process; modules with a module fixture stay on one worker (xdist_group); one thread
# per worker and per subprocess (tests/conftest.py), so that the two do not oversubscribe 2 cores
test: $(BIN)/.installed
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -n 2 --dist loadgroup -m "not long" tests

# the long tier (minutes per test: statistics that the fast tier cannot resolve); its last
# results, with the commit, are in docs/validation.md
test-long: $(BIN)/.installed
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -n 2 --dist loadgroup -m long tests

# the default study (config/config.yaml): simulate, analyse, tables, state diagram, HTML report
demo: $(BIN)/.installed
	PATH=$(abspath $(BIN)):$$PATH OMP_NUM_THREADS=1 $(BIN)/snakemake --cores 2 --workflow-profile workflow/profiles/default
	PATH=$(abspath $(BIN)):$$PATH $(BIN)/snakemake --cores 2 --workflow-profile workflow/profiles/default --report results/report.html

# the workflow through a real single-node Slurm from the OS packages (root; installs slurm-wlm and
# munge with apt-get when missing): sbatch, a time-limit kill and its resumed retry, the tables
slurm-test: $(BIN)/.installed
	$(BIN)/pip install -q snakemake-executor-plugin-slurm
	bash tests/slurm/up.sh
	MPCD_SLURM=1 $(BIN)/python -m pytest -v tests/slurm

clean:
	rm -rf $(VENV) build *.egg-info
