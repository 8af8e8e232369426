"""The multi-phase OCP stage by stage, for FATROP (a structure-exploiting interior-point solver).

FATROP solves NLPs whose variables come stage by stage, (x_0, u_0, x_1, u_1, ..., x_N), whose
rows come stage by stage too (first the gap rows x_{k+1} - F_k(x_k, u_k) = 0, coefficient +1 on
x_{k+1}, then the stage's other rows, which see x_k and u_k only), and whose Lagrangian Hessian
is block diagonal by stage. ``StagedOCP`` writes the NLP of ``MultiPhaseOCP`` so:

- stage k = LGR interval k of the horizon (phase i, interval j: k = i K + j), k = 0 .. N - 1,
  N = phases x intervals, plus the end stage N;
- state x_k = [every phase's duration, the state at the interval's first node]: the durations
  are carried along (d_{k+1} - d_k = 0), so the cost and the defects of every interval see
  a duration of their own stage. Node 0 is the measured start xi0, a parameter as in
  ``MultiPhaseOCP``, so x_0 holds the durations only; x_N = [durations, end state];
- control u_k = [the states at the interval's other nodes, its last node (the next stage's
  first) included, the controls at its collocation points, the slacks of those nodes];
- gap rows x_{k+1} - [d_k, X_k(+1)] = 0; then the interval's dynamics defects (Eq. 14), its
  nodes' sub-region rows (Eq. 22; a node shared by phases i and i + 1 is the last node of a
  stage of phase i and carries both phases' rows there, with its one slack), the rear body
  circles' rows of its nodes (footprint "body"), lift-off (Eq. 23)
  and envelope rows (Eq. 24-25); the terminal rows (Eq. 11-13) in stage N.

Every row and every cost term of ``MultiPhaseOCP`` appears once, evaluated on the copies of
its stage: at a point where the copies agree (every gap row is 0) the staged NLP has the same
cost and the same rows as the original, so both have the same optima. ``arguments`` and
``results`` translate between the two layouts: FATROP is called with the original NLP's
vectors and answers in them.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from agv_core.planning.ocp import MultiPhaseOCP
from agv_core.vehicle.planning_model import N_CONTROL, N_STATE

LOG = logging.getLogger("agv_core.planning")
EXPERIMENTAL = (
    "agv-mpc: solver 'fatrop' is experimental: on some OCPs of the bench's drive FATROP 1.1.8 "
    "stops early or does not return (docs/performance.md)"
)
_warned: list[bool] = []
TERMINAL_ROWS = ("terminal_speed", "range", "horizon")
# FATROP's names of the IPOPT options that carry over (the others, such as linear_solver or
# mu_strategy, have no FATROP counterpart).
FATROP_NAMES = {
    "tol": "tolerance",
    "acceptable_tol": "tol_acceptable",
    "acceptable_iter": "acceptable_iter",
    "constr_viol_tol": "constr_viol_tol",
    "max_iter": "max_iter",
    "mu_init": "mu_init",
    "print_level": "print_level",
}
WARM_BOUND_PUSH = "warm_start_bound_push"  # IPOPT's push of a warm start: FATROP's bound_push
FATROP_SUCCESS = 0  # FATROP's return flag of a converged solve
# FATROP 1.1.8 returns flag 1 for its two other exits, an acceptable point (tol_acceptable held
# for acceptable_iter iterations) and max_iter; the steps taken tell them apart.
FATROP_NOT_CONVERGED = 1
# Largest constraint violation of an acceptable point: IPOPT's acceptable_constr_viol_tol.
ACCEPTABLE_VIOLATION = 1e-2
SUCCEEDED = "Solve_Succeeded"
ACCEPTABLE = "Solved_To_Acceptable_Level"
ITERATIONS_EXCEEDED = "Maximum_Iterations_Exceeded"


@dataclass(frozen=True)
class StageStructure:
    """FATROP's ``N``, ``nx``, ``nu``, ``ng`` (length N + 1 each; gap rows counted in nx)."""

    N: int
    nx: tuple[int, ...]
    nu: tuple[int, ...]
    ng: tuple[int, ...]

    def options(self) -> dict[str, object]:
        return {
            "structure_detection": "manual",
            "N": self.N,
            "nx": list(self.nx),
            "nu": list(self.nu),
            "ng": list(self.ng),
        }


