"""The truck as drawn: the body of ``assets/truck.glb`` and its four wheels as separate nodes,
so that the front wheels steer by the plant's road-wheel angle delta and every wheel spins by
its own angular speed omega (a light hub mark on each shows the spin).
"""

from __future__ import annotations

import functools
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
import viser
import viser.transforms as vtf

from agv_core.plant.plant import PlantState

GLB = Path(__file__).resolve().parent.parent / "assets" / "truck.glb"
WHEELS = ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")
STEERED = ("wheel_fl", "wheel_fr")
HUB = (220, 220, 220)
MAX_SPIN_DT = 0.2  # [s] a longer gap between two drawn states (a jump) spins nothing


@dataclass(frozen=True)
class Wheel:
    name: str
    centre: tuple[float, float, float]  # in the truck's frame
    radius: float
    width: float
    mesh: trimesh.Trimesh  # centred on the wheel's axle


@functools.cache
def parts() -> tuple[bytes, tuple[Wheel, ...]]:
    """The body as GLB bytes (no Draco) and the four wheels, from assets/truck.glb."""
    scene = trimesh.load(GLB, force="scene")
    body = trimesh.Scene()
    wheels = []
    for name, geometry in scene.geometry.items():
        if name in WHEELS:
            (x0, y0, z0), (x1, y1, z1) = geometry.bounds
            centre = (float(x0 + x1) / 2, float(y0 + y1) / 2, float(z0 + z1) / 2)
            mesh = geometry.copy()
            mesh.apply_translation([-c for c in centre])
            wheels.append(Wheel(name, centre, float(z1 - z0) / 2, float(y1 - y0), mesh))
        else:
            body.add_geometry(geometry, node_name=name, geom_name=name)
    buffer = io.BytesIO()
    body.export(buffer, file_type="glb")
    order = {n: i for i, n in enumerate(WHEELS)}
    return buffer.getvalue(), tuple(sorted(wheels, key=lambda w: order[w.name]))


class Truck:
    """The truck's scene nodes; ``show(state, pose)`` moves, steers and spins them."""

    def __init__(self, server: viser.ViserServer) -> None:
        body, wheels = parts()
        scene = server.scene
        self.root = scene.add_frame("/truck", show_axes=False)
        scene.add_glb("/truck/body", body)
        self.wheels = wheels
        self.frames = {}
        self.spin = dict.fromkeys(WHEELS, 0.0)
        for w in wheels:
            frame = scene.add_frame(f"/truck/{w.name}", show_axes=False, position=w.centre)
            scene.add_mesh_trimesh(f"/truck/{w.name}/tire", w.mesh)
            side = 1.0 if w.centre[1] > 0 else -1.0
            scene.add_box(
                f"/truck/{w.name}/hub",
                color=HUB,
                dimensions=(w.radius * 0.9, 0.03, w.radius * 0.25),
                position=(0.0, side * (w.width / 2 + 0.01), 0.0),
            )
            self.frames[w.name] = frame
        self._t: float | None = None

    @property
    def shown_t(self) -> float | None:
        """The time of the state drawn last (None before the first)."""
        return self._t

    def show(self, state: PlantState, pose: tuple[float, ...], t: float) -> None:
        """Put the truck at ``pose`` (X, Y, z, roll, pitch, yaw); steer and spin its wheels."""
        X, Y, z, roll, pitch, yaw = pose
        dt = 0.0 if self._t is None else t - self._t
        self._t = t
        if not 0.0 <= dt <= MAX_SPIN_DT:
            dt = 0.0
        self.root.position = (X, Y, z)
        self.root.wxyz = vtf.SO3.from_rpy_radians(roll, pitch, yaw).wxyz
        delta = float(state.delta)
        for w in self.wheels:
            omega = float(getattr(state, "omega_" + w.name.split("_")[1]))
            self.spin[w.name] = math.remainder(self.spin[w.name] + omega * dt, 2 * math.pi)
            steer = delta if w.name in STEERED else 0.0
            turn = vtf.SO3.from_z_radians(steer) @ vtf.SO3.from_y_radians(self.spin[w.name])
            self.frames[w.name].wxyz = np.asarray(turn.wxyz)
