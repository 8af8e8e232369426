"""What the page says about itself: the Legend of the scene's colours and the sliders' tooltips.

Everything here is the server's own text (no value from a browser or a scenario file goes into
the Legend's HTML).
"""

from __future__ import annotations

import math

from agv_core.planning.settings import Weights
from app import style
from app.style import RGB

# What each weight weighs and where the paper defines it.
WEIGHT_MEANINGS: dict[str, tuple[str, str]] = {
    "w_goal": ("the distance left to the goal at the horizon's end, s_T/s_0", "Eq. (26), (27)"),
    "w_psi": (
        "the heading error at the horizon's end to the direction of the goal, psi_T - psi_frg",
        "Eq. (26), (28)",
    ),
    "w_t": ("the horizon's length T_p: larger prefers shorter plans", "Eq. (26)"),
    "w_I1": ("I1, the tanh penalty on rear tire loads nearing lift-off", "Eq. (26), (29)"),
    "w_I2": ("I2, the squared offset from the goal's approach line", "Eq. (26), (30)"),
    "w_I3": ("I3, the control effort (steer, steer rate, jerk)", "Eq. (26), (31)"),
    "w_delta": ("inside I3, the squared steering angle delta_f^2", "Eq. (31)"),
    "w_s": ("inside I3, the squared steering rate", "Eq. (31)"),
    "w_J": ("inside I3, the squared longitudinal jerk", "Eq. (31)"),
}
U_THRESHOLD_HINT = (
    "Terminal speed bound: every plan ends at most this fast, U_T <= U_threshold (Eq. 11). "
    "Default: the start speed + 1 m/s, unless the scenario's [planner] sets it."
)


def weight_hint(name: str) -> str:
    """The tooltip of the log10 slider of weight ``name``."""
    meaning, equation = WEIGHT_MEANINGS[name]
    default = getattr(Weights(), name)
    return (
        f"Weighs {meaning} in the cost J, paper {equation}. Set as log10 of the weight. "
        f"Default {default:g} (log10 {math.log10(default):.1f})."
    )


def _swatch(colour: RGB, kind: str = "box", opacity: float = 1.0) -> str:
    r, g, b = colour
    shape = "height:12px" if kind == "box" else "height:4px;margin-bottom:3px"
    return (
        f'<span style="display:inline-block;width:18px;{shape};margin-right:6px;'
        f"vertical-align:middle;background:rgba({r},{g},{b},{max(opacity, 0.35):.2f});"
        'border:1px solid #0003"></span>'
    )


def _speed_bar() -> str:
    low, high = style.SPEED_SCALE
    (r0, g0, b0), (r1, g1, b1) = style.SLOW, style.FAST
    return (
        f'<span style="font-size:0.8em">{low:g}</span><span style="display:inline-block;'
        f"width:60px;height:6px;margin:0 4px 2px;vertical-align:middle;background:"
        f'linear-gradient(to right, rgb({r0},{g0},{b0}), rgb({r1},{g1},{b1}))"></span>'
        f'<span style="font-size:0.8em;margin-right:6px">{high:g} m/s</span>'
    )


def _region(key: str) -> str:
    colour, opacity = style.REGION_STYLE[key]
    return _swatch(colour, opacity=opacity)


def legend_entries() -> tuple[tuple[str, str], ...]:
    """(swatch HTML, what it is) for every colour of the scene."""
    lines = style.TRAJECTORY_STYLE
    return (
        (_swatch(style.TRUCK), "truck"),
        (_swatch(style.OBSTACLE), "obstacles"),
        (_swatch(style.VELOCITY, "line"), f"velocity of a moving obstacle ({style.ARROW_S:g} s)"),
        (_swatch(style.TRACKED, "line"), "the planner's tracked estimate of it (thin)"),
        (_swatch(style.RAY_HIT, "line"), "LIDAR ray: hit"),
        (_swatch(style.RAY_MISS, "line"), "LIDAR ray: no hit"),
        (_region("triangle"), "triangle sub-region"),
        (_region("opening"), "feasible opening"),
        (_region("infeasible"), "infeasible opening"),
        (_region("chosen"), "the chosen sequence"),
        (_swatch(style.OUTLINE, "line"), "sub-region outline"),
        (_speed_bar(), "chosen trajectory, by planned speed"),
        (_swatch(lines["other"][0], "line"), "other successful candidates"),
        (_swatch(lines["failed"][0], "line"), "failed candidates"),
        (_swatch(style.CLICKED, "line"), "the candidate you clicked (this tab only)"),
        (_swatch(style.PATH, "line"), "driven path"),
        (_swatch(style.GOAL), "goal (arrow: approach direction)"),
        (_swatch(style.GHOST, "line"), "ghost: the baseline run's path"),
    )


def legend_html() -> str:
    rows = "".join(
        f'<div style="font-size:0.85em;line-height:1.6">{swatch}<span>{what}</span></div>'
        for swatch, what in legend_entries()
    )
    return f'<div style="padding:2px 0">{rows}</div>'
