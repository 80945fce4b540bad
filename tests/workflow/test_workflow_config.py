"""Bad workflow configs stop before any job with the schema's message naming the key
(config/schema.yaml through snakemake.utils.validate, as the Snakefile does)."""
import copy
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = str(ROOT / "config" / "schema.yaml")
CONFIGS = ["config", "ci", "reduced", "reduced_random_start", "rule_check", "chi_reduced", "neutral", "pusher",
           "puller", "chi_phi", "traditional_vs_extended", "validation"]


def load(name):
    return yaml.safe_load((ROOT / "config" / f"{name}.yaml").read_text())


@pytest.mark.parametrize("name", CONFIGS)
def test_shipped_configs_are_valid_and_get_defaults(name):
    config = load(name)
    validate(config, SCHEMA)
    assert config["analysis"]["blocks"] >= 1 and "simulate" in config["resources"]
    assert config["seeds"]


def message(config):
    with pytest.raises(WorkflowError) as info:
        validate(config, SCHEMA)
    return str(info.value)


def test_unknown_top_level_key_is_named():
    config = load("ci")
    config["gird"] = {"phi": [0.1]}
    text = message(config)
    assert "Additional properties are not allowed" in text and "'gird'" in text


def test_unknown_scene_key_is_named_with_its_path():
    config = load("ci")
    config["scene"]["rods"]["radious"] = 2.0
    text = message(config)
    assert "'radious' was unexpected" in text and "['scene']['rods']" in text


@pytest.mark.parametrize("phi", [1.5, 0.0, -0.1])
def test_phi_out_of_range_is_named(phi):
    config = load("ci")
    config["grid"]["phi"] = [0.2, phi]
    text = message(config)
    assert "instance['grid']['phi'][1]" in text and str(phi) in text


def test_empty_grid_list_is_named():
    config = load("ci")
    config["grid"]["alpha"] = []
    text = message(config)
    assert "instance['grid']['alpha']" in text and "non-empty" in text


def test_empty_grid_mapping_is_named():
    config = load("ci")
    config["grid"] = {}
    text = message(config)
    assert "instance['grid']" in text and "non-empty" in text


def test_grid_block_in_a_list_is_checked_too():
    config = load("traditional_vs_extended")
    config["grid"][1]["phi"] = [1.2]
    assert "instance['grid'][1]['phi'][0]" in message(config)


