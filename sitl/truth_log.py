"""The SITL's per-step log of the truth: what ``sitl.npz`` holds and what the run's truth
figures are computed from (``tools/truth.py``). A pure core: flat float buffers, arrays at
the end.

One row per step ``k`` (``t_k``, the state ``x_k`` the sensors saw, the forces held over
``[t_k, t_k + T]``, the thrusts, the true disturbance at ``t_k``, the actuator's timeout
flag, the time of its last accepted command, the monotonic wall time the state was sent);
the final step has the forces of the step before it (nothing more is applied).
"""

from __future__ import annotations

import math
from array import array
from pathlib import Path

import numpy as np


class TruthLog:
    def __init__(self, n_thrusters: int) -> None:
        self.n_thrusters = int(n_thrusters)
        self._width = 1 + 6 + 2 + self.n_thrusters + 3 + 2
        self._rows = array("d")
        self._wall = array("d")

    def add(self, t_s: float, x, tau, thrusts, dist, timed_out: bool, last_command_s: float | None) -> None:
        self._rows.extend((t_s, *x, *tau, *thrusts, *dist, 1.0 if timed_out else 0.0,
                           math.nan if last_command_s is None else last_command_s))

    def add_wall(self, wall_s: float) -> None:
        """The monotonic wall time the step's state was sent (its own column: per step, as rows)."""
        self._wall.append(wall_s)

    @property
    def steps(self) -> int:
        return len(self._rows) // self._width

    def last_command_s(self) -> float:
        """The last row's last-command time (NaN before any row)."""
        return self._rows[-1] if self._rows else math.nan

    def arrays(self) -> dict[str, np.ndarray]:
        """``t_s, state, tau, thrust_N, disturbance, esc_timed_out, last_command_s, wall_s``."""
        rows = np.frombuffer(self._rows, dtype=float).reshape(-1, self._width)
        n = self.n_thrusters
        wall = np.full(len(rows), math.nan)
        w = np.frombuffer(self._wall, dtype=float)[: len(rows)]
        wall[: len(w)] = w
        return {"t_s": rows[:, 0].copy(), "state": rows[:, 1:7].copy(), "tau": rows[:, 7:9].copy(),
                "thrust_N": rows[:, 9:9 + n].copy(), "disturbance": rows[:, 9 + n:12 + n].copy(),
                "esc_timed_out": rows[:, 12 + n] != 0.0, "last_command_s": rows[:, 13 + n].copy(), "wall_s": wall}

    def save(self, path: Path) -> None:
        np.savez_compressed(path, **self.arrays())  # type: ignore[arg-type]
