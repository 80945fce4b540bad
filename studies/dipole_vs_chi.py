"""Force dipole A2 and swim speed of one squirmer rod against the pusher/puller parameter chi
(paper 4 fig. 1b and fig. 2, thesis L9545-L9604): runs `mpcd validate dipole` (or reads its JSON)
and draws A2(chi) with the weighted linear fit and v/v0(chi).

    python studies/dipole_vs_chi.py [--cells 36] [--steps 4000] [--aspect-ratio 2.5] [--json FILE]
    # the chi study's rod in its slit (docs/chi_study.md): dz = 6R, R = 1.5, n0 = 5
    python studies/dipole_vs_chi.py --kind slit --cells 48 --dz 9 --radius 1.5 --n0 5 --B1 0.11 \
        --aspect-ratio 3.25 --chis=-1,0,1 --ghosts thermal --steps 16000

Writes benchmarks/results/dipole_vs_chi_L<cells>.json and .png (bulk; one core: about 10 min at
the defaults on this project's 2-core VM) or dipole_vs_chi_slit_L<cells>_dz<dz>.json and .png.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cells", type=int, default=36)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--aspect-ratio", type=float, default=2.5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--kind", choices=["bulk", "slit"], default="bulk")
    ap.add_argument("--dz", type=int, help="slit height (cells; default 6R)")
    ap.add_argument("--radius", type=float, help="rod sphere radius R (default 3)")
    ap.add_argument("--n0", type=float, help="fluid particles per cell (default the rule's)")
    ap.add_argument("--B1", type=float, default=0.1)
    ap.add_argument("--chis", help="comma-separated chi values (default -1,-0.5,0,0.5,1)")
    ap.add_argument("--ghosts", choices=["mirror", "thermal"], help="slit: wall ghost particles")
    ap.add_argument("--json", help="plot an existing `mpcd validate dipole --json` output instead of running")
    a = ap.parse_args()
    name = f"dipole_vs_chi_L{a.cells}" if a.kind == "bulk" else f"dipole_vs_chi_slit_L{a.cells}_dz{a.dz or 'R6'}"
    out_base = os.path.join(os.path.dirname(HERE), "benchmarks", "results", name)
    if a.json:
        with open(a.json) as fh:
            r = json.load(fh)
    else:
        cmd = [sys.executable, "-m", "engine.cli", "validate", "dipole", "--cells", str(a.cells), "--steps",
               str(a.steps), "--aspect-ratio", str(a.aspect_ratio), "--compile", "--threads", str(a.threads), "--json",
               "--kind", a.kind, "--B1", str(a.B1)]
        for opt, val in (("--dz", a.dz), ("--radius", a.radius), ("--n0", a.n0), ("--ghosts", a.ghosts)):
            if val is not None:
                cmd += [opt, str(val)]
        if a.chis:
            cmd.append(f"--chis={a.chis}")
        r = json.loads(subprocess.check_output(cmd, text=True, cwd=os.path.dirname(HERE)).strip().splitlines()[-1])
        r["command"] = "mpcd " + " ".join(cmd[3:])
        with open(out_base + ".json", "w") as fh:
            json.dump(r, fh)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    chi = np.array([row["chi"] for row in r["rows"]])
    a2 = np.array([row["A2"] for row in r["rows"]])
    ea2 = np.array([row["A2_error"] for row in r["rows"]])
    v = np.array([row["v_over_v0"] for row in r["rows"]])
    ev = np.array([row["v_error"] for row in r["rows"]])
    fig, ax = plt.subplots(figsize=(4.8, 3.4))
    slit = r.get("kind") == "slit"
    fit = "$A_2 r^{-3}$, height-averaged" if slit else "$A_2 r^{-2} + B_2 r^{-4}$"
    ax.errorbar(chi, a2, ea2, fmt="o", color="C0", label=f"A$_2$ (fit {fit})")
    xs = np.linspace(-1, 1, 50)
    ax.plot(xs, r["intercept"] + r["slope"] * xs, "-", color="C0", lw=1,
            label=f"linear: slope {r['slope']:.2f} ± {r['slope_error']:.2f}, $\\chi^2_r$ = {r['measured']:.2f}")
    ax.axhline(0, color="0.7", lw=0.5)
    ax.set_xlabel(r"$\chi$ (pusher < 0 < puller)")
    ax.set_ylabel(r"force dipole $A_2$")
    ax2 = ax.twinx()
    ax2.errorbar(chi, v, ev, fmt="s", color="C3", ms=4)
    ax2.set_ylabel(r"$v / v_0$", color="C3")
    ax2.set_ylim(0, 1.6)
    ax.legend(fontsize=7, loc="upper right")
    W = r["cells"][0]
    box = f"{W}×{W}×{r['cells'][2]} slit" if slit else f"{W}³ box"
    ax.set_title(f"rod α = {r['aspect_ratio']:g}, {box}, {r['steps']} steps per χ ({r['rule']})", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_base + ".png", dpi=130)
    print(f"slope {r['slope']:.3f} ± {r['slope_error']:.3f}, intercept {r['intercept']:.3f} ± "
          f"{r['intercept_error']:.3f}, quadratic {r.get('quadratic', float('nan')):.3f} ± "
          f"{r.get('quadratic_error', float('nan')):.3f}, reduced chi2 {r['measured']:.2f}; {out_base}.png")


if __name__ == "__main__":
    main()
