"""Write the engine scene of one grid point x seed (computed by the Snakefile) as YAML."""
import yaml

with open(snakemake.output[0], "w") as fh:
    yaml.safe_dump(snakemake.params.scene, fh, sort_keys=False)
with open(snakemake.log[0], "w") as fh:
    fh.write(f"scene {snakemake.output[0]} for {snakemake.wildcards.point} seed {snakemake.wildcards.seed}\n")
