"""Shared helpers: the real ``agv`` command and the short, easy fields of the sweep tests."""

from tests.cli import AGV, agv

__all__ = ["AGV", "EASY", "agv"]

# 110 m corridors at 10 m/s, seed 10: the first fields have one obstacle some 8 m off the
# straight line (seen by the LIDAR, no swerve needed), so each run takes a few seconds and its
# outcome and time to goal do not depend on machine load (checked at a load average of 5).
EASY = ("--length", "110", "--speeds", "10", "--modes", "variable,constant", "--seed", "10")
