"""``python -m microdomains figures NAME --config FILE --out FILE.pdf`` (and ``figures movie``).

Draws one paper figure (PDF + PNG beside it) from the results of the run in ``--config``
(``results/<run>/`` relative to the current directory, or ``--run-dir``), or a movie from one
trajectory. A missing input stops with a message naming the file and the snakemake command
that makes it (exit code 2).

The work-precision figures ``wp_integrators``, ``wp_master`` and ``wp_contact`` draw the
committed benchmark results (``benchmarks/results/work_precision.json`` / ``master.json`` /
``contact_control.json`` of the repository, or ``--input FILE``); a missing file names the
benchmark script that writes it.
"""

from __future__ import annotations

HELP = "draw a paper figure (PDF + PNG) or a movie from the workflow's results"

#: work-precision figures drawn from benchmark results or from a run's work-precision report
#: (microdomains.figures.workprecision; a literal, so that the CLI does not import matplotlib
#: to parse its arguments; equal to its NAMES + REPORT_NAMES, tested)
WP_NAMES = ("wp_integrators", "wp_master", "wp_contact", "wp_criterion")
NAMES = ("fig1", "fig2", "fig3", "fig4", "fig5", "fig6", "supp4", "supp5", *WP_NAMES, "movie")


def add_arguments(parser) -> None:
    parser.add_argument("name", choices=NAMES, help="figure to draw, or 'movie'")
    parser.add_argument("--config", required=True,
                        help="run config (YAML; the workflow passes config.resolved.yaml)")
    parser.add_argument("--out", required=True,
                        help="output: NAME.pdf for figures (NAME.png is written beside it); "
                             ".gif or .mp4 for movies")
    parser.add_argument("--traj", help="movie: the trajectory file (traj.nc) to animate")
    parser.add_argument("--run-dir", help="results directory (default results/<run>)")
    parser.add_argument("--input",
                        help=f"{' / '.join(WP_NAMES)}: the benchmark json to draw "
                             "(default: the repository's, in benchmarks/results/)")
    parser.add_argument("--fps", type=float, default=None,
                        help="movie: frames per second (default 4)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    import sys

    from ..workflow import load_config

    config = load_config(args.config)
    if args.name == "movie":
        from ..figures.movie import DEFAULT_FPS, write_movie

        if not args.traj:
            raise ValueError("figures movie needs --traj results/<run>/cells/<cell>/traj.nc")
        path = write_movie(args.traj, args.out, fps=args.fps or DEFAULT_FPS, quiet=args.quiet)
        print(f"wrote {path}", file=sys.stderr)
        return 0
    if args.name in WP_NAMES:
        from ..figures import workprecision

        paths = workprecision.render(args.name, args.out, input=args.input)
        for p in paths:
            print(f"wrote {p}", file=sys.stderr)
        return 0
    if args.input:
        raise ValueError(f"--input is only for {' / '.join(WP_NAMES)}; figure {args.name} "
                         "reads the run's results (see --run-dir)")
    from ..figures import render

    paths = render(args.name, config, args.out, run_dir=args.run_dir)
    for p in paths:
        print(f"wrote {p}", file=sys.stderr)
    return 0
