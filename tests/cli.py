"""The real ``agv`` command, run as a subprocess, and how it refuses bad input."""

import subprocess
import sys
from pathlib import Path

AGV = str(Path(sys.executable).with_name("agv"))


def agv(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([AGV, *args], capture_output=True, text=True, timeout=timeout)


def refusal(result: subprocess.CompletedProcess) -> str:
    """The one stderr line of a run refused with exit status 2."""
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]
