"""The keyboard shortcuts, in-process over a real websocket: viser's command messages for
Space, S and R do what Play/Pause, Step and Reset do, and name nothing else."""

from app.panel import SHORTCUTS
from tests.app.test_app_inprocess import wait_for
from tests.app.wire import Wire


def command_uuid(wire: Wire, label: str) -> str:
    message = wire.wait_for(
        lambda m: m["type"] == "RegisterCommandMessage" and m["props"]["label"] == label
    )
    return message["uuid"]


def test_space_s_and_r_play_pause_step_and_reset(app):
    wire = Wire(app.port)
    try:
        wire.join()
        keys = {
            m["props"]["label"]: m["props"]["hotkey"]
            for m in wire.received
            if m["type"] == "RegisterCommandMessage"
        }
        assert keys == {"Play / Pause": "space", "Step": "S", "Reset": "R"}
        shown = app.panel.keys_help.content  # the Run folder lists them
        for key in ("**Space** Play or Pause", "**S** Step", "**R** Reset"):
            assert key in shown
        play, step, reset = (command_uuid(wire, label) for label, *_ in SHORTCUTS)
        wire.send("CommandTriggerMessage", uuid=step)
        wait_for(lambda: app.runner.view().cycle == 1, 60, "the step")
        assert not app.runner.playing
        wire.send("CommandTriggerMessage", uuid=play)
        wait_for(lambda: app.runner.playing, 30, "play")
        wire.send("CommandTriggerMessage", uuid=play)
        wait_for(lambda: not app.runner.playing, 30, "pause")
        wire.send("CommandTriggerMessage", uuid=reset)
        wait_for(lambda: not app.runner.records(), 60, "the reset")
        wire.send("CommandTriggerMessage", uuid="not-a-command")  # viser drops it
        wire.send("CommandTriggerMessage", uuid=step)
        wait_for(lambda: app.runner.view().cycle == 1, 60, "a step after the unknown one")
        assert not app.errors
    finally:
        wire.close()
