"""Command-line entry point: ``python -m microdomains <subcommand> ...``.

Each subcommand lives in its own module ``microdomains.cli.<name>`` exposing

- ``HELP``: one line for ``--help``;
- ``add_arguments(parser)``: declare its options (cheap: no heavy imports at module level);
- ``run(args) -> int``: do the work (imports numba/xarray lazily), return the exit code.

The Snakemake rules call these, and each is usable by hand on one cell.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: subcommand name -> module (order = order in ``--help``)
SUBCOMMANDS: dict[str, str] = {
    "simulate": "microdomains.cli.simulate",
    "analyse": "microdomains.cli.analyse",
    "aggregate": "microdomains.cli.aggregate",
    "master": "microdomains.cli.master",
    "figures": "microdomains.cli.figures",
    "workprecision": "microdomains.cli.workprecision",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m microdomains",
        description="Simulate, analyse and plot growth-induced nematic microdomains.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=__version__)
    sub = parser.add_subparsers(dest="command", metavar="SUBCOMMAND")
    for name, modname in SUBCOMMANDS.items():
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name != modname:
                raise
            continue  # subcommand not built yet
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except (ValueError, FileNotFoundError, PermissionError, KeyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
