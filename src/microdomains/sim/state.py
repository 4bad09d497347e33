"""Agent state as a structure of arrays, resized as agents divide and are removed.

Contract
--------
- :class:`State` holds ``n`` slots of per-agent arrays (views into buffers with spare
  capacity, so appending daughters is amortised O(1)). Float fields: ``x, y, theta, length,
  growth_rate, birth_time``; int64 fields: ``id, parent_id, alive``.
- A removed agent is a *tombstone* (``alive == 0``) until :meth:`State.compact`; kernels skip
  it. Slot order is free (the simulator sorts agents by cell for cache locality); identity is
  the unique ``id``. ``next_id`` is the id the next newborn gets.
- :meth:`State.frame` returns the alive agents sorted by id (the canonical snapshot order).
- :meth:`State.to_arrays` / :meth:`State.from_arrays` round-trip exactly (checkpoints).
"""

from __future__ import annotations

import numpy as np

FLOAT_FIELDS = ("x", "y", "theta", "length", "growth_rate", "birth_time")
INT_FIELDS = ("id", "parent_id", "alive")
FIELDS = FLOAT_FIELDS + INT_FIELDS

_MIN_CAPACITY = 16


class State:
    """Structure of arrays of ``n`` agent slots (see module docstring).

    Attributes (all shape ``(n,)``, views valid until the next resize)
    ------------------------------------------------------------------
    x, y : centre; theta : axis angle (rad, unwrapped); length : tip-to-tip L;
    growth_rate : g; birth_time : time of birth; id, parent_id : lineage (founder parent -1);
    alive : 1 for agents, 0 for tombstones of removed agents.
    """

    def __init__(self, capacity: int = _MIN_CAPACITY) -> None:
        capacity = max(int(capacity), _MIN_CAPACITY)
        self._buf = {k: np.zeros(capacity, dtype=np.float64) for k in FLOAT_FIELDS}
        self._buf.update({k: np.zeros(capacity, dtype=np.int64) for k in INT_FIELDS})
        self.next_id = 0
        self.t = 0.0
        self._resize(0)

    def _resize(self, n: int) -> None:
        """Set the number of slots and store the field views ``self.x = _buf['x'][:n]``, ...
        as plain instance attributes (re-made whenever n or a buffer changes), not views
        made by ``__getattr__`` at every one of the ~40 accesses of a step."""
        self.n = n
        for k, a in self._buf.items():
            self.__dict__[k] = a[:n]

    def __getstate__(self) -> dict:
        """Copies and pickles hold the buffers, not the views (a deep copy of a view would
        not alias the copied buffer)."""
        return {k: v for k, v in self.__dict__.items() if k not in FIELDS}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._resize(state["n"])

    @property
    def capacity(self) -> int:
        return len(self._buf["x"])

    @property
    def n_alive(self) -> int:
        return int(self.alive.sum())

    def nbytes(self) -> int:
        """Memory held by the buffers (bytes)."""
        return sum(a.nbytes for a in self._buf.values())

    def append(self, k: int) -> np.ndarray:
        """Add ``k`` zeroed slots at the end; return their indices ``(k,)``."""
        new_n = self.n + k
        if new_n > self.capacity:
            cap = max(2 * self.capacity, new_n)
            for name, a in self._buf.items():
                b = np.zeros(cap, dtype=a.dtype)
                b[: self.n] = a[: self.n]
                self._buf[name] = b
        idx = np.arange(self.n, new_n, dtype=np.int64)
        for a in self._buf.values():
            a[self.n : new_n] = 0
        self._resize(new_n)
        return idx

    def add_agents(self, **values: np.ndarray) -> np.ndarray:
        """Append agents with the given field values (missing fields 0, ``alive`` 1)."""
        k = len(next(iter(values.values())))
        idx = self.append(k)
        for name, v in values.items():
            if name not in self._buf:
                raise KeyError(f"unknown state field {name!r}")
            self._buf[name][idx] = v
        if "alive" not in values:
            self._buf["alive"][idx] = 1
        return idx

    def compact(self) -> None:
        """Drop tombstones, keeping the order of the remaining slots."""
        keep = np.flatnonzero(self.alive)
        if len(keep) == self.n:
            return
        self.permute(keep)

    def permute(self, order: np.ndarray) -> None:
        """Reorder (or select) slots: new slot ``p`` is old slot ``order[p]``."""
        m = len(order)
        for a in self._buf.values():
            a[:m] = a[: self.n][order]
        self._resize(m)

    def frame(self) -> dict[str, np.ndarray]:
        """Alive agents sorted by id: arrays ``x, y, theta`` (wrapped to [-pi, pi)),
        ``length, id, parent_id, birth_time, growth_rate`` (copies)."""
        idx = np.flatnonzero(self.alive)
        idx = idx[np.argsort(self.id[idx], kind="stable")]
        out = {k: self._buf[k][idx].copy() for k in FIELDS if k != "alive"}
        out["theta"] = np.mod(out["theta"] + np.pi, 2.0 * np.pi) - np.pi
        out["_index"] = idx
        return out

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Copies of all fields (including tombstones) plus scalars, for a checkpoint."""
        out = {f"state_{k}": getattr(self, k).copy() for k in FIELDS}
        out["state_scalars_f"] = np.array([self.t], dtype=np.float64)
        out["state_scalars_i"] = np.array([self.next_id], dtype=np.int64)
        return out

    @classmethod
    def from_arrays(cls, arrays) -> State:
        """Inverse of :meth:`to_arrays`."""
        n = len(arrays["state_x"])
        s = cls(capacity=max(2 * n, _MIN_CAPACITY))
        s.append(n)
        for k in FIELDS:
            s._buf[k][:n] = arrays[f"state_{k}"]
        s.t = float(arrays["state_scalars_f"][0])
        s.next_id = int(arrays["state_scalars_i"][0])
        return s
