"""Size statistics (microdomains.stats) on samples from known distributions.

The "known" distributions live on s >= 1 (the smallest cluster):
- exponential: s = 1 + Exp(g1), p(s) = e^{1/g1}/g1 * e^{-s/g1} (Eq. 1 with c2 = 0);
- power law (Pareto): p(s) = (g2 - 1) s^{-g2} (Eq. 1 with c1 = 0);
- mixture w * exponential + (1 - w) * power law (all four Eq. 1 parameters known).
Samples come as F "frames" of clusters, so the frame bootstrap states the errors.
"""

import math

import numpy as np
import pytest
from scipy import integrate

from microdomains import stats as st

EDGES = st.log_bin_edges(10, 1e5)
N_FRAMES, PER_FRAME = 40, 5000
G1, G2, W_EXP = 4.0, 3.2, 0.6


def _draw(kind, rng, n):
    if kind == "exp":
        return 1.0 + rng.exponential(G1, n)
    if kind == "power":
        return 1.0 + rng.pareto(G2 - 1.0, n)
    pick = rng.random(n) < W_EXP
    return np.where(pick, 1.0 + rng.exponential(G1, n), 1.0 + rng.pareto(G2 - 1.0, n))


def _truth(kind):
    """(c1, gamma1, c2, gamma2, mean) of the known distribution."""
    c1 = math.exp(1.0 / G1) / G1
    c2 = G2 - 1.0
    mean_exp, mean_pow = 1.0 + G1, (G2 - 1.0) / (G2 - 2.0)
    if kind == "exp":
        return c1, G1, 0.0, G2, mean_exp
    if kind == "power":
        return 0.0, G1, c2, G2, mean_pow
    return (W_EXP * c1, G1, (1 - W_EXP) * c2, G2,
            W_EXP * mean_exp + (1 - W_EXP) * mean_pow)


def _frames(kind, seed=0):
    rng = np.random.default_rng(seed)
    counts, n, s1, s2 = [], [], [], []
    for _ in range(N_FRAMES):
        s = _draw(kind, rng, PER_FRAME)
        c, under, over = st.histogram_sizes(s, EDGES)
        assert under == 0 and over == 0
        counts.append(c)
        n.append(len(s))
        s1.append(s.sum())
        s2.append((s * s).sum())
    return np.array(counts), np.array(n, float), np.array(s1), np.array(s2)


def _true_tail_weight(c1, g1, c2, g2):
    from scipy.optimize import brentq

    return brentq(lambda s: math.log(max(st.eq1_pdf(s, c1, g1, c2, g2), 1e-300))
                  - math.log(1e-4), 1.0, 1e5)


# ----------------------------------------------------------------------------- bins, density
def test_log_bins_start_at_one_and_are_identical_across_calls():
    e = st.log_bin_edges(10, 1e5)
    assert e[0] == 1.0 and e[-1] >= 1e5 and len(e) == 51
    np.testing.assert_allclose(np.diff(np.log10(e)), 0.1)
    np.testing.assert_array_equal(e, st.log_bin_edges(10, 1e5))
    assert st.log_bin_edges(3, 50.0)[-1] >= 50.0
    with pytest.raises(ValueError, match="bins_per_decade"):
        st.log_bin_edges(0, 10.0)
    with pytest.raises(ValueError, match="s_max"):
        st.log_bin_edges(10, 0.5)


def test_histogram_counts_newborn_roundoff_in_first_bin_and_reports_overflow():
    s = np.array([1.0 - 1e-13, 1.0, 1.999, 2.0, 1e6, 0.5])
    counts, under, over = st.histogram_sizes(s, EDGES)
    assert (under, over) == (1, 1)
    assert counts.sum() == 4
    assert counts[0] == 2  # 1 - 1e-13 and 1.0
    assert counts[np.searchsorted(EDGES, 2.0, side="right") - 1] >= 1


