"""`mpcd choose`: the papers' neutral scene comes back from the papers' numbers; every achieved
group is what engine.theory predicts for the chosen scene; out-of-reach targets warn with the
nearest reachable value; the command line."""
import json

import pytest

from engine import theory
from engine.choose import ROD_SPEED, choose_scene
from engine.cli import main

PAPER_II = {"compressibility": 0.358, "peclet": 181.5, "mach_max": 0.1, "radius": 3, "aspect_ratio": 3.25,
            "box_rod_lengths": 15.39, "slit_radii": 6, "swim_times": 188, "phi": 0.4}


def test_papers_scene_from_the_papers_numbers():
    c = choose_scene(PAPER_II)
    s = c.scene
    assert s["box"]["cells"] == [300, 300, 18]
    f = s["fluid"]
    assert f["rule"] == "extended" and f["n0"] == 20 and f["c"] == 0.01
    assert f["dt"] == pytest.approx(0.005, rel=0.02)
    assert s["rods"]["B1"] == pytest.approx(0.1, rel=0.03)
    assert s["run"]["steps"] == pytest.approx(1.0e7, rel=0.02)          # 10^7 sampled steps
    assert not c.warnings


def test_achieved_groups_are_the_theory_of_the_chosen_scene():
    c = choose_scene(PAPER_II)
    f, r = c.scene["fluid"], c.scene["rods"]
    eta = theory.extended_viscosity(f["n0"], f["dt"], f["c"])["total"]
    assert c.achieved["viscosity"] == pytest.approx(eta)
    assert c.achieved["compressibility"] == pytest.approx(theory.extended_compressibility_ratio(f["n0"], f["dt"], f["c"]))
    assert c.achieved["compressibility"] == pytest.approx(0.358, abs=0.005)    # dt rounded to 2 digits
    v0 = 2 / 3 * r["B1"]
    assert c.achieved["peclet"] == pytest.approx(theory.peclet_number(3, v0, eta))
    assert c.achieved["peclet"] == pytest.approx(181.5, rel=0.01)
    assert c.achieved["mach_max"] == pytest.approx(ROD_SPEED * v0)


def test_schmidt_target_sets_dt_for_mpcd_at():
    c = choose_scene({"compressibility": 1.0, "schmidt": 20.0, "n0": 10, "radius": 1.5, "aspect_ratio": 2.5,
                      "box_rod_lengths": 8, "slit_radii": 4, "swim_times": 50, "peclet": 10})
    f = c.scene["fluid"]
    assert f["rule"] == "at"
    sc = theory.at_viscosity(10, f["dt"])["total"] / (10 * theory.at_self_diffusion(10, f["dt"]))
    assert c.achieved["schmidt"] == pytest.approx(sc) and sc == pytest.approx(20.0, rel=0.03)


def test_out_of_reach_targets_warn_with_the_nearest_value():
    c = choose_scene({**PAPER_II, "peclet": 2000.0})           # needs Ma ~ 0.8
    assert any("mach_max 0.1 caps B1" in w and "nearest" in w for w in c.warnings)
    assert 0.099 <= c.achieved["mach_max"] <= 0.1
    c = choose_scene({**PAPER_II, "compressibility": 0.01})
    assert any("compressibility 0.01 is out of reach" in w for w in c.warnings)


def test_command_line(tmp_path, capsys):
    out = tmp_path / "scene.yaml"
    assert main(["choose", "--set", "compressibility=0.358", "--set", "peclet=181.5", "--set", "radius=3",
                 "--set", "swim_times=2", "--set", "box_rod_lengths=2", "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["scene"]["fluid"]["rule"] == "extended" and out.exists()
    assert main(["plan", str(out)]) == 0
    assert main(["choose", "--set", "bogus=1"]) == 2
    assert "targets.bogus" in capsys.readouterr().err
