"""A sweep killed midway (SIGKILL, even in the middle of a row) completes only the rest."""

import csv
import os
import signal
import subprocess
import time

from app.sweep.rows import COLUMNS
from tests.sweep.conftest import AGV, EASY, agv

N = 3  # fields: 6 runs at one speed in two modes


def keys(path):
    with path.open() as f:
        return [(r["field"], r["speed"], r["mode"]) for r in csv.DictReader(f)]


def kill_after_first_row(out) -> None:
    args = [AGV, "bench", "fields", "--n", str(N), *EASY, "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    results = out / "results.csv"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and len(results.read_text().splitlines()) >= 2:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its worker processes
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, "the sweep finished before it could be killed"


def test_a_killed_sweep_reruns_only_the_missing_runs(tmp_path):
    out = tmp_path / "sweep"
    kill_after_first_row(out)
    results = out / "results.csv"
    before = keys(results)
    assert 1 <= len(before) < 2 * N
    assert not (out / "summary.md").exists()
    # As if it had also been killed while writing a row of a run not yet done.
    with results.open("a") as f:
        f.write("2,10,10.0,constant,reac")

    rerun = agv("bench", "fields", "--n", str(N), *EASY, "--workers", "2", "--out", str(out))
    assert rerun.returncode == 0, rerun.stderr
    after = keys(results)
    assert set(before) < set(after)
    assert len(after) == len(set(after)) == 2 * N
    # The finished file is in key order, whatever order the runs finished in.
    assert after == sorted(after, key=lambda k: (int(k[0]), float(k[1]), k[2]))
    assert f"ran {2 * N - len(before)} runs" in rerun.stdout
    with results.open() as f:
        lines = list(csv.reader(f))
    assert lines[0] == list(COLUMNS) and all(len(line) == len(COLUMNS) for line in lines)
    assert "| variable | 10 | 3 |" in (out / "summary.md").read_text()

    again = agv("bench", "fields", "--n", str(N), *EASY, "--workers", "2", "--out", str(out))
    assert again.returncode == 0 and "ran 0 runs" in again.stdout
    assert keys(results) == after


def _children(pid: int) -> list[int]:
    found = []
    for task in os.listdir(f"/proc/{pid}/task"):
        with open(f"/proc/{pid}/task/{task}/children") as f:
            found += [int(c) for c in f.read().split()]
    return found


def test_a_terminated_sweep_stops_at_once_and_leaves_no_worker_processes(tmp_path):
    out = tmp_path / "sweep"
    args = [AGV, "bench", "fields", "--n", str(N), *EASY, "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    results, workers = out / "results.csv", []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        workers = _children(proc.pid)
        if results.exists() and len(results.read_text().splitlines()) >= 2 and workers:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)  # the sweep only, as `kill PID` does
    # as Ctrl-C: it does not wait for the runs in flight (each takes several seconds here)
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 130
    assert err.splitlines()[-1] == "agv bench: interrupted" and "Traceback" not in err
    assert workers
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and any(os.path.exists(f"/proc/{w}") for w in workers):
        time.sleep(0.1)
    alive = [w for w in workers if os.path.exists(f"/proc/{w}")]
    assert not alive, f"worker processes {alive} outlived the sweep"
