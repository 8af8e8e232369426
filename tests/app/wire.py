"""A raw viser client over a real websocket: it sends what a browser (or a hostile page) could.

Client -> server messages are msgpack maps with a ``type``; server -> client frames are viser's
hybrid format (two little-endian lengths, then zstd-compressed msgpack holding ``messages``).
"""

from __future__ import annotations

import time
import uuid

import msgspec
import viser
import zstandard
from websockets.sync.client import connect

CAMERA = {
    "type": "ViewerCameraMessage",
    "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (0.0, 0.0, 10.0),
    "fov": 1.0,
    "near": 0.01,
    "far": 1000.0,
    "image_height": 400,
    "image_width": 640,
    "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}


def decode(frame: bytes) -> list[dict]:
    """The messages of one server -> client frame."""
    inner = int.from_bytes(frame[:8], "little")
    size = int.from_bytes(frame[8:16], "little")
    payload = zstandard.ZstdDecompressor().decompress(frame[16 : 16 + size], max_output_size=inner)
    return list(msgspec.msgpack.decode(payload)["messages"])


class Wire:
    """One connection to a viser server, with everything it has received so far."""

    def __init__(self, port: int, origin: str | None = None, host: str = "127.0.0.1") -> None:
        self.ws = connect(
            f"ws://{host}:{port}",
            origin=origin,
            subprotocols=[f"viser-v{viser.__version__}"],
            proxy=None,
            max_size=None,
            compression=None,
        )
        self.received: list[dict] = []
        self._read = 0  # notified() looks from here on

    def close(self) -> None:
        self.ws.close()

    def send(self, kind: str, **fields) -> None:
        self.ws.send(msgspec.msgpack.encode({"type": kind, **fields}))

    def send_raw(self, message: dict) -> None:
        self.ws.send(msgspec.msgpack.encode(message))

    def join(self) -> None:
        """Become a connected client (viser counts a client once it reports its camera)."""
        self.send_raw(CAMERA)
        # The planner points each new tab's camera at the truck once it counts the tab.
        self.wait_for(lambda m: m["type"] == "SetCameraLookAtMessage", 30.0)

    def wait_for(self, match, timeout: float = 20.0, start: int = 0) -> dict:
        """The first message from index ``start`` on (received before or now) that ``match``es."""
        return self.received[self._find(match, timeout, start)]

    def _find(self, match, timeout: float, start: int) -> int:
        seen = start
        deadline = time.monotonic() + timeout
        while True:
            for i in range(seen, len(self.received)):
                if match(self.received[i]):
                    return i
            seen = max(seen, len(self.received))
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError("timed out waiting for a message")
            try:
                frame = self.ws.recv(timeout=min(left, 0.5))
            except TimeoutError:
                continue
            self.received.extend(decode(frame))

    def notifications(self) -> list[tuple[str, str]]:
        """(title, body) of every notification received so far."""
        return [
            (m["props"]["title"], m["props"]["body"])
            for m in self.received
            if m["type"] == "NotificationShowMessage"
        ]

    def notified(self, title: str, timeout: float = 20.0) -> str:
        """The body of the next notification titled ``title`` (after the one last returned)."""
        i = self._find(
            lambda m: m["type"] == "NotificationShowMessage" and m["props"]["title"] == title,
            timeout,
            self._read,
        )
        self._read = i + 1
        return self.received[i]["props"]["body"]

    def gui_uuid(self, label: str, kind: str = "Gui") -> str:
        """The uuid of the GUI element labelled ``label`` (of a message type starting ``kind``)."""
        message = self.wait_for(
            lambda m: (
                m["type"].startswith(kind)
                and isinstance(m.get("props"), dict)
                and m["props"].get("label") == label
            )
        )
        return message["uuid"]

    def run_button(self, label: str) -> None:
        """Press Play, Pause, Step or Reset (or send any other label)."""
        button_group = self.gui_uuid("", "GuiButtonGroupMessage")
        self.send("GuiUpdateMessage", uuid=button_group, updates={"value": label})

    def set_value(self, label: str, value) -> None:
        self.send("GuiUpdateMessage", uuid=self.gui_uuid(label), updates={"value": value})

    def click(self, label: str) -> None:
        self.set_value(label, True)

    def drop_gizmo(self, name: str, position, wxyz=(1.0, 0.0, 0.0, 0.0)) -> None:
        """Drag the transform gizmo ``name`` to ``position`` and let go."""
        self.send("TransformControlsDragStartMessage", name=name)
        self.send("TransformControlsUpdateMessage", name=name, wxyz=wxyz, position=position)
        self.send("TransformControlsDragEndMessage", name=name)

    def upload(self, label: str, name: str, content: bytes, declared: int | None = None) -> str:
        """Upload ``content`` as the browser does (512 KiB parts); returns the transfer id."""
        transfer = str(uuid.uuid4())
        button = self.gui_uuid(label)
        chunk = 512 * 1024
        parts = [content[i : i + chunk] for i in range(0, len(content), chunk)]
        self.send(
            "FileTransferStartUpload",
            source_component_uuid=button,
            transfer_uuid=transfer,
            filename=name,
            mime_type="application/toml",
            part_count=len(parts),
            size_bytes=len(content) if declared is None else declared,
        )
        for i, part in enumerate(parts):
            self.send(
                "FileTransferPart",
                source_component_uuid=button,
                transfer_uuid=transfer,
                part_index=i,
                content=part,
            )
        return transfer
