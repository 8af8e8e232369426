"""The transcription layout: one parameter table read by both the numeric and symbolic sides."""

import casadi as ca
import numpy as np
import pytest

from agv_core.planning import OCPParameters, OCPShape, Weights
from agv_core.planning.ocp import MultiPhaseOCP
from agv_core.planning.transcription import DecisionLayout, NodeSolution, ParameterLayout
from agv_core.vehicle.params import VehicleParams


def test_parameters_packed_by_value_come_back_by_name():
    # 2 phases, 3 lines: 8 + 2 + 1 + 18 + 12 + 1 + 1 + 3 + 1 = 47 entries.
    layout = ParameterLayout(2, 3)
    assert layout.n_p == 47
    regions = np.arange(18.0).reshape(2, 3, 3)
    params = OCPParameters(
        xi0=np.arange(8.0) + 100.0, goal=np.array([7.0, -7.0]), phi_g=0.25, regions=regions,
        weights=Weights(w_t=0.5), U_threshold=19.0, R_lidar=80.0,
        stop_lines=np.array([0.0, 1.0, 0.0]), stop_decel=2.5,
    )  # fmt: skip
    named = layout.split(ca.DM(params.vector()))
    np.testing.assert_array_equal(np.asarray(named["xi0"]).ravel(), np.arange(8.0) + 100.0)
    np.testing.assert_array_equal(np.asarray(named["goal"]).ravel(), [7.0, -7.0])
    assert float(named["phi_g"]) == 0.25
    # Phase 1's second line is the row [A, B, C] = [3, 4, 5].
    np.testing.assert_array_equal(np.asarray(named["regions"][1])[1], [12.0, 13.0, 14.0])
    np.testing.assert_array_equal(np.asarray(named["regions"][0])[1], [3.0, 4.0, 5.0])
    assert float(named["weights"]["w_t"]) == 0.5
    assert float(named["weights"]["w_slack"]) == 100.0
    assert float(named["U_threshold"]) == 19.0
    assert float(named["R_lidar"]) == 80.0
    np.testing.assert_array_equal(np.asarray(named["stop_lines"]).ravel(), [0.0, 1.0, 0.0])
    assert float(named["stop_decel"]) == 2.5


def test_a_parameter_of_the_wrong_length_is_refused():
    params = OCPParameters(
        xi0=np.zeros(7), goal=np.zeros(2), phi_g=0.0, regions=np.zeros((1, 4, 3)),
        weights=Weights(), U_threshold=20.0, R_lidar=100.0,
    )  # fmt: skip
    with pytest.raises(ValueError, match="xi0"):
        params.vector()


def test_decision_vector_round_trip_and_the_nlp_sizes_follow_the_layout():
    shape = OCPShape(2, 1, 3, 4)
    layout = DecisionLayout(shape)
    # 6 free nodes x 8 states + 6 points x 2 controls + 2 durations + 6 slacks.
    assert layout.n_w == 48 + 12 + 2 + 6
    rng = np.random.default_rng(3)
    sol = NodeSolution(rng.normal(size=(8, 7)), rng.normal(size=(2, 6)), np.array([1.0, 2.0]),
                       rng.random(6))  # fmt: skip
    back = layout.unpack(layout.pack(sol), sol.X[:, 0])
    for a, b in zip((sol.X, sol.Z, sol.durations, sol.slack), (back.X, back.Z, back.durations,
                    back.slack), strict=True):  # fmt: skip
        np.testing.assert_array_equal(a, b)
    ocp = MultiPhaseOCP(shape, VehicleParams())
    assert ocp.nlp["x"].shape[0] == layout.n_w
    assert ocp.nlp["p"].shape[0] == ParameterLayout(2, 4).n_p
    # Constraint blocks tile g without gaps: the last block ends at g's length.
    assert ocp.rows("horizon").stop == ocp.nlp["g"].shape[0] == len(ocp.lbg)
