"""``agv serve`` as a real subprocess: bad listening arguments, and the warning off loopback."""

import select
import signal
import subprocess
import time

import pytest

from tests.cli import AGV, agv, refusal


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (("--port", "99999"), "--port"),
        (("--port", "-1"), "--port"),
        (("--host", "no-such-host.invalid"), "no-such-host.invalid"),
        (("--host", "192.0.2.1"), "192.0.2.1"),  # TEST-NET-1: no interface of this machine has it
        (("--allow-origin", "ftp://example.org"), "--allow-origin"),
        (("--allow-origin", "http://example.org/page"), "--allow-origin"),
    ],
)
def test_a_place_it_cannot_listen_on_exits_2_with_one_line(args, named):
    line = refusal(agv("serve", *args, timeout=60))
    assert line.startswith("agv serve: ") and named in line


def test_listening_beyond_loopback_warns_that_there_is_no_authentication():
    process = subprocess.Popen(
        [AGV, "serve", "--host", "0.0.0.0", "--port", "0"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:  # the warning comes before the server starts
        ready, _, _ = select.select([process.stderr], [], [], 60.0)
        line = process.stderr.readline() if ready else ""
    finally:
        process.terminate()
        process.wait(timeout=30)
    assert line.startswith("agv serve: warning: ") and "no authentication" in line


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_the_first_interrupt_stops_the_server_with_one_line(sig):
    process = subprocess.Popen(
        [AGV, "serve", "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 120.0
        line = ""
        while not line.startswith("agv serve: "):  # viser's own banner comes first
            ready, _, _ = select.select([process.stdout], [], [], 1.0)
            line = process.stdout.readline() if ready else ""
            assert time.monotonic() < deadline and process.poll() is None
        process.send_signal(sig)
        sent = time.monotonic()
        _, err = process.communicate(timeout=30)
        assert time.monotonic() - sent < 5.0
    finally:
        process.kill()
    assert process.returncode == 130
    assert err.strip().splitlines()[-1] == "agv serve: interrupted"
