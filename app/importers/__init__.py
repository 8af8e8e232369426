"""Converters from other scenario formats to scenario files (``agv import``).

Each converter imports its third-party reader itself, when the command runs: nothing here is
imported at start-up.
"""
