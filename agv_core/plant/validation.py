"""The paper's plant figures measured on the 14-DoF plant (paper Figs. 7-12).

- Fig. 11: full throttle from rest reaches a top speed (paper 30.4 m/s), then full brake.
- Fig. 12: full-throttle and full-brake acceleration against Eq. (24)-(25) over 5..25 m/s.
- Fig. 7: longitudinal load transfer from constant-throttle and constant-brake runs, fitted with
  a line through the origin (K_zx, paper 806 N/(m/s^2)).
- Figs. 8-9: lateral load transfer from sinusoidal steering with a slowly varying speed (K_zyf,
  K_zyr, paper 675 and 1076), and the error of the rear-left load predicted by Eq. (17).
- Speed: wall-clock and CPU seconds per simulated second of the plant (60 s of the Fig. 9
  manoeuvre).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from agv_core.plant import experiments as ex
from agv_core.plant.plant import Plant
from agv_core.vehicle.envelope import a_x_max, a_x_min
from agv_core.vehicle.params import VehicleParams

PAPER = {
    "top_speed_mps": 30.4,
    "kzx": 806.0,
    "kzyf": 675.0,
    "kzyr": 1076.0,
    "fz_rl_pred_rel_rms": 0.05,
}
ENVELOPE_SPEEDS = np.arange(5.0, 25.01, 2.5)


def slope_through_origin(a: np.ndarray, dF: np.ndarray) -> float:
    """Least-squares slope of dF = K a (the dashed lines of paper Figs. 7-8)."""
    return float(np.sum(a * dF) / np.sum(a * a))


def binned_mean(speed: np.ndarray, value: np.ndarray, at: float, half_width: float = 0.5) -> float:
    inside = np.abs(speed - at) < half_width
    return float(np.mean(value[inside])) if inside.any() else float("nan")


def envelope_error(plant: Plant, vehicle: VehicleParams) -> tuple[float, list[tuple]]:
    throttle = ex.full_throttle(plant, duration=60.0)
    brake = ex.full_brake(plant, speed=29.5)
    rows, worst = [], 0.0
    for U in ENVELOPE_SPEEDS:
        up, down = a_x_max(U, vehicle.envelope), a_x_min(U, vehicle.envelope)
        got_up = binned_mean(throttle.u, throttle.a_x, U)
        settled = brake.t > 4.0 * plant.params.actuators.tau_brake
        got_down = binned_mean(brake.u[settled], brake.a_x[settled], U)
        err = max(abs(got_up - up) / abs(up), abs(got_down - down) / abs(down))
        worst = max(worst, err)
        rows.append((U, got_up, up, got_down, down))
    return worst, rows


def longitudinal_transfer(plant: Plant, vehicle: VehicleParams) -> float:
    """K_zx from the two simulation sets of paper Fig. 7 (settled samples only)."""
    a, dF = [], []
    F_zr0 = vehicle.balanced_axle_loads()[1]  # the plant's own rear load at rest
    for level in (0.2, 0.4, 0.6, 0.8, 1.0):
        for throttle, brake, speed in ((level, 0.0, 5.0), (0.0, level, 28.0)):
            rec = ex.constant_pedal(plant, throttle, brake, speed, duration=30.0)
            settled = rec.t > 1.0
            a.append(rec.a_x[settled])
            dF.append(rec.F_z[settled, 2] + rec.F_z[settled, 3] - F_zr0)
    return slope_through_origin(np.concatenate(a), np.concatenate(dF))


def lateral_transfer(plant: Plant, vehicle: VehicleParams) -> tuple[float, float, float, float]:
    """K_zyf, K_zyr (paper Fig. 8) and the Eq. (17) prediction error (paper Fig. 9)."""
    rec = ex.sine_steer(plant)
    settled = rec.t > 5.0
    a_y = rec.a_y[settled]
    F = rec.F_z[settled]
    kzyf = slope_through_origin(a_y, (F[:, 1] - F[:, 0]) / 2.0)
    kzyr = slope_through_origin(a_y, (F[:, 3] - F[:, 2]) / 2.0)
    # the planning model's Eq. (17), with its own static load
    predicted = 0.5 * (vehicle.F_zr0 + vehicle.K_zx * rec.a_x[settled]) - vehicle.K_zyr * a_y
    rel_rms = float(np.sqrt(np.mean((predicted - F[:, 2]) ** 2)) / np.sqrt(np.mean(F[:, 2] ** 2)))
    return kzyf, kzyr, rel_rms, float(np.max(np.abs(a_y)))


def time_per_sim_second(plant: Plant, sim_seconds: float = 60.0) -> tuple[float, float]:
    """(wall, CPU) seconds per simulated second of the Fig. 9 manoeuvre. The CPU time is this
    thread's (``time.thread_time``): on a loaded machine the time spent waiting for a core
    counts in the wall time only."""
    wall, cpu = time.perf_counter(), time.thread_time()
    ex.sine_steer(plant, duration=sim_seconds)
    return (time.perf_counter() - wall) / sim_seconds, (time.thread_time() - cpu) / sim_seconds


@dataclass(frozen=True)
class ValidationReport:
    figures: dict[str, float]
    envelope_rows: list[tuple[float, float, float, float, float]]
    a_y_peak: float

    def table(self) -> str:
        lines = [f"{'figure':<28}{'measured':>12}{'paper':>12}{'ratio':>9}"]
        for key, value in self.figures.items():
            paper = PAPER.get(key)
            ratio = f"{value / paper:9.3f}" if paper else " " * 9
            paper_text = f"{paper:12.3f}" if paper else f"{'-':>12}"
            lines.append(f"{key:<28}{value:12.4f}{paper_text}{ratio}")
        lines.append(
            f"(lateral acceleration in the Fig. 9 manoeuvre reached {self.a_y_peak:.2f} m/s^2)"
        )
        lines.append(
            f"\n{'U [m/s]':>8}{'a_max plant':>13}{'Eq. 24':>9}{'a_min plant':>13}{'Eq. 25':>9}"
        )
        for U, got_up, up, got_down, down in self.envelope_rows:
            lines.append(f"{U:8.1f}{got_up:13.3f}{up:9.3f}{got_down:13.3f}{down:9.3f}")
        return "\n".join(lines)


def validate(plant: Plant | None = None) -> ValidationReport:
    """Run every manoeuvre and collect the figures under the keys of the bench's JSON."""
    plant = plant or Plant()
    vehicle = plant.params.vehicle
    top = float(np.max(ex.full_throttle(plant, duration=80.0).u))
    envelope_err, envelope_rows = envelope_error(plant, vehicle)
    kzx = longitudinal_transfer(plant, vehicle)
    kzyf, kzyr, rel_rms, a_y_peak = lateral_transfer(plant, vehicle)
    wall, cpu = time_per_sim_second(plant)
    figures = {
        "top_speed_mps": top,
        "kzx": kzx,
        "kzyf": kzyf,
        "kzyr": kzyr,
        "fz_rl_pred_rel_rms": rel_rms,
        "accel_envelope_max_rel_err": envelope_err,
        "plant_wall_per_sim_s": wall,
        "plant_cpu_per_sim_s": cpu,
    }
    return ValidationReport(figures, envelope_rows, a_y_peak)
