# One-line errors for the config mistakes that JSON-Schema validation reports in hundreds of
# lines (a missing or unknown top-level key), and the device check of the scene.
import os

import yaml as _yaml


def check_top_level(cfg, schema_path):
    """Unknown or missing top-level keys: one line naming them and the allowed ones."""
    with open(os.path.join(workflow.basedir, schema_path)) as fh:
        schema = _yaml.safe_load(fh)
    allowed = list(schema["properties"])
    unknown = [k for k in cfg if k not in allowed]
    if unknown:
        raise WorkflowError(
            f"config: unknown top-level key(s) {', '.join(map(repr, unknown))}; "
            f"allowed: {', '.join(allowed)} (config/README.md)"
        )
    missing = [k for k in schema.get("required", []) if k not in cfg]
    if missing:
        raise WorkflowError(
            f"config: missing top-level key(s) {', '.join(missing)} "
            f"(e.g. `study: my_study`; config/README.md)"
        )


def check_device(cfg):
    """scene.run.device cuda needs a GPU: on this machine, or GPUs asked for per job
    (resources.simulate.gpu >= 1, e.g. a Slurm cluster whose login node has none)."""
    scenes = [cfg.get("scene", {})] + list(cfg.get("variants", {}).values())
    devices = {str((s.get("run") or {}).get("device", "cpu")) for s in scenes}
    cuda = sorted(d for d in devices if d.startswith("cuda"))
    if not cuda or cfg["resources"]["simulate"]["gpu"] >= 1:
        return
    import torch

    if not torch.cuda.is_available():
        raise WorkflowError(
            f"config scene.run.device: {cuda[0]} needs a CUDA GPU; this machine has none and "
            f"resources.simulate.gpu is 0 (set it to 1 for GPU jobs on a cluster, or use cpu)"
        )
