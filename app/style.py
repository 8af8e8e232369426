"""The colours and line widths of the scene, in one place: the scene draws with them and the
panel's Legend names them."""

from __future__ import annotations

RGB = tuple[int, int, int]

TRUCK: RGB = (92, 104, 60)  # the cab and bed of assets/truck.glb
OBSTACLE: RGB = (150, 95, 60)  # brick: apart from the grey ground and every region colour
RAY_HIT: RGB = (230, 40, 40)
RAY_MISS: RGB = (120, 170, 240)
REGION_STYLE: dict[str, tuple[RGB, float]] = {  # colour, opacity
    "chosen": ((255, 200, 40), 0.55),
    "triangle": ((80, 140, 255), 0.30),
    "opening": ((60, 200, 110), 0.30),
    "infeasible": ((190, 190, 190), 0.15),
}
OUTLINE: RGB = (60, 60, 90)
TRAJECTORY_STYLE: dict[str, tuple[RGB, float]] = {  # colour, width in pixels
    "chosen": ((255, 120, 0), 4.0),
    "other": ((40, 110, 255), 2.0),
    "failed": ((150, 150, 150), 1.0),
}
CLICKED: RGB = (0, 230, 230)  # the candidate clicked in a tab, drawn in that tab only
CLICKED_WIDTH = 7.0  # pixels
VELOCITY: RGB = (255, 0, 110)  # a moving obstacle's velocity arrow (its true velocity)
TRACKED: RGB = (0, 150, 140)  # the planner's tracked estimate of an object's velocity
VELOCITY_WIDTH = 5.0  # pixels
ARROW_S = 1.0  # [s] a velocity arrow reaches where its object is this much later
TRACKED_WIDTH = 2.0
PATH: RGB = (20, 20, 20)
GOAL: RGB = (220, 0, 160)
GHOST: RGB = (150, 60, 220)  # the baseline run's driven path
SPEED_SCALE = (0.0, 30.0)  # [m/s] the chosen trajectory's colour scale
SLOW: RGB = (40, 90, 255)
FAST: RGB = (255, 40, 20)


def speed_colours(u) -> list[RGB]:
    """The colour of each speed on the SLOW..FAST scale over SPEED_SCALE."""
    low, high = SPEED_SCALE
    out = []
    for value in u:
        w = min(max((float(value) - low) / (high - low), 0.0), 1.0)
        out.append(tuple(round(a + w * (b - a)) for a, b in zip(SLOW, FAST, strict=True)))
    return out
