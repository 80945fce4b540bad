"""Provenance of a run: code version (package version, git commit, dirty flag), a hash of the
canonical scene, and the platform (torch version, device, dtype). Written into run.json, the
H5MD /parameters (as provenance.*) and from there into every row of the result tables."""
from __future__ import annotations

import functools
import hashlib
import json
import os
import subprocess

VERSION = "0.2.0"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@functools.lru_cache(maxsize=None)
def code_version() -> dict:
    """{"version", "commit", "dirty"}: the git commit of the checkout the engine runs from
    ("unknown" outside a git checkout, e.g. an installed wheel) and whether it has changes."""
    out = {"version": VERSION, "commit": "unknown", "dirty": "unknown"}
    try:
        commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=10)
        if commit.returncode == 0:
            out["commit"] = commit.stdout.strip()
            status = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"],
                                    capture_output=True, text=True, timeout=10)
            out["dirty"] = bool(status.stdout.strip()) if status.returncode == 0 else "unknown"
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def scene_hash(scene_dict: dict) -> str:
    """SHA-256 (first 16 hex digits) of the scene in canonical JSON (sorted keys); the run length
    and the device are left out, as for `--resume` (a resumed or extended run keeps its hash)."""
    d = json.loads(json.dumps(scene_dict, default=str))
    d.get("run", {}).pop("steps", None)
    d.get("run", {}).pop("device", None)
    text = json.dumps(d, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def provenance(sim) -> dict:
    import torch
    v = code_version()
    return {"version": v["version"], "commit": v["commit"], "dirty": str(v["dirty"]),
            "scene_hash": scene_hash(sim.scene.to_dict()), "seed": int(sim.scene.run.seed),
            "device": str(sim.device), "dtype": str(sim.scene.run.dtype), "torch": str(torch.__version__)}
