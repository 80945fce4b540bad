# Software of every rule for `snakemake --sdm conda` (the default is the project's .venv,
# which `make install` creates): Python, torch and this project installed as a package from
# the workflow's source tree (the repository root, two levels above this file). For GPU nodes,
# install a CUDA build of torch 2.13.0 into the environment instead (docs/workflow.md).
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - torch==2.13.0
      - ../..
