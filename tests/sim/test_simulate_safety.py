"""``agv simulate`` refuses hostile input fast, checks --out first, never leaves half-written
results, and stops on the first Ctrl-C or SIGTERM (subprocess tests of the real command)."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.cli import AGV, agv, refusal
from tests.sim.test_simulate_cli import SHORT

ROOT = Path(__file__).resolve().parents[2]
PAPER_S1 = ROOT / "assets" / "scenarios" / "paper_s1.toml"
BIG_INT = "1" + "0" * 400


def _hostile(tmp_path: Path, text: str) -> tuple[str, Path]:
    path = tmp_path / "hostile.toml"
    path.write_text(text)
    out = tmp_path / "out"
    t0 = time.monotonic()
    line = refusal(agv("simulate", str(path), "--out", str(out), timeout=30))
    assert time.monotonic() - t0 < 15.0
    assert "hostile.toml" in line
    assert not out.exists()
    return line, out


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("x = 300.0", "x = 1e308", "goal.x"),
        ("heading_deg = 0.0", f"heading_deg = {BIG_INT}", "start.heading_deg"),
        ("speed = 15.0", "speed = 1000.0", "start.speed"),
        ("x = 300.0", "x = 2.0", "goal"),
        ("max_time = 3.0", "max_time = 3.0\n[planner]\nintervals = 1000000", "planner.intervals"),
        ("max_time = 3.0", "max_time = 3.0\n[lidar]\nresolution_deg = 1.8e-5", "lidar"),
        ("max_time = 3.0", "max_time = 3.0\n[lidar]\nrange = 1e-300", "lidar.range"),
        ("max_time = 3.0", "max_time = 3.0\n[planner]\nmargin_buffer = 50.0", "margin_buffer"),
        ("max_time = 3.0", "max_time = 3.0\n[lidar]\nrange = 1e308", "lidar.range"),
    ],
)
def test_hostile_values_exit_2_naming_the_file_and_field(tmp_path, old, new, field):
    assert old in SHORT
    line, _ = _hostile(tmp_path, SHORT.replace(old, new, 1))
    assert field in line


def test_a_file_name_with_a_newline_or_escape_is_printed_on_one_line(tmp_path):
    path = tmp_path / "bad\nname\x1b[2J.toml"
    path.write_text(SHORT.replace("x = 300.0", "x = 1e308", 1))
    line = refusal(agv("simulate", str(path), "--out", str(tmp_path / "out"), timeout=30))
    assert "bad\\nname\\x1b[2J.toml" in line and "goal.x" in line
    assert "\x1b" not in line


def test_a_hundred_thousand_obstacles_are_refused_fast(tmp_path):
    rows = "".join(
        f"[[obstacles]]\ncircle={{center=[{100 + i % 300},{30 + i // 300}],radius=0.2}}\n"
        for i in range(100_000)
    )
    line, _ = _hostile(tmp_path, SHORT + rows)
    assert "larger than" in line  # the file-size limit comes first at this count
    line, _ = _hostile(tmp_path, SHORT + rows[: rows.index("[[obstacles]]", 6000 * 50)])
    assert "obstacles" in line


def test_deeply_nested_tables_exit_2(tmp_path):
    line, _ = _hostile(
        tmp_path, SHORT.replace('name = "short"', "name = " + "[" * 50000 + "]" * 50000)
    )
    assert "nested deeper" in line


@pytest.mark.parametrize("kind", ["file", "under_a_file", "proc"])
def test_a_bad_out_is_refused_before_the_run(tmp_path, kind):
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT)
    blocker = tmp_path / "taken"
    blocker.write_text("mine")
    out = {
        "file": blocker,
        "under_a_file": blocker / "out",
        "proc": Path("/proc/agv-out-test"),
    }[kind]
    t0 = time.monotonic()
    line = refusal(agv("simulate", str(scenario), "--out", str(out), timeout=60))
    assert time.monotonic() - t0 < 15.0  # the 3 s run would take longer: it never started
    assert line.startswith("agv simulate: --out: ") and str(out) in line
    assert blocker.read_text() == "mine"


def test_foreign_files_in_a_mode_folder_are_not_replaced(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT)
    out = tmp_path / "out"
    (out / "variable").mkdir(parents=True)
    (out / "variable" / "notes.txt").write_text("mine")
    line = refusal(agv("simulate", str(scenario), "--out", str(out), timeout=60))
    assert "notes.txt" not in line and "variable" in line
    assert (out / "variable" / "notes.txt").read_text() == "mine"


def test_a_rerun_replaces_the_earlier_results_of_every_mode(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT.replace("max_time = 3.0", "max_time = 1.0"))
    out = tmp_path / "out"
    for mode in ("variable", "constant"):
        (out / mode).mkdir(parents=True)
        (out / mode / "summary.json").write_text("{}")
        (out / mode / "trace.csv").write_text("stale")
    result = agv("simulate", str(scenario), "--mode", "variable", "--out", str(out), timeout=600)
    assert result.returncode == 0, result.stderr
    assert not (out / "constant").exists()
    assert (out / "variable" / "trace.csv").read_text().startswith("t,")
    assert sorted(p.name for p in out.iterdir()) == ["figures.png", "variable"]


def test_without_a_terminal_stderr_has_one_line_per_mode_and_quiet_has_none(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT.replace("max_time = 3.0", "max_time = 1.0"))
    result = agv("simulate", str(scenario), "--out", str(tmp_path / "a"), timeout=600)
    assert result.returncode == 0, result.stderr
    assert "\r" not in result.stderr
    assert [line.split("]")[0] for line in result.stderr.splitlines()] == ["[variable", "[constant"]
    quiet = agv("simulate", str(scenario), "--quiet", "--out", str(tmp_path / "b"), timeout=600)
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert "variable: timeout" in quiet.stdout


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_the_first_interrupt_stops_the_run_within_2_s_leaving_whole_results(tmp_path, sig):
    out = tmp_path / "out"
    run = subprocess.Popen(
        [AGV, "simulate", str(PAPER_S1), "--mode", "both", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 300
    while not (out / "variable").exists():  # the variable run is done, the constant one solving
        assert run.poll() is None and time.monotonic() < deadline, run.communicate()
        time.sleep(0.05)
    run.send_signal(sig)
    sent = time.monotonic()
    _, err = run.communicate(timeout=30)
    assert time.monotonic() - sent < 2.0
    assert run.returncode == 130
    assert err.strip().splitlines()[-1] == "agv simulate: interrupted"
    assert sorted(p.name for p in out.iterdir()) == ["variable"]
    assert sorted(p.name for p in (out / "variable").iterdir()) == ["summary.json", "trace.csv"]


def test_an_interrupt_before_any_result_leaves_no_out_folder(tmp_path):
    out = tmp_path / "out"
    run = subprocess.Popen(
        [AGV, "simulate", str(PAPER_S1), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 300
    while not out.exists():  # the run has started
        assert run.poll() is None and time.monotonic() < deadline, run.communicate()
        time.sleep(0.05)
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=30)
    assert run.returncode == 130, err
    assert not out.exists()


def test_version():
    result = agv("--version")
    assert result.returncode == 0 and result.stdout.startswith("agv 0.")


def test_importing_the_figures_keeps_the_users_matplotlib_backend():
    code = (
        "import matplotlib; matplotlib.use('svg'); "
        "import agv_core.sim.figures, app.sweep.plots; print(matplotlib.get_backend())"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.stdout.strip() == "svg", result.stderr


def test_scheduler_without_the_cluster_extra_names_the_install(tmp_path):
    code = (
        "import sys; sys.modules['distributed'] = None; from app.cli import main; "
        "sys.exit(main(['bench', 'fields', '--scheduler', 'tcp://127.0.0.1:9', '--out', "
        f"{str(tmp_path / 'sweep')!r}]))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 2
    assert "pip install -e '.[cluster]'" in result.stderr.strip()
    assert not (tmp_path / "sweep").exists()
