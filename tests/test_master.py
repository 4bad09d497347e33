"""Tests of microdomains.master, named after the paper equation they check.

eq_distro_evo = paper Eq. (distro_evo), eq_beta_exp = Eq. (beta_exp), eq_beta_powerlaw =
Eq. (beta_powerlaw); "condition" = the stationarity condition printed one line above each.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from microdomains import master as M

LN2 = math.log(2.0)


def _fit_exponent(ds, lo, hi):
    s, p = ds["s"].values, ds["p"].values
    sel = (s > lo) & (s < hi)
    return np.polyfit(np.log(s[sel]), np.log(p[sel]), 1)[0]


def _pde_residual(beta, A, s, eps=1e-6):
    """−∂s(sA) − βA + 2β(2s)A(2s) with a central difference (independent of any closed form)."""
    dsA = ((s * (1 + eps)) * A(s * (1 + eps)) - (s * (1 - eps)) * A(s * (1 - eps))) / (2 * eps * s)
    return -dsA - beta(s) * A(s) + 2 * beta(2 * s) * A(2 * s)


# --- stationarity conditions, derived from the PDE -----------------------------------------
def test_eq_beta_exp_condition_is_the_pde_for_exponential_A():
    a = 7.0
    def beta(s):
        return 0.3 + np.sin(s) ** 2 + s / 5  # arbitrary rate: the reduction is algebraic
    def A(s):
        return s * np.exp(-s / a)
    s = np.geomspace(0.1, 40, 50)
    cond = -2 + s / a - beta(s) + 4 * beta(2 * s) * np.exp(-s / a)
    np.testing.assert_allclose(_pde_residual(beta, A, s), s * np.exp(-s / a) * cond,
                               rtol=1e-6, atol=1e-9)


def test_eq_beta_powerlaw_condition_is_the_pde_for_powerlaw_A():
    for gamma in (-2.5, -1.5, -4.0):
        def beta(s):
            return 1.0 + 0.5 * np.cos(np.log(s))
        def A(s, g=gamma):
            return s ** (g + 1)
        s = np.geomspace(0.5, 100, 40)
        cond = -(gamma + 2) - beta(s) + beta(2 * s) * 2 ** (gamma + 2)
        np.testing.assert_allclose(_pde_residual(beta, A, s), s ** (gamma + 1) * cond,
                                   rtol=1e-6, atol=1e-12)


# --- closed forms against their conditions ---------------------------------------------------
def _exp_condition(beta, s, a):
    b, b2 = beta(s), beta(2 * s)
    terms = np.abs([2 + 0 * s, s / a, b, 4 * b2 * np.exp(-s / a)]).sum(axis=0)
    return (-2 + s / a - b + 4 * b2 * np.exp(-s / a)) / terms


@pytest.mark.parametrize("a", [3.0, 10.0, 30.0])
def test_eq_beta_exp_satisfies_condition(a):
    C = max(1.0, 2 * M.exponential_C_min(a))
    s = np.geomspace(1e-3, 300 * a, 400)
    r = _exp_condition(lambda x: M.beta_exponential(x, a, C, cap=np.inf), s, a)
    assert np.abs(r).max() < 1e-12


def test_eq_beta_exp_printed_fails_condition_corrected_passes():
    a = 10.0
    s = np.geomspace(0.5, 100 * a, 200)
    printed = _exp_condition(lambda x: M.beta_exponential_as_printed(x, a), s, a)
    corrected = _exp_condition(lambda x: M.beta_exponential(x, a, 1.0, cap=np.inf), s, a)
    assert np.abs(printed).max() > 0.1  # printed s^2/2^n: off by O(1) of the largest term
    assert np.abs(corrected).max() < 1e-12
    # the two agree only in the n = 1 term: at tiny s the difference is (1/4 − 1/8) s^2 e^0 ...
    s0 = 1e-3
    diff = M.beta_exponential_as_printed(np.array([s0]), a) - M.beta_exponential(s0, a, 1.0)
    assert diff[0] == pytest.approx(np.exp(s0 / a) * (1 - 2 / 3), rel=1e-3)  # Σ(1/2^n − 2/4^n)


def test_eq_beta_exp_positivity_needs_C_min():
    # C_min = 1.1789e-3 a^2 from the log-periodic oscillation; printed C = 1 fails at a = 30
    assert M.exponential_C_min(30.0) == pytest.approx(1.0610, rel=1e-3)
    s = np.geomspace(1.0, 2e4, 20000)
    with pytest.raises(ValueError, match="C_min"):
        M.beta_exponential(s, 30.0, 1.0)
    u_min = (M._series_u(np.geomspace(200.0, 400.0 * 2, 4000), 1.0)).min()
    assert -u_min == pytest.approx(M._G_AMPLITUDE, rel=1e-4)
    assert np.all(M.beta_exponential(s, 30.0, M.exponential_C_min(30.0)) >= 0)


def test_eq_beta_exp_no_overflow_to_1000a():
    a = 3.0
    s = np.geomspace(1e-3, 1000 * a, 2000)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(all="raise"):
            lb = M.log_beta_exponential(s, a)
            b = M.beta_exponential(s, a)
            b_inf = M.beta_exponential(s, a, cap=np.inf)
    assert np.all(np.isfinite(lb))  # u = C + a^2 G oscillates by a^2 |G| around C at large s
    assert lb[-1] == pytest.approx(1000 - 2 * np.log(3000), abs=a * a * M._G_AMPLITUDE * 1.01)
    assert np.all(np.isfinite(b)) and b.max() == pytest.approx(M.RATE_CAP)
    assert np.isinf(b_inf[-1]) and np.all(np.isfinite(b_inf[s < 700 * a]))
    assert b[0] == pytest.approx(1.0 / s[0] ** 2, rel=1e-3)  # β ≈ C/s^2 at small s


def test_eq_beta_powerlaw_satisfies_condition():
    for gamma in (-4.0, -3.0, -2.5, -2.0, -1.5, 0.5):
        b = M.beta_powerlaw(gamma)
        assert -(gamma + 2) - b + b * 2 ** (gamma + 2) == pytest.approx(0.0, abs=1e-14)


def test_eq_beta_powerlaw_removable_singularity_at_gamma_minus_2():
    assert M.beta_powerlaw(-2.0) == 1 / LN2
    for eps in (1e-3, 1e-5, 1e-7, 1e-9, 1e-12):
        left, right = M.beta_powerlaw(-2 - eps), M.beta_powerlaw(-2 + eps)
        # smooth: slope is d/dγ [t/(e^t − 1)]/ln 2 = −1/2 at t = 0
        assert (right - left) / (2 * eps) == pytest.approx(-0.5, abs=1e-3 + 1e-4 / eps * 1e-12)
    g = np.linspace(-2.001, -1.999, 2001)
    assert np.all(np.diff(M.beta_powerlaw(g)) < 0)


def test_gamma_powerlaw_inverts_beta_powerlaw():
    g = np.array([-10, -4, -3, -2.5, -2 - 1e-9, -2, -2 + 1e-9, -1.5, 0.0, 3.0])
    np.testing.assert_allclose(M.gamma_powerlaw(M.beta_powerlaw(g)), g, atol=1e-12)


# --- steady states -----------------------------------------------------------------------------
@pytest.mark.parametrize("gamma2", [2.5, 3.0, 4.0])
def test_eq_distro_evo_powerlaw_steady_state(gamma2):
    beta = M.beta_powerlaw(-gamma2)
    ds = M.steady_state(beta, 1.0, 1e8, cells_per_doubling=8)
    assert abs(ds.attrs["leak_rate"]) < 1e-12  # closed: exactly stationary
    assert abs(_fit_exponent(ds, 1e2, 1e4) + gamma2) < 1e-3


@pytest.mark.parametrize("order,grids", [(1, (8, 16, 32)), (3, (4, 8, 16)), (5, (2, 4, 8))])
def test_eq_distro_evo_powerlaw_convergence_order(order, grids):
    for gamma2 in (2.5, 3.0, 4.0):
        beta = M.beta_powerlaw(-gamma2)
        err = [abs(_fit_exponent(M.steady_state(beta, 1.0, 1e8, cells_per_doubling=m,
                                                order=order), 1e2, 1e4) + gamma2)
               for m in grids]
        observed = np.log2(np.array(err[:-1]) / np.array(err[1:]))
        assert np.all(np.abs(observed - order) < 0.35), (gamma2, err, observed)


@pytest.mark.parametrize("a", [3.0, 10.0, 30.0])
def test_eq_beta_exp_steady_state_decay_length(a):
    C = max(1.0, 2 * M.exponential_C_min(a))
    ds = M.steady_state(lambda s: M.beta_exponential(s, a, C), 0.01, 60 * a,
                        cells_per_doubling=32, lower="absorbing", upper="outflow")
    a_fit = -1 / np.polyfit(ds["s"].values[(ds.s > a / 2) & (ds.s < 10 * a)],
                            np.log(ds["p"].values[(ds.s > a / 2) & (ds.s < 10 * a)]), 1)[0]
    lam = ds.attrs["leak_rate"]
    # the deviation is O(λ) (λ ≈ C ln2 / a^2): 18 % at a = 3, 2 % at 10, < 1 % at 30
    assert abs(a_fit / a - 1) < 3.5 * lam
    if a == 30.0:
        assert abs(a_fit / a - 1) < 0.01
    # the leak is the flux the closed form needs from s = ∞ (first order in λ)
    assert lam == pytest.approx(M.expected_exponential_leak(a, C, 0.01), rel=2.5 * lam + 0.01)


@pytest.mark.parametrize("a", [3.0, 30.0])
def test_eq_beta_exp_deviation_is_the_missing_inflow_from_above_s_max(a):
    """Supplying the fragments of clusters in (s_max, 2 s_max] restores the closed form."""
    C, s_min = max(1.0, 2 * M.exponential_C_min(a)), 0.01
    grid = M.LogGrid.build(s_min, 40 * a, 32, 3)

    def inflow(s):  # 2 β(2s) A(2s) = u(2s)/s for A = s e^(−s/a), s in (s_max/2, s_max]
        out = np.zeros_like(s)
        sel = s > grid.s_max / 2
        out[sel] = (C + M._series_u(2 * s[sel], a)) / s[sel]
        return out

    ds = M.steady_state(lambda s: M.beta_exponential(s, a, C), s_min, 40 * a,
                        cells_per_doubling=32, lower="absorbing", upper="outflow", source=inflow)
    s = ds["s"].values
    A = ds["A"].values / ds.attrs["normalisation_factor"]
    sel = (s > 10 * s_min) & (s < 5 * a)
    assert np.abs(A[sel] / (s[sel] * np.exp(-s[sel] / a)) - 1).max() < 1e-4
    qss = M.steady_state(lambda s: M.beta_exponential(s, a, C), s_min, 40 * a,
                         cells_per_doubling=32, lower="absorbing", upper="outflow")
    shape = qss["A"].values[sel] / (s[sel] * np.exp(-s[sel] / a))
    assert shape.max() / shape.min() - 1 > 0.5 * qss.attrs["leak_rate"]  # without it: O(λ)


def test_normalisation_claim_mass_balance_per_beta():
    """'stays normalized automatically': exact discrete balance λ M = losses; λ per case."""
    mixed = M.beta_mixed(M.DEFAULT_CONFIG["cases"]["mixed"]["beta"])
    closed = [M.steady_state(M.beta_powerlaw(-3.0), 1.0, 1e8),
              M.steady_state(mixed, 1.0, 1e6)]
    for ds in closed:
        assert abs(ds.attrs["leak_rate"]) < 1e-12 and ds.attrs["mass_balance_residual"] < 1e-12
    # exponential closed form: leak does NOT vanish as s_min -> 0 (it tends to C ln2 / a^2)
    lam = []
    for s_min in (1e-2, 1e-3, 1e-4):
        ds = M.steady_state(lambda s: M.beta_exponential(s, 10.0), s_min, 600.0,
                            cells_per_doubling=16, lower="absorbing", upper="outflow")
        assert ds.attrs["mass_balance_residual"] < 1e-12
        lam.append(ds.attrs["leak_rate"])
    assert np.ptp(lam) < 1e-3 * lam[0] and lam[-1] > 0.9 * LN2 / 100
    # constant β with fragments lost below s_min: the leak is O(β), also for s_min -> 0
    ds = M.steady_state(M.beta_powerlaw(-3.0), 1e-4, 1e4, lower="absorbing", upper="outflow")
    assert ds.attrs["leak_rate"] > 0.05 and ds.attrs["mass_balance_residual"] < 1e-12


def test_steady_state_against_bruteforce_upwind():
    """Independent reference: dense first-order upwind finite volumes + numpy eig."""
    def beta(s):
        return 0.5 + 2.0 * (s / 30.0) ** 2
    m, s_min, s_max = 64, 1.0, 256.0
    h = LN2 / m
    n = int(round(m * np.log2(s_max / s_min)))
    xc = np.log(s_min) + h * (np.arange(n) + 0.5)
    b = beta(np.exp(xc))
    L = np.zeros((n, n))
    for i in range(n):
        L[i, i] -= 1 / h + b[i]
        if i > 0:
            L[i, i - 1] += 1 / h
        if i + m < n:
            L[i, i + m] += b[i + m]
    w, v = np.linalg.eig(L)
    B = np.abs(v[:, np.argmax(w.real)].real)
    B /= h * B.sum()
    ds = M.steady_state(beta, s_min, s_max, cells_per_doubling=m, lower="absorbing",
                        upper="outflow")
    assert ds.attrs["leak_rate"] == pytest.approx(-w.real.max(), rel=0.08)  # O(h) of upwind
    Bm = np.interp(xc, np.log(ds.s.values), ds.A.values * ds.s.values)
    assert np.abs(Bm - B).max() < 0.03 * B.max()


# --- evolve ------------------------------------------------------------------------------------
def _closed_beta():
    return M.beta_mixed({"blend": 0.5, "regimes": [
        {"kind": "powerlaw", "gamma2": 3.0},
        {"kind": "cutoff", "from": 200.0, "scale": 100.0}]})


def test_eq_distro_evo_conserves_mass_closed():
    beta = _closed_beta()
    ds = M.evolve(lambda s: np.exp(-((np.log(s) - 2.0) ** 2)), beta, 40.0, s_min=1.0,
                  s_max=4096.0, cells_per_doubling=16, upper="outflow", n_out=5)
    m = ds["mass"].values
    assert np.abs(m / m[0] - 1).max() < 1e-12
    assert ds["lost_upper"].values[-1] < 1e-14 * m[0]


def test_evolve_conserves_phase_masses():
    """(ln s − t) mod ln 2 is conserved: the m phase classes rotate, one per step."""
    beta = _closed_beta()
    ev = M.evolve(lambda s: np.exp(-s / 5.0), beta, 3 * LN2 / 8, s_min=1.0, s_max=4096.0,
                  cells_per_doubling=8, n_out=4)
    pm = M.phase_masses(ev)
    assert np.ptp(pm[0]) > 1e-3 * pm[0].sum()  # unequal to start with
    for n in range(1, 4):
        np.testing.assert_allclose(pm[n], np.roll(pm[0], n), rtol=1e-11)


def test_evolve_long_time_agrees_with_steady_state():
    beta = _closed_beta()
    ss = M.steady_state(beta, 1.0, 4096.0, cells_per_doubling=8)
    grid = M.LogGrid.build(1.0, 4096.0, 8, 3)
    a0 = np.exp(-grid.nodes / 5.0)
    a0[0] = 0.0
    for r in range(8):  # equal phase masses: the steady state's phase distribution is uniform
        a0[r::8] /= (grid.nodes * a0)[r::8].sum()
    a0 = np.nan_to_num(a0)
    ev = M.evolve(ss.copy(data={"A": a0, "p": a0, "beta": ss["beta"].values})["A"], beta, 150.0,
                  n_out=2)
    A_end = ev["A"].values[-1] / ev["mass"].values[-1]
    np.testing.assert_allclose(A_end, ss["A"].values, atol=1e-9 * ss["A"].values.max())


def test_evolve_open_mass_balance_and_leak_rate():
    def beta(s):
        return M.beta_exponential(s, 3.0)
    ev = M.evolve(lambda s: s * np.exp(-s / 3.0), beta, 20.0, s_min=0.1, s_max=200.0,
                  lower="absorbing", upper="outflow", n_out=3)
    total = ev["mass"] + ev["lost_lower"] + ev["lost_upper"]
    assert np.abs(total.values / total.values[0] - 1).max() < 1e-12
    ss = M.steady_state(beta, 0.1, 200.0, lower="absorbing", upper="outflow")
    m = ev["mass"].values
    rate = -np.log(m[-1] / m[1]) / (ev.time.values[-1] - ev.time.values[1])
    assert rate == pytest.approx(ss.attrs["leak_rate"], rel=1e-4)


# --- hard cases ----------------------------------------------------------------------------------
def test_rates_spanning_20_orders_of_magnitude():
    def beta(s):
        return 1e-10 * s ** 2  # 1e-10 at s = 1 to 1e10 at s = 1e10
    ds = M.steady_state(beta, 1.0, 1e10, cells_per_doubling=8, lower="absorbing",
                        upper="outflow", tail_tol=np.inf)
    assert np.all(np.isfinite(ds["A"].values)) and ds.attrs["mass_balance_residual"] < 1e-12
    assert ds.attrs["min_relative_A"] > -1e-8
    ev = M.evolve(ds, beta, 5.0, lower="absorbing", upper="outflow", n_out=2)
    total = ev["mass"] + ev["lost_lower"] + ev["lost_upper"]
    assert abs(total.values[-1] / total.values[0] - 1) < 1e-12


def test_exponential_small_s_fast_breakup():
    ds = M.steady_state(lambda s: M.beta_exponential(s, 10.0), 1e-4, 600.0, lower="absorbing",
                        upper="outflow")  # β(s_min) ≈ 1e8
    assert np.all(np.isfinite(ds["A"].values))
    assert ds.attrs["leak_rate"] == pytest.approx(M.expected_exponential_leak(10.0, 1.0, 1e-4),
                                                  rel=0.05)


def test_gamma2_below_2_without_cutoff_is_reported():
    with pytest.raises(M.NotNormalisableError, match="cut-off"):
        M.steady_state(M.beta_powerlaw(-1.5), 1.0, 1e6)
    with pytest.raises(M.NotNormalisableError):
        M.steady_state(M.beta_powerlaw(-1.5), 1.0, 1e6, upper="outflow")
    mixed = M.beta_mixed({"regimes": [{"kind": "powerlaw", "gamma2": 1.5},
                                      {"kind": "cutoff", "from": 1e3, "scale": 1e3}]})
    ds = M.steady_state(mixed, 1.0, 1e6)
    assert ds.attrs["tail_flux"] < 1e-12
    assert abs(_fit_exponent(ds, 4.0, 100.0) + 1.5) < 1e-3


def test_s_max_near_cutoff():
    mixed = M.beta_mixed({"regimes": [{"kind": "powerlaw", "gamma2": 1.5},
                                      {"kind": "cutoff", "from": 1e3, "scale": 1e3}]})
    with pytest.raises(M.NotNormalisableError):
        M.steady_state(mixed, 1.0, 1.5e3)
    ds = M.steady_state(mixed, 1.0, 1.5e3, tail_tol=np.inf)
    assert ds.attrs["tail_flux"] > 1e-3 and np.all(np.isfinite(ds["A"].values))


def test_beta_mixed_expected_exponents():
    spec = M.DEFAULT_CONFIG["cases"]["mixed"]["beta"]
    b = M.beta_mixed(spec)
    assert [e[2] for e in b.expected] == pytest.approx([-3.0, -1.5])
    ds = M.steady_state(b, 1.0, 1e6)
    assert abs(_fit_exponent(ds, 100.0, 300.0) + 3.0) < 0.01
    assert abs(_fit_exponent(ds, 3e3, 1e4) + 1.5) < 0.01
    x = np.geomspace(1.0, 1e6, 2000)
    lb = b.log(x)
    assert np.all(np.isfinite(lb)) and np.abs(np.diff(lb, 2)).max() < 0.1  # smooth blend


# --- bad input -----------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs,match", [
    ({"s_min": 10.0, "s_max": 5.0}, "s_min"),
    ({"s_min": 0.0, "s_max": 5.0}, "s_min"),
    ({"s_min": -1.0, "s_max": 5.0}, "s_min"),
    ({"s_min": 1.0, "s_max": 3.0}, "two doublings"),
    ({"cells_per_doubling": 2.5}, "whole number"),
    ({"order": 2}, "order"),
    ({"lower": "open"}, "lower"),
    ({"upper": "wall"}, "upper"),
])
def test_bad_input_errors(kwargs, match):
    args = {"beta": 1.0, "s_min": 1.0, "s_max": 100.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        M.steady_state(**args)


def test_bad_beta_errors():
    with pytest.raises(ValueError, match="NaN"):
        M.steady_state(lambda s: np.where(s > 10, np.nan, 1.0), 1.0, 100.0)
    with pytest.raises(ValueError, match="negative"):
        M.steady_state(lambda s: 1.0 - s / 50, 1.0, 100.0)
    with pytest.raises(ValueError, match="> 0"):
        M.beta_exponential(np.array([1.0, -1.0]), 3.0)
    with pytest.raises(ValueError, match="regimes"):
        M.beta_mixed({"regimes": []})
    with pytest.raises(ValueError, match="increasing"):
        M.beta_mixed({"regimes": [{"kind": "powerlaw", "gamma2": 3},
                                  {"kind": "powerlaw", "gamma2": 2.5, "from": 100},
                                  {"kind": "powerlaw", "gamma2": 2.2, "from": 50}]})
    with pytest.raises(ValueError, match="unknown keys"):
        M.beta_mixed({"regimes": [{"kind": "powerlaw", "gamma": 3}]})


# --- CLI -----------------------------------------------------------------------------------------
def test_cli_master_writes_fig6_dataset(tmp_path):
    import xarray as xr
    import yaml

    from microdomains.cli import main

    cfg = {"master": {"grid": {"s_min": 1.0, "s_max": 1e5, "cells_per_doubling": 8},
                      "cases": {"exp": {"beta": {"kind": "exponential", "a": 5.0},
                                        "lower": "absorbing"},
                                "pow": {"beta": {"kind": "powerlaw", "gamma2": 3.0}},
                                "mixed": M.DEFAULT_CONFIG["cases"]["mixed"]}}}
    path = tmp_path / "run.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "master.nc"
    assert main(["master", "--config", str(path), "--out", str(out), "--quiet"]) == 0
    ds = xr.open_dataset(out)
    assert set(ds["A"].dims) == {"case", "s"} and ds.sizes["case"] == 3
    assert ds["expected_gamma"].sel(case="mixed").values.tolist() == pytest.approx([-3, -1.5])
    assert "code_version" in ds.attrs and ds["s"].attrs["units"]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"master": {"cases": {"x": {"beta": {"kind": "wrong"}}}}}))
    assert main(["master", "--config", str(bad), "--out", str(out), "--quiet"]) == 2
