"""Workflow logic kept out of the Snakefile so it can be tested without Snakemake.

Contract
--------
- :func:`validate_config` checks a run config against ``config/schema.yaml`` (JSON schema),
  fills every default, and raises :class:`ConfigError` whose message names the key, the value
  and the allowed range (or the unknown key and the allowed ones) -- before any job runs.
- :func:`fmt` maps a parameter value to its one canonical path text (``0.5``, ``0.50`` and
  ``5e-1`` are the same cell ``0.5``; ``0.30000000000000004`` becomes ``0.3``).
  :data:`NUMBER_RE` is the matching wildcard constraint.
- :func:`cells` is the union of the cells every figure declares (``figures.<fig>.<selection>``),
  each with the largest ``t_end`` and the number of replicates any selection asks of it; so no
  cell is simulated that no figure uses.
- :func:`cell_seed` derives a cell's seed from ``seed_base`` and the cell, stably across
  processes and machines (CRC32 of the canonical text, not Python's salted ``hash``).
"""

from __future__ import annotations

import copy
import math
import zlib
from dataclasses import dataclass
from pathlib import Path

import yaml

#: decimals kept in canonical parameter values (1e-9 resolves every value a study would use)
CANONICAL_DECIMALS = 9
#: wildcard constraint for a canonical number: no sign, no exponent, no trailing zeros
NUMBER_RE = r"(0|[1-9][0-9]*)(\.[0-9]*[1-9])?"
SCHEMA_PATH = Path(__file__).resolve().parents[2] / "config" / "schema.yaml"


class ConfigError(ValueError):
    """A run config that the schema rejects (the message says what to change)."""


def fmt(value: float) -> str:
    """Canonical text of a parameter value (used in paths and wildcards).

    >>> [fmt(v) for v in (0.5, 0.50, 5e-1, 1.0, 2, 0.1 + 0.2, 150.0)]
    ['0.5', '0.5', '0.5', '1', '2', '0.3', '150']
    """
    v = float(value)
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"parameter value {value!r} has no canonical path (must be finite, >= 0)")
    text = f"{round(v, CANONICAL_DECIMALS):.{CANONICAL_DECIMALS}f}".rstrip("0").rstrip(".")
    return text or "0"


@dataclass(frozen=True, order=True)
class Cell:
    """One simulated cell: parameters plus replicate index."""

    P: float
    a_d: float
    domain: float
    rep: int

    @property
    def key(self) -> str:
        """Relative directory of the cell, e.g. ``P1/ad4/D150/rep0``."""
        return f"P{fmt(self.P)}/ad{fmt(self.a_d)}/D{fmt(self.domain)}/rep{self.rep}"

    @classmethod
    def from_wildcards(cls, P: str, a_d: str, domain: str, rep: str | int) -> Cell:
        return cls(float(P), float(a_d), float(domain), int(rep))


def _describe(schema: dict) -> str:
    parts = []
    if "minimum" in schema:
        parts.append(f">= {schema['minimum']}")
    if "exclusiveMinimum" in schema:
        parts.append(f"> {schema['exclusiveMinimum']}")
    if "maximum" in schema:
        parts.append(f"<= {schema['maximum']}")
    if "exclusiveMaximum" in schema:
        parts.append(f"< {schema['exclusiveMaximum']}")
    if "enum" in schema:
        parts.append(f"one of {schema['enum']}")
    if "type" in schema:
        parts.insert(0, f"a {schema['type']}")
    if "oneOf" in schema:
        parts.append(" or ".join(_describe(s) for s in schema["oneOf"]))
    desc = schema.get("description")
    return ", ".join(parts) + (f" ({desc})" if desc else "")


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _fill_defaults(instance, schema: dict, root: dict):
    """Insert schema defaults (recursively, also inside defaults that are objects)."""
    if "$ref" in schema:
        schema = _resolve(schema["$ref"], root)
    if not isinstance(instance, dict) or schema.get("type") != "object":
        return instance
    for key, sub in schema.get("properties", {}).items():
        if "$ref" in sub:
            sub = _resolve(sub["$ref"], root)
        if key not in instance and "default" in sub:
            instance[key] = copy.deepcopy(sub["default"])
        if key in instance:
            instance[key] = _fill_defaults(instance[key], sub, root)
    extra = schema.get("additionalProperties")
    if isinstance(extra, dict):
        for key in instance:
            if key not in schema.get("properties", {}):
                instance[key] = _fill_defaults(instance[key], extra, root)
    return instance


def _resolve(ref: str, root: dict) -> dict:
    node = root
    for part in ref.lstrip("#/").split("/"):
        node = node[part]
    return node


