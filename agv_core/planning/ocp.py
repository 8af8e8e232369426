"""The multi-phase OCP of paper Eq. (1)-(13) with the cost of Eq. (26)-(31), as one NLP.

This module is the problem: cost, dynamics and constraints written in named quantities. Where
each quantity sits in the NLP's vectors (the parameter table, the decision vector, the constraint
rows, the tiling of bounds) is the transcription layout of ``agv_core.planning.transcription``.

LGR (hp) collocation per phase; the phases share their boundary state node, which gives the
continuity of Eq. (3) and puts the switching point in both sub-regions. The NLP is built once per
``OCPShape``; everything that changes between replans is an NLP parameter (``OCPParameters``),
and the mode and horizon bounds are constraint bounds (``OCPBounds``): neither rebuilds it.

Positions are in a frame translated to the start, so the values stay small; the sub-region rows
are normalised so a slack is a distance in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from agv_core.planning.collocation import HPMesh
from agv_core.planning.footprint import behind_start
from agv_core.planning.settings import WEIGHT_NAMES, Weights
from agv_core.planning.transcription import (
    DecisionLayout,
    NodeSolution,
    OCPShape,
    ParameterLayout,
    RowLayout,
)
from agv_core.vehicle.envelope import a_x_max, a_x_min
from agv_core.vehicle.loads import rear_lift_off_margins
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import N_CONTROL, N_STATE, loads, low_speed_blend, rhs

__all__ = [
    "IAX", "IDELTA", "IPSI", "IR", "IU", "IV", "IX", "IY", "MultiPhaseOCP", "NodeSolution",
    "OCPBounds", "OCPParameters", "OCPShape", "stop_distance",
]  # fmt: skip

IX, IY, IPSI, IU, IV, IR, IDELTA, IAX = range(N_STATE)
LOAD_SCALE = 1000.0  # lift-off rows in kN: rows of O(1) for IPOPT
# Near the goal s_T (Eq. 26) has a kink and psi_frg (Eq. 28) is undefined: smooth s_T over 1 m
# and fade the psi_diff term out within about 10 m of the goal.
GOAL_SMOOTHING = 1.0
PSI_FADE_DISTANCE = 10.0
AT_GOAL = 1e-6  # [m]: closer than this psi_frg is taken as 0 (a cold guess ends on the goal)


def stop_distance(U: ca.SX | float, decel: ca.SX | float, jerk: float) -> ca.SX | float:
    """Distance to rest from speed U braking straight at ``decel``, the braking ramped up at
    ``jerk`` (Eq. 10): U^2 / (2 decel) + U decel / (2 jerk)."""
    return U**2 / (2.0 * decel) + U * decel / (2.0 * jerk)


@dataclass(frozen=True)
class OCPParameters:
    """Numeric values of the NLP parameters for one solve (local, start-translated frame).

    ``xi0``: the initial state of Eq. (3); ``regions``: (n_phases, n_lines, 3) rows
    [A, B, C] with A x + B y <= C (Eq. 22); ``goal``, ``phi_g``: target and approach direction.
    ``stop_lines``: (n_lines,) 1 for the rows of the last sub-region that the plan's end must
    keep at least the stopping distance (braking at ``stop_decel`` m/s^2) from, 0 for the
    others; None: all 0. ``body_rows``: with the body footprint, the rows that bind each rear
    circle at each node but node 0, (n_nodes - 1, n_rear, n_lines, 3)
    (``footprint.body_rows``); None for the point.
    """

    xi0: np.ndarray
    goal: np.ndarray
    phi_g: float
    regions: np.ndarray
    weights: Weights
    U_threshold: float
    R_lidar: float
    stop_lines: np.ndarray | None = None
    stop_decel: float = 1.0
    body_rows: np.ndarray | None = None

    def vector(self) -> np.ndarray:
        """p, packed by ``transcription.PARAMETER_TABLE``."""
        n_phases, n_lines = np.shape(self.regions)[:2]
        stop = np.zeros(n_lines) if self.stop_lines is None else self.stop_lines
        body = np.zeros((0, n_lines, 3)) if self.body_rows is None else self.body_rows
        n_body = int(np.size(body)) // (3 * n_lines)
        values = {
            "xi0": self.xi0,
            "goal": self.goal,
            "phi_g": self.phi_g,
            "regions": self.regions,
            "weights": self.weights.as_tuple(),
            "U_threshold": self.U_threshold,
            "R_lidar": self.R_lidar,
            "stop_lines": stop,
            "stop_decel": self.stop_decel,
            "body_rows": body,
        }
        return ParameterLayout(n_phases, n_lines, n_body).pack(values)


@dataclass(frozen=True)
class OCPBounds:
    """Per-solve bounds that are not parameters: mode, the horizon of Eq. (13) and the lowest
    planned speed (max of U_min, Eq. 8, and ``U_floor``); ``s_max`` the steering-rate bound of
    Eq. (7) [rad/s], the vehicle's ``s_max`` unless given (``PlannerSettings.steer_rate``)."""

    constant_speed: bool
    T_p_min: float
    T_p_max: float
    T_phase_min: float
    U_floor: float = 0.0
    s_max: float | None = None


