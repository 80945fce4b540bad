# Software of every rule for `snakemake --sdm conda` (the default is the project's .venv,
# which `make install` creates): Python, the CPU torch wheel and this project from the
# repository root (two levels above this file).
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - torch==2.13.0
      - -e ../..
