"""Shared helpers: the real ``agv`` command and the short, easy fields of the sweep tests."""

import subprocess
import sys
from pathlib import Path

AGV = str(Path(sys.executable).with_name("agv"))
# 110 m corridors at 10 m/s, seed 10: the first fields have one obstacle some 8 m off the
# straight line (seen by the LIDAR, no swerve needed), so each run takes a few seconds and its
# outcome and time to goal do not depend on machine load (checked at a load average of 5).
EASY = ("--length", "110", "--speeds", "10", "--modes", "variable,constant", "--seed", "10")


def agv(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([AGV, *args], capture_output=True, text=True, timeout=timeout)
