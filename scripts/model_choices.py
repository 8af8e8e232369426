"""The three choices that separate the 3-DoF model from the authors' code, and what each changes.

Prints three tables for docs/vehicle.md ("Where the model departs from the authors' code"):
the static axle loads (published against moment balance), the front tire's curvature factor E
(the authors' front formula against the one used on both axles), and the zero-slip shifts
S_H, S_V (dropped against kept), each as the tire and steady-state numbers it changes.

    .venv/bin/python scripts/model_choices.py
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import fsolve

from agv_core.vehicle.params import PacejkaLateral, VehicleParams
from agv_core.vehicle.tire import cornering_stiffness, lateral_force

U_TEST = 20.0  # m/s, the paper's start speed


@dataclass(frozen=True)
class Axles:
    F_zf: float
    F_zr: float


def shifted_force(alpha: float, F_z: float, p: PacejkaLateral) -> float:
    """The full magic formula, with the shifts S_H and S_V the code drops: F(alpha + S_H) + S_V
    (``lateral_force`` takes the sign in E from its argument, x = alpha + S_H, as the full
    formula does)."""
    dfz = (F_z - p.FZ0) / p.FZ0
    x = alpha + p.PHY1 + p.PHY2 * dfz
    return float(lateral_force(x, F_z, p)) + (p.PVY1 + p.PVY2 * dfz) * F_z


def authors_front_E(alpha: float, F_z: float, p: PacejkaLateral) -> float:
    """The authors' front curve without the shifts, to isolate its E = E_0 (1 - PEY3) sgn(alpha).

    For positive slip that is the standard E_0 (1 - PEY3 sgn(alpha)); for negative slip it is
    -E_0 (1 - PEY3), which is the standard E with PEY1, PEY2 and PEY3 negated.
    """
    if alpha >= 0.0:
        return float(lateral_force(alpha, F_z, p))
    flipped = replace(p, PEY1=-p.PEY1, PEY2=-p.PEY2, PEY3=-p.PEY3)
    return float(lateral_force(alpha, F_z, flipped))


def peak(force, F_z: float, sign: float) -> float:
    alphas = np.radians(np.linspace(0.0, 20.0, 2001)) * sign
    return max(abs(force(a, F_z)) for a in alphas)


def _number(x: float) -> str:
    return f"{x:.0f}" if abs(x) >= 1000 else f"{x:.4g}"


def loads_table(v: VehicleParams) -> None:
    p = v.tire
    balanced = Axles(*v.balanced_axle_loads())
    published = Axles(v.F_zf0, v.F_zr0)  # the authors' parameter table
    print("## Static axle loads\n")
    print("| quantity | moment balance (plant) | published (planner) | published / balance |")
    print("|---|---|---|---|")
    rows = []
    for name, f in (
        ("F_zf0 (N)", lambda a: a.F_zf),
        ("F_zr0 (N)", lambda a: a.F_zr),
        ("C_f (kN/rad)", lambda a: float(cornering_stiffness(a.F_zf, p)) / 1e3),
        ("C_r (kN/rad)", lambda a: float(cornering_stiffness(a.F_zr, p)) / 1e3),
        ("peak F_yf (kN)", lambda a: peak(lambda x, z: lateral_force(x, z, p), a.F_zf, 1) / 1e3),
        ("peak F_yr (kN)", lambda a: peak(lambda x, z: lateral_force(x, z, p), a.F_zr, 1) / 1e3),
        ("rear lift-off a_y (m/s^2)", lambda a: (a.F_zr / 2 - v.F_z_threshold) / v.K_zyr),
        (
            "understeer gradient (deg/g)",
            lambda a: math.degrees(
                a.F_zf / float(-cornering_stiffness(a.F_zf, p))
                - a.F_zr / float(-cornering_stiffness(a.F_zr, p))
            ),
        ),
        ("pitch moment about the CG (N m)", lambda a: a.F_zf * v.L_f - a.F_zr * v.L_r),
    ):
        b, q = f(balanced), f(published)
        ratio = f"{q / b:.4f}" if abs(b) > 1e-6 else "-"
        rows.append(f"| {name} | {_number(b)} | {_number(q)} | {ratio} |")
    print("\n".join(rows) + "\n")


def curvature_table(v: VehicleParams) -> None:
    p = v.tire
    F_z = v.F_zf0
    print(f"## Front curvature factor E (front axle at {F_z:.0f} N, no shifts)\n")
    print("| alpha (deg) | F_yf, E_0 (1 - PEY3 sgn) (N) | F_yf, authors' front E (N) | ratio |")
    print("|---|---|---|---|")
    for deg in (-10.0, -5.0, -2.0, -1.0, 1.0, 2.0, 5.0, 10.0):
        a = math.radians(deg)
        ours, theirs = float(lateral_force(a, F_z, p)), authors_front_E(a, F_z, p)
        print(f"| {deg:+.0f} | {ours:.0f} | {theirs:.0f} | {theirs / ours:.3f} |")
    for sign, side in ((1.0, "positive"), (-1.0, "negative")):
        ours = peak(lambda x, z: lateral_force(x, z, p), F_z, sign)
        theirs = peak(lambda x, z: authors_front_E(x, z, p), F_z, sign)
        print(f"| peak, {side} slip | {ours:.0f} | {theirs:.0f} | {theirs / ours:.3f} |")
    print()


def straight_run(v: VehicleParams, U: float) -> tuple[float, float]:
    """Steady yaw rate r (rad/s) and side speed V (m/s) at zero steer with the shifted tires."""
    p = v.tire

    def residual(z: np.ndarray) -> list[float]:
        V, r = z
        F_yf = shifted_force(math.atan((V + v.L_f * r) / U), v.F_zf0, p)
        F_yr = shifted_force(math.atan((V - v.L_r * r) / U), v.F_zr0, p)
        return [F_yf + F_yr - v.M * U * r, v.L_f * F_yf - v.L_r * F_yr]

    V, r = fsolve(residual, [0.0, 0.0], xtol=1e-13)
    return float(V), float(r)


def shift_table(v: VehicleParams) -> None:
    p = v.tire
    print("## Zero-slip shifts S_H, S_V (kept against dropped)\n")
    print("| quantity | dropped (this code) | kept |")
    print("|---|---|---|")
    for name, F_z in (("front", v.F_zf0), ("rear", v.F_zr0)):
        print(f"| F_y at zero slip, {name} axle (N) | 0 | {shifted_force(0.0, F_z, p):.0f} |")
    V, r = straight_run(v, U_TEST)
    radius = U_TEST / abs(r)
    drift = 100.0 * abs(V) / U_TEST + 100.0**2 / (2.0 * radius)  # side slip, then the arc
    print(
        f"| steady yaw rate at zero steer, {U_TEST:.0f} m/s (deg/s) | 0 | {math.degrees(r):.3f} |"
    )
    print(f"| turning radius at zero steer (m) | straight | {radius:.0f} |")
    print(f"| lateral drift after 100 m at zero steer (m) | 0 | {drift:.2f} |")
    print(f"| side slip V/U at zero steer (deg) | 0 | {math.degrees(V / U_TEST):.3f} |\n")


def main() -> None:
    v = VehicleParams()
    loads_table(v)
    curvature_table(v)
    shift_table(v)


if __name__ == "__main__":
    main()
