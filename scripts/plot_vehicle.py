"""Draw the plant's versions of the paper's Figs. 7, 8, 9, 11 and 12 into docs/img/.

python scripts/plot_vehicle.py [--out docs/img]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from agv_core.plant import experiments as ex
from agv_core.plant.plant import Plant
from agv_core.vehicle.envelope import a_x_max, a_x_min


def longitudinal_cycle(plant: Plant, out: Path) -> None:
    """Figs. 11 and 12: full throttle from rest, then full brake; envelope against Eq. 24-25."""
    up = ex.full_throttle(plant, duration=60.0)
    plant_state = plant.state
    down = ex.full_brake(plant, speed=plant_state.u)
    t = np.concatenate([up.t, up.t[-1] + down.t])
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    axes[0].plot(t, np.concatenate([up.u, down.u]))
    axes[0].axhline(30.4, ls="--", c="k", lw=0.8, label="paper: 30.4 m/s")
    axes[0].set(xlabel="t [s]", ylabel="U [m/s]", title="Fig. 11a: full throttle, full brake")
    axes[0].legend()
    axes[1].plot(t, np.concatenate([up.a_x, down.a_x]))
    axes[1].set(xlabel="t [s]", ylabel="a_x [m/s^2]", title="Fig. 11b")
    U = np.linspace(5, 25, 50)
    env = plant.params.vehicle.envelope
    axes[2].plot(up.u[up.u > 2], up.a_x[up.u > 2], ".", ms=2, label="plant, full throttle")
    settled = down.t > 0.6
    axes[2].plot(down.u[settled], down.a_x[settled], ".", ms=2, label="plant, full brake")
    axes[2].plot(U, a_x_max(U, env), "k--", label="Eq. 24-25 (paper)")
    axes[2].plot(U, a_x_min(U, env), "k--")
    axes[2].set(xlabel="U [m/s]", ylabel="a_x [m/s^2]", title="Fig. 12: acceleration limits")
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "vehicle_longitudinal.png", dpi=110)
    plt.close(fig)


def load_transfer(plant: Plant, out: Path) -> None:
    """Figs. 7-9: load transfer against acceleration, and the Eq. (17) prediction."""
    v = plant.params.vehicle
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for level in (0.2, 0.4, 0.6, 0.8, 1.0):
        for throttle, brake, speed, colour in ((level, 0, 5.0, "C0"), (0, level, 28.0, "C1")):
            rec = ex.constant_pedal(plant, throttle, brake, speed, 30.0)
            ok = rec.t > 1.0
            dF = rec.F_z[ok, 2] + rec.F_z[ok, 3] - v.F_zr0
            axes[0].plot(rec.a_x[ok], dF, ".", ms=2, c=colour)
    a = np.linspace(-4.5, 2.5, 2)
    axes[0].plot(a, v.K_zx * a, "k--", label=f"paper K_zx = {v.K_zx:.0f}")
    axes[0].set(xlabel="a_x [m/s^2]", ylabel="dF_zx [N]", title="Fig. 7: longitudinal transfer")
    axes[0].legend()
    rec = ex.sine_steer(plant)
    ok = rec.t > 5.0
    a_y = rec.a_y[ok]
    axes[1].plot(a_y, (rec.F_z[ok, 1] - rec.F_z[ok, 0]) / 2, ".", ms=1, label="front (plant)")
    axes[1].plot(a_y, (rec.F_z[ok, 3] - rec.F_z[ok, 2]) / 2, ".", ms=1, label="rear (plant)")
    a = np.linspace(-5, 5, 2)
    axes[1].plot(a, v.K_zyf * a, "k--", lw=0.8, label="paper K_zyf, K_zyr")
    axes[1].plot(a, v.K_zyr * a, "k--", lw=0.8)
    axes[1].set(xlabel="a_y [m/s^2]", ylabel="dF_zy [N]", title="Fig. 8: lateral transfer")
    axes[1].legend(fontsize=7)
    predicted = 0.5 * (v.F_zr0 + v.K_zx * rec.a_x) - v.K_zyr * rec.a_y
    axes[2].plot(rec.t, rec.F_z[:, 2] / 1e3, label="plant F_zrl")
    axes[2].plot(rec.t, predicted / 1e3, "--", label="Eq. (17) prediction")
    axes[2].set(xlabel="t [s]", ylabel="F_z [kN]", title="Fig. 9c: rear-left load")
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "vehicle_load_transfer.png", dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(
        description="Draw the plant's versions of the paper's figures."
    )
    parser.add_argument("--out", type=Path, default=Path("docs/img"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    plant = Plant()
    longitudinal_cycle(plant, args.out)
    load_transfer(plant, args.out)
    print(f"wrote {args.out}/vehicle_longitudinal.png and vehicle_load_transfer.png")


if __name__ == "__main__":
    main()
