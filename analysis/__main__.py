"""Command line of the analysis: one summary row per run, written as tables.

    python -m analysis summarise RUN.h5 [RUN.h5 ...] --out results/tables/NAME [--start N] [--reference DILUTE.h5]
    python -m analysis synthetic        # classify the synthetic state trajectories
    python -m analysis export RUN.h5 --to rods.gsd|rods.h5md   # for OVITO / MDAnalysis (analysis.export)

Bad input is one line on stderr naming the file and dataset, exit code 2.
"""
from __future__ import annotations

import argparse
import sys

from .io import TrajectoryError


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("summarise", help="analyse runs and write NAME.parquet and NAME.csv")
    s.add_argument("trajectories", nargs="+")
    s.add_argument("--out", required=True, help="table path without suffix")
    s.add_argument("--start", type=int, default=0, help="first snapshot analysed")
    s.add_argument("--blocks", type=int, default=5, help="time blocks for errors and confidence")
    s.add_argument("--reference", help="a dilute run of the same α: the free rods that a big cluster's mobility "
                                       "is measured against (default: the runs given with φ <= 0.2)")
    sub.add_parser("synthetic", help="classify one synthetic trajectory per state, print the features")
    e = sub.add_parser("export", help="the rods for OVITO (.gsd) or MDAnalysis (.h5md)")
    e.add_argument("trajectory")
    e.add_argument("--to", required=True, help="output file: .gsd (OVITO, HOOMD-blue) or .h5md (MDAnalysis, pyh5md)")
    args = parser.parse_args(argv)
    if args.command == "export":
        from .export import export
        try:
            out = export(args.trajectory, args.to)
        except TrajectoryError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except ImportError as exc:
            print(f"error: --to {args.to}: needs the package {exc.name!r} (pip install {exc.name})", file=sys.stderr)
            return 2
        print(f"wrote {out}")
        return 0
    if args.command == "synthetic":
        from .synthetic import main as synthetic_main
        synthetic_main()
        return 0
    from .summary import summary_table, write_summary_table
    try:
        table = summary_table(args.trajectories, reference=args.reference, start=args.start, n_blocks=args.blocks)
    except TrajectoryError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    parquet, csv = write_summary_table(table, args.out)
    for row in table.itertuples():
        detail = f" ({row.state_detail})" if row.state_detail else ""
        print(f"{row.path}: {row.state}{detail} (confidence {row.confidence:.2f})")
    print(f"wrote {parquet} and {csv}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