def test_pdf_is_normalised_and_empty_is_nan():
    rng = np.random.default_rng(1)
    counts, _, _ = st.histogram_sizes(1.0 + rng.exponential(3.0, 1000), EDGES)
    p = st.pdf_from_counts(counts, EDGES)
    assert np.sum(p * np.diff(EDGES)) == pytest.approx(1.0)
    assert np.all(np.isnan(st.pdf_from_counts(np.zeros(50), EDGES)))


def test_mean_and_area_weighted_mean_definitions():
    s = np.array([1.0, 1.0, 2.0, 4.0])
    assert st.mean_size(s) == 2.0
    assert st.area_weighted_mean_size(s) == pytest.approx((1 + 1 + 4 + 16) / 8)
    assert math.isnan(st.mean_size(np.zeros(0)))
    assert math.isnan(st.area_weighted_mean_size(np.zeros(0)))


# ----------------------------------------------------------------------------- tail weight
def test_tail_weight_interpolates_log_log_and_skips_empty_bins():
    e = np.array([1.0, 10.0, 100.0, 1000.0])
    p = np.array([1e-2, 0.0, 1e-6])  # empty middle bin: interpolate between the outer two
    s, flag = st.tail_weight(p, e)
    c = st.bin_centres(e)
    assert flag == st.TailFlag.OK
    assert s == pytest.approx(math.sqrt(c[0] * c[2]))  # 1e-4 is halfway in log p


@pytest.mark.parametrize(("p", "flag"), [
    ([1e-2, 1e-3, 0.0], st.TailFlag.NOT_REACHED),
    ([1e-5, 1e-6, 1e-7], st.TailFlag.STARTS_BELOW),
    ([0.0, 0.0, 0.0], st.TailFlag.NO_DATA),
    ([np.nan, np.nan, np.nan], st.TailFlag.NO_DATA),
])
def test_tail_weight_flags_without_crossing(p, flag):
    s, got = st.tail_weight(np.array(p), np.array([1.0, 10.0, 100.0, 1000.0]))
    assert got == flag and math.isnan(s)


# ----------------------------------------------------------------------------- bootstrap
def test_auto_block_length_follows_autocorrelation_time():
    rng = np.random.default_rng(2)
    white = rng.normal(size=2000)
    assert st.auto_block_length(white) <= 2
    phi = 0.8  # AR(1): tau_int = 1/2 + phi/(1-phi) = 4.5 -> block 9
    x = np.zeros(4000)
    for k in range(1, len(x)):
        x[k] = phi * x[k - 1] + rng.normal()
    assert 7 <= st.auto_block_length(x) <= 11
    assert st.auto_block_length(np.ones(50)) == 1
    assert st.auto_block_length(np.arange(3.0)) == 1


def test_block_bootstrap_indices_are_contiguous_blocks():
    idx = st.block_bootstrap_indices(23, 5, 50, np.random.default_rng(0))
    assert idx.shape == (50, 23)
    assert idx.min() >= 0 and idx.max() <= 22
    steps = np.diff(idx[:, :20].reshape(50, 4, 5), axis=2)
    assert np.all(steps == 1)


def test_bootstrap_se_of_mean_matches_iid_theory():
    counts, n, s1, s2 = _frames("exp", seed=3)
    boot = st.block_bootstrap(counts, n, s1, s2, EDGES, n_boot=400, block=1, seed=0)
    # iid clusters: se(mean) = sd / sqrt(N) with sd = G1 for the shifted exponential
    want = G1 / math.sqrt(n.sum())
    assert boot.mean_se == pytest.approx(want, rel=0.2)
    assert boot.block == 1 and boot.pdf_se.shape == (50,)


def test_bootstrap_of_no_frames_is_nan_not_a_crash():
    boot = st.block_bootstrap(np.zeros((0, 50)), np.zeros(0), np.zeros(0), np.zeros(0), EDGES)
    assert math.isnan(boot.mean_se) and math.isnan(boot.tail_weight_se)


