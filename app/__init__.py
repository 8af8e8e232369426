"""The user-facing side of the planner, on top of ``agv_core``.

- ``cli``: the ``agv`` command line (demo, simulate, serve, bench fields, import);
- ``simulate``: ``agv simulate``, a scenario run headless into trace, summary and figures;
- ``server``: ``agv serve``, the viser web planner, with ``runner`` (the simulation thread),
  ``scene``, ``panel``, ``editing`` (field edits), ``catalogue`` (the offered scenarios) and
  ``exposure`` (the checks on what clients send);
- ``sweep``: ``agv bench fields``, success rates over seeded random fields;
- ``importers``: ``agv import``, scenario files from other formats (CommonRoad).
"""
