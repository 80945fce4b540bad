"""Every code block of README.md and docs/*.md that claims to run is run: Python blocks are
executed, scene YAML blocks go through the engine's validation, `mpcd` command lines (those
without placeholders) through its argument parser."""
import os
import re
import shlex
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md")) + [ROOT / "config" / "README.md"]
SCENE_KEYS = {"box", "boundaries", "fluid", "rods", "observables", "run"}


def blocks(kind):
    out = []
    for page in PAGES:
        text = page.read_text()
        for i, m in enumerate(re.finditer(rf"```{kind}\n(.*?)```", text, re.S)):
            # a block inside a list item is indented with it
            out.append(pytest.param(textwrap.dedent(m.group(1)), id=f"{page.relative_to(ROOT)}#{kind}{i}"))
    return out


@pytest.mark.parametrize("code", blocks("python"))
def test_python_blocks_run(code, tmp_path):
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                            timeout=600, env={**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)})
    assert result.returncode == 0, result.stderr[-3000:]


@pytest.mark.parametrize("text", blocks("yaml"))
def test_yaml_blocks_are_valid_scenes_or_workflow_configs(text):
    """A scene goes through the engine's validation, a workflow config (study, grid, ...) through
    config/schema.yaml and, with `targets`, through mpcd choose; any other YAML block fails."""
    d = yaml.safe_load(text)
    assert isinstance(d, dict), "a YAML block must be a scene or a workflow config"
    if set(d) <= SCENE_KEYS:
        from engine import Scene
        Scene.from_dict(d)
        return
    assert "study" in d or "grid" in d, f"neither a scene nor a workflow config: keys {sorted(d)}"
    from snakemake.utils import validate
    validate(d, str(ROOT / "config" / "schema.yaml"))
    if d.get("targets"):
        from engine.choose import choose_scene
        grid = d["grid"][0] if isinstance(d["grid"], list) else d["grid"]
        choose_scene(dict(d["targets"], aspect_ratio=grid["alpha"][0], phi=grid["phi"][0]))


def _commands(text):
    """The command lines of a bash block: comments dropped, backslash continuations joined."""
    joined = re.sub(r"\\\n\s*", " ", text)
    return [ln.split("#")[0].strip() for ln in joined.splitlines() if ln.split("#")[0].strip()]


def _help(argv):
    return subprocess.run([sys.executable, *argv, "--help"], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, env={**os.environ, "OMP_NUM_THREADS": "1"}).stdout


def _check_line(line):
    """One command line of the docs against what the project has: mpcd through its parser; a
    config, profile or script it names exists (a config validates against the schema); every
    --option of a script or module is in its --help; make targets and pip extras exist."""
    words = shlex.split(line)
    if words[0] == "mpcd":
        if not re.search(r"[\[\]|<>]|\.\.\.", line):
            from engine.cli import build_parser
            build_parser().parse_args(words[1:])
        return
    exe = words[0].split("/")[-1]
    if exe == "snakemake":
        from snakemake.utils import validate
        for flag, check in (("--configfile", "config"), ("--workflow-profile", "profile")):
            if flag in words:
                target = ROOT / words[words.index(flag) + 1]
                assert target.exists(), f"{line}: {target} does not exist"
                if check == "config":
                    validate(yaml.safe_load(target.read_text()), str(ROOT / "config" / "schema.yaml"))
        return
    if exe == "make":
        makefile = (ROOT / "Makefile").read_text()
        for target in words[1:]:
            assert re.search(rf"^{re.escape(target)}:", makefile, re.M), f"make target {target!r} missing"
        return
    if exe in ("pip", "pip3") or words[:3] == [words[0], "-m", "venv"]:
        for w in words:
            m = re.match(r"^(?:-e\s*)?\.\[(\w+)\]$", w)
            if m:
                assert f"\n{m.group(1)} = " in (ROOT / "pyproject.toml").read_text(), f"pip extra {m.group(1)!r} missing"
            if w.startswith("torch=="):
                assert w in (ROOT / "Makefile").read_text(), f"{w}: not the pin of the Makefile"
        return
    if exe in ("python", "python3"):
        if words[1] == "-m":
            argv, rest = words[1:3], words[3:]
        else:
            assert (ROOT / words[1]).exists(), f"{line}: {words[1]} does not exist"
            argv, rest = [words[1]], words[2:]
        sub = [w for w in rest if not w.startswith("-")][:1] if argv[-1] == "analysis" else []
        text = _help(argv + sub)
        for w in rest:
            if w.startswith("--"):
                assert w.split("=")[0] in text, f"{line}: {w.split('=')[0]} is not an option of {' '.join(argv + sub)}"
        return
    raise AssertionError(f"a command the docs test does not know: {line}")


@pytest.mark.parametrize("text", blocks("bash"))
def test_command_lines_name_what_the_project_has(text):
    for line in _commands(text):
        _check_line(line)
