"""The transcription layout of the multi-phase OCP: where each quantity sits in the NLP's vectors.

The problem itself (cost, dynamics, constraints: ``agv_core.planning.ocp``) is written in named
quantities; this module says how they are packed:

- ``PARAMETER_TABLE``: the one named table of the parameter vector p, by which both the numeric
  side (``ParameterLayout.pack``, used by ``OCPParameters.vector``) and the symbolic side
  (``ParameterLayout.split``, used by the problem) slice it;
- ``DecisionLayout``: the decision vector w = [X(:, 1:), Z, durations, slack], packing and
  unpacking of a ``NodeSolution`` and the tiling of per-node bounds into lbx / ubx;
- ``RowLayout``: the constraint rows g, block by block, with their default bounds.

A layout depends only on the ``OCPShape`` (and the model's state and control counts).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from agv_core.planning.settings import WEIGHT_NAMES
from agv_core.vehicle.planning_model import N_CONTROL, N_STATE, LowSpeedModel

Vector = ca.SX | ca.MX | np.ndarray


@dataclass(frozen=True)
class OCPShape:
    """What a solver is built for: phases, hp mesh per phase, padded lines per sub-region, and
    the footprint: ``circles`` the body circles' offsets ahead of the front axle point (front
    first, ``agv_core.planning.footprint``), empty for the paper's point; ``low_speed`` the
    planning model below 4 m/s (``planning_model.low_speed_blend``): "kinematic" or "none"."""

    n_phases: int
    intervals: int
    degree: int
    n_lines: int
    circles: tuple[float, ...] = ()
    low_speed: LowSpeedModel = "kinematic"

    @property
    def n_col(self) -> int:
        """Collocation points per phase."""
        return self.intervals * self.degree

    @property
    def n_nodes(self) -> int:
        """State points of the whole horizon, the initial one included."""
        return self.n_phases * self.n_col + 1

    @property
    def n_rear(self) -> int:
        """Body circles behind the front one (0 for the point)."""
        return max(len(self.circles) - 1, 0)

    @property
    def n_body(self) -> int:
        """Sets of rear-circle rows: one per rear circle at every node but node 0."""
        return self.n_rear * (self.n_nodes - 1)

    @property
    def n_variables(self) -> int:
        """Decision variables of the NLP: states at the free nodes, controls at the collocation
        points, phase durations and one slack per free node."""
        return DecisionLayout(self).n_w


@dataclass(frozen=True)
class NodeSolution:
    """An NLP solution unpacked: states at every node, controls at the collocation points."""

    X: np.ndarray = field(repr=False)  # (N_STATE, n_nodes), the initial state included
    Z: np.ndarray = field(repr=False)  # (N_CONTROL, n_phases * n_col)
    durations: np.ndarray  # (n_phases,): T_i - T_{i-1}
    slack: np.ndarray = field(repr=False)  # (n_nodes - 1,): sub-region violation [m]

    @property
    def T_p(self) -> float:
        return float(np.sum(self.durations))

    @property
    def phase_ends(self) -> np.ndarray:
        return np.cumsum(self.durations)


def _blocks(sizes: Mapping[str, int]) -> dict[str, slice]:
    """Consecutive slices of the given sizes, in the mapping's order."""
    out, start = {}, 0
    for name, size in sizes.items():
        out[name] = slice(start, start + size)
        start += size
    return out


# ----- parameters -----
# Entry of the parameter vector p, in order, and its length for (n_phases, n_lines, n_body).
# regions: per phase, per padded line, the row [A, B, C] of A x + B y <= C (Eq. 22);
# body_rows: per node but node 0, per rear body circle, per padded line, the same.
PARAMETER_TABLE: tuple[tuple[str, Callable[[int, int, int], int]], ...] = (
    ("xi0", lambda n_phases, n_lines, n_body: N_STATE),  # initial state, Eq. (3)
    ("goal", lambda n_phases, n_lines, n_body: 2),  # target position (start-translated frame)
    ("phi_g", lambda n_phases, n_lines, n_body: 1),  # approach direction of the goal
    ("regions", lambda n_phases, n_lines, n_body: n_phases * n_lines * 3),
    ("weights", lambda n_phases, n_lines, n_body: len(WEIGHT_NAMES)),  # WEIGHT_NAMES order
    ("U_threshold", lambda n_phases, n_lines, n_body: 1),  # Eq. (11)
    ("R_lidar", lambda n_phases, n_lines, n_body: 1),  # Eq. (12)
    ("stop_lines", lambda n_phases, n_lines, n_body: n_lines),  # kept by the stopping distance
    ("stop_decel", lambda n_phases, n_lines, n_body: 1),  # braking deceleration of that distance
    ("body_rows", lambda n_phases, n_lines, n_body: n_body * n_lines * 3),
)
SCALAR_PARAMETERS = ("phi_g", "U_threshold", "R_lidar", "stop_decel")


