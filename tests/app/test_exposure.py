"""What a client can make the web planner do: a real server on a free port, raw websocket clients.

Each client here sends what a browser tab, a hostile page or a hostile program could send
(crafted GUI values, gizmo poses, uploads, share requests, handshakes from other origins), and
each test checks what the server must refuse, whom it tells, and that nothing changed.
"""

import http.client
import math
import os

import pytest
import viser
from websockets.exceptions import ConnectionClosedError, InvalidStatus

from agv_core.sim.scenario import load, parse
from app.catalogue import DEFAULT_SCENARIO, SCENARIOS
from app.server import ERRORS_KEPT, PlannerApp, with_settings
from tests.app.test_app_inprocess import wait_for
from tests.app.wire import Wire

FRIEND = "http://planner.example:8000"  # given to the server as an --allow-origin
UPLOAD = "Upload scenario (.toml)"
MiB = 1024 * 1024


@pytest.fixture(scope="module")
def server():
    planner = PlannerApp(load(DEFAULT_SCENARIO), port=0, allow_origins=(FRIEND,))
    planner.start()
    yield planner
    planner.stop()


@pytest.fixture
def app(server):
    """The shared server, back on the default scenario after each test."""
    yield server
    if server.panel.current != "paper_s1":
        server.choose("paper_s1")
    default = load(DEFAULT_SCENARIO)
    if server.runner.scenario != default:  # an edit: the simulation's own scenario is as loaded
        sim = server.runner.sim
        server.runner.load(default)
        wait_for(lambda: server.runner.sim is not sim, what="the default scenario reloaded")
    wait_for(lambda: server.runner.sim.scenario == default, what="the default scenario")


@pytest.fixture
def editing(app):
    """The Edit field mode "move": obstacles have gizmos."""
    app.panel.edit.value = "move"
    wait_for(
        lambda: any(isinstance(g, viser.TransformControlsHandle) for g, _ in app.scene.obstacles),
        what="the gizmos",
    )
    yield app
    app.panel.edit.value = "off"
    wait_for(
        lambda: any(isinstance(g, viser.FrameHandle) for g, _ in app.scene.obstacles),
        what="no gizmos",
    )


@pytest.fixture
def tabs(app):
    """Two connected tabs from the server's own origin."""
    own = f"http://127.0.0.1:{app.port}"
    first, second = Wire(app.port, own), Wire(app.port, own)
    first.join()
    second.join()
    yield first, second
    first.close()
    second.close()


def own_next_notification(tab: Wire, title: str) -> list[tuple[str, str]]:
    """The notifications ``tab`` got up to one it triggers itself now (a refused delete)."""
    tab.click("Delete selected obstacle")
    tab.notified("Delete refused")
    return tab.notifications()


# -- 1. the Scenario dropdown -----------------------------------------------------------------
def test_a_scenario_that_is_not_offered_is_refused_and_nothing_changes(app, tabs, tmp_path):
    first, second = tabs
    outside = tmp_path / "elsewhere.toml"  # a valid scenario file outside the shipped folder
    outside.write_text((SCENARIOS / "paper_s2.toml").read_text().replace("paper_s2", "elsewhere"))
    crafted = (
        os.path.relpath(outside.with_suffix(""), SCENARIOS),  # ../../tmp/.../elsewhere
        str(outside.with_suffix("")),  # an absolute path
        "../pyproject",
        "paper_s1.toml",
    )
    for value in crafted:
        first.set_value("Scenario", value)
        body = first.notified("Scenario refused")
        assert "not one of the offered scenarios" in body
        assert app.runner.scenario.name == "paper_s1"
        assert app.panel.scenario.value == "paper_s1"  # put back, for every tab
    second.wait_for(
        lambda m: (
            m["type"] == "GuiUpdateMessage"
            and m["updates"].get("value") == "paper_s1"
            and m["uuid"] == second.gui_uuid("Scenario")
        )
    )
    assert own_next_notification(second, "Delete refused") == [
        ("Delete refused", "click an obstacle first, then delete it")
    ]


