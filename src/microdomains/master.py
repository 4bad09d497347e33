r"""Master equation for microdomain sizes (paper Sec. "A master equation for microdomains").

Equation (paper Eq. distro_evo), for the area fraction density :math:`A(s, t)` of clusters of
size :math:`s` and the breakup rate :math:`\beta(s)` into two equal halves::

    ∂t A(s) + ∂s (s A(s)) = −β(s) A(s) + 2 β(2s) A(2s)                              (1)

Contract
--------
- Closed forms: :func:`beta_exponential` (the stationary rate for ``A ∝ s e^(−s/a)``, *corrected*
  form of paper Eq. beta_exp, see below), :func:`beta_powerlaw` (paper Eq. beta_powerlaw,
  correct as printed) and its inverse :func:`gamma_powerlaw`; :func:`beta_mixed` builds the
  hand-crafted rate of paper Fig. 6C from a small declarative spec (the ``master:`` config).
- Solvers for a prescribed rate ``beta`` (a callable ``s -> rates`` or a constant) on
  ``[s_min, s_max]``: :func:`steady_state` (stationary or quasi-stationary state plus its leak
  rate) and :func:`evolve` (time evolution). Both return an :class:`xarray.Dataset` with
  coordinate ``s`` and variables ``A`` (area fraction density, 1/size), ``p`` (number density,
  1/size^2, ``p = A/s``, same normalisation constant) and ``beta`` (1/time).
- Units: sizes in newborn-cell areas, time in growth times (paper: time rescaled to absorb the
  growth rate), so clusters grow as ds/dt = s.

Discretisation (why it is exact in the shift)
---------------------------------------------
In ``x = ln s`` with ``B(x) = s A(s)`` (area fraction per unit ln s) equation (1) becomes::

    ∂t B + ∂x B = −β(x) B(x) + β(x + ln 2) B(x + ln 2)                               (2)

unit-speed advection plus a source that is an exact shift by ``ln 2``, with no Jacobian factor.
The grid has ``m = cells_per_doubling`` cells per doubling, nodes ``x_j = ln s_min + j h``,
``h = ln 2 / m``. Along the characteristics ``x − t = const`` every node moves to the next one in
time ``h``, and the breakup source at ``x + ln 2`` is the same sub-cell phase ``m`` nodes up, so
(2) becomes a linear ODE system on a lattice that moves one node per time ``h``. It is integrated
with the s-stage Radau IIA collocation method (``order`` 1, 3, 5 for s = 1, 2, 3; L-stable, so
rates with ``β h ≫ 1`` are harmless): the stage points ``x_j + c_k h`` of step ``j`` couple to
the same stage of step ``j + m``, exactly, with no interpolation. The steady state is the fixed
point of this one-step map, i.e. the Radau collocation solution of the stationary (advanced)
ODE ``B' = −(β − λ) B + β(x + ln 2) B(x + ln 2)``; :func:`evolve` iterates the same map, so a long
evolution converges to :func:`steady_state` to round-off. The nodal error is ``O(h^order)``
(tests/test_master.py measures the order). Every Runge–Kutta method preserves linear
invariants, so ``h Σ_j B_j`` (nodes 1..N) changes only by what crosses the boundaries.

Conserved phases (a property of equation (1), not of the scheme)
-----------------------------------------------------------------
Growth moves ``ln s`` by ``t`` and halving moves it by ``−ln 2``, so ``(ln s − t) mod ln 2`` is
conserved along every lineage: the distribution of this phase is transported rigidly and never
relaxes. A steady state has a uniform phase distribution; an initial state without one tends to
a state that oscillates forever with period ln 2 (no damping). On the grid the phase classes are
the m sub-lattices ``j − n mod m`` (n = step), so the step map has the m-th roots of unity as
eigenvalues; :func:`phase_masses` gives the m sub-lattice masses. :func:`evolve` converges to
:func:`steady_state` when they are equal initially (the real colony mixes phases through its
growth-rate spread, which equation (1) leaves out).

Boundary conditions
-------------------
- Lower end ``s_min`` (one cell: clusters smaller than one cell cannot exist): nothing grows in
  from below, ``A(s_min) = 0``. Breakup of a cluster in ``[s_min, 2 s_min)`` would make halves
  below ``s_min``: ``lower="closed"`` (default) forbids it (β is set to 0 there: a cluster of
  less than two cells cannot split into halves of at least one cell); ``lower="absorbing"`` lets
  it happen and the fragments leave the system (counted in ``leak_lower``).
- Upper end ``s_max`` (the finite domain bounds cluster sizes): there are no clusters above
  ``s_max``, so no fragments come from above. A cluster that grows to ``s_max`` either splits
  into two halves of size ``s_max/2`` (``upper="break"``, default: closed) or leaves the system
  (``upper="outflow"``, counted in ``leak_upper``).
- With both ends closed, ``∫A ds`` is conserved exactly and the steady state has ``λ = 0``.
  Otherwise the solver returns the quasi-stationary state ``A(t) = e^(−λ t) A*`` (principal
  eigenvector) with its leak rate ``λ = leak_lower + leak_upper`` (per unit mass and time).
- A state that still carries a noticeable mass flux at ``s_max`` (``B(s_max)/∫B dx >
  tail_tol``) depends on ``s_max``: no normalisable steady state on this domain (e.g. a power law
  with γ2 < 2 and no cut-off). :func:`steady_state` raises :class:`NotNormalisableError`.

Is the distribution "normalized automatically" (paper)?
-------------------------------------------------------
Integrating (1) over ``[s_min, s_max]`` gives exactly::

    d/dt ∫A ds = s_min A(s_min) − s_max A(s_max)
                 − ∫_{s_min}^{2 s_min} βA ds + ∫_{s_max}^{2 s_max} βA ds

The breakup terms cancel elsewhere (halving conserves area), so the claim holds on
``(0, ∞)`` only if ``sA → 0`` at both ends and ``∫βA ds < ∞``. Per case:

- constant β (power law, A ∝ s^(γ+1)): ∫βA ds = β ∫A ds is finite iff γ2 > 2 (γ + 2 < 0); then
  the only loss is the flux through ``s → 0``: ``sA = s^(γ+2) → ∞`` as ``s → 0``: the pure power
  law is not normalisable at small sizes, the cut-off ``s_min`` (closed) is necessary and makes it
  exact. For γ2 < 2 the mass sits at large s (needs a cut-off).
- exponential closed form: ``β A → C/s`` for both ``s → 0`` (β ≈ C/s^2) and ``s → ∞`` (β grows
  like e^(s/a)), so ``∫βA ds`` diverges logarithmically at both ends. The closed form is
  stationary only with a constant mass flux ``C ln 2 · k`` (for ``A = k s e^(−s/a)``) that enters
  from infinitely large clusters and leaves to infinitely small ones: the net size-space flux
  ``J(s) = sA − ∫_s^{2s} βA du`` equals ``−C ln 2 · k`` at every ``s``. It is therefore NOT
  normalized automatically; on any finite domain it decays with leak rate
  ``λ ≈ C ln 2 / (a (a + s_min) e^(−s_min/a))`` (``lower="absorbing"``), which is the deviation of
  the numerical state from the closed form (large at small a, e.g. λ ≈ 0.077 at a = 3 and
  C = 1; see :func:`beta_exponential`).
- mixed β with a closed lower end and a cut-off: exactly conserved (λ = 0 to round-off).

Printed closed forms checked (derivations in the function docstrings)
---------------------------------------------------------------------
- stationarity condition for ``A ∝ s e^(−s/a)``: ``0 = −2 + s/a − β(s) + 4 β(2s) e^(−s/a)``
  (printed, correct);
- Eq. beta_exp: printed ``(s^2/2^n − s^3/(8^n a))``, correct ``(s^2/2^(2n−1) − s^3/(8^n a))``;
  the ``1`` is a free constant ``C`` (any ``C ≥ C_min(a) = 1.1789e-3 a^2`` gives β ≥ 0; the
  printed ``C = 1`` gives negative rates for ``a > 29.1``);
- power-law condition ``0 = −(γ+2) − β(s) + 2^(γ+2) β(2s)`` and Eq. beta_powerlaw
  ``β = (γ+2)/(2^(γ+2) − 1)``: correct as printed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.special import gamma as _gamma_fn
from scipy.special import lambertw

__all__ = [
    "NotNormalisableError",
    "beta_exponential",
    "log_beta_exponential",
    "beta_exponential_as_printed",
    "exponential_C_min",
    "beta_powerlaw",
    "gamma_powerlaw",
    "beta_mixed",
    "MixedBeta",
    "LogGrid",
    "steady_state",
    "evolve",
    "mass",
    "phase_masses",
    "expected_exponential_leak",
]

LN2 = math.log(2.0)

#: Rates above this are replaced by it (and +inf is allowed and means "instant breakup"). With
#: β h ≥ RATE_CAP h ~ 1e13 a cell empties within 1e-13 of its crossing time, so the cap changes
#: the state by < 1e-13 relative while keeping the linear systems well scaled.
RATE_CAP = 1.0e15
#: evolve() accepts (and zeroes) negative A0 values down to −NEG_TOL max(A0): the collocation
#: round-off of a steady_state in a cut-off region (its attr min_relative_A).
NEG_TOL = 1.0e-8
#: Largest admissible mass flux through s_max per unit mass, B(s_max) / ∫B dx (1/time). Above
#: it the state is dominated by the upper boundary (not normalisable on this domain).
TAIL_TOL = 1.0e-3
#: |G| of the log-periodic oscillation of Σ_n f(s/2^n) (units a^2), see beta_exponential:
#: 2 |ω Γ(2 + iω)| / ln 2 with ω = 2π/ln 2, plus a bound on the higher harmonics.
_OMEGA = 2.0 * math.pi / LN2
_G_AMPLITUDE = 2.0 * abs(_OMEGA * complex(_gamma_fn(2.0 + 1j * _OMEGA))) / LN2
_G_MIN_BOUND = _G_AMPLITUDE + 1.0e-8  # second harmonic is 4.3e-9
#: Below |γ+2| ln 2 < this, beta_powerlaw uses the Taylor series of t/(e^t − 1) (error < t^4/720).
_SERIES_T = 1.0e-4
#: Radau IIA tableaux (A, c) by number of stages; the last row of A is b (stiffly accurate).
_R6 = math.sqrt(6.0)
_RADAU = {
    1: (np.array([[1.0]]), np.array([1.0])),
    2: (np.array([[5 / 12, -1 / 12], [3 / 4, 1 / 4]]), np.array([1 / 3, 1.0])),
    3: (
        np.array([
            [(88 - 7 * _R6) / 360, (296 - 169 * _R6) / 1800, (-2 + 3 * _R6) / 225],
            [(296 + 169 * _R6) / 1800, (88 + 7 * _R6) / 360, (-2 - 3 * _R6) / 225],
            [(16 - _R6) / 36, (16 + _R6) / 36, 1 / 9],
        ]),
        np.array([(4 - _R6) / 10, (4 + _R6) / 10, 1.0]),
    ),
}
_ORDER_TO_STAGES = {1: 1, 3: 2, 5: 3}
#: Shift of the shift-invert eigen-solve: below every leak rate (leak rates are ≥ 0).
_EIG_SHIFT = -0.5

UNITS = {"s": "newborn cell areas", "A": "1/size (area fraction per unit size)",
         "p": "1/size^2 (number density, A/s)", "beta": "1/growth time", "time": "growth times"}


class NotNormalisableError(ValueError):
    """The (quasi-)stationary state is dominated by the upper boundary s_max."""


# ---------------------------------------------------------------------------------------------
# closed forms
# ---------------------------------------------------------------------------------------------
def _check_sizes(s, name: str = "s") -> np.ndarray:
    s = np.asarray(s, dtype=float)
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ValueError(f"{name} must be finite and > 0 (sizes in newborn-cell areas)")
    return s


def exponential_C_min(a: float) -> float:
    """Smallest free constant C of :func:`beta_exponential` with β(s) ≥ 0 for all s > 0.

    ``C_min(a) = a^2 · |min_y G(y)|`` with ``|min G| = 2|ω Γ(2+iω)|/ln 2 = 1.17886e-3``
    (ω = 2π/ln 2), the amplitude of the log-periodic oscillation of the series at large s (a
    bound including the higher harmonics is returned). ``C_min(30) = 1.061``: the printed
    constant ``C = 1`` gives negative rates at large s for ``a > 29.1``.
    """
    if not (np.isfinite(a) and a > 0):
        raise ValueError("a (the decay length of p(s) ∝ e^(-s/a)) must be finite and > 0")
    return float(a * a * _G_MIN_BOUND)


def _series_u(s: np.ndarray, a: float) -> np.ndarray:
    """Σ_{n≥1} f(s/2^n), f(z) = (2 z^2 − z^3/a) e^(−z/a), for s of any shape (no overflow)."""
    flat = s.ravel()
    if flat.size == 0:
        return np.zeros_like(s)
    # terms below s/2^n < a 2^-40 are < 2 a^2 2^-80 (relative 1e-24): stop there
    n_max = int(np.ceil(np.log2(max(float(flat.max()) / a, 1.0)))) + 42
    n = np.arange(1, n_max + 1, dtype=float)
    out = np.empty_like(flat)
    for i0 in range(0, flat.size, 4096):
        z = flat[i0:i0 + 4096, None] * np.exp2(-n)[None, :]
        out[i0:i0 + 4096] = ((2.0 * z * z - z * z * z / a) * np.exp(-z / a)).sum(axis=1)
    return out.reshape(s.shape)


def log_beta_exponential(s, a: float, C: float = 1.0) -> np.ndarray:
    r"""Natural log of the exponential-case rate (see :func:`beta_exponential`), overflow-free.

    ``ln β = s/a − 2 ln s + ln(C + Σ_n f(s/2^n))``; finite for any s (e.g. s = 1e4 a).
    """
    s = _check_sizes(s)
    C_min = exponential_C_min(a)
    if not np.isfinite(C):
        raise ValueError("C must be finite")
    u = C + _series_u(s, float(a))
    if np.any(u <= 0):
        raise ValueError(
            f"beta_exponential: C = {C} gives negative rates (C + series <= 0 at s = "
            f"{float(s[u <= 0].ravel()[0]):.4g}); use C >= C_min(a) = {C_min:.6g} "
            "(microdomains.master.exponential_C_min)")
    return s / a - 2.0 * np.log(s) + np.log(u)


def beta_exponential(s, a: float, C: float = 1.0, *, cap: float = RATE_CAP) -> np.ndarray:
    r"""Breakup rate whose steady state is the exponential number density ``p ∝ e^(−s/a)``.

    Correct form of paper Eq. (beta_exp)::

        β(s) = e^(s/a)/s^2 · ( C + Σ_{n≥1} (s^2/2^(2n−1) − s^3/(8^n a)) e^(−s/(2^n a)) )

    Parameters
    ----------
    s : array_like, any shape, > 0
    a : float > 0, decay length of p(s).
    C : float, free constant (the paper's ``1``), ``C ≥ exponential_C_min(a)`` for β ≥ 0.
    cap : float, returned rates are ``min(β, cap)`` (default RATE_CAP; ``np.inf`` for none,
        then values beyond the float range are ``inf`` without a warning).

    Returns
    -------
    ndarray, shape of ``s``.

    Derivation
    ----------
    Stationarity of (1) with ``A = s e^(−s/a)``: ``sA = s^2 e^(−s/a)``,
    ``(sA)' = (2s − s^2/a) e^(−s/a)``, ``2β(2s)A(2s) = 4sβ(2s)e^(−2s/a)``; dividing by
    ``s e^(−s/a)``::

        0 = −2 + s/a − β(s) + 4 β(2s) e^(−s/a)                                   (paper, correct)

    Substitute ``β = e^(s/a) u(s)/s^2``: ``4β(2s)e^(−s/a) = e^(s/a) u(2s)/s^2``, so
    ``u(s) = u(2s) + (s^3/a − 2s^2) e^(−s/a)``, i.e. ``u(s) = u(s/2) + f(s/2)`` with
    ``f(z) = (2z^2 − z^3/a) e^(−z/a)``. Iterating down to ``s/2^n → 0`` (``f(z) ~ 2z^2``, the series
    converges geometrically)::

        u(s) = C + Σ_{n≥1} f(s/2^n) = C + Σ_{n≥1} (2 s^2/4^n − s^3/(8^n a)) e^(−s/(2^n a))

    ``2s^2/4^n = s^2/2^(2n−1)``: the printed ``s^2/2^n`` agrees only for n = 1
    (:func:`beta_exponential_as_printed` fails the condition; tests/test_master.py). The
    homogeneous solution ``C e^(s/a)/s^2`` gives the free constant (a log-periodic C(log2 s)
    would also do; we take it constant). Positivity: ``Σ_n f(s/2^n) = a^2 G(s/a)``; since
    ``∫_0^∞ f(z) dz/z = 0``, G → 0 at large s up to a log-periodic oscillation of amplitude
    ``2|ω Γ(2+iω)|/ln 2 = 1.1789e-3`` (Poisson summation; Mellin transform of f is
    ``−z a^(z+2) Γ(z+2)``), so β ≥ 0 everywhere iff ``C ≥ 1.1789e-3 a^2`` (the global minimum of
    G is this asymptotic one). At small s, β ≈ C/s^2 (very fast breakup of small clusters).

    Deviation of the numerical state
    --------------------------------
    ``β A → C k/s`` at both ends (``A = k s e^(−s/a)``): the closed form is stationary only with
    a mass flux ``C ln 2 k`` entering from infinitely large clusters (``J(s) = sA − ∫_s^{2s}βA =
    −C ln 2 k`` for all s). A finite domain has no clusters above ``s_max``, so the numerical
    state (``lower="absorbing"``) is quasi-stationary with leak rate
    ``λ ≈ C ln 2 / (a (a + s_min) e^(−s_min/a))`` (:func:`expected_exponential_leak`), and it
    equals the closed form once the missing inflow ``2β(2s)A(2s)`` from ``(s_max, 2 s_max]`` is
    supplied as a source (both pinned in tests/test_master.py). The relative deviation of the
    decay length is O(λ): small for a ≫ √C, ≈ 8 % at a = 3.
    """
    lb = log_beta_exponential(s, a, C)
    if not cap > 0:
        raise ValueError("cap must be > 0 (use np.inf for no cap)")
    log_cap = math.log(cap) if np.isfinite(cap) else np.inf
    lb = np.minimum(lb, min(log_cap, 709.0))
    out = np.exp(lb)
    if np.isinf(cap):
        out = np.where(log_beta_exponential(s, a, C) > 709.0, np.inf, out)
    return out


def beta_exponential_as_printed(s, a: float) -> np.ndarray:
    """Paper Eq. (beta_exp) exactly as printed (``s^2/2^n``): WRONG for n ≥ 2, kept as record.

    It does not satisfy the paper's own stationarity condition (tests/test_master.py,
    ``test_eq_beta_exp_printed_fails_condition``). Evaluated without overflow for s < 700 a.
    """
    s = _check_sizes(s)
    n = np.arange(1, 200, dtype=float)
    z = s[..., None] * np.exp2(-n)
    terms = (s[..., None] ** 2 * np.exp2(-n) - s[..., None] ** 3 / (8.0 ** n * a)) * np.exp(-z / a)
    return np.exp(s / a) / s**2 * (1.0 + terms.sum(axis=-1))


def expected_exponential_leak(a: float, C: float, s_min: float) -> float:
    """Leak rate of the exponential closed form on ``[s_min, ∞)`` (mass flux / mass).

    ``C ln 2 k / ∫_{s_min}^∞ k s e^(−s/a) ds = C ln 2 / (a (a + s_min) e^(−s_min/a))``: the flux
    the closed form needs from s = ∞, which a finite domain cannot supply.
    """
    return float(C * LN2 / (a * (a + s_min) * math.exp(-s_min / a)))


def beta_powerlaw(gamma):
    r"""Constant breakup rate with steady state ``p ∝ s^γ`` (paper Eq. beta_powerlaw).

    ``β = (γ+2)/(2^(γ+2) − 1)``, vectorised; at γ = −2 the removable 0/0 is resolved
    (``β = 1/ln 2``), smoothly: with ``t = (γ+2) ln 2``, ``β = (1/ln 2) · t/(e^t − 1)`` and for
    ``|t| < 1e-4`` the series ``1 − t/2 + t^2/12``.

    Derivation (printed condition and formula are correct): with ``A = s^(γ+1)``,
    ``(sA)' = (γ+2) s^(γ+1)`` and ``2β(2s)A(2s) = 2^(γ+2) β(2s) s^(γ+1)``, so
    ``0 = −(γ+2) − β(s) + 2^(γ+2) β(2s)``; a constant β solves it iff ``β (2^(γ+2) − 1) = γ+2``.
    β > 0 for all real γ and decreases with γ (steeper laws need faster breakup).
    """
    g = np.asarray(gamma, dtype=float)
    if not np.all(np.isfinite(g)):
        raise ValueError("gamma must be finite")
    t = (g + 2.0) * LN2
    small = np.abs(t) < _SERIES_T
    t_safe = np.where(small, 1.0, t)
    direct = t_safe / np.expm1(np.minimum(t_safe, 700))
    ratio = np.where(small, 1.0 - t / 2.0 + t * t / 12.0, direct)
    out = ratio / LN2
    return float(out) if out.ndim == 0 else out


def gamma_powerlaw(beta):
    r"""Inverse of :func:`beta_powerlaw`: the exponent γ of ``p ∝ s^γ`` for a constant rate β > 0.

    Non-trivial real root x = γ + 2 of ``β (2^x − 1) = x`` (x = 0 is the other root: the
    constant-flux solution A ∝ 1/s). With ``y = −(x + β) ln 2``: ``y e^y = −β ln 2 e^(−β ln 2)``,
    so ``y = W_k(·)`` on the Lambert-W branch that does not return the trivial ``y = −β ln 2``:
    k = −1 for β ln 2 < 1, k = 0 for β ln 2 > 1; x = 0 (γ = −2) at β = 1/ln 2.
    """
    b = np.asarray(beta, dtype=float)
    if not np.all(np.isfinite(b)) or np.any(b <= 0):
        raise ValueError("beta must be finite and > 0")
    q = b * LN2
    arg = -q * np.exp(-q)
    y = np.where(q < 1.0, lambertw(arg, -1).real, lambertw(arg, 0).real)
    t = (-y / LN2 - b) * LN2  # t = (γ+2) ln 2; W is ill-conditioned near q = 1, so polish:
    # Newton on the monotone, well-conditioned φ(t) = t/(e^t − 1) = q (φ' ≈ −1/2 at t = 0)
    t = np.where(np.abs(1.0 - q) < 1e-3, 2.0 * (1.0 - q) * (1.0 + (1.0 - q) / 3.0), t)
    for _ in range(4):
        small = np.abs(t) < _SERIES_T
        ts = np.where(small, 1.0, np.minimum(t, 700.0))
        em1 = np.expm1(ts)
        phi = np.where(small, 1.0 - t / 2.0 + t * t / 12.0, ts / em1)
        dphi = np.where(small, -0.5 + t / 6.0, (em1 - ts * (em1 + 1.0)) / (em1 * em1))
        t = t - (phi - q) / dphi
    out = t / LN2 - 2.0
    return float(out) if out.ndim == 0 else out


# ---------------------------------------------------------------------------------------------
# mixed rate from a declarative spec (paper Fig. 6C)
# ---------------------------------------------------------------------------------------------
def _smoothstep(t: np.ndarray) -> np.ndarray:
    """C-infinity step: 0 for t ≤ 0, 1 for t ≥ 1, e^(-1/t)/(e^(-1/t)+e^(-1/(1-t))) between."""
    t = np.clip(t, 0.0, 1.0)
    with np.errstate(divide="ignore", over="ignore"):
        f0 = np.where(t > 0, np.exp(-1.0 / np.where(t > 0, t, 1.0)), 0.0)
        f1 = np.where(t < 1, np.exp(-1.0 / np.where(t < 1, 1.0 - t, 1.0)), 0.0)
    return f0 / (f0 + f1)


@dataclass(frozen=True)
class MixedBeta:
    """Piecewise rate blended smoothly in log β over ``blend`` doublings around each boundary.

    Built by :func:`beta_mixed`. Call it with sizes (array, any shape) to get rates (capped at
    RATE_CAP); :meth:`log` gives ln β. ``regimes`` is the validated list of regime dicts,
    ``expected`` the list of ``(s_lo, s_hi, gamma)`` for the power-law regimes (paper Eq.
    beta_powerlaw), for Fig. 6C.
    """

    regimes: tuple
    blend: float
    expected: tuple = field(default=())
    description: str = ""

    def _log_regime(self, i: int, s: np.ndarray) -> np.ndarray:
        r = self.regimes[i]
        kind = r["kind"]
        if kind == "exponential":
            return log_beta_exponential(s, r["a"], r["C"])
        if kind == "powerlaw":
            return np.full_like(s, math.log(r["rate"]))
        if kind == "constant":
            return np.full_like(s, math.log(r["rate"]))
        # cutoff: ln β = ln β_prev(s_from) + (s − s_from)/scale for s > s_from
        s0 = np.array([r["from"]])
        base = float(self._log_regime(i - 1, s0)[0])
        return base + np.maximum(s - r["from"], 0.0) / r["scale"]

    def log(self, s) -> np.ndarray:
        s = _check_sizes(s)
        x = np.log2(s)
        out = np.zeros_like(s)
        n = len(self.regimes)
        for i in range(n):
            lo = (np.ones_like(x) if i == 0 else
                  _smoothstep((x - math.log2(self.regimes[i]["from"])) / self.blend + 0.5))
            hi = (np.zeros_like(x) if i == n - 1 else
                  _smoothstep((x - math.log2(self.regimes[i + 1]["from"])) / self.blend + 0.5))
            w = lo - hi
            sel = w > 0
            if np.any(sel):
                out[sel] += w[sel] * self._log_regime(i, s[sel])
        return out

    def __call__(self, s) -> np.ndarray:
        return np.exp(np.minimum(self.log(s), math.log(RATE_CAP)))


_REGIME_KEYS = {
    "exponential": {"a": None, "C": 1.0},
    "powerlaw": {"gamma2": None},
    "constant": {"rate": None},
    "cutoff": {"scale": None},
}


def beta_mixed(spec: Mapping) -> MixedBeta:
    """Hand-crafted rate of paper Fig. 6C from a declarative spec (the ``beta`` of a config case).

    Parameters
    ----------
    spec : mapping
        ``{"blend": 0.5, "regimes": [ {...}, ... ]}``: regimes in increasing size; every regime
        but the first has ``from`` (size where it takes over; the transition is a C-infinity
        blend of ln β over ``blend`` doublings centred there). Kinds:

        - ``{kind: exponential, a, C=1.0}``: :func:`beta_exponential` (only sensible first);
        - ``{kind: powerlaw, gamma2}``: constant rate ``beta_powerlaw(-gamma2)``, expected
          ``p ∝ s^(−gamma2)``;
        - ``{kind: constant, rate}``: constant rate, expected exponent ``gamma_powerlaw(rate)``;
        - ``{kind: cutoff, scale}`` (last): ln β grows by ``(s − from)/scale`` from its value at
          ``from`` (a large-size cut-off that keeps the mass inside s_max).

    Returns
    -------
    MixedBeta (callable s -> β).
    """
    if not isinstance(spec, Mapping):
        raise ValueError("beta_mixed: spec must be a mapping with keys 'regimes' and 'blend'")
    unknown = set(spec) - {"regimes", "blend", "kind"}
    if unknown:
        raise ValueError(f"beta_mixed: unknown keys {sorted(unknown)}; allowed: regimes, blend")
    blend = float(spec.get("blend", 0.5))
    if not (np.isfinite(blend) and blend > 0):
        raise ValueError("beta_mixed: blend (transition width in doublings) must be > 0")
    raw = spec.get("regimes")
    if not isinstance(raw, Sequence) or isinstance(raw, str) or len(raw) == 0:
        raise ValueError("beta_mixed: 'regimes' must be a non-empty list of regime mappings")
    regimes = []
    prev_from = 0.0
    for i, r in enumerate(raw):
        if not isinstance(r, Mapping) or r.get("kind") not in _REGIME_KEYS:
            raise ValueError(f"beta_mixed: regime {i} needs kind in {sorted(_REGIME_KEYS)}")
        kind = r["kind"]
        allowed = set(_REGIME_KEYS[kind]) | {"kind", "from"}
        bad = set(r) - allowed
        if bad:
            raise ValueError(f"beta_mixed: regime {i} ({kind}) has unknown keys {sorted(bad)}; "
                             f"allowed: {sorted(allowed)}")
        d = {"kind": kind}
        for key, default in _REGIME_KEYS[kind].items():
            if key not in r and default is None:
                raise ValueError(f"beta_mixed: regime {i} ({kind}) needs '{key}'")
            d[key] = float(r.get(key, default))
        if i == 0:
            if "from" in r:
                raise ValueError("beta_mixed: the first regime starts at s_min: drop its 'from'")
        else:
            if "from" not in r:
                raise ValueError(f"beta_mixed: regime {i} ({kind}) needs 'from' (a size > 0)")
            d["from"] = float(r["from"])
            if not d["from"] > prev_from:
                raise ValueError("beta_mixed: 'from' sizes must be > 0 and increasing")
            if i > 1 and math.log2(d["from"] / prev_from) < blend:
                raise ValueError(f"beta_mixed: regimes {i - 1} and {i} are closer than blend = "
                                 f"{blend} doublings; separate them or reduce blend")
            prev_from = d["from"]
        if kind == "exponential":
            exponential_C_min(d["a"])
            if d["C"] < exponential_C_min(d["a"]):
                raise ValueError(f"beta_mixed: regime {i}: C = {d['C']} < C_min(a) = "
                                 f"{exponential_C_min(d['a']):.4g} gives negative rates")
        if kind == "powerlaw":
            if not np.isfinite(d["gamma2"]):
                raise ValueError(f"beta_mixed: regime {i}: gamma2 must be finite")
            d["rate"] = float(beta_powerlaw(-d["gamma2"]))
        if kind == "constant" and not (np.isfinite(d["rate"]) and d["rate"] > 0):
            raise ValueError(f"beta_mixed: regime {i}: rate must be finite and > 0")
        if kind == "cutoff":
            if i == 0 or i != len(raw) - 1:
                raise ValueError("beta_mixed: the cutoff regime must be the last, after another")
            if not (np.isfinite(d["scale"]) and d["scale"] > 0):
                raise ValueError(f"beta_mixed: regime {i}: cutoff scale must be > 0")
        regimes.append(d)
    expected = []
    for i, d in enumerate(regimes):
        if d["kind"] in ("powerlaw", "constant"):
            lo = d.get("from", 0.0)
            hi = regimes[i + 1]["from"] if i + 1 < len(regimes) else math.inf
            expected.append((lo, hi, float(gamma_powerlaw(d["rate"]))))
    desc = "mixed: " + "; ".join(
        ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in d.items())
        for d in regimes) + f"; blend={blend:g} doublings (smooth in ln beta)"
    return MixedBeta(tuple(regimes), blend, tuple(expected), desc)


# ---------------------------------------------------------------------------------------------
# grid and discrete operator
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LogGrid:
    """Log grid with ``m`` cells per doubling: nodes ``s_j = s_min 2^(j/m)``, j = 0..N.

    ``s_max`` is rounded up to a whole number of cells. ``stage_s`` (N, stages) are the Radau
    stage points of step j: ``s_j 2^(c_k/m)``.
    """

    s_min: float
    s_max: float
    m: int
    order: int

    @classmethod
    def build(cls, s_min, s_max, cells_per_doubling, order) -> LogGrid:
        for name, v in (("s_min", s_min), ("s_max", s_max)):
            if not (isinstance(v, int | float | np.floating | np.integer) and np.isfinite(v)
                    and v > 0):
                raise ValueError(f"{name} must be a finite size > 0 (newborn-cell areas)")
        if not s_max > s_min:
            raise ValueError(f"s_min = {s_min} must be < s_max = {s_max}")
        if s_max < 4 * s_min:
            raise ValueError("s_max must be >= 4 s_min (at least two doublings) so that "
                             "breakup couples the grid; enlarge s_max")
        if isinstance(cells_per_doubling, bool) or not isinstance(
                cells_per_doubling, int | np.integer) or cells_per_doubling < 1:
            raise ValueError("cells_per_doubling must be a whole number >= 1 (so that the 2s "
                             "source is an exact shift)")
        if order not in _ORDER_TO_STAGES:
            raise ValueError(f"order must be one of {sorted(_ORDER_TO_STAGES)} (Radau IIA)")
        m = int(cells_per_doubling)
        n = int(math.ceil(m * math.log2(s_max / s_min) - 1e-9))
        return cls(float(s_min), float(s_min) * 2.0 ** (n / m), m, int(order))

    @property
    def h(self) -> float:
        return LN2 / self.m

    @property
    def n_steps(self) -> int:
        return int(round(self.m * math.log2(self.s_max / self.s_min)))

    @property
    def stages(self) -> int:
        return _ORDER_TO_STAGES[self.order]

    @property
    def nodes(self) -> np.ndarray:
        return self.s_min * np.exp2(np.arange(self.n_steps + 1) / self.m)

    @property
    def stage_s(self) -> np.ndarray:
        c = _RADAU[self.stages][1]
        j = np.arange(self.n_steps)[:, None]
        return self.s_min * np.exp2((j + c[None, :]) / self.m)


def _rates(beta, s: np.ndarray) -> np.ndarray:
    """Evaluate and validate β at the sizes s (any shape); +inf and huge values -> RATE_CAP."""
    if callable(beta):
        with np.errstate(over="ignore"):
            b = np.asarray(beta(s), dtype=float)
        if b.shape != s.shape:
            b = np.broadcast_to(b, s.shape).astype(float)
    else:
        b = np.full(s.shape, float(beta))
    if np.any(np.isnan(b)):
        raise ValueError(f"beta returned NaN (first at s = {float(s[np.isnan(b)][0]):.6g}); "
                         "fix the rate function")
    if np.any(b < 0):
        raise ValueError(f"beta returned a negative rate (first at s = {float(s[b < 0][0]):.6g}"
                         f", {float(b[b < 0][0]):.3g}); rates must be >= 0")
    return np.minimum(b, RATE_CAP)


def _operator(grid: LogGrid, b: np.ndarray, lower: str, upper: str, with_prev: bool):
    """Sparse collocation matrix K (n, n), n = N·stages, unknowns Y[j, k] at index j*st + k.

    Row (j, k): ``Y_jk + h Σ_l a_kl (β_jl Y_jl − β_(j+m)l Y_(j+m)l) [− B_j]`` where ``B_j`` is the
    last stage of step j−1 (``with_prev``) plus, for ``upper="break"``, the top node at step
    ``N − m``. Also returns R = h (I ⊗ A) so that the quasi-stationary problem is
    ``K y = λ R y`` (growth rate −λ enters as ``+λ Y`` in the right-hand side of the ODE).
    """
    A = _RADAU[grid.stages][0]
    st, m, N, h = grid.stages, grid.m, grid.n_steps, grid.h
    b = b.copy()
    if lower == "closed":
        b[:m] = 0.0  # steps with stage points in (s_min, 2 s_min]: halves would be < s_min
    idx = np.arange(N * st).reshape(N, st)
    rows, cols, vals = [idx.ravel()], [idx.ravel()], [np.ones(N * st)]
    for k in range(st):
        for ll in range(st):
            rows.append(idx[:, k])
            cols.append(idx[:, ll])
            vals.append(h * A[k, ll] * b[:, ll])
            if N > m:
                rows.append(idx[:N - m, k])
                cols.append(idx[m:, ll])
                vals.append(-h * A[k, ll] * b[m:, ll])
    if with_prev:
        rows.append(idx[1:].ravel())
        cols.append(np.repeat(idx[:-1, -1], st))
        vals.append(-np.ones((N - 1) * st))
        if upper == "break":
            rows.append(idx[N - m])
            cols.append(np.full(st, idx[N - 1, -1]))
            vals.append(-np.ones(st))
    K = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(N * st, N * st))
    R = sp.kron(sp.identity(N, format="csc"), sp.csc_matrix(h * A), format="csc")
    return K, R, b


def _check_bc(lower: str, upper: str) -> None:
    if lower not in ("closed", "absorbing"):
        raise ValueError(f"lower = {lower!r}: use 'closed' or 'absorbing'")
    if upper not in ("break", "outflow"):
        raise ValueError(f"upper = {upper!r}: use 'break' or 'outflow'")


def _describe(beta, beta_description: str | None) -> str:
    if beta_description:
        return beta_description
    if not callable(beta):
        return f"constant {float(beta):g}"
    return getattr(beta, "description", "") or getattr(beta, "__name__", repr(beta))


def _dataset(grid: LogGrid, B: np.ndarray, b_nodes: np.ndarray, attrs: dict, time=None):
    import xarray as xr

    from .provenance import code_version

    s = grid.nodes
    A = B / s
    p = A / s
    dims = ("time", "s") if time is not None else ("s",)
    coords = {"s": ("s", s, {"units": UNITS["s"], "long_name": "cluster size",
                             "grid": f"s_min 2^(j/{grid.m}), j = 0..{grid.n_steps}"})}
    if time is not None:
        coords["time"] = ("time", np.asarray(time), {"units": UNITS["time"]})
    ds = xr.Dataset(
        {
            "A": (dims, A, {"units": UNITS["A"], "long_name": "area fraction density A(s)",
                            "normalisation": "h sum_j s_j A_j = integral A ds (nodes 1..N)"}),
            "p": (dims, p, {"units": UNITS["p"], "long_name": "number density p(s) = A(s)/s"}),
            "beta": (("s",), b_nodes, {"units": UNITS["beta"],
                                      "long_name": "breakup rate into equal halves beta(s)",
                                      "description": attrs.get("beta_description", "")}),
        },
        coords=coords,
    )
    base = {"equation": "dA/dt + d(s A)/ds = -beta(s) A(s) + 2 beta(2s) A(2s)",
            "reference": "Isensee & Bittihn, Sec. 'A master equation for microdomains'",
            "method": f"Radau IIA order {grid.order} along characteristics in x = ln s",
            "s_min": grid.s_min, "s_max": grid.s_max, "cells_per_doubling": grid.m,
            "order": grid.order, "code_version": code_version()}
    base.update(attrs)
    ds.attrs.update(base)
    return ds


def phase_masses(ds) -> np.ndarray:
    """Masses ``h Σ_{j ≡ r (mod m)} s_j A_j`` of the m phase classes (sub-lattices), shape
    (..., m); in :func:`evolve` they rotate by one class per step and are otherwise conserved
    in a closed setting (module docstring, "Conserved phases")."""
    m = int(ds.attrs["cells_per_doubling"])
    h = LN2 / m
    B = ds["A"].values * ds["s"].values
    B = B.copy()
    B[..., 0] = 0.0
    out = np.zeros(B.shape[:-1] + (m,))
    for r in range(m):
        out[..., r] = h * B[..., r::m].sum(axis=-1)
    return out


def mass(ds) -> np.ndarray:
    """``∫A ds`` as the scheme conserves it: ``h Σ_{j≥1} s_j A_j`` (the nodal sum in x = ln s)."""
    h = LN2 / int(ds.attrs["cells_per_doubling"])
    B = ds["A"].values * ds["s"].values
    return h * B[..., 1:].sum(axis=-1)


# ---------------------------------------------------------------------------------------------
# solvers
# ---------------------------------------------------------------------------------------------
def steady_state(beta, s_min: float, s_max: float, *, cells_per_doubling: int = 16,
                 order: int = 3, lower: str = "closed", upper: str = "break",
                 tail_tol: float = TAIL_TOL, source: Callable | None = None,
                 beta_description: str | None = None):
    r"""Stationary (or quasi-stationary) solution of equation (1) on ``[s_min, s_max]``.

    Solves the collocation system of the one-step map (module docstring) for the principal
    eigenpair ``L A = −λ A`` (shift-invert, the eigenvalue nearest 0 from below is the slowest
    decay); ``λ = 0`` when both ends are closed. With ``source`` (a callable ``q(s)``, area
    fraction per unit size and time, e.g. the fragments of clusters above s_max) it instead
    solves ``L A + q = 0`` (needs a leak, else no steady state exists).

    Parameters
    ----------
    beta : callable (array of sizes -> rates >= 0) or float
    s_min, s_max : floats, 0 < s_min, 4 s_min <= s_max (s_max is rounded up to a whole cell).
    cells_per_doubling : int >= 1, m (h = ln 2 / m).
    order : 1, 3 or 5 (Radau IIA with 1, 2, 3 stages).
    lower : "closed" | "absorbing";  upper : "break" | "outflow" (see module docstring).
    tail_tol : largest admissible ``B(s_max)/∫B dx`` (rate of mass reaching s_max); larger
        raises NotNormalisableError (``np.inf`` accepts any state).
    beta_description : text stored in the output (default: the rate's ``description``).

    Returns
    -------
    xarray.Dataset with coordinate s (N+1,), A, p, beta (N+1,) and attrs leak_rate (λ, 1/time),
    leak_lower, leak_upper (per unit mass), mass_balance_residual (|λ M − losses|/M from
    the exact discrete balance, 1/time), tail_flux (B(s_max)/M), min_relative_A (most negative
    A/max A: round-off of the collocation in cut-off regions), plus the grid and BC.

    Raises
    ------
    ValueError for bad input; NotNormalisableError when the state is dominated by s_max.
    """
    _check_bc(lower, upper)
    grid = LogGrid.build(s_min, s_max, cells_per_doubling, order)
    if not tail_tol > 0:
        raise ValueError("tail_tol must be > 0 (np.inf disables the check)")
    b = _rates(beta, grid.stage_s)
    K, R, b_used = _operator(grid, b, lower, upper, with_prev=True)
    N, st = grid.n_steps, grid.stages
    if source is None:
        lu = spla.splu((K - _EIG_SHIFT * R).tocsc())
        op = spla.LinearOperator(K.shape, matvec=lambda v: lu.solve(R @ v), dtype=float)
        v0 = np.ones(K.shape[0])
        w, vec = spla.eigs(op, k=1, which="LM", v0=v0, tol=1e-14, maxiter=5000)
        lam = float(_EIG_SHIFT + 1.0 / w[0].real)
        y = vec[:, 0].real
        y = y / y.sum()
    else:
        q = _rates(source, grid.stage_s)  # same validation: finite and >= 0
        rhs = R @ (q * grid.stage_s).ravel()  # source in B units: s q(s)
        y = spla.spsolve(K.tocsc(), rhs)
        lam = float("nan")
    Y = y.reshape(N, st)
    B = np.concatenate([[0.0], Y[:, -1]])
    h = grid.h
    bq = _RADAU[st][0][-1]  # Radau weights
    M_b = h * float((Y * bq).sum())
    lost_lower = h * float((b_used[:grid.m] * Y[:grid.m] * bq).sum()) if lower == "absorbing" \
        else 0.0
    lost_upper = float(B[-1]) if upper == "outflow" else 0.0
    M = h * float(B[1:].sum())
    if not M > 0:
        raise NotNormalisableError("steady_state: the solution has no positive mass; check beta")
    scale = 1.0 / M
    B *= scale
    tail = float(B[-1]) / (M * scale)
    # exact discrete balance λ M_b = losses (module docstring), as a rate per unit mass
    resid = abs(lam * M_b - lost_lower - lost_upper) / M_b if source is None else float("nan")
    if tail > tail_tol:
        raise NotNormalisableError(
            f"steady_state: mass reaches s_max = {grid.s_max:.4g} at rate {tail:.3g} per unit "
            f"mass (> tail_tol = {tail_tol:g}): the state is set by the upper boundary, not by "
            "beta (no normalisable steady state on this domain, e.g. a power law with "
            "gamma2 <= 2 and no cut-off). Add a large-size cut-off to beta or enlarge s_max "
            "(tail_tol=np.inf accepts it).")
    b_nodes = _rates(beta, grid.nodes)
    if lower == "closed":
        b_nodes = np.where(grid.nodes < 2 * grid.s_min * (1 - 1e-12), 0.0, b_nodes)
    attrs = {
        "beta_description": _describe(beta, beta_description),
        "lower": lower, "upper": upper,
        "leak_rate": lam,
        "leak_lower": lost_lower / M_b if source is None else float("nan"),
        "leak_upper": lost_upper / M_b if source is None else float("nan"),
        "mass_balance_residual": resid,
        "tail_flux": tail,
        "min_relative_A": float(min(0.0, (B[1:] / grid.nodes[1:]).min()
                                    / (B[1:] / grid.nodes[1:]).max())),
        "state": "stationary" if source is not None or abs(lam) < 1e-12 else "quasi-stationary",
    }
    if source is not None:
        attrs["source"] = _describe(source, None)
        attrs["normalisation_factor"] = scale
    return _dataset(grid, B, b_nodes, attrs)


def evolve(A0, beta, t_end: float, *, s_min: float | None = None, s_max: float | None = None,
           cells_per_doubling: int = 16, order: int = 3, lower: str = "closed",
           upper: str = "break", n_out: int = 51, progress: bool = False,
           beta_description: str | None = None):
    r"""Time evolution of equation (1) from ``A0`` to ``t_end``.

    One step advances time by ``h = ln 2 / m`` and the characteristics by exactly one node
    (module docstring), so output times are multiples of h (``t_end`` is rounded up to one).
    ``∫A ds`` (as :func:`mass`) is conserved to round-off except for what crosses the
    boundaries (``lost_lower``, ``lost_upper``, cumulative).

    Parameters
    ----------
    A0 : callable (sizes -> A, >= 0), or an xarray Dataset/DataArray with coordinate s on a
        grid of this module (e.g. a :func:`steady_state` result; its grid is reused).
    beta : callable or float, as in :func:`steady_state`.
    t_end : float > 0 (growth times).
    s_min, s_max, cells_per_doubling, order : grid (required for a callable A0).
    lower, upper : boundary conditions (module docstring).
    n_out : number of stored times (including 0 and t_end), >= 2.
    progress : tqdm progress bar on stderr.

    Returns
    -------
    xarray.Dataset with dims (time, s): A, p; beta (s,); mass, lost_lower, lost_upper (time,).
    """
    _check_bc(lower, upper)
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError("t_end must be finite and > 0 (growth times)")
    if isinstance(n_out, bool) or not isinstance(n_out, int | np.integer) or n_out < 2:
        raise ValueError("n_out must be an integer >= 2")
    if callable(A0) and not hasattr(A0, "dims"):
        if s_min is None or s_max is None:
            raise ValueError("evolve: a callable A0 needs s_min and s_max")
        grid = LogGrid.build(s_min, s_max, cells_per_doubling, order)
        a0 = np.asarray(A0(grid.nodes), dtype=float)
    else:
        da = A0["A"] if hasattr(A0, "data_vars") else A0
        if "s" not in getattr(da, "coords", {}):
            raise ValueError("evolve: A0 must be a callable or an xarray object with coord s")
        s = da["s"].values
        m = int(da.attrs.get("cells_per_doubling", 0) or
                (A0.attrs.get("cells_per_doubling", 0) if hasattr(A0, "attrs") else 0))
        if m < 1:
            m = int(round(LN2 / math.log(s[1] / s[0])))
        grid = LogGrid.build(float(s[0]), float(s[-1]), m, order)
        if grid.n_steps + 1 != s.size or not np.allclose(grid.nodes, s, rtol=1e-10):
            raise ValueError("evolve: A0's s coordinate is not a log grid s_min 2^(j/m)")
        a0 = np.asarray(da.values, dtype=float)
        if a0.ndim != 1:
            raise ValueError("evolve: A0 must be one-dimensional in s (select one time/case)")
    if a0.shape == grid.nodes.shape and np.all(np.isfinite(a0)):
        a0 = np.where(a0 < 0, np.where(a0 >= -NEG_TOL * a0.max(), 0.0, a0), a0)
    if a0.shape != grid.nodes.shape or not np.all(np.isfinite(a0)) or np.any(a0 < 0):
        raise ValueError("evolve: A0 must give finite values >= 0 at every grid node")
    N, st, m, h = grid.n_steps, grid.stages, grid.m, grid.h
    b = _rates(beta, grid.stage_s)
    K, _, b_used = _operator(grid, b, lower, upper, with_prev=False)
    lu = spla.splu(K.tocsc())
    bq = _RADAU[st][0][-1]
    B = a0 * grid.nodes
    B[0] = 0.0  # nothing grows in from below s_min
    n_steps = int(math.ceil(t_end / h - 1e-9))
    save = np.unique(np.round(np.linspace(0, n_steps, n_out)).astype(int))
    out = np.empty((save.size, N + 1))
    masses = np.empty(save.size)
    lost_lo = np.empty(save.size)
    lost_up = np.empty(save.size)
    cum_lo = cum_up = 0.0
    k_save = 0
    rhs = np.empty((N, st))
    iterator = range(n_steps + 1)
    if progress:
        from tqdm import tqdm
        iterator = tqdm(iterator, desc="evolve", file=None, mininterval=1.0)
    for n in iterator:
        if k_save < save.size and n == save[k_save]:
            out[k_save] = B
            masses[k_save] = h * B[1:].sum()
            lost_lo[k_save], lost_up[k_save] = cum_lo, cum_up
            k_save += 1
        if n == n_steps:
            break
        rhs[:] = B[:N, None]
        if upper == "break":
            rhs[N - m] += B[N]
        else:
            cum_up += h * B[N]
        Y = lu.solve(rhs.ravel()).reshape(N, st)
        if lower == "absorbing":
            cum_lo += h * h * float((b_used[:m] * Y[:m] * bq).sum())
        B = np.concatenate([[0.0], Y[:, -1]])
    time = save * h
    b_nodes = _rates(beta, grid.nodes)
    if lower == "closed":
        b_nodes = np.where(grid.nodes < 2 * grid.s_min * (1 - 1e-12), 0.0, b_nodes)
    ds = _dataset(grid, out, b_nodes, {"beta_description": _describe(beta, beta_description),
                                      "lower": lower, "upper": upper, "dt": h}, time=time)
    ds["mass"] = ("time", masses, {"units": "1", "long_name": "h sum_j s_j A_j (conserved)"})
    ds["lost_lower"] = ("time", lost_lo, {"long_name": "cumulative fragments lost below s_min"})
    ds["lost_upper"] = ("time", lost_up, {"long_name": "cumulative outflow through s_max"})
    return ds


# ---------------------------------------------------------------------------------------------
# the cases of Fig. 6 from the ``master:`` config section
# ---------------------------------------------------------------------------------------------
#: Defaults of the ``master:`` config section (config/schema.yaml describes every key).
DEFAULT_CONFIG: dict = {
    "grid": {"s_min": 1.0, "s_max": 1.0e6, "cells_per_doubling": 16, "order": 3},
    "tail_tol": TAIL_TOL,
    "cases": {
        "exp_a3": {"beta": {"kind": "exponential", "a": 3.0, "C": 1.0}, "lower": "absorbing"},
        "exp_a10": {"beta": {"kind": "exponential", "a": 10.0, "C": 1.0}, "lower": "absorbing"},
        "exp_a30": {"beta": {"kind": "exponential", "a": 30.0, "C": 2.0}, "lower": "absorbing"},
        "pow_g2.5": {"beta": {"kind": "powerlaw", "gamma2": 2.5}},
        "pow_g3": {"beta": {"kind": "powerlaw", "gamma2": 3.0}},
        "pow_g4": {"beta": {"kind": "powerlaw", "gamma2": 4.0}},
        "mixed": {"beta": {"kind": "mixed", "blend": 0.5, "regimes": [
            {"kind": "exponential", "a": 5.0, "C": 1.0},
            {"kind": "powerlaw", "gamma2": 3.0, "from": 30.0},
            {"kind": "powerlaw", "gamma2": 1.5, "from": 1.0e3},
            {"kind": "cutoff", "from": 3.0e4, "scale": 1.0e4}]}},
    },
}
_CASE_KEYS = {"beta", "lower", "upper"}


def _rate_from_spec(spec: Mapping, where: str):
    """(callable β, description, expected [(s_lo, s_hi, γ)], decay length a or nan)."""
    if not isinstance(spec, Mapping) or "kind" not in spec:
        raise ValueError(f"{where}: beta must be a mapping with 'kind' "
                         "(exponential | powerlaw | constant | mixed)")
    kind = spec["kind"]
    allowed = {"exponential": {"a", "C"}, "powerlaw": {"gamma2"}, "constant": {"rate"},
               "mixed": {"regimes", "blend"}}
    if kind not in allowed:
        raise ValueError(f"{where}: unknown beta kind {kind!r}; use one of {sorted(allowed)}")
    bad = set(spec) - allowed[kind] - {"kind"}
    if bad:
        raise ValueError(f"{where}: unknown keys {sorted(bad)} for kind {kind}; "
                         f"allowed: {sorted(allowed[kind])}")
    if kind == "mixed":
        mb = beta_mixed(spec)
        return mb, mb.description, list(mb.expected), float("nan")
    if kind == "exponential":
        if "a" not in spec:
            raise ValueError(f"{where}: exponential beta needs 'a'")
        a, C = float(spec["a"]), float(spec.get("C", 1.0))
        if C < exponential_C_min(a):
            raise ValueError(f"{where}: C = {C} < C_min(a) = {exponential_C_min(a):.4g} gives "
                             "negative rates; raise C")
        return (lambda s: beta_exponential(s, a, C),
                f"exponential closed form (corrected Eq. beta_exp), a={a:g}, C={C:g}", [], a)
    if kind == "powerlaw":
        if "gamma2" not in spec:
            raise ValueError(f"{where}: powerlaw beta needs 'gamma2'")
        g2 = float(spec["gamma2"])
        rate = float(beta_powerlaw(-g2))
        return rate, f"constant {rate:.10g} = beta_powerlaw(gamma=-{g2:g})", \
            [(0.0, math.inf, -g2)], float("nan")
    if "rate" not in spec:
        raise ValueError(f"{where}: constant beta needs 'rate'")
    rate = float(spec["rate"])
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"{where}: rate must be finite and > 0")
    return rate, f"constant {rate:g}", [(0.0, math.inf, float(gamma_powerlaw(rate)))], \
        float("nan")


def solve_cases(config: Mapping | None = None, *, progress: bool = False):
    """Steady states of all cases of the ``master:`` config section, as one Dataset (Fig. 6).

    Parameters
    ----------
    config : the ``master:`` mapping (missing keys take DEFAULT_CONFIG; ``cases`` replaces the
        default cases entirely when given).

    Returns
    -------
    xarray.Dataset with dims (case, s) for A, p, beta; (case,) for kind, lower, upper,
    leak_rate, leak_lower, leak_upper, tail_flux, mass_balance_residual, decay_length;
    (case, regime) for expected_gamma, regime_s_lo, regime_s_hi (NaN-padded; the exponents of
    p ∝ s^γ expected from Eq. beta_powerlaw).
    """
    import xarray as xr

    cfg = dict(config or {})
    bad = set(cfg) - set(DEFAULT_CONFIG)
    if bad:
        raise ValueError(f"master config: unknown keys {sorted(bad)}; allowed: "
                         f"{sorted(DEFAULT_CONFIG)}")
    grid = dict(DEFAULT_CONFIG["grid"])
    g_in = cfg.get("grid") or {}
    if not isinstance(g_in, Mapping) or set(g_in) - set(grid):
        raise ValueError(f"master.grid: allowed keys {sorted(grid)}")
    grid.update(g_in)
    tail_tol = float(cfg.get("tail_tol", DEFAULT_CONFIG["tail_tol"]))
    cases = cfg.get("cases", DEFAULT_CONFIG["cases"])
    if not isinstance(cases, Mapping) or not cases:
        raise ValueError("master.cases must be a non-empty mapping name -> {beta, lower, upper}")
    names, dss, kinds, expected, decay = [], [], [], [], []
    items = list(cases.items())
    if progress:
        from tqdm import tqdm
        items = tqdm(items, desc="master cases")
    for name, case in items:
        where = f"master.cases.{name}"
        if not isinstance(case, Mapping) or "beta" not in case or set(case) - _CASE_KEYS:
            raise ValueError(f"{where}: needs 'beta' and optionally 'lower', 'upper'")
        beta, desc, exp_list, a = _rate_from_spec(case["beta"], where)
        ds = steady_state(beta, float(grid["s_min"]), float(grid["s_max"]),
                          cells_per_doubling=int(grid["cells_per_doubling"]),
                          order=int(grid["order"]), lower=case.get("lower", "closed"),
                          upper=case.get("upper", "break"), tail_tol=tail_tol,
                          beta_description=desc)
        names.append(str(name))
        kinds.append(str(case["beta"]["kind"]))
        dss.append(ds)
        expected.append([(max(lo, ds.attrs["s_min"]), min(hi, ds.attrs["s_max"]), g)
                         for lo, hi, g in exp_list])
        decay.append(a)
    n_reg = max(1, max(len(e) for e in expected))
    eg = np.full((len(names), n_reg), np.nan)
    lo = np.full_like(eg, np.nan)
    hi = np.full_like(eg, np.nan)
    for i, e in enumerate(expected):
        for r, (l_, h_, g) in enumerate(e):
            lo[i, r], hi[i, r], eg[i, r] = l_, h_, g
    per_case = ["leak_rate", "leak_lower", "leak_upper", "tail_flux", "mass_balance_residual"]
    first = dss[0]
    out = xr.Dataset(
        {
            "A": (("case", "s"), np.stack([d["A"].values for d in dss]), first["A"].attrs),
            "p": (("case", "s"), np.stack([d["p"].values for d in dss]), first["p"].attrs),
            "beta": (("case", "s"), np.stack([d["beta"].values for d in dss]),
                     {**first["beta"].attrs, "description": "per case: see beta_description"}),
            "beta_description": (("case",), np.array([d.attrs["beta_description"]
                                                      for d in dss], dtype=object)),
            "kind": (("case",), np.array(kinds, dtype=object)),
            "lower": (("case",), np.array([d.attrs["lower"] for d in dss], dtype=object)),
            "upper": (("case",), np.array([d.attrs["upper"] for d in dss], dtype=object)),
            "decay_length": (("case",), np.array(decay),
                             {"units": UNITS["s"],
                              "long_name": "a of p ∝ exp(-s/a) (closed form)"}),
            "expected_gamma": (("case", "regime"), eg, {
                "long_name": "expected exponent gamma of p ∝ s^gamma (Eq. beta_powerlaw)"}),
            "regime_s_lo": (("case", "regime"), lo, {"units": UNITS["s"]}),
            "regime_s_hi": (("case", "regime"), hi, {"units": UNITS["s"]}),
            **{k: (("case",), np.array([d.attrs[k] for d in dss]),
                   {"units": "1/growth time" if k != "mass_balance_residual" else
                    "1/growth time", "long_name": k.replace("_", " ")}) for k in per_case},
        },
        coords={"case": ("case", np.array(names, dtype=object)), "s": first["s"]},
    )
    keep = {k: v for k, v in first.attrs.items()
            if k not in ("beta_description", "lower", "upper", "state", "min_relative_A")
            and k not in per_case}
    import json
    out.attrs.update(keep)
    out.attrs["tail_tol"] = tail_tol
    out.attrs["parameters"] = json.dumps({"grid": grid, "tail_tol": tail_tol, "cases": cases},
                                         sort_keys=True, default=str)
    out.attrs["seed"] = "none (deterministic)"
    return out
