"""The multi-phase OCP of paper Eq. (1)-(13) with the cost of Eq. (26)-(31), as one NLP.

LGR (hp) collocation per phase; the phases share their boundary state node, which gives the
continuity of Eq. (3) and puts the switching point in both sub-regions. The NLP is built once per
``OCPShape``; everything that changes between replans is an NLP parameter (``OCPParameters``),
and the mode and horizon bounds are constraint bounds (``OCPBounds``): neither rebuilds it.

Positions are in a frame translated to the start, so the values stay small; the sub-region rows
are normalised so a slack is a distance in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from agv_core.planning.collocation import HPMesh
from agv_core.planning.settings import WEIGHT_NAMES, Weights
from agv_core.vehicle.envelope import a_x_max, a_x_min
from agv_core.vehicle.loads import rear_lift_off_margins
from agv_core.vehicle.params import VehicleParams
from agv_core.vehicle.planning_model import N_CONTROL, N_STATE, loads, rhs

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
class OCPShape:
    """What a solver is built for: phases, hp mesh per phase, padded lines per sub-region."""

    n_phases: int
    intervals: int
    degree: int
    n_lines: int

    @property
    def n_col(self) -> int:
        """Collocation points per phase."""
        return self.intervals * self.degree

    @property
    def n_nodes(self) -> int:
        """State points of the whole horizon, the initial one included."""
        return self.n_phases * self.n_col + 1

    @property
    def n_variables(self) -> int:
        """Decision variables of the NLP: states at the free nodes, controls at the collocation
        points, phase durations and one slack per free node."""
        n_free = self.n_nodes - 1
        return N_STATE * n_free + N_CONTROL * self.n_phases * self.n_col + self.n_phases + n_free


@dataclass(frozen=True)
class OCPParameters:
    """Numeric values of the NLP parameters for one solve (local, start-translated frame).

    ``xi0``: the initial state of Eq. (3); ``regions``: (n_phases, n_lines, 3) rows
    [A, B, C] with A x + B y <= C (Eq. 22); ``goal``, ``phi_g``: target and approach direction.
    ``stop_lines``: (n_lines,) 1 for the rows of the last sub-region that the plan's end must
    keep at least the stopping distance (braking at ``stop_decel`` m/s^2) from, 0 for the
    others; None: all 0.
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

    def vector(self) -> np.ndarray:
        n_lines = np.shape(self.regions)[1]
        stop = np.zeros(n_lines) if self.stop_lines is None else self.stop_lines
        return np.concatenate(
            (
                np.asarray(self.xi0, float),
                np.asarray(self.goal, float),
                [self.phi_g],
                np.asarray(self.regions, float).ravel(),
                self.weights.as_tuple(),
                [self.U_threshold, self.R_lidar],
                np.asarray(stop, float).ravel(),
                [self.stop_decel],
            )
        )


@dataclass(frozen=True)
class OCPBounds:
    """Per-solve bounds that are not parameters: mode, the horizon of Eq. (13) and the lowest
    planned speed (max of U_min, Eq. 8, and ``U_floor``)."""

    constant_speed: bool
    T_p_min: float
    T_p_max: float
    T_phase_min: float
    U_floor: float = 0.0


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


@dataclass(frozen=True)
class _Symbols:
    """The NLP parameter vector split into named symbols."""

    xi0: ca.SX
    goal: ca.SX
    phi_g: ca.SX
    regions: list
    weights: dict
    U_threshold: ca.SX
    R_lidar: ca.SX
    stop_lines: ca.SX
    stop_decel: ca.SX