@dataclass(frozen=True)
class _Symbols:
    """The NLP parameters as named symbols (``ParameterLayout.split``)."""

    xi0: ca.SX
    goal: ca.SX
    phi_g: ca.SX
    regions: list
    weights: dict
    U_threshold: ca.SX
    R_lidar: ca.SX
    stop_lines: ca.SX
    stop_decel: ca.SX
    body_rows: list


class MultiPhaseOCP:
    """The NLP of one shape: its equations, laid out by ``transcription``."""

    def __init__(self, shape: OCPShape, vehicle: VehicleParams, symbolic: str = "SX") -> None:
        self.shape = shape
        self.vehicle = vehicle
        self.blend = low_speed_blend(shape.low_speed)
        self.mesh = HPMesh.uniform(shape.intervals, shape.degree)
        self.sym = ca.SX if symbolic == "SX" else ca.MX
        self.layout = DecisionLayout(shape)
        self.parameters = ParameterLayout(shape.n_phases, shape.n_lines, shape.n_body)
        self._g = RowLayout()
        self.nlp = self._build()
        self.lbg, self.ubg = self._g.bounds()

    # ----- layout (transcription) -----
    @property
    def n_w(self) -> int:
        return self.layout.n_w

    @property
    def n_p(self) -> int:
        """Length of the parameter vector (``OCPParameters.vector``)."""
        return self.parameters.n_p

    def unpack(self, w: np.ndarray, xi0: np.ndarray) -> NodeSolution:
        return self.layout.unpack(w, xi0)

    def pack(self, sol: NodeSolution) -> np.ndarray:
        return self.layout.pack(sol)

    def rows(self, name: str) -> slice:
        return self._g.slices[name]

    def node_times(self, durations: np.ndarray) -> np.ndarray:
        """Time of every state node for given phase durations."""
        starts = np.concatenate(([0.0], np.cumsum(durations)[:-1]))
        local = (self.mesh.tau[:-1] + 1.0) / 2.0
        t = [starts[i] + durations[i] * local for i in range(self.shape.n_phases)]
        return np.concatenate((*t, [float(np.sum(durations))]))

    # ----- the NLP -----
    def _build(self) -> dict:
        w = self.sym.sym("w", self.n_w)
        par = self.sym.sym("p", self.n_p)
        P = _Symbols(**self.parameters.split(par))
        X, Z, durations, slack = self.layout.symbols(w, P.xi0)
        cost_integral, point_costs = self._collocation(X, Z, durations, P)
        self._g.add("region", self._region_rows(X, slack, P), -np.inf, 0.0)
        if self.shape.n_rear:
            self._g.add("body", self._body_rows(X, slack, P), -np.inf, 0.0)
        self._path_rows(X[:, 1:])
        self._terminal_rows(X[:, -1], durations, P)
        terminal = self._terminal_cost(X[:, -1], ca.sum1(durations), P)
        slack_costs = P.weights["w_slack"] * slack
        J = terminal + cost_integral + P.weights["w_slack"] * ca.sum1(slack)
        # J as a sum of terms that each belong to one node or the end (``stages``).
        self.cost_terms = {
            "x": w, "p": par, "terms": ca.vertcat(terminal, point_costs, slack_costs),
        }  # fmt: skip
        return {"x": w, "p": par, "f": J, "g": self._g.g()}

    def _collocation(
        self, X: ca.SX, Z: ca.SX, durations: ca.SX, P: _Symbols
    ) -> tuple[ca.SX, ca.SX]:
        """Dynamics defects (Eq. 2, 14) per phase; returns the quadrature of Eq. (29)-(31) and
        its terms, one per collocation point.

        Phase i maps tau in [-1, 1] to [T_{i-1}, T_i]: D X_i = (T_i - T_{i-1}) / 2 f(X_i, Z_i).
        """
        s = self.shape
        model = self._model_function()
        D, quad = ca.DM(self.mesh.D), ca.DM(self.mesh.w).T
        weights = ca.vertcat(*P.weights.values())
        defects, integral, points = [], 0, []
        for i in range(s.n_phases):
            Xi = X[:, i * s.n_col : (i + 1) * s.n_col + 1]
            Zi = Z[:, i * s.n_col : (i + 1) * s.n_col]
            f, integrand = model(Xi[:, :-1], Zi, P.goal, P.phi_g, weights)
            defects.append(ca.mtimes(Xi, D.T) - durations[i] / 2 * f)
            integral += durations[i] / 2 * ca.mtimes(quad, integrand.T)
            points.append(durations[i] / 2 * (quad * integrand).T)
        self._g.add("dynamics", ca.horzcat(*defects), 0.0, 0.0)
        return integral, ca.vertcat(*points)

    def _region_rows(self, X: ca.SX, slack: ca.SX, P: _Symbols) -> ca.SX:
        """A x + B y - C - slack <= 0 (Eq. 4, 22) at every node of each phase, its ends included.

        The node shared by phases i and i+1 carries both sets, so the switch lies in both
        sub-regions; the measured start (node 0) is no decision and carries none. At the end
        node the lines marked in ``stop_lines`` are kept by the stopping distance as well
        (``stop_distance(U(T_p))``): the truck can still brake to rest before them, whatever
        its heading there.

        With the body footprint the point is the front circle's centre, d_0 ahead of the front
        axle point, and the rows come shrunk by the circles' ``shrink`` (``footprint``).
        """
        s = self.shape
        x, y = self._centres(X, s.circles[0] if s.circles else 0.0)
        rows = []
        for i, abc in enumerate(P.regions):
            for node in range(max(i * s.n_col, 1), (i + 1) * s.n_col + 1):
                rows.append(abc[:, 0] * x[node] + abc[:, 1] * y[node] - abc[:, 2]
                            - slack[node - 1])  # fmt: skip
        stop = stop_distance(X[IU, -1], P.stop_decel, self.vehicle.J_max)
        rows[-1] = rows[-1] + P.stop_lines * stop
        return ca.vertcat(*rows)

    def _centres(self, X: ca.SX, offset: float) -> tuple[ca.SX, ca.SX]:
        """x, y of the point ``offset`` [m] ahead of the front axle point along the heading at
        every node (the front axle point itself for offset 0)."""
        if offset == 0.0:
            return X[IX, :], X[IY, :]
        return (X[IX, :] + offset * ca.cos(X[IPSI, :]),
                X[IY, :] + offset * ca.sin(X[IPSI, :]))  # fmt: skip

    def _body_rows(self, X: ca.SX, slack: ca.SX, P: _Symbols) -> ca.SX:
        """A c_x + B c_y - C - slack <= 0 for every rear body circle's centre c at every node
        but node 0, each with the rows ``body_rows`` chosen for it (Eq. 22 for a circle,
        ``footprint``); node by node, circle by circle, sharing the node's slack. A centre q
        metres behind the start line is let off by ``footprint.behind_start(q)``."""
        s = self.shape
        rear = [self._centres(X, d) for d in s.circles[1:]]
        ahead = ca.vertcat(ca.cos(X[IPSI, 0]), ca.sin(X[IPSI, 0]))
        rows = []
        for node in range(1, s.n_nodes):
            for j, (x, y) in enumerate(rear):
                abc = P.body_rows[(node - 1) * s.n_rear + j]
                q = (x[node] - X[IX, 0]) * ahead[0] + (y[node] - X[IY, 0]) * ahead[1]
                rows.append(abc[:, 0] * x[node] + abc[:, 1] * y[node] - abc[:, 2]
                            - slack[node - 1] - behind_start(q))  # fmt: skip
        return ca.vertcat(*rows)

    def _path_rows(self, X: ca.SX) -> None:
        """Rear lift-off (Eq. 5, 23) and the acceleration envelope (Eq. 9, 24-25) at the nodes."""
        p = self.vehicle
        self._g.add("lift_off", self._rear_margin_function()(X) / LOAD_SCALE, 0.0, np.inf)
        U, a_x = X[IU, :], X[IAX, :]
        self._g.add("a_x_max", a_x - a_x_max(U, p.envelope), -np.inf, 0.0)
        self._g.add("a_x_min", a_x - a_x_min(U, p.envelope), 0.0, np.inf)

    def _terminal_rows(self, end: ca.SX, durations: ca.SX, P: _Symbols) -> None:
        """U(T_p) <= U_threshold (Eq. 11), |p(T_p) - p(0)| <= R_lidar (Eq. 12), T_p (Eq. 13)."""
        self._g.add("terminal_speed", end[IU] - P.U_threshold, -np.inf, 0.0)
        d_end = end[[IX, IY]] - P.xi0[[IX, IY]]
        self._g.add("range", ca.sumsqr(d_end) / P.R_lidar**2 - 1.0, -np.inf, 0.0)
        self._g.add("horizon", ca.sum1(durations), 0.0, np.inf)

    def _terminal_cost(self, end: ca.SX, T_p: ca.SX, P: _Symbols) -> ca.SX:
        """The terms of J (Eq. 26-28) at the plan's end; J adds the integral and the L1
        penalty on the sub-region slacks."""
        wt = P.weights
        s_0 = ca.sqrt(ca.sumsqr(P.xi0[[IX, IY]] - P.goal) + GOAL_SMOOTHING**2)
        d2_T = ca.sumsqr(end[[IX, IY]] - P.goal)
        s_T = ca.sqrt(d2_T + GOAL_SMOOTHING**2)
        to_goal = P.goal - end[[IX, IY]]
        at_goal = d2_T < AT_GOAL**2  # atan2(0, 0) has no derivative; psi_fade is 0 there
        psi_frg = ca.atan2(
            ca.if_else(at_goal, 0.0, to_goal[1]), ca.if_else(at_goal, 1.0, to_goal[0])
        )
        psi_diff = ca.atan2(ca.sin(end[IPSI] - psi_frg), ca.cos(end[IPSI] - psi_frg))
        psi_fade = d2_T / (d2_T + PSI_FADE_DISTANCE**2)
        return wt["w_goal"] * s_T / s_0 + wt["w_psi"] * psi_fade * psi_diff**2 + wt["w_t"] * T_p

    def _model_function(self) -> ca.Function:
        """Per node: xi' (Eq. 14, blended at low speed by the shape's ``low_speed``) and the
        weighted integrand w_I1 I1 + w_I2 I2 + w_I3 I3."""
        p = self.vehicle
        sym = ca.SX
        xi, zeta = sym.sym("xi", N_STATE), sym.sym("zeta", N_CONTROL)
        goal, phi_g = sym.sym("goal", 2), sym.sym("phi_g")
        wv = sym.sym("weights", len(WEIGHT_NAMES))
        wt = dict(zip(WEIGHT_NAMES, ca.vertsplit(wv), strict=True))
        F = loads(xi, p, self.blend)
        I1 = 2 + ca.tanh(-(F.F_zrl - wt["a"]) / wt["b"]) + ca.tanh(-(F.F_zrr - wt["a"]) / wt["b"])
        I2 = (ca.sin(phi_g) * (xi[IX] - goal[0]) - ca.cos(phi_g) * (xi[IY] - goal[1])) ** 2
        I3 = wt["w_s"] * zeta[0] ** 2 + wt["w_delta"] * xi[IDELTA] ** 2 + wt["w_J"] * zeta[1] ** 2
        integrand = wt["w_I1"] * I1 + wt["w_I2"] * I2 + wt["w_I3"] * I3
        node = ca.Function(
            "node", [xi, zeta, goal, phi_g, wv], [rhs(xi, zeta, p, self.blend), integrand]
        )
        return node.map(self.shape.n_col)

    def _rear_margin_function(self) -> ca.Function:
        """Rear lift-off margins F_zrl - F_z,threshold, F_zrr - F_z,threshold, Eq. (23)."""
        xi = ca.SX.sym("xi", N_STATE)
        F = loads(xi, self.vehicle, self.blend)
        margins = ca.vertcat(*rear_lift_off_margins(F, self.vehicle))
        return ca.Function("rear_margins", [xi], [margins]).map(self.shape.n_nodes - 1)

    # ----- bounds -----
    def bounds(self, b: OCPBounds) -> dict[str, np.ndarray]:
        """lbx, ubx, lbg, ubg for one solve (mode and horizon bounds, Eq. 6-8, 10, 11, 13)."""
        p = self.vehicle
        big = np.inf
        U_lo = max(p.U_min, b.U_floor)
        x_lo = np.array([-big, -big, -big, U_lo, -big, -big, -p.delta_max, -6.0])
        x_hi = np.array([big, big, big, p.U_max, big, big, p.delta_max, 4.0])
        J_lim = 0.0 if b.constant_speed else p.J_max
        s_max = p.s_max if b.s_max is None else b.s_max
        z_lo, z_hi = np.array([-s_max, -J_lim]), np.array([s_max, J_lim])
        lbx = self.layout.tile(x_lo, z_lo, b.T_phase_min, 0.0)
        ubx = self.layout.tile(x_hi, z_hi, b.T_p_max, big)
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        lbg[self.rows("horizon")] = b.T_p_min
        ubg[self.rows("horizon")] = b.T_p_max
        if b.constant_speed:
            ubg[self.rows("terminal_speed")] = np.inf
        return {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
