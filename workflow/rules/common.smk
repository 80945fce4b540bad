# Grid of the study (Paramspace over formatted values), scenes per grid point x seed, targets.
import copy
import functools
import json
import itertools
import os
import shutil
import sys

import pandas as pd
from snakemake.utils import Paramspace

#: fixed float format of the `key~value` path parts (alpha~2.50_phi~0.40_chi~0.00)
FLOAT_FORMAT = "{:.2f}"
#: grid key -> scene field it sets
GRID_KEYS = {
    "alpha": ("rods", "aspect_ratio"),
    "phi": ("rods", "phi"),
    "chi": ("rods", "chi"),
}
#: the rules call `mpcd` and `python` from the job's environment (the local .venv, a conda env of
#: `--sdm conda`, or a cluster node's), never an absolute path. When Snakemake itself runs from a
#: virtual environment that is not on PATH (`.venv/bin/snakemake ...`), its bin folder is put in
#: front of PATH here, so that local jobs, and Slurm jobs (sbatch exports the environment), find it.
MPCD = "mpcd"
_bin = os.path.dirname(sys.executable)
if shutil.which("mpcd") is None and os.path.exists(os.path.join(_bin, "mpcd")):
    os.environ["PATH"] = _bin + os.pathsep + os.environ.get("PATH", "")

STUDY = config["study"]
RUN_DIR = f"runs/{STUDY}/{{point}}/seed~{{seed}}"
ANALYSIS_DIR = f"results/{STUDY}/runs/{{point}}/seed~{{seed}}"
TABLES = "results/tables"
FIGURES = "results/figures"


def _format(key, value):
    if key == "variant":
        return str(value)
    text = FLOAT_FORMAT.format(float(value))
    if float(text) != float(value):
        raise WorkflowError(
            f"config grid.{key}: {value} is not representable in the path format "
            f"{FLOAT_FORMAT} (use at most two decimals)"
        )
    return text


def _grid_frame(grid):
    """One row per grid point (strings in the fixed float format); union of block products.
    A block's own `seeds` list replaces the study's `seeds` for its points (column `seeds`).
    """
    blocks = grid if isinstance(grid, list) else [grid]
    defaults = config["scene"].get("rods", {})
    rows = []
    for block in blocks:
        seeds = tuple(block.get("seeds", config["seeds"]))
        keys = [k for k in ("alpha", "phi", "chi", "variant") if k in block]
        for values in itertools.product(*(block[k] for k in keys)):
            row = dict(zip(keys, values))
            if "chi" not in row:
                row["chi"] = defaults.get("chi", 0.0)
            for k in ("alpha", "phi"):
                if k not in row:
                    raise WorkflowError(
                        f"config grid.{k}: every grid block needs a non-empty list `{k}`"
                    )
            rows.append({**{k: _format(k, v) for k, v in row.items()}, "seeds": seeds})
    frame = pd.DataFrame(rows)
    seeds = frame.pop("seeds")
    if "variant" in frame:
        if frame["variant"].isna().any():
            raise WorkflowError(
                "config grid.variant: give `variant` in every grid block or in none"
            )
        unknown = sorted(set(frame["variant"]) - set(config["variants"]))
        if unknown:
            raise WorkflowError(
                f"config grid.variant: {unknown} not defined under `variants` "
                f"(defined: {sorted(config['variants'])})"
            )
        frame = frame[["variant", "alpha", "phi", "chi"]]
    else:
        frame = frame[["alpha", "phi", "chi"]]
    if frame.duplicated().any():
        raise WorkflowError(
            f"config grid: duplicate grid points {frame[frame.duplicated()].to_dict('records')}"
        )
    return frame.reset_index(drop=True), list(seeds)


def _deep_merge(base, override):
    out = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


@functools.lru_cache(maxsize=None)
def _chosen_scene(targets_json):
    """engine.choose.choose_scene for one set of targets (a JSON string, for the cache)."""
    from engine.choose import choose_scene

    return choose_scene(json.loads(targets_json)).scene