def test_an_uploaded_scenario_is_offered_shown_and_can_be_picked_again(app, tabs):
    first, _ = tabs
    text = (SCENARIOS / "paper_s2.toml").read_text().replace('name = "paper_s2"', 'name = "mine"')
    first.upload(UPLOAD, "mine.toml", text.encode())
    assert first.notified("Scenario loaded") == "mine"
    wait_for(lambda: app.runner.sim.scenario.name == "mine", what="the upload to load")
    assert "mine" in app.panel.scenario.options and app.panel.scenario.value == "mine"
    first.set_value("Scenario", "paper_s2")
    wait_for(lambda: app.runner.sim.scenario.name == "paper_s2", what="paper_s2 to load")
    first.set_value("Scenario", "mine")
    wait_for(lambda: app.runner.sim.scenario.name == "mine", what="the upload to load again")
    assert app.runner.scenario == parse(text)


def test_a_gui_update_of_anything_but_a_value_is_dropped(app, tabs):
    first, _ = tabs
    dropdown = first.gui_uuid("Scenario")
    for updates in ({"removed": True}, {"update_cb": []}, {"props": None, "value": "x"}):
        first.send("GuiUpdateMessage", uuid=dropdown, updates=updates)
    first.set_value("Scenario", "paper_s2")  # the dropdown still works
    wait_for(lambda: app.runner.sim.scenario.name == "paper_s2", what="paper_s2 to load")
    assert app.panel.scenario.options == app.catalogue.labels()


def test_slider_dropdown_and_button_values_outside_what_is_offered_are_refused(app, tabs):
    first, _ = tabs
    first.set_value("Playback speed", 1e9)
    assert "Playback speed" in first.notified("Value refused")
    assert app.runner.speed == 1.0 and app.panel.speed.value == 1.0
    first.set_value("log10 w_psi (heading)", math.inf)
    assert "w_psi" in first.notified("Value refused")
    first.set_value("Mode", "sideways")
    assert "Mode" in first.notified("Value refused")
    assert app.panel.mode.value == "variable" and app.runner.sim.mode == "variable"
    first.run_button("Explode")
    assert "Run" in first.notified("Value refused")
    assert not any(t == "That did not work" for t, _ in first.notifications())


# -- 2. origins -------------------------------------------------------------------------------
def test_only_the_servers_own_origins_and_the_allowed_ones_may_open_a_websocket(app):
    port = app.port
    accepted = (
        f"http://127.0.0.1:{port}",
        f"http://localhost:{port}",
        f"http://[::1]:{port}",
        FRIEND,
        None,  # no Origin: not a browser (docs/web.md)
    )
    refused = (
        "http://evil.example",
        f"http://evil.example:{port}",  # DNS rebinding: the page's name, the server's port
        f"http://localhost.evil.example:{port}",
        f"http://127.0.0.1:{port + 1}",
        f"https://127.0.0.1:{port}",
        "null",  # a sandboxed or file:// page
    )
    for origin in accepted:
        Wire(port, origin).close()
    for origin in refused:
        with pytest.raises(InvalidStatus) as refusal:
            Wire(port, origin)
        assert refusal.value.response.status_code == 403, origin


def test_the_static_files_are_refused_to_other_origins_too(app):
    def get(headers: dict) -> int:
        connection = http.client.HTTPConnection("127.0.0.1", app.port, timeout=10)
        connection.request("GET", "/", headers=headers)
        status = connection.getresponse().status
        connection.close()
        return status

    assert get({}) == 200
    assert get({"Origin": f"http://localhost:{app.port}"}) == 200
    assert get({"Origin": "http://evil.example"}) == 403


# -- 3. share ---------------------------------------------------------------------------------
def test_a_share_request_is_refused_without_share(app, tabs):
    first, second = tabs
    theme = first.wait_for(lambda m: m["type"] == "ThemeConfigurationMessage")
    assert theme["show_share_button"] is False
    first.send("ShareUrlRequest")
    assert "--share" in first.notified("Share refused")
    assert app.server._share_tunnel is None  # no tunnel was opened
    assert own_next_notification(second, "Delete refused") == [
        ("Delete refused", "click an obstacle first, then delete it")
    ]


