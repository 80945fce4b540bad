"""Force dipole A2 and swim speed of a bulk squirmer rod against the pusher/puller parameter chi
(paper 4 fig. 1b, thesis L9545-L9566): runs `mpcd validate dipole` (or reads its JSON) and draws
A2(chi) with the weighted linear fit and v/v0(chi).

    python studies/dipole_vs_chi.py [--cells 36] [--steps 4000] [--aspect-ratio 2.5] [--json FILE]

Writes benchmarks/results/dipole_vs_chi_L<cells>.json and .png (one core: about 10 min at the
defaults on this project's 2-core VM).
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
    ap.add_argument("--json", help="plot an existing `mpcd validate dipole --json` output instead of running")
    a = ap.parse_args()
    out_base = os.path.join(os.path.dirname(HERE), "benchmarks", "results", f"dipole_vs_chi_L{a.cells}")
    if a.json:
        with open(a.json) as fh:
            r = json.load(fh)
    else:
        cmd = [sys.executable, "-m", "engine.cli", "validate", "dipole", "--cells", str(a.cells), "--steps",
               str(a.steps), "--aspect-ratio", str(a.aspect_ratio), "--compile", "--threads", str(a.threads), "--json"]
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
    ax.errorbar(chi, a2, ea2, fmt="o", color="C0", label="A$_2$ (fit $A_2 r^{-2} + B_2 r^{-4}$)")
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
    ax.set_title(f"rod α = {r['aspect_ratio']:g}, {W}³ box, {r['steps']} steps per χ ({r['rule']})", fontsize=8)
    fig.tight_layout()
    fig.savefig(out_base + ".png", dpi=130)
    print(f"slope {r['slope']:.3f} ± {r['slope_error']:.3f}, intercept {r['intercept']:.3f} ± "
          f"{r['intercept_error']:.3f}, quadratic {r.get('quadratic', float('nan')):.3f} ± "
          f"{r.get('quadratic_error', float('nan')):.3f}, reduced chi2 {r['measured']:.2f}; {out_base}.png")


if __name__ == "__main__":
    main()