def scene_for(point, seed):
    """The engine scene (plain dict) of one grid point and seed: from the config's `targets`
    (mpcd choose, with the point's alpha, phi and chi) if it has them, overridden by `scene` and
    the point's variant."""
    values = paramspace.instance({"point": point})
    base = config["scene"]
    if config.get("targets"):
        t = dict(config["targets"])
        for key, target in (("alpha", "aspect_ratio"), ("phi", "phi"), ("chi", "chi")):
            if key in values:
                t[target] = float(values[key])
        base = _deep_merge(
            _chosen_scene(json.dumps(t, sort_keys=True)), config["scene"]
        )
    scene = _deep_merge(base, config["variants"].get(values.get("variant"), {}))
    rods = scene.setdefault("rods", {})
    rods["enabled"] = True
    for key, (section, field) in GRID_KEYS.items():
        scene.setdefault(section, {})[field] = float(values[key])
    scene.setdefault("run", {})["seed"] = int(seed)
    return scene


def _check_scenes():
    """Every scene through the engine's own validation, before any job runs."""
    from engine.core.errors import InputError
    from engine.core.scene import Scene

    for point in paramspace.instance_patterns:
        try:
            Scene.from_dict(scene_for(point, SEEDS_OF[point][0]))
        except InputError as exc:
            raise WorkflowError(f"config scene at grid point {point}: {exc}")


def grid_values(point):
    """Grid columns of the tables: grid.alpha, grid.phi, grid.chi (floats), grid.variant."""
    values = paramspace.instance({"point": point})
    return {f"grid.{k}": (v if k == "variant" else float(v)) for k, v in values.items()}


def run_ids():
    """(point, seed) of every run: each point with its block's seeds."""
    return [(p, s) for p in paramspace.instance_patterns for s in SEEDS_OF[p]]


def all_targets():
    targets = []
    if HAS_GRID:
        targets += [
            f"{TABLES}/{STUDY}_{kind}.{ext}"
            for kind in ("runs", "points")
            for ext in ("parquet", "csv")
        ]
        targets.append(f"{FIGURES}/{STUDY}_state_diagram.png")
        if config["plots"]["run_figures"]:
            targets += [f"{FIGURES}/{STUDY}/{p}_seed~{s}.png" for p, s in run_ids()]
    if config["validation"]["cases"]:
        targets += [f"{TABLES}/validation.parquet", f"{TABLES}/validation.csv"]
    return targets


def segments_of(point, seed):
    """Segments of one run (config segment_steps): the steps at which segments 1..K-1 end; the
    last segment is the rule simulate. Empty when runs are not segmented."""
    size = int(config.get("segment_steps", 0) or 0)
    if size <= 0:
        return []
    run = scene_for(point, seed).get("run", {})
    total = int(run.get("equilibration", 0)) + int(run.get("steps", 1000))
    return list(range(size, total, size))


def previous_segment(wc):
    """Input of a segment (or of the final job): the marker of the segment before it, if any."""
    ends = segments_of(wc.point, wc.seed)
    k = int(getattr(wc, "k", len(ends) + 1))
    return (
        [f"runs/{STUDY}/{wc.point}/seed~{wc.seed}/segment~{k - 1}.done"]
        if k > 1
        else []
    )


def _simulate_resources():
    res = config["resources"]["simulate"]
    out = dict(mem_mb=res["mem_mb"], gpu=res["gpu"])
    if res["gpu_model"]:
        out["gpu_model"] = res["gpu_model"]
    return out


CASES = {c["name"]: c for c in config["validation"]["cases"]}
if len(CASES) != len(config["validation"]["cases"]):
    raise WorkflowError("config validation.cases: names must be unique")


def validate_arguments(wc):
    case = CASES[wc.name]
    options = [
        f"--{key.replace('_', '-')} {value}"
        for key, value in case.items()
        if key not in ("name", "case", "compressibility")
    ]
    if case.get("compressibility"):
        options.append("--compressibility")
    return " ".join(options)


HAS_GRID = "grid" in config
if not HAS_GRID and not config["validation"]["cases"]:
    raise WorkflowError(
        "config: give `grid` (a study) or `validation.cases` (validation runs); both are missing"
    )
if HAS_GRID:
    _frame, _seeds = _grid_frame(config["grid"])
    paramspace = Paramspace(
        _frame,
        filename_params="*",
        param_sep="~",
        filename_sep="_",
        single_wildcard="point",
    )
    #: the seeds of each grid point (its block's `seeds`, else the study's)
    SEEDS_OF = dict(zip(paramspace.instance_patterns, _seeds))
    _check_scenes()


wildcard_constraints:
    point="[A-Za-z0-9.~_-]+",
    seed="[0-9]+",
    k="[0-9]+",