def test_share_shows_the_share_button():
    shared = PlannerApp(load(DEFAULT_SCENARIO), port=0, share=True)
    try:
        tab = Wire(shared.port)
        theme = tab.wait_for(lambda m: m["type"] == "ThemeConfigurationMessage")
        assert theme["show_share_button"] is True
        tab.close()
    finally:
        shared.server.stop()


# -- 4. uploads -------------------------------------------------------------------------------
def test_an_upload_over_the_limit_is_refused_before_its_parts_are_kept(app, tabs):
    first, second = tabs
    before = app.runner.scenario
    transfer = first.upload(UPLOAD, "big.toml", b"#" * (3 * MiB))
    body = first.notified("Upload refused")
    assert "big.toml" in body and "2.0 MiB" in body  # the limit of docs/web.md
    first.click("Delete selected obstacle")  # handled after every part
    first.notified("Delete refused")
    acks = [
        m
        for m in first.received
        if m["type"] == "FileTransferPartAck" and m["transfer_uuid"] == transfer
    ]
    assert [a["transferred_bytes"] for a in acks] == [1]  # only the one closing the upload
    assert app.uploads._buffers == {} and app.runner.scenario is before
    assert own_next_notification(second, "Delete refused") == [
        ("Delete refused", "click an obstacle first, then delete it")
    ]


def test_an_upload_that_sends_more_than_it_declared_is_dropped(app, tabs):
    first, _ = tabs
    before = app.runner.scenario
    first.upload(UPLOAD, "liar.toml", b"#" * (3 * MiB), declared=1000)
    assert "more than the 1000 bytes it declared" in first.notified("Upload refused")
    first.click("Delete selected obstacle")
    first.notified("Delete refused")
    assert app.uploads._buffers == {} and app.runner.scenario is before


def test_an_upload_split_into_too_many_parts_is_refused(app, tabs):
    first, _ = tabs
    first.send(
        "FileTransferStartUpload",
        source_component_uuid=first.gui_uuid(UPLOAD),
        transfer_uuid="t-many",
        filename="many.toml",
        mime_type="",
        part_count=100_000,
        size_bytes=100_000,
    )
    assert "100000 parts" in first.notified("Upload refused")
    assert app.uploads._buffers == {}


def test_uploads_in_progress_over_all_tabs_are_bounded(app):
    own = f"http://127.0.0.1:{app.port}"
    tabs = [Wire(app.port, own) for _ in range(5)]
    try:
        for i, tab in enumerate(tabs):
            tab.join()
            tab.send(  # declared, parts never sent: the server would hold 2 MiB for each
                "FileTransferStartUpload",
                source_component_uuid=tab.gui_uuid(UPLOAD),
                transfer_uuid=f"t-slow-{i}",
                filename=f"slow{i}.toml",
                mime_type="",
                part_count=4,
                size_bytes=2 * MiB,
            )
        body = tabs[4].notified("Upload refused")
        assert "slow4.toml" in body and "8.0 MiB" in body
        held = sum(u.declared for u in app.uploads._uploads.values())
        assert held == 8 * MiB and len(app.uploads._buffers) == 4
        tabs[0].close()  # a tab that leaves frees its share
        wait_for(lambda: len(app.uploads._buffers) == 3, what="the closed tab's upload to go")
        tabs[4].upload(UPLOAD, "late.toml", b"# not a scenario\n")
        assert "late.toml" in tabs[4].notified("Scenario refused")
    finally:
        for tab in tabs[1:]:
            tab.close()


def test_a_message_larger_than_any_upload_part_closes_the_connection(app):
    tab = Wire(app.port)
    tab.join()
    tab.send("FileTransferPart", transfer_uuid="x", part_index=0, content=b"#" * (5 * MiB))
    with pytest.raises(ConnectionClosedError) as closed:
        tab.wait_for(lambda m: False, timeout=10.0)
    assert closed.value.rcvd.code == 1009  # message too big