def load_schema(path: str | Path = SCHEMA_PATH) -> dict:
    with open(path) as fh:
        return yaml.safe_load(fh)


def validate_config(config: dict, schema: dict | None = None) -> dict:
    """Validate ``config`` and return a copy with every default filled in.

    Raises
    ------
    ConfigError
        Listing each problem as ``config key 'a.b' = value: must be <allowed range>``.
    """
    import jsonschema

    schema = schema or load_schema()
    cfg = copy.deepcopy(config or {})
    validator = jsonschema.Draft202012Validator(schema)
    problems = []
    for err in sorted(validator.iter_errors(cfg), key=lambda e: list(map(str, e.path))):
        key = ".".join(str(p) for p in err.absolute_path) or "<top level>"
        if err.validator == "additionalProperties":
            allowed = sorted(err.schema.get("properties", {}))
            unknown = sorted(set(err.instance) - set(allowed))
            where = f"under '{key}'" if err.absolute_path else "at the top level"
            hint = f"; allowed keys: {', '.join(allowed)}" if allowed else ""
            problems.append(f"unknown config key(s) {unknown} {where} (typo?){hint}")
        elif err.validator in ("required",):
            problems.append(f"config key '{key}': {err.message}")
        else:
            hint = ""
            if isinstance(err.instance, str) and _looks_numeric(err.instance):
                hint = " (YAML reads this as text: write e.g. 1.0e+4, with the sign)"
            problems.append(
                f"config key '{key}' = {err.instance!r}: must be {_describe(err.schema)}{hint}"
            )
    if problems:
        raise ConfigError("invalid run config:\n  - " + "\n  - ".join(problems))
    cfg = _fill_defaults(cfg, schema, schema)
    wp = cfg.get("work_precision")
    if wp is not None:
        from .workprecision import check_settings, is_variant

        try:
            check_settings(wp["settings"])
        except ValueError as exc:
            raise ConfigError(f"invalid run config:\n  - config key 'work_precision.settings': "
                              f"{exc}") from None
        n_fit = sum(not is_variant(x) for x in wp["settings"])
        if n_fit * wp["scenes"] * wp["noise"] < wp["scenes"] + 2:
            raise ConfigError("invalid run config:\n  - config key 'work_precision.noise' = "
                              f"{wp['noise']}: the dt -> 0 fit needs a degree of freedom; with "
                              f"{n_fit} fit settings and {wp['scenes']} scene(s) use noise >= 2")
        if wp["every"] > wp["window"]:
            raise ConfigError(f"invalid run config:\n  - config key 'work_precision.every' = "
                              f"{wp['every']}: must be <= work_precision.window ({wp['window']})")
        wp.setdefault("E", cfg["model"]["E"])
    return cfg


def load_config(path: str | Path) -> dict:
    """Read a YAML run config and validate it (defaults filled)."""
    with open(path) as fh:
        return validate_config(yaml.safe_load(fh) or {})


@dataclass(frozen=True)
class CellSpec:
    """What a cell must be simulated with: time span and seed."""

    t_end: float
    seed: int


def selection_cells(selection: dict) -> list[Cell]:
    """Cells of one figure selection (validated config), replicates included."""
    pairs = selection.get("cells")
    if pairs is None:
        pairs = [(p, a) for p in selection["P"] for a in selection["a_d"]]
    reps = selection.get("replicates", 1)
    out = []
    for p, a in pairs:
        for d in selection["domain"]:
            for r in range(reps):
                out.append(Cell(float(fmt(p)), float(fmt(a)), float(fmt(d)), r))
    return out


def figure_cells(config: dict, figure: str, selection: str | None = None) -> list[Cell]:
    """Cells one figure (or one of its selections) needs, sorted and unique."""
    sels = config["figures"].get(figure, {})
    names = [selection] if selection else list(sels)
    out = set()
    for name in names:
        out.update(selection_cells(sels[name]))
    return sorted(out)


def cell_seed(seed_base: int, cell: Cell) -> int:
    """Stable per-cell seed (CRC32 of ``seed_base`` and the canonical cell key)."""
    return zlib.crc32(f"{seed_base}:{cell.key}".encode()) & 0x7FFFFFFF


def cells(config: dict) -> dict[Cell, CellSpec]:
    """Union over every figure selection: cell -> (largest t_end asked, seed)."""
    t_default = config["simulation"]["t_end"]
    out: dict[Cell, float] = {}
    for sels in config["figures"].values():
        for sel in sels.values():
            t = sel.get("t_end", t_default)
            for c in selection_cells(sel):
                out[c] = max(out.get(c, 0.0), t)
    return {c: CellSpec(t, cell_seed(config["seed_base"], c)) for c, t in sorted(out.items())}
