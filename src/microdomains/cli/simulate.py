"""``python -m microdomains simulate``: simulate one cell and write its trajectory.

Per-cell values (``--P``, ``--a-d``, ``--domain``, ``--seed``, ``--t-end``) override the run
config (``--config FILE``: sections ``model``, ``integrator``, ``simulation``). A rerun of the
same command resumes from the checkpoint (``--checkpoint``, default ``<out>.ckpt``).
"""

from __future__ import annotations

import argparse
import sys

HELP = "simulate one cell (P, a_d, domain, seed) and write its trajectory (netCDF)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", metavar="FILE",
                        help="run config YAML (sections model, integrator, simulation)")
    parser.add_argument("--P", type=float, help="pointiness in [0, 2]")
    parser.add_argument("--a-d", dest="a_d", type=float, help="division aspect ratio >= 2")
    parser.add_argument("--domain", type=float, help="disk diameter D > 0")
    parser.add_argument("--seed", type=int, help="random seed (integer >= 0)")
    parser.add_argument("--t-end", dest="t_end", type=float,
                        help="simulated time (default: simulation.t_end of the config)")
    parser.add_argument("--out", required=True, metavar="FILE", help="output trajectory (.nc)")
    parser.add_argument("--checkpoint", metavar="FILE",
                        help="checkpoint file (default: <out>.ckpt); resumed if present")
    parser.add_argument("--threads", type=int,
                        help="numba threads (default: simulation.threads of the config)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--progress", dest="progress", action="store_true", default=None,
                       help="show a progress bar on stderr (default when stderr is a terminal)")
    group.add_argument("--quiet", dest="progress", action="store_false",
                       help="no progress bar")


def load_config(path: str | None) -> dict:
    """The run config validated against config/schema.yaml, defaults filled (the schema's
    defaults without a file); a missing file or a bad value is a clear error."""
    from ..workflow import load_config as load_validated
    from ..workflow import validate_config

    if path is None:
        return validate_config({})
    try:
        return load_validated(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"--config {path!r} does not exist") from None


def run(args: argparse.Namespace) -> int:
    import time

    cfg = load_config(args.config)
    sim_cfg = cfg["simulation"]
    threads = args.threads if args.threads is not None else sim_cfg["threads"]
    from .._jit import configure_threads

    configure_threads(threads)  # before numba's threading layer starts
    from ..sim import Params, simulate

    params = Params.from_config(cfg, P=args.P, a_d=args.a_d, domain=args.domain, seed=args.seed)
    t_end = args.t_end if args.t_end is not None else sim_cfg["t_end"]
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    t0 = time.perf_counter()
    ds = simulate(params, t_end, snapshot_every=sim_cfg["snapshot_every"], out=args.out,
                  checkpoint=args.checkpoint, checkpoint_minutes=sim_cfg["checkpoint_minutes"],
                  threads=threads, progress=progress)
    print(f"wrote {args.out}: {ds.sizes['frame']} frames, {int(ds['count'].values[-1])} agents "
          f"at t={float(ds['time'].values[-1]):g}, {time.perf_counter() - t0:.1f} s",
          file=sys.stderr)
    return 0