class MultiPhaseOCP:
    """The NLP of one shape: symbols, constraint rows and their default bounds."""

    def __init__(self, shape: OCPShape, vehicle: VehicleParams, symbolic: str = "SX") -> None:
        self.shape = shape
        self.vehicle = vehicle
        self.mesh = HPMesh.uniform(shape.intervals, shape.degree)
        self.sym = ca.SX if symbolic == "SX" else ca.MX
        self._rows: dict[str, slice] = {}
        self._lbg: list[np.ndarray] = []
        self._ubg: list[np.ndarray] = []
        self._g: list[ca.SX] = []
        self.nlp = self._build()

    # ----- layout of the decision vector w = [X(:, 1:), Z, durations, slack] -----
    @property
    def n_w(self) -> int:
        return self.shape.n_variables

    def _split(self, w: ca.SX | np.ndarray) -> tuple:
        s = self.shape
        n_free = s.n_nodes - 1
        n_x, n_z = N_STATE * n_free, N_CONTROL * s.n_phases * s.n_col
        i = np.cumsum([0, n_x, n_z, s.n_phases, n_free])
        return w[i[0] : i[1]], w[i[1] : i[2]], w[i[2] : i[3]], w[i[3] : i[4]]

    def unpack(self, w: np.ndarray, xi0: np.ndarray) -> NodeSolution:
        w = np.asarray(w, float).ravel()
        xs, zs, ds, ss = self._split(w)
        X = np.column_stack((np.asarray(xi0, float), xs.reshape(-1, N_STATE).T))
        return NodeSolution(X, zs.reshape(-1, N_CONTROL).T, ds.copy(), ss.copy())

    def pack(self, sol: NodeSolution) -> np.ndarray:
        return np.concatenate((sol.X[:, 1:].T.ravel(), sol.Z.T.ravel(), sol.durations, sol.slack))

    def node_times(self, durations: np.ndarray) -> np.ndarray:
        """Time of every state node for given phase durations."""
        starts = np.concatenate(([0.0], np.cumsum(durations)[:-1]))
        local = (self.mesh.tau[:-1] + 1.0) / 2.0
        t = [starts[i] + durations[i] * local for i in range(self.shape.n_phases)]
        return np.concatenate((*t, [float(np.sum(durations))]))

    # ----- the NLP -----
    def _add(self, name: str, g: ca.SX, lb: float, ub: float) -> None:
        g = ca.vec(g)
        start = sum(len(b) for b in self._lbg)
        self._rows[name] = slice(start, start + g.shape[0])
        self._g.append(g)
        self._lbg.append(np.full(g.shape[0], lb))
        self._ubg.append(np.full(g.shape[0], ub))

    def _build(self) -> dict:
        w = self.sym.sym("w", self.n_w)
        par = self.sym.sym("p", self.n_p)
        P = self._parameters(par)
        X, Z, durations, slack = self._variables(w, P.xi0)
        cost_integral = self._collocation(X, Z, durations, P)
        self._add("region", self._region_rows(X, slack, P), -np.inf, 0.0)
        self._path_rows(X[:, 1:])
        self._terminal_rows(X[:, -1], durations, P)
        J = self._objective(X[:, -1], ca.sum1(durations), cost_integral, slack, P)
        self.lbg = np.concatenate(self._lbg)
        self.ubg = np.concatenate(self._ubg)
        return {"x": w, "p": par, "f": J, "g": ca.vertcat(*self._g)}

    @property
    def n_p(self) -> int:
        """Length of the parameter vector (``OCPParameters.vector``)."""
        s = self.shape
        return N_STATE + 3 + s.n_phases * s.n_lines * 3 + len(WEIGHT_NAMES) + 2 + s.n_lines + 1

    def _parameters(self, par: ca.SX) -> _Symbols:
        s = self.shape
        k = N_STATE + 3
        n_reg = s.n_phases * s.n_lines * 3
        rows = [
            ca.reshape(par[k + i * s.n_lines * 3 : k + (i + 1) * s.n_lines * 3], 3, s.n_lines).T
            for i in range(s.n_phases)
        ]
        w = ca.vertsplit(par[k + n_reg : k + n_reg + len(WEIGHT_NAMES)])
        j = k + n_reg + len(WEIGHT_NAMES) + 2  # after U_threshold and R_lidar
        return _Symbols(
            xi0=par[:N_STATE],
            goal=par[N_STATE : N_STATE + 2],
            phi_g=par[N_STATE + 2],
            regions=rows,
            weights=dict(zip(WEIGHT_NAMES, w, strict=True)),
            U_threshold=par[j - 2],
            R_lidar=par[j - 1],
            stop_lines=par[j : j + s.n_lines],
            stop_decel=par[j + s.n_lines],
        )

    def _variables(self, w: ca.SX, xi0: ca.SX) -> tuple:
        """States at every node (node 0 is the parameter xi0), controls, durations, slacks."""
        s = self.shape
        xs, zs, durations, slack = self._split(w)
        X = ca.horzcat(xi0, ca.reshape(xs, N_STATE, s.n_nodes - 1))
        Z = ca.reshape(zs, N_CONTROL, s.n_phases * s.n_col)
        return X, Z, durations, slack

    def _collocation(self, X: ca.SX, Z: ca.SX, durations: ca.SX, P: _Symbols) -> ca.SX:
        """Dynamics defects (Eq. 2, 14) per phase; returns the quadrature of Eq. (29)-(31).

        Phase i maps tau in [-1, 1] to [T_{i-1}, T_i]: D X_i = (T_i - T_{i-1}) / 2 f(X_i, Z_i).
        """
        s = self.shape
        model = self._model_function()
        D, quad = ca.DM(self.mesh.D), ca.DM(self.mesh.w).T
        weights = ca.vertcat(*P.weights.values())
        defects, integral = [], 0
        for i in range(s.n_phases):
            Xi = X[:, i * s.n_col : (i + 1) * s.n_col + 1]
            Zi = Z[:, i * s.n_col : (i + 1) * s.n_col]
            f, integrand = model(Xi[:, :-1], Zi, P.goal, P.phi_g, weights)
            defects.append(ca.mtimes(Xi, D.T) - durations[i] / 2 * f)
            integral += durations[i] / 2 * ca.mtimes(quad, integrand.T)
        self._add("dynamics", ca.horzcat(*defects), 0.0, 0.0)
        return integral

    def _region_rows(self, X: ca.SX, slack: ca.SX, P: _Symbols) -> ca.SX:
        """A x + B y - C - slack <= 0 (Eq. 4, 22) at every node of each phase, its ends included.

        The node shared by phases i and i+1 carries both sets, so the switch lies in both
        sub-regions; the measured start (node 0) is no decision and carries none. At the end
        node the lines marked in ``stop_lines`` are kept by the stopping distance as well
        (``stop_distance(U(T_p))``): the truck can still brake to rest before them, whatever
        its heading there.
        """
        s = self.shape
        rows = []
        for i, abc in enumerate(P.regions):
            for node in range(max(i * s.n_col, 1), (i + 1) * s.n_col + 1):
                rows.append(abc[:, 0] * X[IX, node] + abc[:, 1] * X[IY, node] - abc[:, 2]
                            - slack[node - 1])  # fmt: skip
        stop = stop_distance(X[IU, -1], P.stop_decel, self.vehicle.J_max)
        rows[-1] = rows[-1] + P.stop_lines * stop
        return ca.vertcat(*rows)

    def _path_rows(self, X: ca.SX) -> None:
        """Rear lift-off (Eq. 5, 23) and the acceleration envelope (Eq. 9, 24-25) at the nodes."""
        p = self.vehicle
        self._add("lift_off", self._rear_margin_function()(X) / LOAD_SCALE, 0.0, np.inf)
        U, a_x = X[IU, :], X[IAX, :]
        self._add("a_x_max", a_x - a_x_max(U, p.envelope), -np.inf, 0.0)
        self._add("a_x_min", a_x - a_x_min(U, p.envelope), 0.0, np.inf)

    def _terminal_rows(self, end: ca.SX, durations: ca.SX, P: _Symbols) -> None:
        """U(T_p) <= U_threshold (Eq. 11), |p(T_p) - p(0)| <= R_lidar (Eq. 12), T_p (Eq. 13)."""
        self._add("terminal_speed", end[IU] - P.U_threshold, -np.inf, 0.0)
        d_end = end[[IX, IY]] - P.xi0[[IX, IY]]
        self._add("range", ca.sumsqr(d_end) / P.R_lidar**2 - 1.0, -np.inf, 0.0)
        self._add("horizon", ca.sum1(durations), 0.0, np.inf)

    def _objective(
        self, end: ca.SX, T_p: ca.SX, integral: ca.SX, slack: ca.SX, P: _Symbols
    ) -> ca.SX:
        """J of Eq. (26)-(28) plus the L1 penalty on the sub-region slacks."""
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
        return (
            wt["w_goal"] * s_T / s_0
            + wt["w_psi"] * psi_fade * psi_diff**2
            + wt["w_t"] * T_p
            + integral
            + wt["w_slack"] * ca.sum1(slack)
        )

    def _model_function(self) -> ca.Function:
        """Per node: xi' (Eq. 14) and the weighted integrand w_I1 I1 + w_I2 I2 + w_I3 I3."""
        p = self.vehicle
        sym = ca.SX
        xi, zeta = sym.sym("xi", N_STATE), sym.sym("zeta", N_CONTROL)
        goal, phi_g = sym.sym("goal", 2), sym.sym("phi_g")
        wv = sym.sym("weights", len(WEIGHT_NAMES))
        wt = dict(zip(WEIGHT_NAMES, ca.vertsplit(wv), strict=True))
        F = loads(xi, p)
        I1 = 2 + ca.tanh(-(F.F_zrl - wt["a"]) / wt["b"]) + ca.tanh(-(F.F_zrr - wt["a"]) / wt["b"])
        I2 = (ca.sin(phi_g) * (xi[IX] - goal[0]) - ca.cos(phi_g) * (xi[IY] - goal[1])) ** 2
        I3 = wt["w_s"] * zeta[0] ** 2 + wt["w_delta"] * xi[IDELTA] ** 2 + wt["w_J"] * zeta[1] ** 2
        integrand = wt["w_I1"] * I1 + wt["w_I2"] * I2 + wt["w_I3"] * I3
        node = ca.Function("node", [xi, zeta, goal, phi_g, wv], [rhs(xi, zeta, p), integrand])
        return node.map(self.shape.n_col)

    def _rear_margin_function(self) -> ca.Function:
        """Rear lift-off margins F_zrl - F_z,threshold, F_zrr - F_z,threshold, Eq. (23)."""
        xi = ca.SX.sym("xi", N_STATE)
        margins = ca.vertcat(*rear_lift_off_margins(loads(xi, self.vehicle), self.vehicle))
        return ca.Function("rear_margins", [xi], [margins]).map(self.shape.n_nodes - 1)

    # ----- bounds -----
    def bounds(self, b: OCPBounds) -> dict[str, np.ndarray]:
        """lbx, ubx, lbg, ubg for one solve (mode and horizon bounds, Eq. 6-8, 10, 11, 13)."""
        s, p = self.shape, self.vehicle
        n_free = s.n_nodes - 1
        big = np.inf
        U_lo = max(p.U_min, b.U_floor)
        x_lo = np.array([-big, -big, -big, U_lo, -big, -big, -p.delta_max, -6.0])
        x_hi = np.array([big, big, big, p.U_max, big, big, p.delta_max, 4.0])
        J_lim = 0.0 if b.constant_speed else p.J_max
        z_lo, z_hi = np.array([-p.s_max, -J_lim]), np.array([p.s_max, J_lim])
        n_z = s.n_phases * s.n_col
        lbx = np.concatenate(
            (np.tile(x_lo, n_free), np.tile(z_lo, n_z), np.full(s.n_phases, b.T_phase_min),
             np.zeros(n_free))
        )  # fmt: skip
        ubx = np.concatenate(
            (np.tile(x_hi, n_free), np.tile(z_hi, n_z), np.full(s.n_phases, b.T_p_max),
             np.full(n_free, big))
        )  # fmt: skip
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        lbg[self._rows["horizon"]] = b.T_p_min
        ubg[self._rows["horizon"]] = b.T_p_max
        if b.constant_speed:
            ubg[self._rows["terminal_speed"]] = np.inf
        return {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}

    def rows(self, name: str) -> slice:
        return self._rows[name]
