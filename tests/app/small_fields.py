"""Small scenario files for the web planner's tests, as a user would upload them."""


def small_field(name: str, goal: tuple[float, float], obstacles: str = "") -> str:
    """A scenario file: the truck at the origin heading +x at 20 m/s, a 5 m goal circle."""
    return f"""name = "{name}"

[start]
x = 0.0
y = 0.0
heading_deg = 0.0
speed = 20.0

[goal]
x = {goal[0]}
y = {goal[1]}
approach_deg = 0.0
tolerance = 5.0
{obstacles}
[sim]
max_time = 20.0
"""


# A truck at 20 m/s with a wall across its way 25 m ahead: stopping takes U^2 / 2a = 43 m at
# its largest deceleration (4.7 m/s^2, agv_core/sim/truck.py), so no plan is feasible
# (fallback) and it collides.
WALL_AHEAD = small_field(
    "wall_ahead",
    (200.0, 0.0),
    "\n[[obstacles]]\npolygon = [[25.0, -60.0], [30.0, -60.0], [30.0, 60.0], [25.0, 60.0]]\n",
)
# A goal 70 m ahead and 8 m to the left of a truck at 20 m/s: reached in about 3 s, steering.
SHORT = small_field("short", (70.0, 8.0))
