"""``workprecision`` subcommand: the work-precision study as jobs
(:mod:`microdomains.workprecision`).

- ``scene``: grow a full disk from one founder (the package's default integrator) and save it;
- ``window``: one observable window of one setting from one scene -> one JSON record;
- ``report``: the dt -> 0 fit and the criterion over window records -> JSON + markdown.

The workflow (rules/workprecision.smk) runs one job per scene and per window; each is
usable by hand.
"""

from __future__ import annotations

import argparse

HELP = "work-precision study: grow a scene, run one observable window, or report the criterion"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    sc = sub.add_parser("scene", help="grow a full disk from one founder and save it (npz)")
    sc.add_argument("--P", type=float, required=True)
    sc.add_argument("--a-d", type=float, required=True)
    sc.add_argument("--domain", type=float, required=True)
    sc.add_argument("--E", type=float, required=True, help="contact stiffness")
    sc.add_argument("--seed", type=int, required=True)
    sc.add_argument("--t", type=float, default=None,
                    help="growth time (default ln(N_full) + 1.5: the disk is full)")
    sc.add_argument("--threads", type=int, default=None)
    sc.add_argument("--out", required=True, metavar="FILE", help="scene npz")
    sc.add_argument("--quiet", action="store_true", help="no progress bar")

    wi = sub.add_parser("window", help="one observable window of one setting -> JSON")
    wi.add_argument("--scene", required=True, metavar="FILE", help="scene npz (scene action)")
    wi.add_argument("--setting", required=True, help="a label of workprecision.SETTINGS")
    wi.add_argument("--rng", type=int, required=True,
                    help="division-noise offset (seed = scene seed + rng)")
    wi.add_argument("--discard", type=float, required=True)
    wi.add_argument("--length", type=float, required=True)
    wi.add_argument("--every", type=float, required=True)
    wi.add_argument("--threads", type=int, default=None)
    wi.add_argument("--out", required=True, metavar="FILE", help="window JSON")
    wi.add_argument("--quiet", action="store_true", help="no progress bar")

    rp = sub.add_parser("report", help="the dt -> 0 fit and the criterion over windows")
    rp.add_argument("windows", nargs="+", metavar="WINDOW_JSON")
    rp.add_argument("--length", type=float, required=True, help="window length (time units)")
    rp.add_argument("--se-cell", default=None, metavar="JSON",
                    help='a paper cell\'s standard errors, e.g. \'{"mean": 0.017}\' '
                         "(default: the window-noise estimate)")
    rp.add_argument("--out-json", required=True, metavar="FILE")
    rp.add_argument("--out-md", required=True, metavar="FILE")


def _threads(n: int | None) -> None:
    """numba's thread count for this process (and, on >= 2 threads, the OpenMP wait policy
    the simulator measured best: :func:`microdomains._jit.configure_threads`)."""
    if n:
        from .._jit import configure_threads

        configure_threads(n)  # before numba's threading layer starts
        import numba

        if not 1 <= n <= numba.config.NUMBA_NUM_THREADS:
            raise ValueError(f"--threads {n}: this machine allows "
                             f"1..{numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(n)


def _write(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (a failed job leaves no file)."""
    from ..provenance import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _write_json(obj, path) -> None:
    import json

    _write(path, json.dumps(obj, indent=1, sort_keys=True) + "\n")


def run(args: argparse.Namespace) -> int:
    import json
    import math
    from pathlib import Path

    from .. import criterion
    from .. import workprecision as wp
    from ..provenance import check_writable, code_version

    if args.action == "scene":
        check_writable(args.out)
        _threads(args.threads)
        t = wp.scene_time(args.domain) if args.t is None else args.t
        if not t > 0:
            raise ValueError(f"--t {t}: the growth time must be positive")
        state = wp.grow_scene(args.P, args.a_d, args.domain, args.E, args.seed, t,
                              progress=not args.quiet)
        meta = {"P": args.P, "a_d": args.a_d, "domain": args.domain, "E": args.E,
                "seed": args.seed, "t": state.t, "n_alive": int(state.n_alive)}
        wp.save_scene(state, args.out, meta)
        if not args.quiet:
            print(f"scene: N = {state.n_alive} at t = {state.t:.3f} -> {args.out}")
        return 0

    if args.action == "window":
        check_writable(args.out)
        label, _, _, _ = wp.setting(args.setting)
        _threads(args.threads)
        scene, meta = wp.load_scene(args.scene)
        rec = wp.window(meta["P"], meta["a_d"], meta["domain"], meta["E"], meta["seed"], scene,
                        label, args.discard, args.length, args.every, args.rng,
                        progress=not args.quiet)
        import numba

        rec.update(scene=str(args.scene), scene_meta=meta, discard=args.discard,
                   length=args.length, every=args.every, code_version=code_version(),
                   threads=numba.get_num_threads())
        _write_json(rec, args.out)
        return 0

    # report
    for out in (args.out_json, args.out_md):
        check_writable(out)
    recs = []
    for path in args.windows:
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"window record {path!r} not found")
        recs.append(json.loads(p.read_text()))
    lengths = sorted({r.get("length", args.length) for r in recs})
    if any(not math.isclose(x, args.length) for x in lengths):
        raise ValueError(f"windows of lengths {lengths} cannot be pooled with --length "
                         f"{args.length}: rerun them with one window length")
    physics = {json.dumps({k: r.get("scene_meta", {}).get(k) for k in ("P", "a_d", "domain", "E")},
                          sort_keys=True) for r in recs}
    if len(physics) > 1:
        raise ValueError(f"the windows come from scenes of different physics {sorted(physics)}: "
                         "report each (P, a_d, domain, E) separately")
    se_cell = json.loads(args.se_cell) if args.se_cell else None
    if se_cell is not None and (not isinstance(se_cell, dict)
                                or not set(se_cell) <= set(wp.OBS)):
        raise ValueError(f"--se-cell must be a JSON mapping with keys among {wp.OBS}; "
                         f"got {args.se_cell!r}")
    result = criterion.assess(recs, args.length, se_cell)
    meta = {**json.loads(physics.pop()), "windows": len(recs), "length": args.length,
            "scene_seeds": sorted({r["seed"] for r in recs}), "code_version": code_version(),
            "window_code_versions": sorted({r.get("code_version", "?") for r in recs})}
    result["meta"] = meta
    _write_json(result, args.out_json)
    _write(args.out_md, criterion.report_markdown(result, meta))
    return 0
