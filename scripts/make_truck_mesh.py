"""Build the truck mesh drawn by the web planner: assets/truck.glb (no Draco compression).

    python scripts/make_truck_mesh.py [--out assets/truck.glb]

Frame: x forward, y left, z up; the origin is on the ground under the centre of gravity, so the
app poses the mesh with the plant's CG position and its roll, pitch and yaw. Dimensions are the
HMMWV's: 4.6 m long, 2.2 m wide, 1.8 m tall, wheels of 0.47 m radius on a 1.82 m track, axles
1.5775 m ahead of and 1.7245 m behind the CG.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh

from agv_core.vehicle.params import VehicleParams

WHEEL_RADIUS = 0.47
WHEEL_WIDTH = 0.32
OLIVE = (92, 104, 60, 255)
DARK_OLIVE = (70, 80, 45, 255)
GLASS = (60, 80, 100, 255)
RUBBER = (25, 25, 25, 255)


def _box(
    extents: tuple[float, float, float], centre: tuple[float, float, float], colour
) -> trimesh.Trimesh:
    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation(centre)
    mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=colour)
    return mesh


def _wheel(x: float, y: float) -> trimesh.Trimesh:
    mesh = trimesh.creation.cylinder(radius=WHEEL_RADIUS, height=WHEEL_WIDTH, sections=24)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    mesh.apply_translation((x, y, WHEEL_RADIUS))
    mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=RUBBER)
    return mesh


def truck_parts(v: VehicleParams) -> dict[str, trimesh.Trimesh]:
    front = v.L_f + v.front_overhang
    rear = front - v.length
    half_track = v.track / 2.0
    parts = {
        "chassis": _box((v.length, v.width, 0.55), ((front + rear) / 2, 0.0, 0.75), DARK_OLIVE),
        "hood": _box((1.5, v.width * 0.9, 0.35), (front - 0.75, 0.0, 1.2), OLIVE),
        "cab": _box((1.6, v.width * 0.92, 0.75), (front - 2.3, 0.0, 1.4), OLIVE),
        "windshield": _box((0.05, v.width * 0.8, 0.45), (front - 1.49, 0.0, 1.5), GLASS),
        "cargo": _box((1.5, v.width * 0.95, 0.6), (rear + 0.75, 0.0, 1.3), DARK_OLIVE),
    }
    for name, (x, y) in {
        "wheel_fl": (v.L_f, half_track),
        "wheel_fr": (v.L_f, -half_track),
        "wheel_rl": (-v.L_r, half_track),
        "wheel_rr": (-v.L_r, -half_track),
    }.items():
        parts[name] = _wheel(x, y)
    return parts


def main() -> None:
    parser = argparse.ArgumentParser(description="Build the truck mesh for the web planner.")
    parser.add_argument("--out", type=Path, default=Path("assets/truck.glb"))
    args = parser.parse_args()
    scene = trimesh.Scene()
    for name, mesh in truck_parts(VehicleParams()).items():
        scene.add_geometry(mesh, node_name=name, geom_name=name)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_bytes(scene.export(file_type="glb"))
    print(f"wrote {args.out} ({args.out.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