@dataclass(frozen=True)
class ParameterLayout:
    """The parameter vector of one (phase count, padded line count, sets of rear-circle rows),
    by ``PARAMETER_TABLE``."""

    n_phases: int
    n_lines: int
    n_body: int = 0

    def _size(self, size: Callable[[int, int, int], int]) -> int:
        return size(self.n_phases, self.n_lines, self.n_body)

    @property
    def slices(self) -> dict[str, slice]:
        return _blocks({name: self._size(size) for name, size in PARAMETER_TABLE})

    @property
    def n_p(self) -> int:
        return sum(self._size(size) for _, size in PARAMETER_TABLE)

    def pack(self, values: Mapping[str, ArrayLike]) -> np.ndarray:
        """p from a value per table entry (``regions`` shaped (n_phases, n_lines, 3),
        ``body_rows`` (n_body, n_lines, 3) or any shape of that many values)."""
        slices = self.slices
        p = np.empty(self.n_p)
        for name, where in slices.items():
            value = np.asarray(values[name], float).ravel()
            if value.size != where.stop - where.start:
                raise ValueError(
                    f"parameter {name!r}: {value.size} values, the layout has "
                    f"{where.stop - where.start}"
                )
            p[where] = value
        return p

    def split(self, p: Vector) -> dict[str, Vector]:
        """The entries of a (symbolic) p by name: scalars as scalars, ``regions`` as a list of
        (n_lines, 3) matrices [A, B, C] per phase, ``body_rows`` as such a list per set (node by
        node, rear circle by circle), ``weights`` as a dict by weight name."""
        out: dict[str, Vector] = {}
        for name, where in self.slices.items():
            out[name] = p[where.start] if name in SCALAR_PARAMETERS else p[where]
        k, size = self.slices["regions"].start, self.n_lines * 3
        out["regions"] = [
            ca.reshape(p[k + i * size : k + (i + 1) * size], 3, self.n_lines).T
            for i in range(self.n_phases)
        ]
        k = self.slices["body_rows"].start
        out["body_rows"] = [
            ca.reshape(p[k + i * size : k + (i + 1) * size], 3, self.n_lines).T
            for i in range(self.n_body)
        ]
        out["weights"] = dict(zip(WEIGHT_NAMES, ca.vertsplit(out["weights"]), strict=True))
        return out


# ----- decision variables -----
@dataclass(frozen=True)
class DecisionLayout:
    """w = [X(:, 1:) node by node, Z point by point, durations, slack]; node 0 of X is xi0."""

    shape: OCPShape

    @property
    def sizes(self) -> dict[str, int]:
        s = self.shape
        n_free = s.n_nodes - 1
        return {
            "X": N_STATE * n_free,
            "Z": N_CONTROL * s.n_phases * s.n_col,
            "durations": s.n_phases,
            "slack": n_free,
        }

    @property
    def n_w(self) -> int:
        return sum(self.sizes.values())

    def split(self, w: Vector) -> tuple[Vector, Vector, Vector, Vector]:
        """The blocks X (free nodes, flat), Z (flat), durations, slack of w."""
        b = _blocks(self.sizes)
        return w[b["X"]], w[b["Z"]], w[b["durations"]], w[b["slack"]]

    def symbols(self, w: Vector, xi0: Vector) -> tuple[Vector, Vector, Vector, Vector]:
        """States at every node (node 0 is xi0) as (N_STATE, n_nodes), controls as
        (N_CONTROL, n_col per phase), durations, slacks."""
        s = self.shape
        xs, zs, durations, slack = self.split(w)
        X = ca.horzcat(xi0, ca.reshape(xs, N_STATE, s.n_nodes - 1))
        Z = ca.reshape(zs, N_CONTROL, s.n_phases * s.n_col)
        return X, Z, durations, slack

    def unpack(self, w: ArrayLike, xi0: ArrayLike) -> NodeSolution:
        w = np.asarray(w, float).ravel()
        xs, zs, ds, ss = self.split(w)
        X = np.column_stack((np.asarray(xi0, float), xs.reshape(-1, N_STATE).T))
        return NodeSolution(X, zs.reshape(-1, N_CONTROL).T, ds.copy(), ss.copy())

    def pack(self, sol: NodeSolution) -> np.ndarray:
        return np.concatenate((sol.X[:, 1:].T.ravel(), sol.Z.T.ravel(), sol.durations, sol.slack))

    def tile(
        self, state: ArrayLike, control: ArrayLike, duration: float, slack: float
    ) -> np.ndarray:
        """A vector over w with the same value per node state, per control point, per phase
        duration and per slack (bounds of Eq. 6-8, 13)."""
        s = self.shape
        n_free = s.n_nodes - 1
        return np.concatenate(
            (np.tile(np.asarray(state, float), n_free),
             np.tile(np.asarray(control, float), s.n_phases * s.n_col),
             np.full(s.n_phases, duration), np.full(n_free, slack))
        )  # fmt: skip


# ----- constraint rows -----
@dataclass
class RowLayout:
    """The constraint rows g, block by block in the order they are added, and their bounds."""

    slices: dict[str, slice] = field(default_factory=dict)
    _rows: list = field(default_factory=list)
    _lbg: list = field(default_factory=list)
    _ubg: list = field(default_factory=list)

    def add(self, name: str, g: ca.SX | ca.MX, lb: float, ub: float) -> None:
        """Append the rows of ``g`` (any shape, taken column by column) with bounds lb, ub."""
        g = ca.vec(g)
        start = sum(len(b) for b in self._lbg)
        self.slices[name] = slice(start, start + g.shape[0])
        self._rows.append(g)
        self._lbg.append(np.full(g.shape[0], lb))
        self._ubg.append(np.full(g.shape[0], ub))

    def g(self) -> ca.SX | ca.MX:
        return ca.vertcat(*self._rows)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the default lbg, ubg."""
        return np.concatenate(self._lbg), np.concatenate(self._ubg)
