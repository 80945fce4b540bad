"""One row per `mpcd validate` case: the case's settings and the JSON it printed (measured,
theory, rel_error, stat_error, wall_s, ...)."""
import json
import sys
from pathlib import Path

import pandas as pd

sys.stderr = sys.stdout = open(snakemake.log[0], "w")
rows = []
for path in snakemake.input:
    name = Path(path).stem
    result = json.loads(Path(path).read_text().strip().splitlines()[-1])
    flat = {k: (json.dumps(v) if isinstance(v, (dict, list)) else v) for k, v in result.items()}
    rows.append({**{f"case.{k}": v for k, v in snakemake.params.cases[name].items()}, **flat})
table = pd.DataFrame(rows)
table.to_parquet(snakemake.output.parquet, index=False)
table.to_csv(snakemake.output.csv, index=False)
print(table.to_string())