# ----------------------------------------------------------------------------- known samples
@pytest.fixture(scope="module", params=["exp", "power", "mix"])
def sample(request):
    kind = request.param
    counts, n, s1, s2 = _frames(kind)
    pooled = counts.sum(0)
    pdf = st.pdf_from_counts(pooled, EDGES)
    boot = st.block_bootstrap(counts, n, s1, s2, EDGES, n_boot=200, block=1, seed=1)
    fit = st.fit_eq1(pooled, EDGES)
    return kind, counts, n, s1, s2, pdf, boot, fit


def test_pdf_matches_known_bin_averages_within_bootstrap_errors(sample):
    kind, counts, *_, pdf, boot, _ = sample
    c1, g1, c2, g2, _ = _truth(kind)
    want = st.eq1_bin_average(EDGES[:-1], EDGES[1:], c1, g1, c2, g2)
    ok = counts.sum(0) >= 20
    z = np.abs(pdf[ok] - want[ok]) / boot.pdf_se[ok]
    assert ok.sum() >= 10
    assert np.all(z < 4.0), z.max()


def test_mean_sizes_within_bootstrap_errors(sample):
    kind, counts, n, s1, s2, pdf, boot, _ = sample
    mean = s1.sum() / n.sum()
    want = _truth(kind)[4]
    assert abs(mean - want) < 3.0 * boot.mean_se
    assert boot.mean_se < 0.02 * want  # the stated error is informative
    assert s2.sum() / s1.sum() > mean  # <s>_A >= <s>


def test_tail_weight_within_bootstrap_plus_binning_error(sample):
    kind, *_, pdf, boot, _ = sample
    got, flag = st.tail_weight(pdf, EDGES)
    want = _true_tail_weight(*_truth(kind)[:4])
    assert flag == st.TailFlag.OK
    tol = 3.0 * boot.tail_weight_se + st.tail_weight_binning_tolerance(10) * want
    assert abs(got - want) < tol, (got, want, boot.tail_weight_se)
    assert boot.tail_weight_valid == 1.0


def test_eq1_fit_recovers_parameters_within_standard_errors(sample):
    kind, *_, fit = sample
    c1, g1, c2, g2, _ = _truth(kind)
    assert fit.s_range[0] >= st.FIT_S_MIN and fit.n_points >= 8
    assert np.all(fit.model[fit.fitted] > 0) and np.all(np.isnan(fit.model[~fit.fitted]))
    if kind == "mix":
        assert not fit.degenerate, fit.flag
        for got, se, want in zip(fit.params, fit.se, (c1, g1, c2, g2), strict=True):
            assert abs(got - want) < 3.0 * se, (got, se, want)
            assert se < 0.5 * want
        assert 0.3 < fit.chi2_red < 3.0
    elif kind == "exp":
        assert fit.degenerate and fit.flag & st.FitFlag.POWER_NEGLIGIBLE
        assert abs(fit.params[0] - c1) < 3.0 * fit.se[0]
        assert abs(fit.params[1] - g1) < 3.0 * fit.se[1]
    else:
        assert fit.degenerate  # the exponential term is not determined by a pure power law
        assert abs(fit.params[2] - c2) < 3.0 * fit.se[2]
        assert abs(fit.params[3] - g2) < 3.0 * fit.se[3]


def test_fit_with_too_few_points_is_flagged_not_raised():
    counts = np.zeros(50, np.int64)
    counts[:5] = [100, 50, 20, 10, 5]
    fit = st.fit_eq1(counts, EDGES)
    assert fit.flag == st.FitFlag.TOO_FEW_POINTS and fit.degenerate
    assert np.all(np.isnan(fit.params))
    empty = st.fit_eq1(np.zeros(50), EDGES)
    assert empty.flag == st.FitFlag.TOO_FEW_POINTS and empty.n_points == 0


@pytest.mark.parametrize("g2", [0.7, 1.0, 1.0 + 1e-10, 2.5])
def test_eq1_bin_average_equals_quadrature(g2):
    lo, hi = EDGES[:-1][:30], EDGES[1:][:30]
    got = st.eq1_bin_average(lo, hi, 0.3, 5.0, 2.0, g2)
    want = [integrate.quad(lambda s: st.eq1_pdf(s, 0.3, 5.0, 2.0, g2), a, b, epsrel=1e-12)[0]
            / (b - a) for a, b in zip(lo, hi, strict=True)]
    np.testing.assert_allclose(got, want, rtol=1e-9)


