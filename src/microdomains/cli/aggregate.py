"""``aggregate``: many stats files -> ``grid.nc`` + phase-diagram and fit tables.

Usage::

    python -m microdomains aggregate STATS.nc ... --out grid.nc --fits fits.csv --phase phase.csv

Each table is written as CSV and as netCDF beside it (same stem, ``.nc``). Formats and
columns: :mod:`microdomains.analysis` (``PHASE_COLUMNS``, ``FIT_COLUMNS``).
"""

from __future__ import annotations

import argparse

HELP = "combine per-cell statistics into grid.nc, phase-diagram and Eq. 1 fit tables"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("stats", nargs="+", metavar="STATS", help="stats netCDF files")
    parser.add_argument("--out", required=True, metavar="FILE", help="grid netCDF")
    parser.add_argument("--fits", metavar="FILE.csv", help="Eq. 1 fit table (CSV + .nc)")
    parser.add_argument("--phase", metavar="FILE.csv", help="phase-diagram table (CSV + .nc)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    import sys

    from ..analysis import aggregate, fit_table, phase_table, write_stats, write_table
    from ..provenance import check_writable

    for p in [args.out, args.fits, args.phase]:
        if p:
            check_writable(p)
    for p in (args.fits, args.phase):
        if p and not p.endswith(".csv"):
            raise ValueError(f"table path {p!r} must end in .csv (the .nc is written beside it)")
    grid = aggregate(args.stats, quiet=args.quiet)
    write_stats(grid, args.out)
    meta = {k: grid.attrs[k] for k in ("tolerance", "bins_per_decade", "s_max", "fit_rule",
                                       "code_version")}
    if args.phase:
        write_table(phase_table(grid), args.phase, {"title": "tail weight phase diagram",
                                                    **meta})
    if args.fits:
        write_table(fit_table(grid), args.fits, {"title": "Eq. 1 fits of pooled p(s)", **meta})
    print(f"{len(args.stats)} cells -> {args.out}", file=sys.stderr)
    return 0
