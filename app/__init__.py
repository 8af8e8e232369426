"""The user-facing side: the ``agv`` command line and (later) the viser web planner."""
