"""Neighbour search: a Verlet half list with a skin, built from a cell list.

Contract
--------
- Every agent is enclosed by its bounding circle of radius ``R = sqrt(L^2 + w^2) / 2`` about
  its centre (it encloses the L x w bounding box, hence every shape of the family, at any
  orientation). A pair ``(i, j)`` is listed when, at build time,
  ``|r_i - r_j| < R_i + R_j + skin``.
- Rebuild criterion (explicit, :meth:`NeighbourList.is_valid`): the list stays complete while
  every agent's current circle lies inside its build-time circle inflated by ``skin / 2``,
  i.e. ``max_i (|r_i - r_i^ref| + R_i - R_i^ref) <= skin / 2`` (rotation needs no budget).
  Two agents in contact have intersecting circles, so their build-time circles were within
  ``R_i^ref + R_j^ref + skin``: no contact is ever missed.
- Division without a rebuild: a daughter's shape lies inside its parent's, so daughter 1 keeps
  the parent's slot and pairs and daughter 2 becomes the parent's *twin* (inherits its
  reference circle; every pair of the parent is also evaluated for the twin, plus the pair
  parent-twin). A twin never divides before the next rebuild (the simulator rebuilds first).
- Removal without a rebuild: tombstones (``alive == 0``) are skipped by every kernel and
  dropped at the next build.
- Layout for a deterministic parallel force sum: pairs are grouped by the first member's
  position ``p`` in the cell-sorted ``order`` (CSR ``start``/``nbr``), the second member lies
  in the same cell column or the next one. Cell columns are *stripes*
  (``stripe_start``); stripes of the same parity never write to the same agent, so they run in
  parallel in two phases with a fixed summation order for every agent (see
  :mod:`microdomains.sim.forces`).

Reference: the neighbour list with rebuild criterion of jax-md ``partition`` (Schoenholz and
Cubuk 2020), here with per-agent growth of the reach and CPU cell lists.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit, njit_parallel, prange

#: default skin in units of the width w: larger = fewer rebuilds, more candidate pairs
DEFAULT_SKIN_OVER_W = 0.4
#: slack of the box culling test (units of w): a pair whose boxes are apart by less than
#: this still goes to the contact kernel, so round-off never drops a touching contact
BOX_MARGIN_OVER_W = 1e-9


@njit
def bounding_radius(length, w):
    """R = sqrt(L^2 + w^2) / 2: the circle about the centre enclosing the L x w box."""
    return 0.5 * np.sqrt(length * length + w * w)


@njit
def boxes_overlap(dx, dy, uax, uay, la, ubx, uby, lb, w):
    """Do the L x w bounding boxes of two agents overlap (separating-axis test)?

    Box a: centre 0, axis (uax, uay), half extents (la/2, w/2); box b: centre (dx, dy), axis
    (ubx, uby), half extents (lb/2, w/2). Every shape of the family lies inside its box
    (MODEL.md: "the bounding box is always L x w"), so False proves "no contact" and the
    contact kernel can be skipped (broad phase). Boxes within ``BOX_MARGIN_OVER_W * w`` of
    each other count as overlapping.
    """
    tol = BOX_MARGIN_OVER_W * w
    hw = 0.5 * w
    c = abs(uax * ubx + uay * uby)  # |cos| of the relative angle
    s = abs(uax * uby - uay * ubx)  # |sin|
    # axis u_a and its normal
    if abs(dx * uax + dy * uay) > 0.5 * la + 0.5 * lb * c + hw * s + tol:
        return False
    if abs(-dx * uay + dy * uax) > hw + 0.5 * lb * s + hw * c + tol:
        return False
    # axis u_b and its normal
    if abs(dx * ubx + dy * uby) > 0.5 * lb + 0.5 * la * c + hw * s + tol:
        return False
    if abs(-dx * uby + dy * ubx) > hw + 0.5 * la * s + hw * c + tol:
        return False
    return True



@njit
def _half_shell(c, ncx, ncy, cell_start):
    """Candidate ranges (positions in cell-key order) of the half shell of cell ``c``:
    range 1 = rest of its own cell and the cell above (contiguous in key order, from p + 1 to
    ``hi1``), range 2 = the three cells of the next column, rows cy-1..cy+1 (``lo2:hi2``)."""
    cx = c // ncy
    cy = c - cx * ncy
    hi1 = cell_start[c + 2] if cy + 1 < ncy else cell_start[c + 1]
    lo2 = hi2 = 0
    if cx + 1 < ncx:
        lo2 = cell_start[(cx + 1) * ncy + max(cy - 1, 0)]
        hi2 = cell_start[(cx + 1) * ncy + min(cy + 1, ncy - 1) + 1]
    return hi1, lo2, hi2

@njit_parallel
def _build(x, y, length, alive, w, skin):
    """Cell list + half Verlet list of the alive agents.

    Returns ``order`` (m,) slot of each sorted position, ``start`` (m+1,), ``nbr`` (n_pairs,)
    second members (slots), ``stripe_start`` (n_columns+1,) positions where each cell column
    begins. Cells are ordered column-major (key = cx * ncy + cy), the sort is a stable counting
    sort (deterministic).
    """
    n = len(x)
    m = 0
    rmax = 0.0
    xmin = np.inf
    xmax = -np.inf
    ymin = np.inf
    ymax = -np.inf
    for i in range(n):
        if alive[i]:
            m += 1
            r = 0.5 * np.sqrt(length[i] * length[i] + w * w)
            rmax = max(rmax, r)
            xmin = min(xmin, x[i])
            xmax = max(xmax, x[i])
            ymin = min(ymin, y[i])
            ymax = max(ymax, y[i])
    if m == 0:
        return (np.zeros(0, np.int64), np.zeros(1, np.int64), np.zeros(0, np.int64),
                np.zeros(1, np.int64))
    h = 2.0 * rmax + skin
    ncx = int((xmax - xmin) / h) + 1
    ncy = int((ymax - ymin) / h) + 1
    ncell = ncx * ncy
    key = np.empty(n, np.int64)
    cell_start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        if alive[i]:
            cx = min(int((x[i] - xmin) / h), ncx - 1)
            cy = min(int((y[i] - ymin) / h), ncy - 1)
            key[i] = cx * ncy + cy
            cell_start[key[i] + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    order = np.empty(m, np.int64)
    pos_key = np.empty(m, np.int64)
    for i in range(n):
        if alive[i]:
            p = fill[key[i]]
            order[p] = i
            pos_key[p] = key[i]
            fill[key[i]] += 1
    rad = np.empty(m)
    px = np.empty(m)
    py = np.empty(m)
    for p in range(m):
        i = order[p]
        rad[p] = 0.5 * np.sqrt(length[i] * length[i] + w * w)
        px[p] = x[i]
        py[p] = y[i]
    counts = np.zeros(m + 1, np.int64)
    for p in prange(m):
        hi1, lo2, hi2 = _half_shell(pos_key[p], ncx, ncy, cell_start)
        cnt = 0
        for q in range(p + 1, hi1):
            dx = px[q] - px[p]
            dy = py[q] - py[p]
            reach = rad[p] + rad[q] + skin
            if dx * dx + dy * dy < reach * reach:
                cnt += 1
        for q in range(lo2, hi2):
            dx = px[q] - px[p]
            dy = py[q] - py[p]
            reach = rad[p] + rad[q] + skin
            if dx * dx + dy * dy < reach * reach:
                cnt += 1
        counts[p + 1] = cnt
    for p in range(m):
        counts[p + 1] += counts[p]
    start = counts
    nbr = np.empty(start[m], np.int64)
    for p in prange(m):
        hi1, lo2, hi2 = _half_shell(pos_key[p], ncx, ncy, cell_start)
        k = start[p]
        for q in range(p + 1, hi1):
            dx = px[q] - px[p]
            dy = py[q] - py[p]
            reach = rad[p] + rad[q] + skin
            if dx * dx + dy * dy < reach * reach:
                nbr[k] = order[q]
                k += 1
        for q in range(lo2, hi2):
            dx = px[q] - px[p]
            dy = py[q] - py[p]
            reach = rad[p] + rad[q] + skin
            if dx * dx + dy * dy < reach * reach:
                nbr[k] = order[q]
                k += 1
    stripe_start = np.empty(ncx + 1, np.int64)
    for cx in range(ncx):
        stripe_start[cx] = cell_start[cx * ncy]
    stripe_start[ncx] = m
    return order, start, nbr, stripe_start


@njit
def _max_excursion(x, y, length, alive, ref_x, ref_y, ref_r, w):
    """max_i over alive agents of |r_i - r_i^ref| + R_i - R_i^ref (0 if none)."""
    worst = 0.0
    for i in range(len(x)):
        if alive[i]:
            dx = x[i] - ref_x[i]
            dy = y[i] - ref_y[i]
            e = np.sqrt(dx * dx + dy * dy) + 0.5 * np.sqrt(length[i] ** 2 + w * w) - ref_r[i]
            if not e <= worst:  # also catches NaN
                worst = e if e == e else np.inf
    return worst


@njit
def _can_divide(slots, twin):
    """No slot is out of range, has a twin, or is one (one O(n) pass: ``np.isin`` sorted
    the twin array at every division event)."""
    n = len(twin)
    is_twin = np.zeros(n, np.bool_)
    for p in range(n):
        if twin[p] >= 0:
            is_twin[twin[p]] = True
    for k in range(len(slots)):
        i = slots[k]
        if i < 0 or i >= n or twin[i] >= 0 or is_twin[i]:
            return False
    return True


class NeighbourList:
    """Verlet half list with skin and displacement rebuild criterion (see module docstring).

    Parameters
    ----------
    width : agent width w
    skin : extra reach added to every pair (>= 0); the list is valid while no agent's circle
        has left its build-time circle inflated by skin / 2.

    Attributes (after :meth:`build`)
    --------------------------------
    order (m,), start (m+1,), nbr (n_pairs,), stripe_start (n_stripes+1,) : see module docstring
    twin (n,) : slot of the twin of each slot, -1 if none
    absent : slots that are in no cell (tombstones at build time)
    ref_x, ref_y, ref_r (n,) : build-time circles (twins inherit their parent's)
    n_builds : number of builds so far
    """

    def __init__(self, width: float, skin: float) -> None:
        if not width > 0:
            raise ValueError(f"width={width!r} must be > 0")
        if not skin >= 0:
            raise ValueError(f"skin={skin!r} must be >= 0")
        self.width = float(width)
        self.skin = float(skin)
        self.n_builds = 0
        self.built = False

    def build(self, x: np.ndarray, y: np.ndarray, length: np.ndarray,
              alive: np.ndarray) -> np.ndarray:
        """Build the list for the current configuration; returns ``order`` (m,)."""
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))
                and np.all(np.isfinite(length))):
            raise FloatingPointError(
                "non-finite agent positions or lengths: the integration blew up; "
                "use a smaller integrator.dt"
            )
        self.order, self.start, self.nbr, self.stripe_start = _build(
            x, y, length, alive, self.width, self.skin
        )
        self.absent = np.flatnonzero(alive == 0).astype(np.int64)
        self.ref_x = x.copy()
        self.ref_y = y.copy()
        self.ref_r = bounding_radius(length, self.width)
        self.twin = np.full(len(x), -1, dtype=np.int64)
        self.n_builds += 1
        self.built = True
        return self.order

    def relabel(self, order: np.ndarray) -> None:
        """After the caller permuted its slots by ``order`` (new slot p = old slot order[p]),
        rename the list's slots so that the cell order becomes the identity."""
        inv = np.full(len(self.ref_x), -1, dtype=np.int64)
        inv[order] = np.arange(len(order), dtype=np.int64)
        self.nbr = inv[self.nbr]
        self.ref_x = self.ref_x[order]
        self.ref_y = self.ref_y[order]
        self.ref_r = self.ref_r[order]
        self.twin = np.full(len(order), -1, dtype=np.int64)
        self.order = np.arange(len(order), dtype=np.int64)
        self.absent = np.zeros(0, dtype=np.int64)  # every new slot is in the order

    def excursion(self, x, y, length, alive) -> float:
        """max_i (|r_i - r_i^ref| + R_i - R_i^ref); inf if never built or sizes differ."""
        if not self.built or len(x) != len(self.ref_x):
            return np.inf
        return float(_max_excursion(x, y, length, alive, self.ref_x, self.ref_y, self.ref_r,
                                    self.width))

    def is_valid(self, x, y, length, alive) -> bool:
        """The rebuild criterion: True while the list still holds every possible contact."""
        return self.excursion(x, y, length, alive) <= 0.5 * self.skin

    def can_divide(self, slots: np.ndarray) -> bool:
        """Whether the agents in ``slots`` may divide without a rebuild (none is a twin or
        has one already)."""
        if not self.built:
            return False
        return bool(_can_divide(np.asarray(slots, dtype=np.int64), self.twin))

    def add_twins(self, parents: np.ndarray, children: np.ndarray) -> None:
        """Register newborn ``children`` (new slots, appended in order) as twins of
        ``parents`` (checked with :meth:`can_divide` first)."""
        parents = np.asarray(parents, dtype=np.int64)
        children = np.asarray(children, dtype=np.int64)
        n0 = len(self.ref_x)
        if len(children) and not np.array_equal(children, np.arange(n0, n0 + len(children))):
            raise ValueError("twins must be appended slots, in order")
        self.ref_x = np.concatenate([self.ref_x, self.ref_x[parents]])
        self.ref_y = np.concatenate([self.ref_y, self.ref_y[parents]])
        self.ref_r = np.concatenate([self.ref_r, self.ref_r[parents]])
        self.twin = np.concatenate([self.twin, np.full(len(children), -1, np.int64)])
        self.twin[parents] = children

    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """All candidate pairs as slot arrays ``(i, j)``, twins expanded (for tests)."""
        ii, jj = [], []
        first = np.repeat(self.order, np.diff(self.start))
        for a, b in zip(first.tolist(), self.nbr.tolist(), strict=True):
            for aa in (a, self.twin[a]):
                for bb in (b, self.twin[b]):
                    if aa >= 0 and bb >= 0:
                        ii.append(aa)
                        jj.append(bb)
        for p in np.flatnonzero(self.twin >= 0).tolist():
            ii.append(p)
            jj.append(int(self.twin[p]))
        return np.asarray(ii, np.int64), np.asarray(jj, np.int64)

    def nbytes(self) -> int:
        if not self.built:
            return 0
        return sum(a.nbytes for a in (self.order, self.start, self.nbr, self.stripe_start,
                                      self.twin, self.absent, self.ref_x, self.ref_y,
                                      self.ref_r))