@dataclass(frozen=True)
class _WIndex:
    """Positions of the original NLP's variables in w (``DecisionLayout``)."""

    X: int
    Z: int
    durations: int
    slack: int

    def node(self, n: int) -> list[int]:
        """The state at node n >= 1."""
        return list(range(self.X + (n - 1) * N_STATE, self.X + n * N_STATE))

    def point(self, j: int) -> list[int]:
        return list(range(self.Z + j * N_CONTROL, self.Z + (j + 1) * N_CONTROL))

    def slack_of(self, n: int) -> int:
        return self.slack + n - 1


@dataclass
class _Stages:
    """What is collected while the staged variables are laid out."""

    source: list[int] = field(default_factory=list)  # w index of each staged variable
    primary: dict[int, int] = field(default_factory=dict)  # w index -> its bounded copy
    local: list[dict[int, int]] = field(default_factory=list)  # per stage: w index -> copy

    def add(self, stage: int, w_indices: list[int], primary: bool) -> None:
        for j in w_indices:
            self.local[stage][j] = len(self.source)
            if primary:
                self.primary[j] = len(self.source)
            self.source.append(j)


class StagedOCP:
    """The NLP of a ``MultiPhaseOCP`` stage by stage (module docstring), with the maps between
    its vectors and the original's."""

    def __init__(self, ocp: MultiPhaseOCP) -> None:
        self.ocp = ocp
        s = ocp.shape
        self.N = s.n_phases * s.intervals
        sizes = ocp.layout.sizes  # w = [X, Z, durations, slack] (``DecisionLayout``)
        starts = dict(zip(sizes, np.cumsum([0, *sizes.values()])[:-1].tolist(), strict=True))
        self._w = _WIndex(starts["X"], starts["Z"], starts["durations"], starts["slack"])
        stages = self._variables()
        self.source = np.array(stages.source)
        self.primary = np.array([stages.primary[j] for j in range(ocp.n_w)])
        self.n_v = len(self.source)
        row_stage = self._row_stages()
        term_stage = self._term_stages()
        self.nlp, self.row_of, ng = self._build(stages.local, row_stage, term_stage)
        d = s.degree
        n_u = N_STATE * d + N_CONTROL * d + d
        self.structure = StageStructure(
            self.N,
            (s.n_phases, *(s.n_phases + N_STATE,) * self.N),
            (*(n_u,) * self.N, 0),
            tuple(ng),
        )
        self.n_g = sum(self.structure.nx[1:]) + sum(ng)

    # ----- layout -----
    def _variables(self) -> _Stages:
        """Stage k: x_k = [durations, X(node k d)], u_k = [X(nodes k d + 1 .. (k + 1) d),
        Z(points k d .. (k + 1) d - 1), slack(nodes k d + 1 .. (k + 1) d)]; x_N = [durations,
        X(end)]. The bounded (primary) copy of a shared node is the one in u."""
        s, w, d = self.ocp.shape, self._w, self.ocp.shape.degree
        stages = _Stages(local=[{} for _ in range(self.N + 1)])
        durations = list(range(w.durations, w.durations + s.n_phases))
        for k in range(self.N + 1):
            stages.add(k, durations, primary=k == 0)
            if k > 0:
                stages.add(k, w.node(k * d), primary=False)
            if k == self.N:
                break
            nodes = range(k * d + 1, (k + 1) * d + 1)
            stages.add(k, [j for n in nodes for j in w.node(n)], primary=True)
            points = range(k * d, (k + 1) * d)
            stages.add(k, [j for p in points for j in w.point(p)], primary=True)
            stages.add(k, [w.slack_of(n) for n in nodes], primary=True)
        return stages

    def _node_stage(self, node: int) -> int:
        """The stage whose u holds node >= 1."""
        return (node - 1) // self.ocp.shape.degree

    def _row_stages(self) -> np.ndarray:
        """The stage of every row of the original NLP (``MultiPhaseOCP.rows``)."""
        ocp, s = self.ocp, self.ocp.shape
        stage = np.full(len(ocp.lbg), -1)
        points = np.arange(s.n_phases * s.n_col)
        stage[ocp.rows("dynamics")] = np.repeat(points // s.degree, N_STATE)
        region_nodes = [
            node
            for i in range(s.n_phases)
            for node in range(max(i * s.n_col, 1), (i + 1) * s.n_col + 1)
        ]
        stage[ocp.rows("region")] = np.repeat(
            [self._node_stage(n) for n in region_nodes], s.n_lines
        )
        nodes = np.arange(1, s.n_nodes)
        node_stages = (nodes - 1) // s.degree
        if s.n_rear:  # node by node, rear circle by circle (``MultiPhaseOCP._body_rows``)
            stage[ocp.rows("body")] = np.repeat(node_stages, s.n_rear * s.n_lines)
        stage[ocp.rows("lift_off")] = np.repeat(node_stages, 2)
        for name in ("a_x_max", "a_x_min"):
            stage[ocp.rows(name)] = node_stages
        for name in TERMINAL_ROWS:
            stage[ocp.rows(name)] = self.N
        if np.any(stage < 0):
            raise ValueError("a row of the OCP has no stage")
        return stage

    def _term_stages(self) -> np.ndarray:
        """The stage of every cost term (``MultiPhaseOCP.cost_terms``): the terminal cost,
        one term per collocation point, one per slack."""
        s = self.ocp.shape
        points = np.arange(s.n_phases * s.n_col) // s.degree
        slacks = (np.arange(1, s.n_nodes) - 1) // s.degree
        return np.concatenate(([self.N], points, slacks))

    # ----- the NLP -----
    def _build(
        self, local: list[dict[int, int]], row_stage: np.ndarray, term_stage: np.ndarray
    ) -> tuple[dict, np.ndarray, list[int]]:
        """Each stage's rows and cost terms, evaluated on that stage's copies."""
        ocp = self.ocp
        nlp, terms = ocp.nlp, ocp.cost_terms
        g_of = ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])
        terms_of = ca.Function("terms", [terms["x"], terms["p"]], [terms["terms"]])
        v = ca.SX.sym("v", self.n_v)
        p = ca.SX.sym("p", ocp.n_p)
        n_dur = ocp.shape.n_phases
        rows, cost, ng = [], 0, []
        row_of = np.empty(len(ocp.lbg), dtype=int)
        n_rows = 0
        starts = self._stage_starts()
        for k in range(self.N + 1):
            w_k = ca.vertcat(*(v[local[k].get(j, self.primary[j])] for j in range(ocp.n_w)))
            if k < self.N:  # gap rows: x_{k+1} - [d_k, X_k(+1)]
                nxt = starts[k + 1]
                end_node = (k + 1) * ocp.shape.degree
                carried = [local[k][j] for j in range(self._w.durations, self._w.durations + n_dur)]
                carried += [local[k][j] for j in self._w.node(end_node)]
                gap = v[nxt : nxt + len(carried)] - ca.vertcat(*(v[i] for i in carried))
                rows.append(gap)
                n_rows += len(carried)
            mine = np.flatnonzero(row_stage == k)
            rows.append(g_of(w_k, p)[mine.tolist()])
            row_of[mine] = n_rows + np.arange(len(mine))
            n_rows += len(mine)
            ng.append(len(mine))
            cost = cost + ca.sum1(terms_of(w_k, p)[np.flatnonzero(term_stage == k).tolist()])
        return {"x": v, "p": p, "f": cost, "g": ca.vertcat(*rows)}, row_of, ng

    def _stage_starts(self) -> list[int]:
        """Position in v of each stage's first variable."""
        s = self.ocp.shape
        n_u = (N_STATE + N_CONTROL + 1) * s.degree
        starts, at = [], 0
        for k in range(self.N + 1):
            starts.append(at)
            at += s.n_phases + (N_STATE if k > 0 else 0) + (n_u if k < self.N else 0)
        return starts

    # ----- translating vectors -----
    def to_stages(self, w: np.ndarray) -> np.ndarray:
        """A point of the original NLP as a staged point (every copy set)."""
        return np.asarray(w, float).ravel()[self.source]

    def from_stages(self, v: np.ndarray) -> np.ndarray:
        """The original NLP's variables from a staged point (the bounded copies)."""
        return np.asarray(v, float).ravel()[self.primary]

    def arguments(self, args: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """nlpsol arguments of the original NLP (x0, p, lbx, ubx, lbg, ubg) for the staged one.

        Only the bounded copy of a variable keeps its bounds; the gap rows are equalities.
        Multipliers (lam_x0, lam_g0) are not passed: FATROP starts its duals itself.
        """
        out: dict[str, np.ndarray] = {"p": np.asarray(args["p"], float).ravel()}
        if "x0" in args:
            out["x0"] = self.to_stages(args["x0"])
        for name, fill in (("lbx", -math.inf), ("ubx", math.inf)):
            if name in args:
                bound = np.full(self.n_v, fill)
                bound[self.primary] = np.asarray(args[name], float).ravel()
                out[name] = bound
        for name in ("lbg", "ubg"):
            if name in args:
                bound = np.zeros(self.n_g)
                bound[self.row_of] = np.asarray(args[name], float).ravel()
                out[name] = bound
        return out

    def results(self, out: Mapping[str, ca.DM]) -> dict[str, np.ndarray]:
        """The staged solver's output in the original NLP's vectors (x, f, g, lam_x, lam_g)."""
        v = np.asarray(out["x"]).ravel()
        g = np.asarray(out["g"]).ravel()
        return {
            "x": self.from_stages(v),
            "f": float(np.asarray(out["f"]).ravel()[0]),
            "g": g[self.row_of],
            "lam_x": np.asarray(out["lam_x"]).ravel()[self.primary],
            "lam_g": np.asarray(out["lam_g"]).ravel()[self.row_of],
            "gaps": self._gaps(v),
        }

    def _gaps(self, v: np.ndarray) -> float:
        """Largest difference between two copies of a variable."""
        return float(np.max(np.abs(v - self.from_stages(v)[self.source]), initial=0.0))


def fatrop_options(ipopt: Mapping[str, object], warm: bool) -> dict[str, object]:
    """FATROP's options from the planner's IPOPT options (``FATROP_NAMES``).

    The IPOPT cap (max_iter) becomes FATROP's, so the work budget counts FATROP's iterations as
    it counts IPOPT's. A warm-started solve keeps IPOPT's small mu_init and uses IPOPT's warm
    bound push as FATROP's bound_push (FATROP has no dual warm start).
    """
    out = {FATROP_NAMES[k]: v for k, v in ipopt.items() if k in FATROP_NAMES}
    for name in ("max_iter", "acceptable_iter", "print_level"):
        if name in out:
            out[name] = int(out[name])
    if warm and WARM_BOUND_PUSH in ipopt:
        out["bound_push"] = float(ipopt[WARM_BOUND_PUSH])
    return out


class FatropSolver:
    """FATROP on the staged NLP, called and answering like the original NLP's ``nlpsol``.

    ``stats()`` reports IPOPT's status names, so a caller checks one set of names: a solve is
    ``Solve_Succeeded`` only if FATROP reports success *and* the answer is finite, its rows
    hold to ``feasible_tol`` and its copies agree (a failed FATROP solve may return zeros);
    one that used up ``max_iter`` is ``Maximum_Iterations_Exceeded`` (the caller judges its
    constraint violation as for IPOPT); one that stopped earlier at an acceptable point
    (finite, rows within IPOPT's acceptable 1e-2) ``Solved_To_Acceptable_Level``; anything
    else is ``FATROP_Failed (flag ...)``.
    """

    def __init__(
        self,
        staged: StagedOCP,
        options: Mapping[str, object],
        feasible_tol: float,
        library: str | None = None,
    ) -> None:
        if not _warned:
            LOG.warning(EXPERIMENTAL)
            _warned.append(True)
        self.staged = staged
        self.options = dict(options)
        self.feasible_tol = feasible_tol
        opts = {
            **staged.structure.options(),
            "fatrop": self.options,
            "print_time": False,
            "error_on_fail": False,
        }
        name = f"fatrop_{staged.ocp.shape.n_phases}"
        self.solver = ca.nlpsol(name, "fatrop", library or staged.nlp, opts)
        nlp = staged.ocp.nlp
        self._original = ca.Function("original", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]])
        self._stats: dict[str, object] = {}

    def __call__(self, **args: np.ndarray) -> dict[str, np.ndarray]:
        """Solve from ``x0`` with parameters ``p`` and the bounds; NaN in x0 or p raises
        (FATROP's inertia correction has no way out of a NaN matrix)."""
        for name in ("x0", "p"):
            if name in args and not np.all(np.isfinite(np.asarray(args[name], float))):
                raise ValueError(f"FATROP: {name} is not finite")
        staged_args = self.staged.arguments(args)
        answer = self.solver(**staged_args)
        out = self.staged.results(answer)
        # f and g of the original NLP at the returned x: a capped iterate's copies may differ
        f, g = self._original(out["x"], staged_args["p"])
        out["f"], out["g"] = float(f), np.asarray(g).ravel()
        raw = self.solver.stats()
        violation = _violation(answer, staged_args)
        # FATROP counts its iterates, the initial one included; IPOPT (and the work budget)
        # counts the steps between them.
        steps = max(int(raw.get("iter_count", 0)) - 1, 0)
        self._stats = {
            "iter_count": steps,
            "return_status": self._status(raw, out, violation, steps),
            "fatrop_return_flag": raw.get("return_status"),
            "violation": violation,
        }
        return out

    def stats(self) -> dict[str, object]:
        return dict(self._stats)

    def _status(self, raw: Mapping[str, object], out: Mapping, violation: float, steps: int) -> str:
        finite = all(np.all(np.isfinite(out[k])) for k in ("x", "f", "g"))
        flag = raw.get("return_status")
        capped = steps >= int(self.options.get("max_iter", math.inf))
        if flag == FATROP_SUCCESS and finite:
            if violation <= self.feasible_tol:
                return SUCCEEDED
            return "FATROP_Succeeded_Infeasible"
        if capped:
            return ITERATIONS_EXCEEDED
        if flag == FATROP_NOT_CONVERGED and finite and violation <= ACCEPTABLE_VIOLATION:
            return ACCEPTABLE
        return f"FATROP_Failed (flag {flag})"


def _violation(answer: Mapping[str, ca.DM], args: Mapping[str, np.ndarray]) -> float:
    """Largest violation of a staged solution's rows and bounds (the gap rows included);
    inf if it is not finite."""
    x, g = np.asarray(answer["x"]).ravel(), np.asarray(answer["g"]).ravel()
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(g))):
        return math.inf
    parts = [0.0]
    for value, lo, hi in ((x, "lbx", "ubx"), (g, "lbg", "ubg")):
        if lo in args:
            parts.append(float(np.max(args[lo] - value, initial=0.0)))
        if hi in args:
            parts.append(float(np.max(value - args[hi], initial=0.0)))
    return max(parts)
