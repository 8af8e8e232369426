"""Fit the plant's powertrain to the paper's Figs. 11-12 (how the defaults were chosen).

    python scripts/tune_powertrain.py [--evaluations N]

Free parameters: full-load torque level, final drive, first-gear ratio and its upshift speed,
torque-converter capacity factor, stall torque ratio and coupling speed ratio, drag area.
Cost: the largest relative error of full-throttle acceleration against Eq. (24) over 5..25 m/s,
plus half its RMS, plus 0.1 per m/s of top-speed error against 30.4 m/s. Nelder-Mead; each
evaluation is a 70 s full-throttle run of the plant (about a second).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
from scipy.optimize import minimize

from agv_core.plant import experiments as ex
from agv_core.plant.params import PlantParams, PowertrainParams
from agv_core.plant.plant import Plant
from agv_core.vehicle.envelope import a_x_max

SPEEDS = np.arange(5.0, 25.01, 2.5)
TOP_SPEED = 30.4


def powertrain(z: np.ndarray) -> PowertrainParams:
    T0, final_drive, first_gear, upshift, capacity, stall_ratio, coupling, rho_CdA = z
    return replace(
        PowertrainParams(),
        engine_rpm=(0.0, 1000.0, 3000.0, 3200.0, 3400.0),
        engine_torque=(0.75 * T0, T0, 0.9 * T0, 0.6 * T0, 0.0),
        final_drive=final_drive,
        gear_ratios=(first_gear, 1.0),
        upshift_speeds=(upshift,),
        tc_speed_ratio=(0.0, coupling, 0.9, 0.97, 1.0),
        tc_capacity=(capacity, capacity, 1.3 * capacity, 2.5 * capacity, 5.0 * capacity),
        tc_torque_ratio=(stall_ratio, 1.0, 1.0, 1.0, 1.0),
        rho_CdA=rho_CdA,
    )


def cost(z: np.ndarray) -> float:
    if min(z) <= 0 or z[2] < 1.0 or z[5] < 1.0 or z[6] >= 0.9:
        return 10.0
    plant = Plant(PlantParams(powertrain=powertrain(z)))
    rec = ex.full_throttle(plant, duration=70.0)
    env = plant.params.vehicle.envelope
    errors = []
    for U in SPEEDS:
        near = np.abs(rec.u - U) < 0.5
        a = float(np.mean(rec.a_x[near])) if near.any() else 0.0
        errors.append((a - a_x_max(U, env)) / a_x_max(U, env))
    e = np.array(errors)
    value = np.max(np.abs(e)) + 0.5 * np.sqrt(np.mean(e**2)) + 0.1 * abs(rec.u.max() - TOP_SPEED)
    print(np.round(z, 3).tolist(), f"cost {value:.4f} top {rec.u.max():.2f}", flush=True)
    return float(value)


def main() -> None:
    parser = argparse.ArgumentParser(description="Fit the powertrain to the paper's Figs. 11-12.")
    parser.add_argument("--evaluations", type=int, default=200)
    args = parser.parse_args()
    start = np.array([420.0, 5.0, 1.6, 9.0, 12.0, 1.8, 0.6, 2.6])
    result = minimize(cost, start, method="Nelder-Mead", options={"maxfev": args.evaluations})
    print("best:", np.round(result.x, 3).tolist(), f"cost {result.fun:.4f}")


if __name__ == "__main__":
    main()
