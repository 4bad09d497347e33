"""Per-cell cluster statistics files, tolerance sweeps, and their aggregation into ``grid.nc``.

Pipeline: trajectory (:mod:`microdomains.trajectory`) -> per frame :func:`find_clusters`
-> binned counts and exact sums -> pooled statistics over the stationary frames
(:mod:`microdomains.stats`) -> a *stats* netCDF per cell -> :func:`aggregate` -> ``grid.nc``
+ phase-diagram and fit tables (netCDF + CSV).

Stats file (``format = "microdomains-stats"``, one per cell and replicate)
-------------------------------------------------------------------------
Dimensions: ``s_bin`` (global log bins), ``frame`` (every snapshot from t = 0), ``r_bin``
(relative radius r/R, R = domain/2), ``param`` (c1, gamma1, c2, gamma2), ``bound`` (2).

==========================  ===============  ===============================================
variable                    dims             meaning
==========================  ===============  ===============================================
``s_bin`` (coord)           (s_bin,)         geometric bin centre; ``s_lower``, ``s_upper``
``time`` (coord)            (frame,)         snapshot time
``r_rel`` (coord)           (r_bin,)         bin centre of r/R; ``r_rel_lower/upper``
``n_agents``                (frame,)         N(t)
``n_clusters``              (frame,)         clusters per frame
``sum_s``, ``sum_s2``       (frame,)         sum of s and s^2 over the frame's clusters
``largest_s``               (frame,)         largest cluster size (NaN if empty)
``overflow_by_time``        (frame,)         clusters with s beyond the last edge
``stationary``              (frame,)         1 if the frame is in the stationary window
``counts_by_time``          (frame, s_bin)   cluster counts of each frame
``counts``                  (s_bin,)         pooled over stationary frames
``counts_by_radius``        (r_bin, s_bin)   pooled, by centroid radius r/R (r/R >= 1 in
                                             the last bin)
``pdf``, ``pdf_se``         (s_bin,)         p(s) and its bootstrap s.e.
``pdf_fit``                 (s_bin,)         Eq. 1 bin averages in the fit range, else NaN
``mean_size`` (+``_se``, ``_ci``)            <s>, bootstrap s.e., 95 % interval (bound)
``aw_mean_size`` (+...)                      <s>_A = sum s^2 / sum s
``tail_weight`` (+...)                       s at p(s) = tail_level; ``tail_weight_flag``
``fit_value``, ``fit_se``   (param,)         Eq. 1 parameters and standard errors
``fit_flag``, ``fit_s_min``, ``fit_s_max``, ``fit_n_points``, ``fit_chi2_red``
``n_clusters_total``, ``sum_s_total``, ``sum_s2_total``, ``overflow_total`` (stationary)
==========================  ===============  ===============================================

Global attributes: ``format``, ``format_version``, ``P``, ``a_d``, ``domain``, ``width``,
``replicate``, ``seed`` (of the simulation), ``tolerance``, ``stationary_from`` (as given),
``stationary_rule``, ``t_fill``, ``t_stationary``, ``n_plateau``, ``stationary_reached``,
``bins_per_decade``, ``s_min``, ``s_max``, ``radial_bins``, ``tail_level``,
``bootstrap_n``, ``bootstrap_block`` (used), ``bootstrap_block_setting``, ``bootstrap_seed``,
``fit_rule``, ``source``, ``source_code_version``, ``code_version``, ``Conventions``.

Tolerance-sweep file (``format = "microdomains-tolerance-sweep"``): dims ``tolerance``,
``s_bin``; variables ``counts`` (tolerance, s_bin), ``pdf``, ``n_clusters_total``,
``mean_size``, ``mean_size_se``, ``aw_mean_size``, ``aw_mean_size_se``, ``tail_weight``,
``tail_weight_se``, ``tail_weight_flag`` (tolerance,); attributes as the stats file.

Grid (``format = "microdomains-grid"``): every non-frame variable of the stats files with the
leading dims ``(P, a_d, domain, replicate)`` (NaN where a cell is missing; ``present`` says
which exist), built by ``concat`` along a stacked cell index + ``unstack``; plus replicate-
pooled ``counts_pooled``, ``pdf_pooled`` (+``_se``), ``mean_size_pooled``,
``aw_mean_size_pooled``, ``tail_weight_pooled`` (+``_flag``), their standard errors
``*_pooled_se`` (below), the same three observables' standard errors from the scatter between
replicates alone (``mean_size_between_se``, ``aw_mean_size_between_se``,
``tail_weight_between_se``: sd / sqrt(n) over the n replicates with a value, NaN below two)
and the Eq. 1 fit of the pooled counts
(``fit_pooled_value``/``_se`` (P, a_d, domain, param), ``fit_pooled_flag`` ...). Frame-resolved
variables stay in the per-cell files (their time axes differ between cells).

Pooled standard errors: ``*_pooled_se_bootstrap`` = sqrt(sum_r se_r^2) / n_rep from the
replicates' block bootstraps; ``*_pooled_se`` = that x ``se_inflation_applied`` of the
observable (dim ``observable``: mean_size, aw_mean_size, tail_weight, pdf), the factor by which
the scatter between replicates exceeds the bootstrap, measured over all cells of the grid
(:func:`microdomains.stats.se_inflation`; for p(s) over all cells and bins; never below 1, and
1 when the grid has fewer than ``SE_INFLATION_MIN_DOF`` replicate degrees of freedom). The
bootstrap of one replicate was measured 1.34-1.43x below the scatter between seeds at D = 40
(``benchmarks/results/replicates.md``): it misses the seed-level offset of the colony's slow
memory. ``se_inflation_factor`` (+``_se``, ``_dof``, ``_groups``) keep the measurement.
The Eq. 1 fit of the pooled counts likewise: ``fit_pooled_se`` = ``fit_pooled_se_model`` (the
fit's own errors) x the factor measured on the replicates' own fits (observables
``fit_c1``, ``fit_gamma1``, ``fit_c2``, ``fit_gamma2``; degenerate fits left out).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import stats as st
from .clusters import aligned_contacts, clusters_from_edges

STATS_FORMAT = "microdomains-stats"
SWEEP_FORMAT = "microdomains-tolerance-sweep"
GRID_FORMAT = "microdomains-grid"
FORMAT_VERSION = 1

#: "auto" stationary rule: N(t) reaches this fraction of its plateau ...
STATIONARY_FRACTION = 0.95
#: ... plus this margin (growth times) for the interior to relax after the fill
STATIONARY_MARGIN = 1.0
#: the plateau is the median of N over the last this-fraction of the frames
PLATEAU_TAIL = 1.0 / 3.0
#: the plateau counts as reached if N grows by less than this factor across that tail
PLATEAU_MAX_GROWTH = 1.10
#: time comparisons of snapshot times (snapshots are at multiples of 0.5)
TIME_EPS = 1e-9
#: stream id mixed into the bootstrap seed (keeps it distinct from the simulation's streams)
BOOTSTRAP_STREAM = 0xB007

STATIONARY_RULE = (
    f"auto: t_fill = first time N(t) >= {STATIONARY_FRACTION} * N_plateau, N_plateau = median "
    f"of N over the last {PLATEAU_TAIL:.3g} of the frames; stationary frames t >= t_fill + "
    f"{STATIONARY_MARGIN}; plateau reached if N grows by < {PLATEAU_MAX_GROWTH} over that tail"
)
FIT_RULE = (
    f"bins with lower edge >= {st.FIT_S_MIN} and >= {st.FIT_MIN_COUNT} clusters at or beyond "
    "the bin; least squares of Poisson deviance residuals (= sqrt(n) * log-space residual at "
    "large n) of the exact bin averages of Eq. 1, log-parametrised; se scaled by "
    "max(1, chi2_red)"
)


# --------------------------------------------------------------------------------------------
# settings
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AnalysisSettings:
    """The ``analysis`` config section as typed values (defaults = config/schema.yaml)."""

    tolerance: float = 0.05
    stationary_from: str | float = "auto"
    bins_per_decade: int = 10
    s_max: float = 1.0e5
    radial_bins: int = 10
    bootstrap_n: int = 200
    bootstrap_block: int | str = "auto"
    tolerance_sweep: tuple[float, ...] = (0.01, 0.02, 0.05, 0.1, 0.2)

    def __post_init__(self):
        if not 0 < self.tolerance <= math.pi / 2:
            raise ValueError(f"analysis.tolerance = {self.tolerance!r}: must be in (0, pi/2]")
        sf = self.stationary_from
        if not (sf == "auto" or (isinstance(sf, int | float) and sf >= 0)):
            raise ValueError(f"analysis.stationary_from = {sf!r}: must be 'auto' or a time >= 0")
        if int(self.bins_per_decade) != self.bins_per_decade or self.bins_per_decade < 1:
            raise ValueError(f"analysis.bins_per_decade = {self.bins_per_decade!r}: must be a "
                             "positive integer")
        if not self.s_max > 1:
            raise ValueError(f"analysis.s_max = {self.s_max!r}: must be > 1")
        if int(self.radial_bins) != self.radial_bins or self.radial_bins < 1:
            raise ValueError(f"analysis.radial_bins = {self.radial_bins!r}: must be >= 1")
        if self.bootstrap_n < 1:
            raise ValueError(f"analysis.bootstrap.n = {self.bootstrap_n!r}: must be >= 1")
        b = self.bootstrap_block
        if not (b == "auto" or (isinstance(b, int) and b >= 1)):
            raise ValueError(f"analysis.bootstrap.block = {b!r}: must be 'auto' or an int >= 1")
        if not self.tolerance_sweep or any(
                not 0 < t <= math.pi / 2 for t in self.tolerance_sweep):
            raise ValueError(f"analysis.tolerance_sweep = {self.tolerance_sweep!r}: need "
                             "tolerances in (0, pi/2]")

    @classmethod
    def from_config(cls, config: Mapping) -> AnalysisSettings:
        """From a whole run config (its ``analysis`` section) or the section itself."""
        sec = config.get("analysis", config) if isinstance(config, Mapping) else {}
        boot = sec.get("bootstrap", {}) or {}
        kw = {}
        for key in ("tolerance", "stationary_from", "bins_per_decade", "s_max", "radial_bins"):
            if key in sec:
                kw[key] = sec[key]
        if "n" in boot:
            kw["bootstrap_n"] = int(boot["n"])
        if "block" in boot:
            kw["bootstrap_block"] = boot["block"]
        if "tolerance_sweep" in sec:
            kw["tolerance_sweep"] = tuple(float(t) for t in sec["tolerance_sweep"])
        for key in ("tolerance", "s_max"):
            if key in kw:
                kw[key] = float(kw[key])
        for key in ("bins_per_decade", "radial_bins"):
            if key in kw:
                kw[key] = int(kw[key])
        return cls(**kw)

    @property
    def edges(self) -> np.ndarray:
        return st.log_bin_edges(self.bins_per_decade, self.s_max)


# --------------------------------------------------------------------------------------------
# stationary window
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Stationary:
    """Stationary window: frames ``t >= t_start``; ``t_fill``, ``n_plateau``, ``reached``
    (see :data:`STATIONARY_RULE`); ``mask`` (F,) bool."""

    t_start: float
    t_fill: float
    n_plateau: float
    reached: bool
    mask: np.ndarray


def stationary_window(times: np.ndarray, n_agents: np.ndarray, rule: str | float = "auto"
                      ) -> Stationary:
    """Frames of the stationary state, from N(t) (``rule="auto"``) or a given start time.

    The auto rule (:data:`STATIONARY_RULE`): N_plateau = median of N(t) over the last third of
    the frames; t_fill = first time N >= 0.95 N_plateau; stationary from t_fill + 1. If that
    leaves no frame, the frames from t_fill are used. ``reached`` is False when N still grows
    by >= 10 % across the last third (no plateau yet: statistics are then transient).
    """
    t = np.asarray(times, dtype=np.float64)
    n = np.asarray(n_agents, dtype=np.float64)
    if t.size == 0:
        raise ValueError("no frames: cannot define a stationary window")
    if rule != "auto":
        t0 = float(rule)
        mask = t >= t0 - TIME_EPS
        if not mask.any():
            raise ValueError(
                f"stationary_from = {t0} is after the last snapshot (t = {t[-1]}); "
                "lower analysis.stationary_from or simulate longer"
            )
        return Stationary(t0, math.nan, math.nan, True, mask)
    n_tail = max(1, int(math.ceil(PLATEAU_TAIL * t.size)))
    tail = n[-n_tail:]
    plateau = float(np.median(tail))
    if plateau <= 0:
        # no agents at all at the end: every frame is "stationary" (empty statistics)
        return Stationary(float(t[0]), float(t[0]), plateau, False, np.ones(t.size, bool))
    reached = bool(tail[-1] < PLATEAU_MAX_GROWTH * max(tail[0], 1.0)) and n_tail >= 2
    k_fill = int(np.argmax(n >= STATIONARY_FRACTION * plateau))
    t_fill = float(t[k_fill])
    t_start = t_fill + STATIONARY_MARGIN
    mask = t >= t_start - TIME_EPS
    if not mask.any():
        t_start = t_fill
        mask = t >= t_start - TIME_EPS
        reached = False
    return Stationary(t_start, t_fill, plateau, reached, mask)


# --------------------------------------------------------------------------------------------
# per-frame statistics
# --------------------------------------------------------------------------------------------
@dataclass
class FrameStats:
    """Statistics of one snapshot (arrays over the global bins)."""

    n_agents: int
    n_clusters: int
    sum_s: float
    sum_s2: float
    largest_s: float
    counts: np.ndarray  # (K,)
    underflow: int
    overflow: int
    counts_by_radius: np.ndarray  # (radial_bins, K)


def frame_statistics(frame: Mapping[str, np.ndarray], *, P: float, width: float, domain: float,
                     tolerance: float, edges: np.ndarray, radial_bins: int,
                     separation=None) -> FrameStats:
    """Cluster a snapshot and bin its cluster sizes (globally and by centroid radius r/R)."""
    x, y, th, ln = (np.asarray(frame[k], dtype=np.float64) for k in ("x", "y", "theta",
                                                                      "length"))
    n = len(x)
    n_bins = len(edges) - 1
    if n == 0:
        z = np.zeros(n_bins, np.int64)
        return FrameStats(0, 0, 0.0, 0.0, math.nan, z, 0, 0,
                          np.zeros((radial_bins, n_bins), np.int64))
    i, j, dth = aligned_contacts(x, y, th, ln, P=P, width=width, max_angle=tolerance,
                                 separation=separation)
    e = dth < tolerance
    cl = clusters_from_edges(n, i[e], j[e], ln * width, x, y, frame.get("id"))
    return _bin_clusters(n, cl.size, cl.radius, domain, edges, radial_bins)


def _bin_clusters(n, size, radius, domain, edges, radial_bins) -> FrameStats:
    counts, under, over = st.histogram_sizes(size, edges)
    n_bins = len(edges) - 1
    rb = np.minimum((radius / (0.5 * domain) * radial_bins).astype(np.int64), radial_bins - 1)
    kb = np.searchsorted(edges, size, side="right") - 1
    kb[(size < edges[0]) & (size >= edges[0] * (1 - st.SIZE_FLOOR_RTOL))] = 0
    ok = (kb >= 0) & (kb < n_bins)
    by_r = np.zeros((radial_bins, n_bins), np.int64)
    np.add.at(by_r, (rb[ok], kb[ok]), 1)
    return FrameStats(int(n), int(len(size)), float(size.sum()), float((size * size).sum()),
                      float(size.max()) if len(size) else math.nan, counts, under, over, by_r)


def _bootstrap_seed(seed: int, replicate: int) -> int:
    ss = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, int(replicate), BOOTSTRAP_STREAM])
    return int(ss.generate_state(1)[0])


def _progress(iterable, total, desc, quiet):
    if quiet:
        return iterable
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc=desc, file=sys.stderr, leave=False)


def _cell_attrs(traj_attrs: Mapping, replicate: int) -> dict:
    missing = [k for k in ("P", "a_d", "domain", "width") if k not in traj_attrs]
    if missing:
        raise ValueError(f"trajectory attributes lack {missing}")
    return {
        "P": float(traj_attrs["P"]),
        "a_d": float(traj_attrs["a_d"]),
        "domain": float(traj_attrs["domain"]),
        "width": float(traj_attrs["width"]),
        "replicate": int(replicate),
        "seed": int(traj_attrs.get("seed", -1)),
        "source_code_version": str(traj_attrs.get("code_version", "unknown")),
    }


def _settings_attrs(settings: AnalysisSettings) -> dict:
    return {
        "tolerance": float(settings.tolerance),
        "stationary_from": str(settings.stationary_from),
        "bins_per_decade": int(settings.bins_per_decade),
        "s_min": 1.0,
        "s_max": float(settings.s_max),
        "radial_bins": int(settings.radial_bins),
        "tail_level": st.TAIL_LEVEL,
        "bootstrap_n": int(settings.bootstrap_n),
        "bootstrap_block_setting": str(settings.bootstrap_block),
    }


def _s_coords(edges):
    centres = st.bin_centres(edges)
    return {
        "s_bin": ("s_bin", centres, {"long_name": "cluster size (geometric bin centre)",
                                     "units": "newborn_area"}),
        "s_lower": ("s_bin", edges[:-1], {"long_name": "lower bin edge", "units": "newborn_area"}),
        "s_upper": ("s_bin", edges[1:], {"long_name": "upper bin edge", "units": "newborn_area"}),
    }


def _tail_flag_attrs():
    return {"flag_values": np.array([int(f) for f in st.TailFlag], np.int8),
            "flag_meanings": st.TAIL_FLAG_MEANINGS,
            "long_name": "outcome of the tail-weight interpolation"}


def _fit_flag_attrs():
    return {"flag_masks": np.array(st.FIT_FLAG_MASKS, np.int16),
            "flag_meanings": st.FIT_FLAG_MEANINGS,
            "long_name": "Eq. 1 fit problems (bit mask, 0 = ok)",
            "degenerate_mask": int(st.FIT_DEGENERATE)}


def pooled_statistics(counts_f: np.ndarray, n_f: np.ndarray, s1_f: np.ndarray,
                      s2_f: np.ndarray, over_f: np.ndarray, edges: np.ndarray, *,
                      n_boot: int, block: int | str, seed: int) -> dict:
    """Pooled p(s), means, tail weight, bootstrap and Eq. 1 fit of a set of frames.

    Parameters are per-frame arrays of the pooled frames ((F, K) counts, (F,) others).
    Returns a dict of plain values/arrays (see :func:`stats_dataset` for the names).
    """
    counts = counts_f.sum(0).astype(np.int64)
    n_tot = float(n_f.sum())
    over = float(over_f.sum())
    pdf = st.pdf_from_counts(counts, edges, total=counts.sum() + over)
    tw, tflag = st.tail_weight(pdf, edges)
    boot = st.block_bootstrap(counts_f, n_f, s1_f, s2_f, edges, n_boot=n_boot, block=block,
                              seed=seed, overflow_by_frame=over_f)
    fit = st.fit_eq1(counts, edges, total=counts.sum() + over)
    return {
        "counts": counts, "pdf": pdf, "pdf_se": boot.pdf_se, "pdf_fit": fit.model,
        "n_clusters_total": n_tot, "sum_s_total": float(s1_f.sum()),
        "sum_s2_total": float(s2_f.sum()), "overflow_total": over,
        "mean_size": float(s1_f.sum() / n_tot) if n_tot > 0 else math.nan,
        "aw_mean_size": float(s2_f.sum() / s1_f.sum()) if s1_f.sum() > 0 else math.nan,
        "tail_weight": tw, "tail_weight_flag": int(tflag), "boot": boot, "fit": fit,
    }


def stats_dataset(times, per_frame: list[FrameStats], stationary: Stationary, edges,
                  settings: AnalysisSettings, cell_attrs: Mapping, *, source: str = "",
                  bootstrap_seed: int = 0):
    """Assemble the stats Dataset (format in the module docstring) from per-frame stats."""
    import xarray as xr

    from .provenance import code_version

    n_bins = len(edges) - 1
    nf = len(per_frame)
    cbt = np.array([f.counts for f in per_frame], np.int64).reshape(nf, n_bins)
    n_ag = np.array([f.n_agents for f in per_frame], np.int64)
    n_cl = np.array([f.n_clusters for f in per_frame], np.float64)
    s1 = np.array([f.sum_s for f in per_frame], np.float64)
    s2 = np.array([f.sum_s2 for f in per_frame], np.float64)
    over = np.array([f.overflow for f in per_frame], np.float64)
    m = stationary.mask
    by_r = np.zeros((settings.radial_bins, n_bins), np.int64)
    for k in np.flatnonzero(m):
        by_r += per_frame[k].counts_by_radius
    pooled = pooled_statistics(cbt[m], n_cl[m], s1[m], s2[m], over[m], edges,
                               n_boot=settings.bootstrap_n, block=settings.bootstrap_block,
                               seed=bootstrap_seed)
    boot, fit = pooled["boot"], pooled["fit"]
    r_edges = np.linspace(0.0, 1.0, settings.radial_bins + 1)
    size_u = {"units": "newborn_area"}
    ci = {"long_name": "bootstrap 95% percentile interval", "units": "newborn_area"}
    data = {
        "n_agents": ("frame", n_ag, {"long_name": "number of agents N(t)", "units": "1"}),
        "n_clusters": ("frame", n_cl.astype(np.int64), {"long_name": "clusters", "units": "1"}),
        "sum_s": ("frame", s1, {"long_name": "sum of cluster sizes", **size_u}),
        "sum_s2": ("frame", s2, {"long_name": "sum of squared cluster sizes",
                                 "units": "newborn_area2"}),
        "largest_s": ("frame", np.array([f.largest_s for f in per_frame], np.float64),
                      {"long_name": "largest cluster size", **size_u}),
        "overflow_by_time": ("frame", over.astype(np.int64),
                             {"long_name": "clusters beyond the last bin edge"}),
        "stationary": ("frame", m.astype(np.int8),
                       {"long_name": "frame in the stationary window", "flag_values":
                        np.array([0, 1], np.int8), "flag_meanings": "transient stationary"}),
        "counts_by_time": (("frame", "s_bin"), cbt.astype(np.int32),
                           {"long_name": "cluster counts per frame and size bin"}),
        "counts": ("s_bin", pooled["counts"],
                   {"long_name": "cluster counts pooled over stationary frames"}),
        "counts_by_radius": (("r_bin", "s_bin"), by_r,
                             {"long_name": "pooled cluster counts by centroid radius r/R"}),
        "pdf": ("s_bin", pooled["pdf"], {"long_name": "p(s), pooled stationary",
                                         "units": "1/newborn_area"}),
        "pdf_se": ("s_bin", boot.pdf_se, {"long_name": "bootstrap standard error of p(s)",
                                          "units": "1/newborn_area"}),
        "pdf_fit": ("s_bin", pooled["pdf_fit"],
                    {"long_name": "Eq. 1 fit, bin averages (NaN outside the fit range)",
                     "units": "1/newborn_area"}),
        "mean_size": ((), pooled["mean_size"], {"long_name": "mean cluster size", **size_u}),
        "mean_size_se": ((), boot.mean_se, {"long_name": "bootstrap s.e. of mean_size",
                                            **size_u}),
        "mean_size_ci": ("bound", np.array(boot.mean_ci), ci),
        "aw_mean_size": ((), pooled["aw_mean_size"],
                         {"long_name": "area-weighted mean size sum s^2 / sum s", **size_u}),
        "aw_mean_size_se": ((), boot.aw_mean_se, {"long_name": "bootstrap s.e.", **size_u}),
        "aw_mean_size_ci": ("bound", np.array(boot.aw_mean_ci), ci),
        "tail_weight": ((), pooled["tail_weight"],
                        {"long_name": f"size where p(s) first falls to {st.TAIL_LEVEL:g}",
                         **size_u}),
        "tail_weight_se": ((), boot.tail_weight_se, {"long_name": "bootstrap s.e.", **size_u}),
        "tail_weight_ci": ("bound", np.array(boot.tail_weight_ci), ci),
        "tail_weight_flag": ((), np.int8(pooled["tail_weight_flag"]), _tail_flag_attrs()),
        "tail_weight_boot_valid": ((), boot.tail_weight_valid,
                                   {"long_name": "fraction of resamples with a tail weight"}),
        "fit_value": ("param", fit.params, {
            "long_name": "Eq. 1 parameters p(s) = c1 exp(-s/gamma1) + c2 s^-gamma2",
            "comment": "units: c1 1/newborn_area, gamma1 newborn_area, c2 "
                       "newborn_area^(gamma2-1), gamma2 1"}),
        "fit_se": ("param", fit.se, {"long_name": "standard errors of fit_value"}),
        "fit_flag": ((), np.int16(int(fit.flag)), _fit_flag_attrs()),
        "fit_s_min": ((), fit.s_range[0], {"long_name": "lower end of the fit range",
                                           **size_u}),
        "fit_s_max": ((), fit.s_range[1], {"long_name": "upper end of the fit range",
                                           **size_u}),
        "fit_n_points": ((), np.int32(fit.n_points), {"long_name": "bins fitted"}),
        "fit_chi2_red": ((), fit.chi2_red, {"long_name": "reduced chi-square of the fit"}),
        "n_clusters_total": ((), pooled["n_clusters_total"],
                             {"long_name": "clusters in the stationary frames"}),
        "sum_s_total": ((), pooled["sum_s_total"], size_u),
        "sum_s2_total": ((), pooled["sum_s2_total"], {"units": "newborn_area2"}),
        "overflow_total": ((), pooled["overflow_total"],
                           {"long_name": "stationary clusters beyond the last bin edge"}),
        "n_frames_stationary": ((), np.int32(m.sum()), {"long_name": "stationary frames"}),
    }
    coords = {
        **_s_coords(edges),
        "time": ("frame", np.asarray(times, np.float64), {"units": "growth_time",
                                                          "standard_name": "time"}),
        "r_rel": ("r_bin", 0.5 * (r_edges[:-1] + r_edges[1:]),
                  {"long_name": "relative radius r/R of the cluster centroid", "units": "1"}),
        "r_rel_lower": ("r_bin", r_edges[:-1], {"units": "1"}),
        "r_rel_upper": ("r_bin", r_edges[1:], {"units": "1"}),
        "param": ("param", np.array(st.FIT_PARAMS)),
        "bound": ("bound", np.array([2.5, 97.5]), {"long_name": "percentile"}),
    }
    attrs = {
        "format": STATS_FORMAT, "format_version": FORMAT_VERSION,
        "Conventions": "CF-1.10",
        "title": "microdomain (cluster) statistics of one simulated cell",
        **dict(cell_attrs), **_settings_attrs(settings),
        "stationary_rule": STATIONARY_RULE if settings.stationary_from == "auto"
        else f"given: frames t >= {settings.stationary_from}",
        "t_fill": stationary.t_fill, "t_stationary": stationary.t_start,
        "n_plateau": stationary.n_plateau, "stationary_reached": int(stationary.reached),
        "bootstrap_block": int(boot.block), "bootstrap_seed": int(bootstrap_seed),
        "bootstrap_method": "moving-block bootstrap over stationary frames",
        "fit_rule": FIT_RULE,
        "tail_weight_binning_tolerance": st.tail_weight_binning_tolerance(
            settings.bins_per_decade),
        "source": source, "code_version": code_version(),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def analyse_trajectory(traj, settings: AnalysisSettings | None = None, *, replicate: int = 0,
                       quiet: bool = True, separation=None):
    """Trajectory (object or path) -> stats Dataset of the cell (see the module docstring)."""
    from .trajectory import Trajectory, open_trajectory

    settings = settings or AnalysisSettings()
    if not isinstance(traj, Trajectory):
        traj = open_trajectory(traj)
    cell = _cell_attrs(traj.attrs, replicate)
    edges = settings.edges
    per_frame = []
    for _, frame in _progress(traj.frames(), traj.n_frames, "analyse", quiet):
        per_frame.append(frame_statistics(
            frame, P=cell["P"], width=cell["width"], domain=cell["domain"],
            tolerance=settings.tolerance, edges=edges, radial_bins=settings.radial_bins,
            separation=separation))
    n_ag = np.array([f.n_agents for f in per_frame])
    stat = stationary_window(traj.time, n_ag, settings.stationary_from)
    return stats_dataset(traj.time, per_frame, stat, edges, settings, cell,
                         source=os.path.basename(traj.path),
                         bootstrap_seed=_bootstrap_seed(cell["seed"], replicate))


def tolerance_sweep(traj, settings: AnalysisSettings | None = None, *, replicate: int = 0,
                    tolerances: Iterable[float] | None = None, quiet: bool = True,
                    separation=None):
    """Mean size and tail weight versus tolerance (Supp. Fig. 5) from stored snapshots.

    Contacts are computed once per stationary frame for the largest tolerance; each tolerance
    then thresholds the stored orientation differences (same contacts for every tolerance).
    """
    import xarray as xr

    from .provenance import code_version
    from .trajectory import Trajectory, open_trajectory

    settings = settings or AnalysisSettings()
    tols = np.array(sorted(float(t) for t in (tolerances or settings.tolerance_sweep)))
    if tols.size == 0 or tols[0] <= 0 or tols[-1] > math.pi / 2:
        raise ValueError(f"tolerances must be in (0, pi/2], got {tols.tolist()}")
    if not isinstance(traj, Trajectory):
        traj = open_trajectory(traj)
    cell = _cell_attrs(traj.attrs, replicate)
    edges = settings.edges
    n_agents = np.diff(traj.offsets)
    stat = stationary_window(traj.time, n_agents, settings.stationary_from)
    frames = np.flatnonzero(stat.mask)
    per_tol = [[] for _ in tols]
    for k in _progress(frames, len(frames), "tolerance sweep", quiet):
        f = traj.frame(int(k))
        x, y, th, ln = f["x"], f["y"], f["theta"], f["length"]
        if len(x):
            i, j, dth = aligned_contacts(x, y, th, ln, P=cell["P"], width=cell["width"],
                                         max_angle=float(tols[-1]), separation=separation)
        for a, tol in enumerate(tols):
            if len(x) == 0:
                per_tol[a].append(_bin_clusters(0, np.zeros(0), np.zeros(0), cell["domain"],
                                                edges, 1))
                continue
            e = dth < tol
            cl = clusters_from_edges(len(x), i[e], j[e], ln * cell["width"], x, y, f["id"])
            per_tol[a].append(_bin_clusters(len(x), cl.size, cl.radius, cell["domain"], edges,
                                            1))
    seed = _bootstrap_seed(cell["seed"], replicate)
    out = {k: [] for k in ("counts", "pdf", "n_clusters_total", "mean_size", "mean_size_se",
                           "aw_mean_size", "aw_mean_size_se", "tail_weight", "tail_weight_se",
                           "tail_weight_flag")}
    block_used = []
    for a in range(len(tols)):
        pf = per_tol[a]
        n_bins = len(edges) - 1
        c = np.array([f.counts for f in pf], np.int64).reshape(len(pf), n_bins)
        pooled = pooled_statistics(
            c, np.array([f.n_clusters for f in pf], float), np.array([f.sum_s for f in pf]),
            np.array([f.sum_s2 for f in pf]), np.array([f.overflow for f in pf], float),
            edges, n_boot=settings.bootstrap_n, block=settings.bootstrap_block, seed=seed)
        boot = pooled["boot"]
        block_used.append(boot.block)
        for key in ("counts", "pdf", "n_clusters_total", "mean_size", "aw_mean_size",
                    "tail_weight", "tail_weight_flag"):
            out[key].append(pooled[key])
        out["mean_size_se"].append(boot.mean_se)
        out["aw_mean_size_se"].append(boot.aw_mean_se)
        out["tail_weight_se"].append(boot.tail_weight_se)
    size_u = {"units": "newborn_area"}
    data = {
        "counts": (("tolerance", "s_bin"), np.array(out["counts"], np.int64),
                   {"long_name": "pooled stationary cluster counts"}),
        "pdf": (("tolerance", "s_bin"), np.array(out["pdf"]), {"units": "1/newborn_area"}),
        "n_clusters_total": ("tolerance", np.array(out["n_clusters_total"])),
        "mean_size": ("tolerance", np.array(out["mean_size"]), size_u),
        "mean_size_se": ("tolerance", np.array(out["mean_size_se"]), size_u),
        "aw_mean_size": ("tolerance", np.array(out["aw_mean_size"]), size_u),
        "aw_mean_size_se": ("tolerance", np.array(out["aw_mean_size_se"]), size_u),
        "tail_weight": ("tolerance", np.array(out["tail_weight"]), size_u),
        "tail_weight_se": ("tolerance", np.array(out["tail_weight_se"]), size_u),
        "tail_weight_flag": ("tolerance", np.array(out["tail_weight_flag"], np.int8),
                             _tail_flag_attrs()),
        "bootstrap_block": ("tolerance", np.array(block_used, np.int32)),
    }
    coords = {**_s_coords(edges),
              "tolerance": ("tolerance", tols, {"long_name": "orientation tolerance",
                                                "units": "rad"})}
    attrs = {"format": SWEEP_FORMAT, "format_version": FORMAT_VERSION, "Conventions": "CF-1.10",
             "title": "cluster statistics versus orientation tolerance (Supp. Fig. 5)",
             **cell, **_settings_attrs(settings),
             "stationary_rule": STATIONARY_RULE if settings.stationary_from == "auto"
             else f"given: frames t >= {settings.stationary_from}",
             "t_fill": stat.t_fill, "t_stationary": stat.t_start,
             "stationary_reached": int(stat.reached), "n_frames_stationary": int(len(frames)),
             "bootstrap_seed": seed, "source": os.path.basename(traj.path),
             "code_version": code_version()}
    attrs.pop("tolerance")
    return xr.Dataset(data, coords=coords, attrs=attrs)


# --------------------------------------------------------------------------------------------
# files
# --------------------------------------------------------------------------------------------
STATS_REQUIRED_VARS = ("counts", "counts_by_time", "counts_by_radius", "n_agents", "n_clusters",
                       "sum_s", "sum_s2", "stationary", "mean_size", "tail_weight", "fit_value")
STATS_REQUIRED_ATTRS = ("P", "a_d", "domain", "replicate", "tolerance", "bins_per_decade",
                        "s_max", "radial_bins", "code_version")


def write_stats(ds, path) -> Path:
    """Write a stats or sweep Dataset atomically (provenance.write_netcdf)."""
    from .provenance import write_netcdf

    return write_netcdf(ds, path)


def open_stats(path, *, fmt: str = STATS_FORMAT):
    """Read and validate a stats file (or, with ``fmt``, a sweep/grid file).

    Raises FileNotFoundError (with the command that makes it) or ValueError naming the file
    and what is wrong (unreadable/truncated, foreign format, missing variables/attributes).
    """
    from .provenance import load_netcdf

    path = str(path)
    ds = load_netcdf(path, fmt=fmt, what=f"{fmt} file", rerun="analysis",
                     make=f"'python -m microdomains analyse TRAJ --config FILE --out {path}'")
    if fmt == STATS_FORMAT:
        missing = [v for v in STATS_REQUIRED_VARS if v not in ds.variables]
        if missing:
            raise ValueError(f"statistics file {path!r} lacks variables {missing}")
        missing = [a for a in STATS_REQUIRED_ATTRS if a not in ds.attrs]
        if missing:
            raise ValueError(f"statistics file {path!r} lacks attributes {missing}")
    ds.encoding["source"] = path
    return ds


# --------------------------------------------------------------------------------------------
# aggregation
# --------------------------------------------------------------------------------------------
#: attributes that must agree across the cells of one grid (else the counts do not pool)
GRID_COMMON_ATTRS = ("tolerance", "bins_per_decade", "s_min", "s_max", "radial_bins",
                     "tail_level", "stationary_from", "format_version")
#: per-cell attributes that become variables of the grid
GRID_CELL_ATTRS = ("seed", "width", "t_fill", "t_stationary", "n_plateau", "stationary_reached",
                   "bootstrap_block", "bootstrap_seed")
CELL_DIMS = ("P", "a_d", "domain", "replicate")


def aggregate(paths: Iterable[str | os.PathLike], *, quiet: bool = True):
    """Stats files -> grid Dataset with dims (P, a_d, domain, replicate, s_bin, r_bin, param).

    Raises ValueError when files disagree on the binning/tolerance attributes or two files
    describe the same cell.
    """
    import xarray as xr

    from .provenance import code_version

    paths = [str(p) for p in paths]
    if not paths:
        raise ValueError("aggregate needs at least one statistics file")
    parts, seen, ref = [], {}, None
    for p in _progress(paths, len(paths), "aggregate", quiet):
        ds = open_stats(p)
        key = tuple(ds.attrs[k] for k in CELL_DIMS)
        if key in seen:
            raise ValueError(f"{p!r} and {seen[key]!r} are the same cell "
                             f"{dict(zip(CELL_DIMS, key, strict=True))}")
        seen[key] = p
        common = {k: ds.attrs.get(k) for k in GRID_COMMON_ATTRS}
        if ref is None:
            ref = (p, common)
        elif common != ref[1]:
            diff = {k: (ref[1][k], common[k]) for k in common if common[k] != ref[1][k]}
            raise ValueError(f"{p!r} disagrees with {ref[0]!r} on {diff}: cells analysed with "
                             "different settings cannot be pooled; rerun their analysis")
        frame_vars = [v for v in ds.data_vars if "frame" in ds[v].dims]
        ds = ds.drop_vars(frame_vars + ["time"])
        for a in GRID_CELL_ATTRS:
            ds[a] = ((), ds.attrs.get(a, np.nan))
        ds["source"] = ((), os.path.basename(p))
        ds["code_version_cell"] = ((), str(ds.attrs.get("code_version", "")))
        cell = {k: ("cell", [float(ds.attrs[k])]) for k in CELL_DIMS[:3]}
        cell["replicate"] = ("cell", [int(ds.attrs["replicate"])])
        ds = ds.expand_dims(cell=1).assign_coords(cell)
        ds.attrs = {}
        parts.append(ds)
    grid = xr.concat(parts, dim="cell", coords="minimal", compat="override",
                     data_vars="all", join="exact")
    grid = grid.set_index(cell=list(CELL_DIMS)).unstack("cell")
    grid = grid.transpose(*CELL_DIMS, ...)
    for name in ("source", "code_version_cell"):  # missing cells: empty text, not NaN
        grid[name] = grid[name].fillna("").astype(str)
    grid["present"] = grid["counts"].notnull().all("s_bin").astype(np.int8)
    grid["present"].attrs = {"long_name": "a stats file exists for this cell",
                             "flag_values": np.array([0, 1], np.int8),
                             "flag_meanings": "missing present"}
    edges = np.append(grid["s_lower"].values, grid["s_upper"].values[-1])
    _add_pooled(grid, edges)
    for name, attrs in (("P", {"long_name": "pointiness", "units": "1"}),
                        ("a_d", {"long_name": "division aspect ratio", "units": "1"}),
                        ("domain", {"long_name": "domain diameter D",
                                    "units": "sqrt_newborn_area"}),
                        ("replicate", {"long_name": "replicate index"})):
        grid[name].attrs = attrs
    grid.attrs = {"format": GRID_FORMAT, "format_version": FORMAT_VERSION,
                  "Conventions": "CF-1.10",
                  "title": "microdomain statistics over the parameter grid",
                  **{k: v for k, v in ref[1].items() if k != "format_version"},
                  "n_cells": len(parts), "fit_rule": FIT_RULE,
                  "pooled_se_rule": "replicate-pooled s.e. = sqrt(sum se_r^2) / n_rep x "
                                    "se_inflation_applied (scatter between replicates / "
                                    "bootstrap over the grid, >= 1)",
                  "code_version": code_version()}
    return grid


def _inflation_text(i: st.SeInflation) -> str:
    """How a pooled s.e. was calibrated, for its long_name (says so when it was not)."""
    if i.dof < st.SE_INFLATION_MIN_DOF:
        return (f"1: not calibrated, {i.dof} replicate degrees of freedom < "
                f"{st.SE_INFLATION_MIN_DOF}; the bootstrap alone was measured 1.34-1.43x too "
                "small at D = 40")
    return f"{i.applied:.3g}, measured {i.factor:.3g} +- {i.factor_se:.2g} over {i.dof} dof"


def _add_pooled(grid, edges):
    """Replicate-pooled counts, p(s), means, tail weight and Eq. 1 fit (in place)."""
    counts = grid["counts"].fillna(0).sum("replicate")
    over = grid["overflow_total"].fillna(0).sum("replicate")
    n_rep = grid["present"].sum("replicate")
    shape = counts.shape[:-1]
    pdf = st.pdf_from_counts(counts.values, edges, total=counts.values.sum(-1) + over.values)
    pdf = np.where((n_rep.values > 0)[..., None], pdf, np.nan)
    tw = np.full(shape, np.nan)
    twf = np.full(shape, int(st.TailFlag.NO_DATA), np.int8)
    fit_v = np.full((*shape, 4), np.nan)
    fit_se = np.full((*shape, 4), np.nan)
    fit_flag = np.full(shape, int(st.FitFlag.TOO_FEW_POINTS), np.int16)
    fit_lo = np.full(shape, np.nan)
    fit_hi = np.full(shape, np.nan)
    fit_n = np.zeros(shape, np.int32)
    fit_chi = np.full(shape, np.nan)
    pdf_fit = np.full(pdf.shape, np.nan)
    for idx in np.ndindex(*shape):
        if n_rep.values[idx] == 0:
            continue
        tw[idx], f = st.tail_weight(pdf[idx], edges)
        twf[idx] = int(f)
        c_idx = counts.values[idx]
        fr = st.fit_eq1(c_idx, edges, total=c_idx.sum() + over.values[idx])
        fit_v[idx], fit_se[idx], fit_flag[idx] = fr.params, fr.se, int(fr.flag)
        fit_lo[idx], fit_hi[idx] = fr.s_range
        fit_n[idx], fit_chi[idx] = fr.n_points, fr.chi2_red
        pdf_fit[idx] = fr.model
    dims = counts.dims[:-1]
    s1 = grid["sum_s_total"].fillna(0).sum("replicate")
    s2 = grid["sum_s2_total"].fillna(0).sum("replicate")
    nc = grid["n_clusters_total"].fillna(0).sum("replicate")
    size_u = {"units": "newborn_area"}

    def pooled_se(name):
        se = grid[name]
        return np.sqrt((se**2).sum("replicate", min_count=1)) / n_rep.where(n_rep > 0)

    def between_se(name):
        # sd of the replicates' values / sqrt(n): independent of the bootstrap (which
        # underestimates a replicate's error, benchmarks/results/replicates.md); NaN below two
        # replicates (the explicit branch: no spread to measure); n counts the replicates
        # that have a value (a tail weight can be NaN in one of them)
        n = grid[name].count("replicate")
        v = grid[name].where(n >= 2)
        mean = v.sum("replicate", min_count=1) / n.where(n >= 2)
        ss = ((v - mean) ** 2).sum("replicate", min_count=1)
        return np.sqrt(ss / (n - 1).where(n >= 2)) / np.sqrt(n.where(n >= 2))

    def replicates_last(da):
        # (groups, replicate): every other dim flattened into groups
        da = da.transpose(..., "replicate")
        return da.values.reshape(-1, da.sizes["replicate"])

    infl = {name: st.se_inflation(replicates_last(grid[name]),
                                  replicates_last(grid[f"{name}_se"]))
            for name in ("mean_size", "aw_mean_size", "tail_weight", "pdf")}
    # Eq. 1 parameters: the replicates' own fits (degenerate ones left out) against their
    # standard errors; the pooled fit's errors get the same factor
    flag = grid["fit_flag"]
    usable = flag.notnull() & ((flag.fillna(0).astype(np.int64) & int(st.FIT_DEGENERATE)) == 0)
    for k, name in enumerate(st.FIT_PARAMS):
        infl[f"fit_{name}"] = st.se_inflation(
            replicates_last(grid["fit_value"].isel(param=k).where(usable)),
            replicates_last(grid["fit_se"].isel(param=k).where(usable)))
    observables = list(infl)
    grid.coords["observable"] = observables
    for field, long_name in (
            ("factor", "scatter between replicates / their stated s.e. (whole grid)"),
            ("factor_se", "standard error of se_inflation_factor (chi-square)"),
            ("dof", "replicate degrees of freedom behind se_inflation_factor"),
            ("groups", "cells (x bins for pdf) behind se_inflation_factor"),
            ("applied", "factor applied in *_pooled_se (>= 1; 1 below "
                        f"{st.SE_INFLATION_MIN_DOF} dof)")):
        key = "n_groups" if field == "groups" else field
        vals = [getattr(infl[o], key) for o in observables]
        grid[f"se_inflation_{field}"] = ("observable", np.array(
            vals, np.int32 if field in ("dof", "groups") else np.float64),
            {"long_name": long_name})
    grid["n_replicates"] = n_rep.astype(np.int32)
    grid["n_replicates"].attrs = {"long_name": "replicates present"}
    grid["counts_pooled"] = counts.astype(np.int64)
    grid["counts_pooled"].attrs = {"long_name": "stationary counts summed over replicates"}
    grid["pdf_pooled"] = ((*dims, "s_bin"), pdf, {"long_name": "replicate-pooled p(s)",
                                                  "units": "1/newborn_area"})
    grid["pdf_fit_pooled"] = ((*dims, "s_bin"), pdf_fit,
                              {"long_name": "Eq. 1 fit of pdf_pooled (bin averages)",
                               "units": "1/newborn_area"})
    grid["mean_size_pooled"] = (s1 / nc.where(nc > 0)).assign_attrs(
        long_name="replicate-pooled mean size", **size_u)
    for name in ("mean_size", "aw_mean_size", "tail_weight", "pdf"):
        u = {"units": "1/newborn_area"} if name == "pdf" else size_u
        boot = pooled_se(f"{name}_se")
        f = infl[name].applied
        grid[f"{name}_pooled_se_bootstrap"] = boot.assign_attrs(
            long_name=f"replicate-pooled bootstrap s.e. of {name}_pooled", **u)
        grid[f"{name}_pooled_se"] = (boot * f).assign_attrs(
            long_name=f"s.e. of {name}_pooled: the bootstrap x se_inflation_applied "
                      f"({_inflation_text(infl[name])})", **u)
    grid["aw_mean_size_pooled"] = (s2 / s1.where(s1 > 0)).assign_attrs(
        long_name="replicate-pooled area-weighted mean size", **size_u)
    grid["tail_weight_pooled"] = (dims, tw, {"long_name": "tail weight of pdf_pooled", **size_u})
    grid["tail_weight_pooled_flag"] = (dims, twf, _tail_flag_attrs())
    for name in ("mean_size", "aw_mean_size", "tail_weight"):
        grid[f"{name}_between_se"] = between_se(name).assign_attrs(
            long_name=f"s.e. of {name} from the scatter between replicates "
                      "(sd / sqrt(n) over replicates with a value; NaN below 2)", **size_u)
    grid["fit_pooled_value"] = ((*dims, "param"), fit_v, {"long_name": "Eq. 1 parameters"})
    fit_f = np.array([infl[f"fit_{name}"].applied for name in st.FIT_PARAMS])
    grid["fit_pooled_se_model"] = ((*dims, "param"), fit_se, {
        "long_name": "standard errors of the fit (Poisson deviance, scaled by chi2_red > 1)"})
    grid["fit_pooled_se"] = ((*dims, "param"), fit_se * fit_f, {
        "long_name": "standard errors: fit_pooled_se_model x se_inflation_applied of the "
                     "parameter (" + "; ".join(
                         f"{name}: {_inflation_text(infl[f'fit_{name}'])}"
                         for name in st.FIT_PARAMS) + ")"})
    grid["fit_pooled_flag"] = (dims, fit_flag, _fit_flag_attrs())
    grid["fit_pooled_s_min"] = (dims, fit_lo, size_u)
    grid["fit_pooled_s_max"] = (dims, fit_hi, size_u)
    grid["fit_pooled_n_points"] = (dims, fit_n)
    grid["fit_pooled_chi2_red"] = (dims, fit_chi)


PHASE_COLUMNS = ("P", "a_d", "domain", "n_replicates", "tail_weight", "tail_weight_se",
                 "tail_weight_flag", "mean_size", "mean_size_se", "aw_mean_size",
                 "aw_mean_size_se", "n_clusters")
FIT_COLUMNS = ("P", "a_d", "domain", "n_replicates", "c1", "c1_se", "gamma1", "gamma1_se", "c2",
               "c2_se", "gamma2", "gamma2_se", "fit_s_min", "fit_s_max", "n_points",
               "chi2_red", "fit_flag", "degenerate", "flag_names")


def _cells_with_data(grid):
    """(P, a_d, domain, cell view) for every grid cell that has at least one replicate."""
    for P in grid["P"].values:
        for a in grid["a_d"].values:
            for d in grid["domain"].values:
                g = grid.sel(P=P, a_d=a, domain=d)
                if int(g["n_replicates"]) > 0:
                    yield float(P), float(a), float(d), g


def phase_table(grid):
    """Phase diagram table (one row per P, a_d, domain with data): :data:`PHASE_COLUMNS`."""
    import pandas as pd

    rows = []
    for P, a, d, g in _cells_with_data(grid):
        rows.append((P, a, d, int(g["n_replicates"]),
                     float(g["tail_weight_pooled"]), float(g["tail_weight_pooled_se"]),
                     st.TailFlag(int(g["tail_weight_pooled_flag"])).name.lower(),
                     float(g["mean_size_pooled"]), float(g["mean_size_pooled_se"]),
                     float(g["aw_mean_size_pooled"]), float(g["aw_mean_size_pooled_se"]),
                     int(g["n_clusters_total"].sum())))
    return pd.DataFrame(rows, columns=list(PHASE_COLUMNS))


def fit_table(grid):
    """Eq. 1 fits of the replicate-pooled p(s): :data:`FIT_COLUMNS` (``flag_names`` joins the
    set :class:`~microdomains.stats.FitFlag` bits with '|', 'ok' if none)."""
    import pandas as pd

    rows = []
    for P, a, d, g in _cells_with_data(grid):
        v, se = g["fit_pooled_value"].values, g["fit_pooled_se"].values
        flag = st.FitFlag(int(g["fit_pooled_flag"]))
        names = "|".join(f.name.lower() for f in st.FitFlag if f.value and f & flag)
        rows.append((P, a, d, int(g["n_replicates"]),
                     v[0], se[0], v[1], se[1], v[2], se[2], v[3], se[3],
                     float(g["fit_pooled_s_min"]), float(g["fit_pooled_s_max"]),
                     int(g["fit_pooled_n_points"]), float(g["fit_pooled_chi2_red"]),
                     int(flag), bool(flag & st.FIT_DEGENERATE), names or "ok"))
    return pd.DataFrame(rows, columns=list(FIT_COLUMNS))


def write_table(df, csv_path, attrs: Mapping | None = None) -> tuple[Path, Path]:
    """Write a table as CSV and as netCDF (same stem, ``.nc``), both atomically."""
    import xarray as xr

    from .provenance import atomic_path, write_netcdf

    csv_path = Path(csv_path)
    with atomic_path(csv_path) as tmp:
        df.to_csv(tmp, index=False, float_format="%.10g")
    ds = xr.Dataset.from_dataframe(df.reset_index(drop=True).rename_axis("row"))
    ds.attrs = {"Conventions": "CF-1.10", **dict(attrs or {})}
    nc = write_netcdf(ds, csv_path.with_suffix(".nc"))
    return csv_path, nc