def test_bad_config_stops_snakemake_before_any_job(tmp_path):
    config = load("ci")
    config["grid"]["phi"] = [0.2, 1.5]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(config))
    result = subprocess.run([sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
                             "--directory", str(tmp_path), "--configfile", str(bad), "--cores", "1"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert "instance['grid']['phi'][1]" in result.stdout + result.stderr
    assert not (tmp_path / "runs").exists() and not (tmp_path / "results").exists()


def test_engine_errors_stop_snakemake_before_any_job(tmp_path):
    """A scene the engine rejects (box shorter than the rod) is caught at parse time, naming the field."""
    config = load("ci")
    config["scene"]["box"]["cells"] = [6, 6, 6]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(config))
    result = subprocess.run([sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
                             "--directory", str(tmp_path), "--configfile", str(bad), "--cores", "1"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert "box.cells" in result.stdout + result.stderr
    assert not (tmp_path / "runs").exists()


def _snakemake_dry(tmp_path, config):
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(config))
    result = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--snakefile", str(ROOT / "Snakefile"),
                             "--directory", str(tmp_path), "--configfile", str(path), "--cores", "1"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    return result.stdout + result.stderr


@pytest.mark.parametrize("edit, needle", [
    (lambda c: c.pop("study"), "missing top-level key(s) study"),
    (lambda c: c.update(bogus=1), "unknown top-level key(s) 'bogus'"),
    (lambda c: c.update(study=".."), "'..' does not match"),
    (lambda c: c["resources"].setdefault("simulate", {}).update(gpu_model="a100; rm -rf ~"), "does not match"),
])
def test_bad_top_level_and_path_names_are_short_errors(tmp_path, edit, needle):
    config = load("ci")
    edit(config)
    text = _snakemake_dry(tmp_path, config)
    assert needle in text
    assert len(text.splitlines()) < 40          # not the ~325 lines of a schema dump


def test_cuda_scene_without_gpu_is_refused_at_parse_time(tmp_path):
    import torch
    if torch.cuda.is_available():
        pytest.skip("this machine has a GPU")
    config = load("ci")
    config["scene"]["run"]["device"] = "cuda"
    assert "needs a CUDA GPU" in _snakemake_dry(tmp_path, config)
    config["resources"]["simulate"]["gpu"] = 1          # GPU jobs on a cluster: allowed
    path = tmp_path / "ok.yaml"
    path.write_text(yaml.safe_dump(config))
    result = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--snakefile", str(ROOT / "Snakefile"),
                             "--directory", str(tmp_path), "--configfile", str(path), "--cores", "1"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]


def test_targets_choose_each_points_scene(tmp_path):
    """A config with `targets` gets each grid point's scene from mpcd choose, with the point's
    alpha: the box in rod lengths follows alpha, the fluid follows the compressibility target,
    and `scene` still overrides any field."""
    from engine.choose import choose_scene
    config = {"study": "targets", "grid": {"alpha": [2.0, 3.0], "phi": [0.3]}, "seeds": [1],
              "targets": {"compressibility": 0.5, "n0": 8, "radius": 1.5, "box_rod_lengths": 4, "slit_radii": 4,
                          "peclet": 100, "swim_times": 2, "equilibration_swim_times": 0.5},
              "scene": {"run": {"dtype": "float64"}}}
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(config))
    result = subprocess.run([sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
                             "--directory", str(tmp_path), "--configfile", str(path), "--cores", "1",
                             "--allowed-rules", "scene", "--", *[f"runs/targets/alpha~{a:.2f}_phi~0.30_chi~0.00/seed~1/scene.yaml"
                                                                for a in (2.0, 3.0)]],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    for a in (2.0, 3.0):
        scene = yaml.safe_load((tmp_path / f"runs/targets/alpha~{a:.2f}_phi~0.30_chi~0.00/seed~1/scene.yaml").read_text())
        chosen = choose_scene(dict(config["targets"], aspect_ratio=a, phi=0.3, chi=0.0)).scene
        assert scene["box"]["cells"] == chosen["box"]["cells"]
        assert scene["fluid"]["rule"] == "extended" and scene["fluid"]["dt"] == chosen["fluid"]["dt"]
        assert scene["rods"]["aspect_ratio"] == a and scene["run"]["dtype"] == "float64"
    cells = [yaml.safe_load((tmp_path / f"runs/targets/alpha~{a:.2f}_phi~0.30_chi~0.00/seed~1/scene.yaml").read_text())
             ["box"]["cells"][0] for a in (2.0, 3.0)]
    assert cells[1] > cells[0]                     # 4 rod lengths of a longer rod


def test_snakefiles_are_snakefmt_clean():
    """The Snakefile and every rule file are formatted as snakefmt wants (catalogue convention)."""
    pytest.importorskip("snakefmt")
    files = [str(ROOT / "Snakefile")] + sorted(str(p) for p in (ROOT / "workflow/rules").glob("*.smk"))
    result = subprocess.run([sys.executable, "-m", "snakefmt", "--check", *files], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


def test_conda_env_spec_installs_this_project_with_the_pinned_torch():
    """workflow/envs/mpcd.yaml (`--sdm conda`): its pip section installs the project from the
    workflow's source tree, non-editable, with the torch pin of the Makefile. No conda is on this
    machine or in CI, so the environment itself is not built here (docs/workflow.md)."""
    spec = yaml.safe_load((ROOT / "workflow/envs/mpcd.yaml").read_text())
    pip = next(d["pip"] for d in spec["dependencies"] if isinstance(d, dict) and "pip" in d)
    local = [p for p in pip if p.startswith(".")]
    assert local == ["../.."] and not any(p.startswith("-e") for p in pip)
    assert ((ROOT / "workflow/envs" / local[0]).resolve() / "pyproject.toml").exists()
    torch_pin = next(p for p in pip if p.startswith("torch"))
    assert torch_pin in (ROOT / "Makefile").read_text()
    assert "python=3.11" in spec["dependencies"]


def test_a_blocks_seeds_replace_the_studys_seeds(tmp_path):
    """`seeds` inside a grid block gives that block's points their own seeds; the other points
    keep the study's. The dry run's simulate jobs are exactly those (point, seed) pairs."""
    config = {"study": "seeds", "seeds": [1],
              "grid": [{"alpha": [2.0], "phi": [0.3], "seeds": [1, 2, 5]}, {"alpha": [3.0], "phi": [0.3]}],
              "scene": {"box": {"cells": [16, 16, 6]}, "boundaries": {"walls": True},
                        "rods": {"radius": 1.0, "confinement": "constraint"}, "run": {"steps": 10}}}
    validate(copy.deepcopy(config), SCHEMA)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(config))
    result = subprocess.run([sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
                             "--directory", str(tmp_path), "--configfile", str(path), "--cores", "1", "-n"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    import re
    runs = set(re.findall(r"output: runs/seeds/(\S+)/seed~(\d+)/trajectory\.h5", result.stdout))
    assert runs == {("alpha~2.00_phi~0.30_chi~0.00", "1"), ("alpha~2.00_phi~0.30_chi~0.00", "2"),
                    ("alpha~2.00_phi~0.30_chi~0.00", "5"), ("alpha~3.00_phi~0.30_chi~0.00", "1")}
