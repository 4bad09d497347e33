"""``master`` subcommand: steady states of the master equation for paper Fig. 6.

Reads the ``master:`` section of a run config (``--config FILE``, the whole run config YAML;
schema in config/schema.yaml, defaults in ``microdomains.master.DEFAULT_CONFIG``) and writes one
netCDF (``--out FILE``) with the exponential, power-law and mixed cases: coordinate s, A, p,
beta per case and the expected power-law exponents (paper Eq. beta_powerlaw).
"""

from __future__ import annotations

import argparse

HELP = "solve the master equation (Fig. 6 steady states) and write one netCDF"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True, metavar="FILE",
                        help="run config YAML; its 'master:' section is used (may be absent)")
    parser.add_argument("--out", required=True, metavar="FILE", help="output netCDF path")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import yaml

    from .. import master
    from ..provenance import check_writable, write_netcdf

    path = Path(args.config)
    if not path.is_file():
        raise FileNotFoundError(f"config file {str(path)!r} not found; pass --config FILE")
    check_writable(args.out)
    with path.open() as fh:
        cfg = yaml.safe_load(fh) or {}
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: the config must be a YAML mapping")
    section = cfg.get("master") or {}
    if not isinstance(section, dict):
        raise ValueError(f"{path}: 'master' must be a mapping (see config/schema.yaml)")
    ds = master.solve_cases(section, progress=not args.quiet)
    ds.attrs["config_file"] = str(path)
    write_netcdf(ds, args.out)
    if not args.quiet:
        for name, lam in zip(ds["case"].values, ds["leak_rate"].values, strict=True):
            print(f"{name}: leak rate {lam:.3g} per growth time")
    return 0
