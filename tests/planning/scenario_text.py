"""A small scenario file's text with one [planner] setting, for the settings' loader tests."""


def with_planner(key: str, value: str) -> str:
    """A straight drive north at 10 m/s whose [planner] sets ``key = value`` (TOML text)."""
    return f"""
name = "{key}"
[start]
x = 0.0
y = 0.0
heading_deg = 90.0
speed = 10.0
[goal]
x = 0.0
y = 200.0
approach_deg = 90.0
[planner]
{key} = {value}
"""
