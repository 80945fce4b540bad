# Snakemake workflow catalog (https://snakemake.github.io/snakemake-workflow-catalog/)
usage:
  mandatory-flags:
    desc: "Give a study config; the default (config/config.yaml) is the small CPU demo."
    flags: "--configfile config/<study>.yaml --workflow-profile workflow/profiles/default"
  software-stack-deployment:
    conda: true
  report: true
