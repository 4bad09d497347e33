"""Following a microdomain through time by lineage (paper Fig. 2B).

Clustering works on instantaneous snapshots only; continuity is recovered by following a
cluster's members and their descendants (paper, Sec. Clustering). With the agents' ``id`` and
``parent_id``:

    T_0 = ids of the members of cluster c in frame f0
    frame k > f0:  agent a is tracked  <=>  id_a in T_{k-1}  or  parent_id_a in T_{k-1}
                   T_k = T_{k-1} + {ids of tracked agents of frame k}

This finds every descendant provided no agent is born *and* divides between two snapshots,
i.e. for snapshot spacing below the shortest doubling time ``ln 2 / (1 + sigma_g)`` (0.58 at
sigma_g = 0.2, above the paper's Delta t = 0.5). Agents removed at the domain edge simply
drop out.

Contract
--------
- :func:`lineage_masks` -> per-frame boolean masks of tracked agents (plain arrays in, so it
  runs on synthetic lineages).
- :func:`track_lineage` -> a :class:`pandas.DataFrame`, one row per (frame, cluster)
  holding tracked agents: ``frame, time, cluster, n_tracked, s_tracked, cluster_size,
  cluster_cells, fraction, purity`` (see :func:`track_lineage`). Rows ordered by frame, then
  ``s_tracked`` descending.
- :func:`track_domain` does the same from a trajectory, clustering each frame itself, and
  also returns the masks and labels the figure draws.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

TABLE_COLUMNS = ("frame", "time", "cluster", "n_tracked", "s_tracked", "cluster_size",
                 "cluster_cells", "fraction", "purity")


def lineage_masks(ids: Sequence[np.ndarray], parent_ids: Sequence[np.ndarray], start: int,
                  members: np.ndarray) -> list[np.ndarray]:
    """Tracked agents of frames ``start, start+1, ...`` (masks of shape (n_k,) bool).

    Parameters
    ----------
    ids, parent_ids : per frame (n_k,) int arrays
    start : index of the first frame
    members : (m,) bool mask over frame ``start``'s agents or int array of their ids
    """
    if not 0 <= start < len(ids):
        raise ValueError(f"start frame {start} out of range for {len(ids)} frames")
    ids0 = np.asarray(ids[start], dtype=np.int64)
    members = np.asarray(members)
    if members.dtype == bool:
        if members.shape != ids0.shape:
            raise ValueError(f"member mask has shape {members.shape}, frame has {ids0.shape}")
        tracked = np.unique(ids0[members])
        masks = [members.copy()]
    else:
        tracked = np.unique(members.astype(np.int64))
        missing = np.setdiff1d(tracked, ids0)
        if missing.size:
            raise ValueError(f"member ids {missing[:5].tolist()} are not in frame {start}")
        masks = [np.isin(ids0, tracked)]
    for k in range(start + 1, len(ids)):
        idk = np.asarray(ids[k], dtype=np.int64)
        pk = np.asarray(parent_ids[k], dtype=np.int64)
        m = np.isin(idk, tracked, assume_unique=False) | np.isin(pk, tracked)
        tracked = np.union1d(tracked, idk[m])
        masks.append(m)
    return masks


def track_lineage(ids: Sequence[np.ndarray], parent_ids: Sequence[np.ndarray],
                  labels: Sequence[np.ndarray], start: int, cluster: int, *,
                  times: Sequence[float] | None = None,
                  areas: Sequence[np.ndarray] | None = None):
    """Which clusters a cluster's members and descendants belong to in later frames.

    Parameters
    ----------
    ids, parent_ids, labels : per frame (n_k,) arrays (labels: canonical cluster per agent)
    start : first frame; cluster : label of the followed cluster in frame ``start``
    times : (n_frames,) snapshot times (default: the frame index)
    areas : per frame (n_k,) ``L w`` (default 1 per agent, i.e. cell counts)

    Returns
    -------
    pandas.DataFrame with columns
        frame, time; cluster (label in that frame); n_tracked, s_tracked (tracked agents in
        it and their area); cluster_size, cluster_cells (the whole cluster); fraction =
        s_tracked / (tracked area in the frame); purity = s_tracked / cluster_size.
    """
    import pandas as pd

    lab0 = np.asarray(labels[start])
    if not np.any(lab0 == cluster):
        raise ValueError(f"frame {start} has no cluster {cluster} "
                         f"(labels 0..{lab0.max(initial=-1)})")
    masks = lineage_masks(ids, parent_ids, start, lab0 == cluster)
    rows = []
    for off, m in enumerate(masks):
        k = start + off
        lab = np.asarray(labels[k], dtype=np.int64)
        area = np.ones(len(lab)) if areas is None else np.asarray(areas[k], dtype=np.float64)
        t = float(k if times is None else times[k])
        if not m.any():
            continue
        n_cl = int(lab.max()) + 1 if lab.size else 0
        s_all = np.bincount(lab, weights=area, minlength=n_cl)
        c_all = np.bincount(lab, minlength=n_cl)
        s_tr = np.bincount(lab[m], weights=area[m], minlength=n_cl)
        c_tr = np.bincount(lab[m], minlength=n_cl)
        tot = s_tr.sum()
        for c in np.flatnonzero(c_tr):
            rows.append((k, t, int(c), int(c_tr[c]), float(s_tr[c]), float(s_all[c]),
                         int(c_all[c]), float(s_tr[c] / tot), float(s_tr[c] / s_all[c])))
    df = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    return df.sort_values(["frame", "s_tracked", "cluster"], ascending=[True, False, True],
                          ignore_index=True)


@dataclass
class Tracked:
    """Result of :func:`track_domain`: ``table`` (see :func:`track_lineage`), and per frame
    from ``start`` on the ``masks`` of tracked agents and the canonical ``labels``."""

    table: object
    start: int
    frames: list[int]
    masks: list[np.ndarray]
    labels: list[np.ndarray]


def track_domain(traj, t0: float, cluster: int = 0, *, tolerance: float = 0.05,
                 n_frames: int | None = None) -> Tracked:
    """Follow cluster ``cluster`` of the snapshot nearest to ``t0`` through later snapshots.

    Parameters
    ----------
    traj : :class:`microdomains.trajectory.Trajectory` or a path to one
    t0 : start time; cluster : canonical label at t0 (0 = largest)
    tolerance : clustering tolerance (rad)
    n_frames : number of frames to follow including the first (default: to the end)
    """
    from .clusters import find_clusters
    from .trajectory import Trajectory, open_trajectory

    if not isinstance(traj, Trajectory):
        traj = open_trajectory(traj)
    P, width = float(traj.attrs["P"]), float(traj.attrs["width"])
    start = traj.frame_index(t0)
    stop = traj.n_frames if n_frames is None else min(traj.n_frames, start + int(n_frames))
    if stop <= start:
        raise ValueError(f"n_frames must be >= 1, got {n_frames}")
    ids, parents, labels, areas = [], [], [], []
    for k in range(stop):
        if k < start:  # frames before the start are not used; keep the indices aligned
            ids.append(np.zeros(0, np.int64))
            parents.append(np.zeros(0, np.int64))
            labels.append(np.zeros(0, np.int64))
            areas.append(np.zeros(0))
            continue
        f = traj.frame(k)
        cl = find_clusters(f["x"], f["y"], f["theta"], f["length"], P=P, width=width,
                           tolerance=tolerance, ids=f["id"])
        ids.append(f["id"])
        parents.append(f["parent_id"])
        labels.append(cl.labels)
        areas.append(f["length"] * width)
    table = track_lineage(ids, parents, labels, start, cluster, times=traj.time, areas=areas)
    masks = lineage_masks(ids, parents, start, labels[start] == cluster)
    return Tracked(table, start, list(range(start, stop)), masks, labels[start:])