# --------------------------------------------------------------------------------------------
# se_inflation: the bootstrap against the scatter between replicates
# --------------------------------------------------------------------------------------------
def _replicates(rng, n_groups, n_rep, true_over_stated):
    """Groups of replicate values with stated errors on very different scales and a true
    scatter true_over_stated x the stated error."""
    scale = 10.0 ** rng.uniform(-2, 3, n_groups)
    stated = scale[:, None] * rng.uniform(0.8, 1.25, (n_groups, n_rep))
    values = 5.0 * scale[:, None] + true_over_stated * scale[:, None] * rng.standard_normal(
        (n_groups, n_rep))
    return values, stated


def test_se_inflation_matches_a_loop_over_groups():
    rng = np.random.default_rng(3)
    v, e = _replicates(rng, 40, 4, 1.5)
    v[rng.random(v.shape) < 0.2] = np.nan
    e[0, :] = np.nan  # a group without errors
    e[1, :] = 0.0  # errors all zero: nothing to compare with
    e[2, 0], v[2, 0] = 0.0, 0.0  # an empty p(s) bin of one replicate: a value, kept
    num = dof = groups = 0
    for vr, er in zip(v, e, strict=True):
        keep = [(a, b) for a, b in zip(vr, er, strict=True)
                if math.isfinite(a) and math.isfinite(b)]
        if len(keep) < 2 or sum(b * b for _, b in keep) == 0:
            continue
        vals = [a for a, _ in keep]
        mean = sum(vals) / len(vals)
        s2 = sum((a - mean) ** 2 for a in vals) / (len(vals) - 1)
        ms = sum(b * b for _, b in keep) / len(keep)
        num += (len(keep) - 1) * s2 / ms
        dof += len(keep) - 1
        groups += 1
    got = st.se_inflation(v, e)
    assert got.dof == dof and got.n_groups == groups
    assert got.factor == pytest.approx(math.sqrt(num / dof), rel=1e-12)
    assert got.applied == got.factor and got.factor_se == pytest.approx(
        got.factor / math.sqrt(2 * dof))


@pytest.mark.parametrize("true_over_stated", [1.0, 1.4, 2.0])
def test_se_inflation_recovers_the_true_factor_of_synthetic_replicates(true_over_stated):
    rng = np.random.default_rng(int(10 * true_over_stated))
    v, e = _replicates(rng, 600, 3, true_over_stated)
    got = st.se_inflation(v, e)
    # the stated errors vary by +-25 % within a group: <se^2> is their mean square
    want = true_over_stated / math.sqrt(np.mean(np.random.default_rng(0).uniform(
        0.8, 1.25, 10**6) ** 2))
    assert abs(got.factor - want) < 3.0 * got.factor_se, (got, want)
    assert got.dof == 1200 and got.applied == max(got.factor, 1.0)


def test_se_inflation_never_shrinks_and_needs_enough_dof():
    rng = np.random.default_rng(5)
    v, e = _replicates(rng, 300, 3, 0.3)  # stated errors 3x too large
    got = st.se_inflation(v, e)
    assert got.factor < 0.5 and got.applied == 1.0
    few = st.se_inflation(*_replicates(rng, 5, 3, 2.0))  # 10 dof < SE_INFLATION_MIN_DOF
    assert few.dof == 10 and math.isfinite(few.factor) and few.applied == 1.0
    assert st.se_inflation(*_replicates(rng, 5, 3, 2.0), min_dof=10).applied > 1.0
    none = st.se_inflation(np.ones((3, 1)), np.ones((3, 1)))  # one replicate per cell
    assert math.isnan(none.factor) and none.dof == 0 and none.applied == 1.0
    with pytest.raises(ValueError, match="one \\(groups, replicates\\) shape"):
        st.se_inflation(np.ones((3, 2)), np.ones((3, 3)))