# -- 5. gizmo drops ---------------------------------------------------------------------------
def received_download(tab: Wire) -> bytes:
    """Click Download and put the file the server sends together."""
    tab.click("Download field (.toml)")
    start = tab.wait_for(lambda m: m["type"] == "FileTransferStartDownload")
    parts = {}
    while len(parts) < start["part_count"]:
        part = tab.wait_for(
            lambda m: (
                m["type"] == "FileTransferPart"
                and m["transfer_uuid"] == start["transfer_uuid"]
                and m["part_index"] not in parts
            )
        )
        parts[part["part_index"]] = part["content"]
    return b"".join(parts[i] for i in range(start["part_count"]))


def downloaded(app, field):
    """What Download writes for ``field``: it and the planner's settings."""
    return with_settings(field, app.runner.settings)


@pytest.mark.parametrize(
    ("position", "wxyz", "problem"),
    [
        ((1e308, 1e308, 3.0), (1.0, 0.0, 0.0, 0.0), "leave the ground"),
        ((math.nan, 250.0, 3.0), (1.0, 0.0, 0.0, 0.0), "not a finite number"),
        ((395.0, 247.5, 3.0), (0.0, 0.0, 0.0, 0.0), "not a rotation"),
        ((395.0, 247.5, 3.0), (1e308, 1e308, 0.0, 0.0), "not a rotation"),
        ((400.0, 100.0, 3.0), (1.0, 0.0, 0.0, 0.0), "start"),  # onto the truck at its start
        ((400.0, 650.0, 3.0), (1.0, 0.0, 0.0, 0.0), "goal"),  # over the goal
    ],
)
def test_a_drop_the_loader_would_refuse_is_refused_and_the_field_stays_loadable(
    editing, app, tabs, capfd, position, wxyz, problem
):
    first, second = tabs
    before = app.runner.scenario
    gizmo = app.scene.obstacles[0][0]
    drawn = tuple(gizmo.position)
    first.drop_gizmo("/obstacles/o0", position, wxyz)
    assert problem in first.notified("Move refused")
    assert app.runner.scenario == before
    assert tuple(gizmo.position) == drawn  # the gizmo is back where the obstacle is
    second.wait_for(
        lambda m: (
            m["type"] == "SetPositionMessage"
            and m["name"] == "/obstacles/o0"
            and tuple(m["position"]) == drawn
        )
    )
    assert parse(received_download(second).decode()) == downloaded(app, before)
    sim = app.runner.sim
    second.run_button("Reset")
    wait_for(lambda: app.runner.sim is not sim, what="the reset")
    assert own_next_notification(second, "Delete refused") == [
        ("Delete refused", "click an obstacle first, then delete it")
    ]
    err = capfd.readouterr().err
    assert "Traceback" not in err and "GEOS" not in err


def test_a_drop_on_the_ground_moves_the_obstacle(editing, app, tabs):
    first, _ = tabs
    x, y, z = (float(v) for v in app.scene.obstacles[0][0].position)
    before = app.runner.scenario.world().obstacles[0].centroid
    first.drop_gizmo("/obstacles/o0", (x + 6.0, y, z))
    wait_for(
        lambda: app.runner.sim.world.obstacles[0].centroid.x == pytest.approx(before.x + 6.0),
        what="the obstacle to move",
    )
    assert parse(received_download(first).decode()) == downloaded(app, app.runner.scenario)


def test_a_drop_outside_the_edit_field_mode_changes_nothing(app, tabs):
    first, _ = tabs
    assert app.scene.edit_mode == "off"
    before = app.runner.scenario
    x, y, z = (float(v) for v in app.scene.obstacles[0][0].position)
    first.drop_gizmo("/obstacles/o0", (x + 6.0, y, z))
    first.click("Delete selected obstacle")  # a message the server answers, after the drop
    first.notified("Delete refused")
    assert app.runner.scenario == before


# -- 7. errors --------------------------------------------------------------------------------
def test_the_error_log_keeps_only_the_newest_errors(app, tabs):
    first, _ = tabs
    count = ERRORS_KEPT + 30
    for _ in range(count):
        first.click("Delete selected obstacle")
    for _ in range(count):
        first.notified("Delete refused")
    assert len(app.errors) == ERRORS_KEPT
    assert set(app.errors) == {"Delete refused: click an obstacle first, then delete it"}
