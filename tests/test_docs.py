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
def test_scene_blocks_are_valid_scenes(text):
    from engine import Scene
    d = yaml.safe_load(text)
    if not isinstance(d, dict) or not set(d) <= SCENE_KEYS:
        pytest.skip("not a scene")
    Scene.from_dict(d)


@pytest.mark.parametrize("text", blocks("bash"))
def test_mpcd_command_lines_parse(text):
    from engine.cli import build_parser
    lines = [ln.split("#")[0].strip() for ln in text.splitlines()]
    cmds = [ln for ln in lines if ln.startswith("mpcd ") and not re.search(r"[\[\]|<>]|\.\.\.", ln)]
    if not cmds:
        pytest.skip("no mpcd command without placeholders")
    for c in cmds:
        build_parser().parse_args(shlex.split(c)[1:])
