"""Cluster-size statistics: log bins, p(s), mean sizes, tail weight, block bootstrap, Eq. 1 fit.

Everything here takes plain arrays (cluster sizes, bin counts, per-frame sums), so it runs the
same on clusters of a simulation, on stored statistics files and on synthetic samples. The
definitions (``shared/MODEL.md``, *Size statistics*; paper, Results):

- **Bins.** Global fixed logarithmic bins ``s_k = 10**(k / bins_per_decade)`` from ``s = 1``
  (a newborn agent; singletons have s in [1, 2)) up to the first edge >= ``s_max``. The same
  ``(bins_per_decade, s_max)`` give bit-identical edges, so counts pool across replicates,
  cells and radii by addition. Sizes below 1 (only round-off, see :data:`SIZE_FLOOR_RTOL`)
  go into the first bin; sizes beyond the last edge are counted as overflow.
- **Density.** ``p_k = n_k / (N * (s_{k+1} - s_k))`` with ``N`` the total number of clusters
  (in-range plus overflow): the bin average of the number density of cluster sizes.
- **Mean size** ``<s> = sum s / N``; **area-weighted mean size** ``<s>_A = sum s^2 / sum s``
  (the size of the cluster a randomly picked unit of area belongs to). Both are exact, from
  per-frame sums, not from the binned counts.
- **Tail weight** ``s*``: the size where p(s) first falls to ``level = 1e-4`` (paper Fig. 5B),
  by linear interpolation of ``log p`` against ``log s`` between the geometric bin centres of
  the last non-empty bin above the level and the next non-empty bin at or below it. Empty bins
  (p = 0) are skipped: they carry no value of log p. See :class:`TailFlag` for the cases
  without a crossing (value NaN). Systematic error from the binning: at most about half a bin
  in log s (factor ``10**(0.5/bins_per_decade)``), see :func:`tail_weight_binning_tolerance`.
- **Eq. 1 fit** ``p(s) = c1 exp(-s/gamma1) + c2 s^(-gamma2)``: least squares of Poisson
  deviance residuals (= count-weighted log-space residuals at large counts) with
  log-parametrised (hence positive) parameters; the model is integrated exactly over each bin,
  so there is no binning bias. See :func:`fit_eq1`.
- **Uncertainty** by a moving-block bootstrap over frames (neighbouring snapshots are
  correlated); see :func:`block_bootstrap` and :func:`auto_block_length`. The bootstrap of one
  replicate misses the seed-to-seed offset of a colony's slow memory (measured 1.34-1.43x too
  small at D = 40, ``benchmarks/results/replicates.md``); :func:`se_inflation` measures the
  factor from the scatter between replicates.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

#: relative round-off below s = 1 still counted in the first bin: a newborn has L*w = 1 up to
#: a few ulps (L_d/2 * w with w = sqrt(2/a_d)); real sizes are never smaller.
SIZE_FLOOR_RTOL = 1e-9
#: the density level that defines the tail weight (paper Fig. 5B)
TAIL_LEVEL = 1e-4
#: Eq. 1 fit: smallest size fitted by default. Below s = 2 the clusters are mostly singletons,
#: whose p(s) is the single-cell length distribution (a finite-number effect, paper Sec. 3.3).
FIT_S_MIN = 2.0
#: Eq. 1 fit: the fit range ends with the last bin that has at least this many clusters at or
#: beyond it (cumulative, so the end does not depend on one noisy bin; beyond it finite-number
#: noise and the domain cut-off dominate).
FIT_MIN_COUNT = 10
#: Eq. 1 fit: fewer fitted bins than this -> flag TOO_FEW_POINTS and no parameters
FIT_MIN_POINTS = 6
#: Eq. 1 fit: a component contributing less than this fraction of the model at every fitted
#: bin is unidentifiable -> flag EXP_NEGLIGIBLE / POWER_NEGLIGIBLE
FIT_NEGLIGIBLE = 0.01
#: Eq. 1 fit: bounds of the log-parameters (c1, gamma1, c2, gamma2); a fit ending within
#: FIT_BOUND_MARGIN (in log) of a bound is flagged AT_BOUND
FIT_LOG_BOUNDS = (
    np.log([1e-30, 1e-3, 1e-30, 1e-3]),
    np.log([1e30, 1e8, 1e30, 20.0]),
)
FIT_BOUND_MARGIN = 1e-3
#: Eq. 1 fit: Jacobian condition number beyond which the covariance is not trusted
FIT_MAX_COND = 1e12
#: Eq. 1 fit: relative standard error beyond which a parameter counts as undetermined
FIT_MAX_RSE = 1.0
#: names of the Eq. 1 parameters, in order
FIT_PARAMS = ("c1", "gamma1", "c2", "gamma2")


# --------------------------------------------------------------------------------------------
# bins and densities
# --------------------------------------------------------------------------------------------
def log_bin_edges(bins_per_decade: int = 10, s_max: float = 1e5, s_min: float = 1.0) -> np.ndarray:
    """Edges ``10**(k / bins_per_decade) * s_min`` for k = 0 .. K, the last edge >= ``s_max``.

    Returns
    -------
    edges : (K + 1,) float64, strictly increasing

    >>> log_bin_edges(2, 10.0)
    array([ 1.        ,  3.16227766, 10.        ])
    """
    if int(bins_per_decade) != bins_per_decade or bins_per_decade < 1:
        raise ValueError(f"bins_per_decade must be a positive integer, got {bins_per_decade!r}")
    if not (np.isfinite(s_max) and s_max > s_min > 0):
        raise ValueError(f"need s_max > s_min > 0, got s_min={s_min!r}, s_max={s_max!r}")
    n = int(math.ceil(round(bins_per_decade * math.log10(s_max / s_min), 9)))
    return s_min * 10.0 ** (np.arange(n + 1) / bins_per_decade)


def bin_centres(edges: np.ndarray) -> np.ndarray:
    """Geometric bin centres ``sqrt(s_k s_{k+1})``, shape (K,)."""
    edges = np.asarray(edges, dtype=np.float64)
    return np.sqrt(edges[:-1] * edges[1:])


def histogram_sizes(sizes: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, int, int]:
    """Counts of ``sizes`` (any shape) in the bins ``[s_k, s_{k+1})``.

    Returns
    -------
    counts : (K,) int64
    underflow : number of sizes below ``edges[0] * (1 - SIZE_FLOOR_RTOL)`` (not in counts)
    overflow : number of sizes >= ``edges[-1]`` (not in counts)
    """
    s = np.asarray(sizes, dtype=np.float64).ravel()
    k = np.searchsorted(edges, s, side="right") - 1
    floor = (s < edges[0]) & (s >= edges[0] * (1.0 - SIZE_FLOOR_RTOL))
    k[floor] = 0
    under = int(np.count_nonzero(k < 0))
    n_bins = len(edges) - 1
    over = int(np.count_nonzero(k >= n_bins))
    ok = (k >= 0) & (k < n_bins)
    counts = np.bincount(k[ok], minlength=n_bins).astype(np.int64)
    return counts, under, over


def pdf_from_counts(counts: np.ndarray, edges: np.ndarray, total: float | None = None,
                    axis: int = -1) -> np.ndarray:
    """Probability density ``p_k = n_k / (N (s_{k+1} - s_k))`` along ``axis`` (the size axis).

    Parameters
    ----------
    counts : (..., K) cluster counts per size bin
    edges : (K + 1,) bin edges
    total : N; default ``counts.sum(axis)`` (pass it to include overflow). Where N = 0 the
        density is NaN (no clusters: no distribution).
    """
    counts = np.moveaxis(np.asarray(counts, dtype=np.float64), axis, -1)
    widths = np.diff(np.asarray(edges, dtype=np.float64))
    n = counts.sum(-1) if total is None else np.asarray(total, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.where(n > 0, counts / (np.where(n > 0, n, 1.0) * widths), np.nan)
    return np.moveaxis(p, -1, axis)


def mean_size(sizes: np.ndarray) -> float:
    """Number mean ``<s> = sum s / N`` (NaN for no clusters)."""
    s = np.asarray(sizes, dtype=np.float64)
    return float(s.mean()) if s.size else math.nan


def area_weighted_mean_size(sizes: np.ndarray) -> float:
    """Area-weighted mean ``<s>_A = sum s^2 / sum s`` (NaN for no clusters)."""
    s = np.asarray(sizes, dtype=np.float64)
    tot = s.sum()
    return float((s * s).sum() / tot) if s.size and tot > 0 else math.nan


# --------------------------------------------------------------------------------------------
# tail weight
# --------------------------------------------------------------------------------------------
class TailFlag(enum.IntEnum):
    """Outcome of :func:`tail_weight` (stored as CF ``flag_values`` / ``flag_meanings``)."""

    OK = 0  #: p crosses the level between two non-empty bins
    NOT_REACHED = 1  #: every non-empty bin has p > level (data end before the crossing)
    STARTS_BELOW = 2  #: the first non-empty bin already has p <= level
    NO_DATA = 3  #: no clusters


TAIL_FLAG_MEANINGS = " ".join(f.name.lower() for f in TailFlag)


def tail_weight(pdf: np.ndarray, edges: np.ndarray, level: float = TAIL_LEVEL
                ) -> tuple[float, TailFlag]:
    """Size ``s*`` at which p(s) first falls to ``level``, by log-log interpolation.

    With ``(s_a, p_a)`` the last non-empty bin (geometric centre) having ``p > level`` before
    the first non-empty bin ``(s_b, p_b)`` with ``p <= level``::

        log s* = log s_a + (log level - log p_a) (log s_b - log s_a) / (log p_b - log p_a)

    Returns
    -------
    s_star : float (NaN unless the flag is OK)
    flag : :class:`TailFlag`

    >>> s_star, flag = tail_weight(np.array([1e-3, 1e-5]), np.array([1.0, 10.0, 100.0]))
    >>> round(s_star, 9), flag.name   # centres 10**0.5, 10**1.5; level halfway in log p
    (10.0, 'OK')
    """
    p = np.asarray(pdf, dtype=np.float64)
    centres = bin_centres(edges)
    nz = np.flatnonzero(np.isfinite(p) & (p > 0))
    if nz.size == 0:
        return math.nan, TailFlag.NO_DATA
    below = nz[p[nz] <= level]
    if below.size == 0:
        return math.nan, TailFlag.NOT_REACHED
    b = below[0]
    if b == nz[0]:
        return math.nan, TailFlag.STARTS_BELOW
    a = nz[np.searchsorted(nz, b) - 1]
    la, lb = math.log(centres[a]), math.log(centres[b])
    pa, pb = math.log(p[a]), math.log(p[b])
    if pb == pa:  # pragma: no cover - excluded by p_a > level >= p_b
        return math.nan, TailFlag.NOT_REACHED
    return math.exp(la + (math.log(level) - pa) * (lb - la) / (pb - pa)), TailFlag.OK


def tail_weight_binning_tolerance(bins_per_decade: int) -> float:
    """Relative systematic error bound of :func:`tail_weight` from binning: half a bin in log s,
    ``10**(0.5/bins_per_decade) - 1`` (12 % at 10 bins per decade)."""
    return 10.0 ** (0.5 / bins_per_decade) - 1.0


# --------------------------------------------------------------------------------------------
# block bootstrap over frames
# --------------------------------------------------------------------------------------------
def auto_block_length(series: np.ndarray) -> int:
    """Block length (frames) for the block bootstrap: ``ceil(2 tau_int)`` of ``series``.

    ``tau_int = 1/2 + sum_{k>=1} rho(k)`` with the sample autocorrelation ``rho`` summed up to
    (excluding) its first non-positive value (initial positive sequence). The result is
    clipped to ``[1, max(1, n // 2)]``. A constant or too short (< 4) series gives 1.
    """
    x = np.asarray(series, dtype=np.float64)
    x = x[np.isfinite(x)]
    n = x.size
    if n < 4:
        return 1
    x = x - x.mean()
    var = float(np.dot(x, x))
    if var <= 0:
        return 1
    tau = 0.5
    for k in range(1, n // 2):
        rho = float(np.dot(x[:-k], x[k:])) / var
        if rho <= 0:
            break
        tau += rho
    return int(min(max(1, math.ceil(2.0 * tau)), max(1, n // 2)))


def block_bootstrap_indices(n: int, block: int, n_boot: int, rng: np.random.Generator
                            ) -> np.ndarray:
    """Moving-block bootstrap resamples of ``range(n)``: (n_boot, n) int64.

    Each resample concatenates ``ceil(n / block)`` blocks of ``block`` consecutive indices,
    block starts uniform in ``[0, n - block]``, truncated to length n.
    """
    if n < 1:
        raise ValueError("block bootstrap needs at least one frame")
    block = int(min(max(1, block), n))
    n_blocks = -(-n // block)
    starts = rng.integers(0, n - block + 1, size=(n_boot, n_blocks))
    idx = (starts[:, :, None] + np.arange(block)[None, None, :]).reshape(n_boot, -1)
    return idx[:, :n]


@dataclass
class BootstrapResult:
    """Bootstrap of the pooled statistics of one cell.

    ``*_se`` = standard deviation over resamples; ``*_ci`` = (2.5, 97.5) percentiles;
    ``tail_weight_valid`` = fraction of resamples with a valid tail weight (others are NaN and
    left out of its se/ci); ``pdf_se`` (K,) per bin.
    """

    block: int
    n_boot: int
    mean_se: float
    mean_ci: tuple[float, float]
    aw_mean_se: float
    aw_mean_ci: tuple[float, float]
    tail_weight_se: float
    tail_weight_ci: tuple[float, float]
    tail_weight_valid: float
    pdf_se: np.ndarray = field(repr=False)


def _column_std(x: np.ndarray) -> np.ndarray:
    """Sample standard deviation (ddof 1) of each column over its finite entries; NaN for
    columns with fewer than two (no warnings)."""
    ok = np.isfinite(x)
    n = ok.sum(0)
    z = np.where(ok, x, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = z.sum(0) / np.where(n > 0, n, 1)
        var = (np.where(ok, x - mean, 0.0) ** 2).sum(0) / np.where(n > 1, n - 1, 1)
    return np.where(n > 1, np.sqrt(var), np.nan)


def _spread(values: np.ndarray) -> tuple[float, tuple[float, float]]:
    v = values[np.isfinite(values)]
    if v.size < 2:
        return math.nan, (math.nan, math.nan)
    lo, hi = np.percentile(v, [2.5, 97.5])
    return float(v.std(ddof=1)), (float(lo), float(hi))


def block_bootstrap(counts_by_frame: np.ndarray, n_by_frame: np.ndarray, sum_s_by_frame:
                    np.ndarray, sum_s2_by_frame: np.ndarray, edges: np.ndarray, *,
                    n_boot: int = 200, block: int | str = "auto", seed: int = 0,
                    overflow_by_frame: np.ndarray | None = None,
                    level: float = TAIL_LEVEL) -> BootstrapResult:
    """Moving-block bootstrap over frames of mean size, area-weighted mean, tail weight, p(s).

    Parameters
    ----------
    counts_by_frame : (F, K) counts of the stationary frames
    n_by_frame, sum_s_by_frame, sum_s2_by_frame : (F,) clusters, sum s and sum s^2 per frame
    edges : (K + 1,) bin edges
    n_boot : number of resamples
    block : block length in frames or ``"auto"`` (:func:`auto_block_length` of the per-frame
        mean size)
    seed : seed of the resampling (deterministic output)
    overflow_by_frame : (F,) clusters beyond the last edge (counted in N), default 0
    """
    counts = np.asarray(counts_by_frame, dtype=np.float64)
    n_f = np.asarray(n_by_frame, dtype=np.float64)
    s1 = np.asarray(sum_s_by_frame, dtype=np.float64)
    s2 = np.asarray(sum_s2_by_frame, dtype=np.float64)
    over = np.zeros_like(n_f) if overflow_by_frame is None else np.asarray(
        overflow_by_frame, dtype=np.float64)
    n_frames = counts.shape[0]
    if n_frames == 0 or n_boot < 1:
        nan2 = (math.nan, math.nan)
        blk = 1 if block == "auto" else int(block)
        return BootstrapResult(blk, int(n_boot), math.nan, nan2, math.nan, nan2, math.nan, nan2,
                               0.0, np.full(counts.shape[1] if counts.ndim == 2 else 0, np.nan))
    if block == "auto":
        with np.errstate(invalid="ignore", divide="ignore"):
            per_frame_mean = np.where(n_f > 0, s1 / np.where(n_f > 0, n_f, 1), np.nan)
        block = auto_block_length(per_frame_mean)
    block = int(min(max(1, int(block)), n_frames))
    rng = np.random.default_rng(seed)
    idx = block_bootstrap_indices(n_frames, block, n_boot, rng)
    # pooled sums of each resample via a frame-multiplicity matrix (n_boot, F)
    mult = np.zeros((n_boot, n_frames))
    np.add.at(mult, (np.repeat(np.arange(n_boot), n_frames), idx.ravel()), 1.0)
    c_b = mult @ counts
    n_b = mult @ n_f
    tot_b = c_b.sum(1) + mult @ over
    s1_b, s2_b = mult @ s1, mult @ s2
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_b = np.where(n_b > 0, s1_b / n_b, np.nan)
        aw_b = np.where(s1_b > 0, s2_b / s1_b, np.nan)
    pdf_b = pdf_from_counts(c_b, edges, total=tot_b)
    tw_b = np.array([tail_weight(p, edges, level)[0] for p in pdf_b])
    m_se, m_ci = _spread(mean_b)
    a_se, a_ci = _spread(aw_b)
    t_se, t_ci = _spread(tw_b)
    pdf_se = _column_std(pdf_b)
    return BootstrapResult(block, int(n_boot), m_se, m_ci, a_se, a_ci, t_se, t_ci,
                           float(np.mean(np.isfinite(tw_b))), pdf_se)


#: replicate degrees of freedom (sum over groups of n - 1) below which
#: :func:`se_inflation` measures no factor (relative error of the factor ~ 1 / sqrt(2 dof):
#: 16 % at 20)
SE_INFLATION_MIN_DOF = 20


@dataclass
class SeInflation:
    """Calibration of a standard error against the scatter between replicates.

    ``factor`` = sqrt of the dof-weighted mean over groups of s^2 / <se^2> (the sample
    variance of a group's replicate values over the mean square of their stated standard
    errors); ``factor_se`` ~ factor / sqrt(2 dof) (chi-square); ``dof`` = sum of (n - 1) over
    the groups used; ``applied`` = max(factor, 1) when dof >= min_dof, else 1 (too few
    replicates to measure: the stated errors are kept, never shrunk)."""

    factor: float
    factor_se: float
    dof: int
    n_groups: int
    applied: float


def se_inflation(values: np.ndarray, se: np.ndarray, min_dof: int | None = None
                 ) -> SeInflation:
    """How much larger the scatter between replicates is than their stated standard errors.

    ``values``, ``se`` : (groups, replicates) arrays, NaN where a replicate has no value.
    A group (a grid cell, or a cell and a p(s) bin) counts with the replicates that have a
    finite value and a finite se, when there are at least two and their mean square se is
    > 0 (a p(s) bin that is empty in one replicate has p = 0 with se = 0 there: a real value,
    kept). Each group's ratio s^2 / <se^2> is scale-free (cells with large values do not
    dominate); under the hypothesis "the true error is factor x the stated one in every
    group" the ratio is factor^2 chi^2_(n-1) / (n - 1), so the dof-weighted mean estimates
    factor^2 without bias.
    No usable group: factor NaN, applied 1. ``min_dof`` defaults to
    :data:`SE_INFLATION_MIN_DOF` (read at call time).
    """
    min_dof = SE_INFLATION_MIN_DOF if min_dof is None else int(min_dof)
    v = np.asarray(values, dtype=np.float64)
    e = np.asarray(se, dtype=np.float64)
    if v.shape != e.shape or v.ndim != 2:
        raise ValueError(f"se_inflation needs values and se of one (groups, replicates) shape, "
                         f"got {v.shape} and {e.shape}")
    ok = np.isfinite(v) & np.isfinite(e)
    n = ok.sum(1)
    ms = (np.where(ok, e, 0.0) ** 2).sum(1) / np.maximum(n, 1)
    use = (n >= 2) & (ms > 0)
    if not use.any():
        return SeInflation(math.nan, math.nan, 0, 0, 1.0)
    v, ok, n, ms = v[use], ok[use], n[use], ms[use]
    mean = np.where(ok, v, 0.0).sum(1) / n
    s2 = (np.where(ok, v - mean[:, None], 0.0) ** 2).sum(1) / (n - 1)
    ratio = s2 / ms
    dof = int((n - 1).sum())
    factor = math.sqrt(float(((n - 1) * ratio).sum()) / dof)
    applied = max(factor, 1.0) if dof >= min_dof else 1.0
    return SeInflation(factor, factor / math.sqrt(2.0 * dof), dof, int(use.sum()), applied)


# --------------------------------------------------------------------------------------------
# Eq. 1 fit
# --------------------------------------------------------------------------------------------
class FitFlag(enum.IntFlag):
    """Bit mask of problems of :func:`fit_eq1` (CF ``flag_masks`` / ``flag_meanings``)."""

    OK = 0
    EXP_NEGLIGIBLE = 1  #: the exponential term is < FIT_NEGLIGIBLE of the model everywhere
    POWER_NEGLIGIBLE = 2  #: the power-law term is < FIT_NEGLIGIBLE of the model everywhere
    AT_BOUND = 4  #: a parameter ended at its bound
    SINGULAR = 8  #: Jacobian rank-deficient / ill-conditioned: standard errors not trusted
    TOO_FEW_POINTS = 16  #: fewer than FIT_MIN_POINTS bins in the fit range: no fit
    NOT_CONVERGED = 32  #: the solver reported failure
    UNDETERMINED = 64  #: a non-negligible parameter has relative standard error > FIT_MAX_RSE


FIT_FLAG_MEANINGS = " ".join(f.name.lower() for f in FitFlag if f.value)
FIT_FLAG_MASKS = [f.value for f in FitFlag if f.value]

#: a fit is degenerate when any of these bits is set
FIT_DEGENERATE = (FitFlag.EXP_NEGLIGIBLE | FitFlag.POWER_NEGLIGIBLE | FitFlag.AT_BOUND
                  | FitFlag.SINGULAR | FitFlag.TOO_FEW_POINTS | FitFlag.NOT_CONVERGED
                  | FitFlag.UNDETERMINED)


def eq1_pdf(s: np.ndarray, c1: float, gamma1: float, c2: float, gamma2: float) -> np.ndarray:
    """Paper Eq. 1 at sizes ``s``: ``c1 exp(-s/gamma1) + c2 s^(-gamma2)``."""
    s = np.asarray(s, dtype=np.float64)
    return c1 * np.exp(-s / gamma1) + c2 * s ** (-gamma2)


def _eq1_bin_terms(lo, hi, gamma1, gamma2):
    """Bin averages of exp(-s/g1) and s^-g2 over [lo, hi] (exact integrals / width)."""
    w = hi - lo
    # int exp(-s/g) = g (e^{-lo/g} - e^{-hi/g}) = g e^{-lo/g} (-expm1(-w/g))
    t1 = gamma1 * np.exp(-lo / gamma1) * (-np.expm1(-w / gamma1)) / w
    # int s^-g = lo^{1-g} ln(hi/lo) expm1(u)/u, u = (1-g) ln(hi/lo)   (g = 1 continuous)
    lr = np.log(hi / lo)
    u = (1.0 - gamma2) * lr
    small = np.abs(u) < 1e-8
    ratio = np.where(small, 1.0 + u / 2.0, np.expm1(u) / np.where(small, 1.0, u))
    t2 = lo ** (1.0 - gamma2) * lr * ratio / w
    return t1, t2


def eq1_bin_average(lo: np.ndarray, hi: np.ndarray, c1: float, gamma1: float, c2: float,
                    gamma2: float) -> np.ndarray:
    """Average of Eq. 1 over each bin ``[lo, hi]`` (what a histogram density estimates)."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    t1, t2 = _eq1_bin_terms(lo, hi, gamma1, gamma2)
    return c1 * t1 + c2 * t2


@dataclass
class FitResult:
    """Eq. 1 fit. ``params``/``se`` ordered as :data:`FIT_PARAMS` (NaN when no fit);
    ``s_range`` = (lower edge of the first, upper edge of the last fitted bin);
    ``chi2_red`` = reduced chi-square of the weighted log residuals; ``flag`` :class:`FitFlag`;
    ``fitted`` (K,) bool mask of the bins used; ``model`` (K,) model bin averages (NaN outside
    the fit range)."""

    params: np.ndarray
    se: np.ndarray
    s_range: tuple[float, float]
    n_points: int
    chi2_red: float
    flag: FitFlag
    fitted: np.ndarray = field(repr=False)
    model: np.ndarray = field(repr=False)

    @property
    def degenerate(self) -> bool:
        return bool(self.flag & FIT_DEGENERATE)


def fit_range(counts: np.ndarray, edges: np.ndarray, s_min: float = FIT_S_MIN,
              min_count: int = FIT_MIN_COUNT) -> np.ndarray:
    """Bins used by the Eq. 1 fit, (K,) bool: lower edge >= ``s_min`` (finite-number end at
    small s) and at least ``min_count`` clusters in this bin or beyond (noise and the domain
    cut-off at large s). Empty bins inside the range are kept (the Poisson deviance handles
    them)."""
    counts = np.asarray(counts, dtype=np.float64)
    edges = np.asarray(edges, dtype=np.float64)
    n_at_or_above = np.cumsum(counts[::-1])[::-1]
    return (edges[:-1] >= s_min * (1.0 - 1e-12)) & (n_at_or_above >= min_count)


def _starts(s, logp, mean_s):
    """Starting points (log params) for the multi-start fit."""
    starts = []
    # exponential slope over the lower half, power-law slope over the upper half
    h = max(2, len(s) // 2)
    try:
        b1 = np.polyfit(s[:h], logp[:h], 1)
        g1 = -1.0 / b1[0] if b1[0] < 0 else max(mean_s, 1.0)
    except (np.linalg.LinAlgError, ValueError):  # pragma: no cover
        g1 = max(mean_s, 1.0)
    try:
        b2 = np.polyfit(np.log(s[-h:]), logp[-h:], 1)
        g2 = -b2[0] if b2[0] < -0.05 else 2.0
    except (np.linalg.LinAlgError, ValueError):  # pragma: no cover
        g2 = 2.0
    for gamma1 in {g1, max(mean_s, 1.0), 3.0 * max(mean_s, 1.0)}:
        for gamma2 in {g2, 1.5, 3.0}:
            gamma1c = float(np.clip(gamma1, 1e-2, 1e7))
            gamma2c = float(np.clip(gamma2, 1e-2, 19.0))
            # split the first point's density evenly between the terms
            p0 = math.exp(logp[0])
            c1 = 0.5 * p0 * math.exp(s[0] / gamma1c)
            c2 = 0.5 * p0 * s[0] ** gamma2c
            starts.append(np.log([max(c1, 1e-29), gamma1c, max(c2, 1e-29), gamma2c]))
    return starts


def fit_eq1(counts: np.ndarray, edges: np.ndarray, *, total: float | None = None,
            s_min: float = FIT_S_MIN, min_count: int = FIT_MIN_COUNT,
            mask: np.ndarray | None = None) -> FitResult:
    """Fit paper Eq. 1, ``p(s) = c1 exp(-s/gamma1) + c2 s^(-gamma2)``, to binned counts.

    Least squares in log space, made exact for Poisson counts: the residuals are the deviance
    residuals ``r_k = sign(n_k - mu_k) sqrt(2 (mu_k - n_k + n_k log(n_k / mu_k)))`` with
    ``mu_k = N (s_{k+1} - s_k) pbar_k(theta)`` the expected count and ``pbar_k`` the exact bin
    average of Eq. 1. For large counts ``r_k ~ sqrt(n_k) (log p_k - log pbar_k)``, the
    log-space residual weighted by its Poisson error; unlike that one it is unbiased at low
    counts and defined for empty bins. Parameters ``theta = log(c1, gamma1, c2, gamma2)`` (all
    positive), solved by ``scipy.optimize.least_squares`` (trf, bounds :data:`FIT_LOG_BOUNDS`)
    from several starts, the best kept. Standard errors: ``cov(theta) = max(1, chi2_red)
    (J^T J)^-1`` (Poisson errors are the floor; over-dispersion from correlated frames widens
    them), then
    ``se(c) = c se(log c)`` (delta method).

    Parameters
    ----------
    counts : (K,) pooled counts; edges : (K + 1,) bin edges
    total : number of clusters N for the density (default ``counts.sum()``)
    s_min, min_count : fit range rule, see :func:`fit_range`; or give ``mask`` (K,) bool
    """
    from scipy.optimize import least_squares

    counts = np.asarray(counts, dtype=np.float64)
    edges = np.asarray(edges, dtype=np.float64)
    n_bins = len(counts)
    nan4 = np.full(4, np.nan)
    fitted = fit_range(counts, edges, s_min, min_count) if mask is None else np.asarray(
        mask, dtype=bool) & (counts > 0)
    n_pts = int(fitted.sum())
    s_range = ((float(edges[:-1][fitted][0]), float(edges[1:][fitted][-1])) if n_pts
               else (math.nan, math.nan))
    model = np.full(n_bins, np.nan)
    if n_pts < FIT_MIN_POINTS:
        return FitResult(nan4, nan4.copy(), s_range, n_pts, math.nan, FitFlag.TOO_FEW_POINTS,
                         fitted, model)
    p = pdf_from_counts(counts, edges, total=total)
    lo, hi = edges[:-1][fitted], edges[1:][fitted]
    n_k = counts[fitted]
    n_log_n = np.where(n_k > 0, n_k * np.log(np.where(n_k > 0, n_k, 1.0)), 0.0)
    expected = (counts.sum() if total is None else float(total)) * (hi - lo)
    nz = n_k > 0
    logp = np.log(p[fitted][nz])
    s_c = np.sqrt(lo * hi)[nz]
    mean_s = float(np.sum(counts * bin_centres(edges)) / max(counts.sum(), 1.0))

    lb, ub = FIT_LOG_BOUNDS

    def model_terms(theta, which):
        c1, g1, c2, g2 = np.exp(theta)
        t1, t2 = _eq1_bin_terms(lo, hi, g1, g2)
        return c1 * t1 * (which != "power"), c2 * t2 * (which != "exp")

    def solve(which, starts):
        free = {"full": slice(0, 4), "exp": slice(0, 2), "power": slice(2, 4)}[which]

        def resid(x):
            theta = np.zeros(4)
            theta[free] = x
            m1, m2 = model_terms(theta, which)
            mu = np.maximum(expected * (m1 + m2), 1e-300)
            dev = 2.0 * (mu - n_k + n_log_n - n_k * np.log(mu))
            return np.sign(n_k - mu) * np.sqrt(np.maximum(dev, 0.0))

        best = None
        for x0 in starts:
            x0 = np.clip(x0[free], lb[free] + 1e-6, ub[free] - 1e-6)
            try:
                res = least_squares(resid, x0, bounds=(lb[free], ub[free]), method="trf",
                                    x_scale="jac", max_nfev=2000)
            except (ValueError, FloatingPointError):  # pragma: no cover - defensive
                continue
            if best is None or res.cost < best.cost:
                best = res
        return best

    starts = _starts(s_c, logp, mean_s)
    best = solve("full", starts)
    if best is None:  # pragma: no cover
        return FitResult(nan4, nan4.copy(), s_range, n_pts, math.nan, FitFlag.NOT_CONVERGED,
                         fitted, model)
    flag = FitFlag.OK
    if not best.success:
        flag |= FitFlag.NOT_CONVERGED
    theta = best.x
    params = np.exp(theta)
    m1, m2 = model_terms(theta, "full")
    tot = m1 + m2
    keep = np.ones(4, dtype=bool)
    # a term is negligible when it is tiny everywhere, or when the one-term model explains the
    # data as well (quasi-AIC: chi2 / chi2_red(full) + 2 k, the extra term not supported)
    chi2_scale = max(2.0 * best.cost / max(n_pts - 4, 1), 1.0)
    qaic_full = 2.0 * best.cost / chi2_scale + 8.0
    for which, bit, drop in (("exp", FitFlag.POWER_NEGLIGIBLE, slice(2, 4)),
                             ("power", FitFlag.EXP_NEGLIGIBLE, slice(0, 2))):
        term = m2 if which == "exp" else m1
        one = solve(which, starts)
        qaic_one = 2.0 * one.cost / chi2_scale + 4.0 if one is not None else math.inf
        if np.all(term < FIT_NEGLIGIBLE * tot) or qaic_one <= qaic_full:
            flag |= bit
            keep[drop] = False
    dof = n_pts - int(keep.sum())
    chi2_red = float(2.0 * best.cost / dof) if dof > 0 else math.nan
    at_bound = (theta - lb < FIT_BOUND_MARGIN) | (ub - theta < FIT_BOUND_MARGIN)
    if np.any(at_bound & keep):
        flag |= FitFlag.AT_BOUND
    # standard errors of the identifiable parameters only (a negligible term's columns would
    # make J^T J singular; its parameters keep se = NaN)
    se = np.full(4, np.nan)
    jac = best.jac[:, keep]
    sv = np.linalg.svd(jac, compute_uv=False) if keep.any() else np.zeros(0)
    if sv.size == 0 or sv[-1] <= 0 or sv[0] / sv[-1] > FIT_MAX_COND:
        flag |= FitFlag.SINGULAR
    else:
        # Poisson errors are a floor: scale by chi2_red only when it exceeds 1
        cov = np.linalg.inv(jac.T @ jac) * (max(chi2_red, 1.0) if np.isfinite(chi2_red) else 1.0)
        se[keep] = params[keep] * np.sqrt(np.maximum(np.diag(cov), 0.0))
        if np.any(se[keep] > FIT_MAX_RSE * params[keep]):
            flag |= FitFlag.UNDETERMINED
    model[fitted] = tot
    return FitResult(params, se, s_range, n_pts, chi2_red, FitFlag(flag), fitted, model)
