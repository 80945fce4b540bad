# Squirmer-rod parameter studies: grid (alpha x phi x chi [x variant]) x seeds
#   -> simulate (mpcd run) -> analyse (one summary row per run) -> aggregate tables
#   -> state diagram and per-run figures -> `snakemake --report` HTML report.
# Config keys: config/README.md; schema: config/schema.yaml. Validation cases: config/validation.yaml.
from snakemake.utils import min_version, validate

min_version("8.0")


# the jobs find `mpcd` and `python` on PATH (workflow/rules/common.smk)
envvars:
    "PATH",


if not config:  # no --configfile / --config given: the default study

    configfile: "config/config.yaml"


include: "workflow/rules/config_check.smk"


check_top_level(config, "config/schema.yaml")
validate(config, "config/schema.yaml")
check_device(config)


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/analyse.smk"
include: "workflow/rules/aggregate.smk"
include: "workflow/rules/plot.smk"
include: "workflow/rules/validate.smk"
include: "workflow/rules/studies.smk"


rule all:
    default_target: True
    input:
        all_targets(),
