"""Parameters of one simulated cell: the model of ``shared/MODEL.md`` plus the integrator.

Contract
--------
- :class:`Params` is a frozen dataclass; construction validates every field and raises
  ``ValueError`` naming the key, the value and the allowed range (before any work).
- Defaults are those of ``config/schema.yaml`` (sections ``model`` and ``integrator``).
- :meth:`Params.from_config` reads a run config (the whole YAML mapping, sections ``model`` and
  ``integrator``) and applies per-cell overrides (P, a_d, domain, seed).
- Derived geometry (MODEL.md, Units): width ``w = sqrt(2/a_d)``, division length
  ``L_d = a_d w``, newborn length ``L_d/2`` (newborn area ``L w = 1``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields

#: integrator names this simulator knows (see :mod:`microdomains.sim.integrators`)
INTEGRATOR_NAMES = ("euler", "heun", "adaptive", "rkc1", "rkc2")
#: contact models: the two-point manifold of MODEL.md, or its deepest point alone (the
#: control of issue 9: a single closest-point contact, whose torque flips sign as two nearly
#: parallel agents pass through parallel)
CONTACT_MODELS = ("manifold", "single_point")

# config key (section, key) -> Params field
_CONFIG_KEYS = {
    ("model", "E"): "E",
    ("model", "sigma_g"): "sigma_g",
    ("model", "sigma_theta"): "sigma_theta",
    ("model", "kappa"): "kappa",
    ("model", "contact"): "contact",
    ("integrator", "name"): "integrator",
    ("integrator", "dt"): "dt",
    ("integrator", "max_displacement"): "max_displacement",
    ("integrator", "max_rotation"): "max_rotation",
    ("integrator", "rtol"): "rtol",
    ("integrator", "dt_max"): "dt_max",
}


@dataclass(frozen=True)
class Params:
    """Everything that defines a simulated cell except the simulated time span.

    Attributes
    ----------
    P : pointiness in [0, 2] (0 rectangle, 1 spherocylinder, 2 pointed caps)
    a_d : division aspect ratio L_d / w, >= 2
    domain : disk diameter D > 0; agents with centre radius >= D/2 are removed
    E : contact stiffness > 0 (point force E sqrt(w) delta^(3/2))
    seed : seed of the numpy PCG64 generator, integer >= 0
    sigma_g : growth rates uniform in [1 - sigma_g, 1 + sigma_g], 0 <= sigma_g < 1
    sigma_theta : std of the daughters' orientation noise (rad), >= 0
    kappa : friction anisotropy zeta_perp / zeta_par > 0
    contact : "manifold" (MODEL.md: force at every point of the two-point manifold) or
        "single_point" (only the deepest point, a control; see :data:`CONTACT_MODELS`)
    integrator : integrator name (one of :data:`INTEGRATOR_NAMES`)
    dt : (initial) time step > 0, growth times
    max_displacement, max_rotation, rtol, dt_max : further integrator settings (used by the
        adaptive / error-controlled integrators; recorded for all)
    """

    P: float = 1.0
    a_d: float = 4.0
    domain: float = 150.0
    E: float = 1.8e5
    seed: int = 0
    sigma_g: float = 0.2
    sigma_theta: float = 0.01
    kappa: float = 1.0
    contact: str = "manifold"
    integrator: str = "rkc1"
    dt: float = 1.0e-3
    max_displacement: float = 0.01
    max_rotation: float = 0.01
    rtol: float = 1.0e-3
    dt_max: float = 1.0e-2

    def __post_init__(self) -> None:
        def num(key: str) -> float:
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise ValueError(f"parameter {key}={v!r} must be a number")
            if not math.isfinite(v):
                raise ValueError(f"parameter {key}={v!r} must be finite")
            object.__setattr__(self, key, float(v))
            return float(v)

        def check(key: str, ok: bool, allowed: str) -> None:
            if not ok:
                raise ValueError(
                    f"parameter {key}={getattr(self, key)!r} is out of range: allowed {allowed}"
                )

        check("P", 0.0 <= num("P") <= 2.0, "P in [0, 2]")
        check("a_d", num("a_d") >= 2.0, "a_d >= 2 (below 2 a newborn is shorter than wide)")
        check("domain", num("domain") > 0.0, "domain > 0")
        check("E", num("E") > 0.0, "E > 0")
        check("sigma_g", 0.0 <= num("sigma_g") < 1.0, "sigma_g in [0, 1)")
        check("sigma_theta", num("sigma_theta") >= 0.0, "sigma_theta >= 0")
        check("kappa", num("kappa") > 0.0, "kappa > 0")
        check("dt", num("dt") > 0.0, "dt > 0")
        for key in ("max_displacement", "max_rotation", "rtol", "dt_max"):
            check(key, num(key) > 0.0, f"{key} > 0")
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            # accept integral floats from YAML/CLI (e.g. 3.0)
            if isinstance(seed, float) and seed.is_integer() and seed >= 0:
                object.__setattr__(self, "seed", int(seed))
            else:
                raise ValueError(f"parameter seed={seed!r} is out of range: allowed integer >= 0")
        if self.contact not in CONTACT_MODELS:
            raise ValueError(
                f"parameter contact={self.contact!r} is unknown: allowed "
                f"{', '.join(CONTACT_MODELS)}"
            )
        if self.integrator not in INTEGRATOR_NAMES:
            raise ValueError(
                f"parameter integrator={self.integrator!r} is unknown: allowed "
                f"{', '.join(INTEGRATOR_NAMES)}"
            )

    # ---- derived geometry -------------------------------------------------------------
    @property
    def width(self) -> float:
        """w = sqrt(2 / a_d)."""
        return math.sqrt(2.0 / self.a_d)

    @property
    def division_length(self) -> float:
        """L_d = a_d w."""
        return self.a_d * self.width

    @property
    def newborn_length(self) -> float:
        """L_d / 2 (newborn area L w = 1)."""
        return 0.5 * self.division_length

    # ---- conversions ------------------------------------------------------------------
    def to_dict(self) -> dict:
        """All fields as plain Python values (for attributes and checkpoints)."""
        return asdict(self)

    def replace(self, **changes) -> Params:
        """A validated copy with some fields changed."""
        return Params(**{**self.to_dict(), **changes})

    @classmethod
    def from_config(cls, config: Mapping | None = None, **overrides) -> Params:
        """Params from a run config (sections ``model``/``integrator``) plus overrides.

        Keys of other sections are ignored; unknown keys inside ``model`` and ``integrator``
        are errors (a typo must not silently fall back to a default). ``None`` overrides are
        ignored, so CLI options that were not given keep the config value.
        """
        config = dict(config or {})
        kw: dict = {}
        for section in ("model", "integrator"):
            sec = config.get(section) or {}
            if not isinstance(sec, Mapping):
                raise ValueError(f"config section {section!r} must be a mapping, got {sec!r}")
            for key, value in sec.items():
                field = _CONFIG_KEYS.get((section, key))
                if field is None:
                    allowed = sorted(k for s, k in _CONFIG_KEYS if s == section)
                    raise ValueError(
                        f"unknown config key {section}.{key}={value!r}; allowed keys: {allowed}"
                    )
                kw[field] = value
        names = {f.name for f in fields(cls)}
        for key, value in overrides.items():
            if key not in names:
                raise ValueError(f"unknown parameter {key!r}; allowed: {sorted(names)}")
            if value is not None:
                kw[key] = value
        return cls(**kw)
