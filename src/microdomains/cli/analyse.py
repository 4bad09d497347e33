"""``analyse``: one trajectory -> its cluster-statistics netCDF (or its tolerance sweep).

Usage::

    python -m microdomains analyse TRAJ.nc --config RUN.yaml --out STATS.nc [--replicate N]
    python -m microdomains analyse TRAJ.nc --config RUN.yaml --tolerance-sweep --out SWEEP.nc

The ``analysis`` section of the config gives tolerance, stationary window, bins, bootstrap and
the sweep's tolerances (``config/schema.yaml``); ``--tolerance`` and ``--stationary-from``
override it. Formats: :mod:`microdomains.analysis`.
"""

from __future__ import annotations

import argparse

HELP = "cluster statistics of one trajectory (stats netCDF), or its tolerance sweep"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trajectory", metavar="TRAJ", help="trajectory netCDF (simulate output)")
    parser.add_argument("--config", metavar="FILE", help="run config YAML (analysis section)")
    parser.add_argument("--out", required=True, metavar="FILE", help="output netCDF")
    parser.add_argument("--replicate", type=int, default=0, metavar="N",
                        help="replicate index recorded in the output (default 0)")
    parser.add_argument("--tolerance-sweep", action="store_true",
                        help="write the tolerance sweep (analysis.tolerance_sweep) instead")
    parser.add_argument("--tolerance", type=float, metavar="RAD",
                        help="override analysis.tolerance")
    parser.add_argument("--stationary-from", metavar="T|auto",
                        help="override analysis.stationary_from")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    import dataclasses
    import sys

    from ..analysis import AnalysisSettings, analyse_trajectory, tolerance_sweep, write_stats
    from ..provenance import check_writable
    from ..trajectory import open_trajectory

    if args.replicate < 0:
        raise ValueError(f"--replicate must be >= 0, got {args.replicate}")
    cfg = {}
    if args.config:
        from ..workflow import load_config

        cfg = load_config(args.config)
    settings = AnalysisSettings.from_config(cfg)
    over = {}
    if args.tolerance is not None:
        over["tolerance"] = args.tolerance
    if args.stationary_from is not None:
        sf = args.stationary_from
        over["stationary_from"] = sf if sf == "auto" else float(sf)
    settings = dataclasses.replace(settings, **over)
    check_writable(args.out)
    traj = open_trajectory(args.trajectory)
    if args.tolerance_sweep:
        ds = tolerance_sweep(traj, settings, replicate=args.replicate, quiet=args.quiet)
        write_stats(ds, args.out)
        print(f"tolerance sweep {list(ds.tolerance.values)} of {args.trajectory} -> {args.out}",
              file=sys.stderr)
        return 0
    ds = analyse_trajectory(traj, settings, replicate=args.replicate, quiet=args.quiet)
    write_stats(ds, args.out)
    print(
        f"{args.trajectory}: {traj.n_frames} frames, stationary from t = "
        f"{ds.attrs['t_stationary']:.3g} ({int(ds.n_frames_stationary)} frames), "
        f"mean size {float(ds.mean_size):.4g} +- {float(ds.mean_size_se):.2g}, tail weight "
        f"{float(ds.tail_weight):.4g} -> {args.out}", file=sys.stderr)
    return 0
