"""What the planner's server lets a client do, and the checks it adds to viser 1.1.

viser serves its client (static files) and a websocket on one port. Out of the box it accepts a
websocket from any web page, answers a client's share-URL request (a public tunnel), buffers
an upload of any size and lets a client set any property of a GUI element. Each check here goes
through the narrowest hook there is:

- websocket origins: viser starts its server with ``websockets.asyncio.server.serve`` and takes
  no ``process_request`` of its own, so ``start_viser`` wraps viser's through that call while
  the server starts (and caps a client's message size there too);
- share, uploads and GUI updates: viser dispatches client messages to handlers registered on
  its websocket server (``register_handler``); the checks replace viser's handler with one that
  refuses first and then calls viser's.

viser's private names used: ``ViserServer._websock_server``, the ``GuiApi`` upload and update
handlers and its upload buffers, ``ClientHandle._websock_connection``. The package pins viser to
1.1.x and ``tests/app/test_exposure.py`` fails if any of these checks stops working.
"""

from __future__ import annotations

import contextlib
import http
import io
import ipaddress
import socket
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from urllib.parse import urlsplit

import viser
import websockets.asyncio.server
from viser import _messages as messages

from app.page import page_response

MAX_UPLOAD_BYTES = 2 * 1024 * 1024  # a scenario file is a few kB
MAX_UPLOADS_IN_PROGRESS_BYTES = 4 * MAX_UPLOAD_BYTES  # all tabs together: 8 MiB
MAX_UPLOAD_PARTS = 64  # the browser sends 512 KiB parts: 4 for the largest upload allowed
MAX_MESSAGE_BYTES = 4 * 1024 * 1024  # one websocket message from a client (viser allows 50 MB)
MAX_FILENAME_CHARS = 255
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1")
WILDCARD_HOSTS = ("", "0.0.0.0", "::")

OriginKey = tuple[str, str, int]  # scheme, host (lower case, IPv6 without brackets), port


class ServeError(ValueError):
    """The server cannot start as asked; the message is one line for the user."""


# -- where it listens -------------------------------------------------------------------------
def check_listen(host: str, port: int) -> tuple[str, ...]:
    """The addresses ``host`` stands for, once it is sure the server can listen there.

    viser does not survive a port outside 0..65535 (a traceback in its thread, then a hang) or
    an address it cannot bind (it tries 1000 ports, then hangs), so both are refused first.
    """
    if not isinstance(port, int) or not 0 <= port <= 65535:
        raise ServeError(f"--port must be 0..65535 (0 picks a free one), got {port}")
    try:
        infos = socket.getaddrinfo(
            host or None, 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
        )
    except OSError as exc:
        raise ServeError(f"cannot listen on --host {host!r}: {exc.strerror or exc}") from None
    family, kind, proto, _, address = infos[0]
    try:
        with socket.socket(family, kind, proto) as probe:
            probe.bind(address)
    except OSError as exc:
        raise ServeError(f"cannot listen on --host {host!r}: {exc.strerror or exc}") from None
    return tuple(info[4][0] for info in infos)


def is_loopback(addresses: tuple[str, ...]) -> bool:
    """True when every address is a loopback one (only this machine can connect)."""
    return all(ipaddress.ip_address(a.split("%")[0]).is_loopback for a in addresses)


# -- origins ----------------------------------------------------------------------------------
def origin_key(text: str) -> OriginKey | None:
    """(scheme, host, port) of an http(s) origin such as ``http://localhost:8080``, else None."""
    try:
        parts = urlsplit(text.strip())
        port = parts.port
    except ValueError:
        return None
    if parts.scheme not in ("http", "https") or not parts.hostname:
        return None
    if parts.path not in ("", "/") or parts.query or parts.fragment or parts.username:
        return None
    return (parts.scheme, parts.hostname, port or (80 if parts.scheme == "http" else 443))


def allowed_origin(text: str) -> OriginKey:
    """An ``--allow-origin`` value; ServeError if it is not of the form scheme://host[:port]."""
    key = origin_key(text)
    if key is None:
        raise ServeError(f"--allow-origin must look like http://HOST:PORT, got {text!r}")
    return key


@dataclass
class OriginPolicy:
    """Which ``Origin`` a websocket handshake may carry.

    The server's own address (every loopback name when it listens on loopback or on all
    interfaces, and ``host`` itself) at its port, and the ``extra`` origins. A handshake
    without an ``Origin`` header is no browser's (browsers always send one) and is accepted:
    a program that can reach the port could send any header anyway. ``Origin: null``
    (sandboxed or file:// pages) is refused.
    """

    host: str
    extra: frozenset[OriginKey] = frozenset()
    port: int | None = None  # known once the server is bound; until then every Origin is refused

    def own(self) -> frozenset[OriginKey]:
        if self.port is None:
            return frozenset()
        host = self.host.strip("[]").lower()
        names = set() if host in WILDCARD_HOSTS else {host}
        if host in WILDCARD_HOSTS or host in LOOPBACK_NAMES or _is_loopback_literal(host):
            names.update(LOOPBACK_NAMES)
        return frozenset(("http", name, self.port) for name in names)

    def allows(self, origins: list[str]) -> bool:
        if not origins:
            return True
        if len(origins) > 1:
            return False
        key = origin_key(origins[0])
        return key is not None and (key in self.extra or key in self.own())


def _is_loopback_literal(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _checking_origin(
    original: Callable | None, policy: OriginPolicy, on_refused: Callable[[str], None]
) -> Callable:
    """viser's ``process_request`` behind an Origin check: a refused request gets 403; the
    page itself is the planner's (app/page.py)."""

    def process_request(connection, request):
        origins = request.headers.get_all("Origin")
        if not policy.allows(origins):
            on_refused(", ".join(origins))
            return connection.respond(http.HTTPStatus.FORBIDDEN, "Origin not allowed\n")
        page = page_response(request)
        if page is not None:
            return page
        return None if original is None else original(connection, request)

    return process_request


_START_LOCK = threading.Lock()


def start_viser(
    host: str, port: int, policy: OriginPolicy, on_refused: Callable[[str], None]
) -> viser.ViserServer:
    """A viser server whose websocket (and HTTP) requests pass ``policy`` first.

    viser calls ``websockets.asyncio.server.serve`` on its own thread while the constructor
    waits for it (once per port it tries); the call is wrapped only for that time.
    """
    original = websockets.asyncio.server.serve
    wrapped: list[bool] = []

    def serve(*args, **kwargs):
        kwargs["process_request"] = _checking_origin(
            kwargs.get("process_request"), policy, on_refused
        )
        kwargs["max_size"] = MAX_MESSAGE_BYTES
        wrapped.append(True)
        return original(*args, **kwargs)

    with _START_LOCK:
        websockets.asyncio.server.serve = serve
        try:
            # viser prints its own URL banner; the planner prints its URL once it is ready
            with contextlib.redirect_stdout(io.StringIO()):
                server = viser.ViserServer(host=host, port=port, verbose=False)
        finally:
            websockets.asyncio.server.serve = original
    if not wrapped:
        server.stop()
        raise RuntimeError("viser did not start through websockets.asyncio.server.serve")
    policy.port = server.get_port()
    return server


# -- client messages --------------------------------------------------------------------------
def refuse_share_requests(server: viser.ViserServer, refuse: Callable[[int], None]) -> None:
    """Answer every share-URL request with ``refuse(client_id)`` instead of opening a tunnel."""
    websock = server._websock_server
    websock.unregister_handler(messages.ShareUrlRequest)
    websock.register_handler(messages.ShareUrlRequest, lambda client_id, _msg: refuse(client_id))


def accept_value_updates_only(server: viser.ViserServer) -> None:
    """Drop a client's GUI update that sets anything but an element's value.

    The browser only ever sends values; viser would set any attribute of the element's state
    that a client names (``removed``, its callbacks, its properties) for every tab.
    """
    websock = server._websock_server
    original = server.gui._handle_gui_updates
    websock.unregister_handler(messages.GuiUpdateMessage, original)

    async def values_only(client_id, message: messages.GuiUpdateMessage) -> None:
        if isinstance(message.updates, dict) and set(message.updates) == {"value"}:
            try:
                await original(client_id, message)
            except Exception:  # a value viser cannot cast: nothing was changed
                return

    websock.register_handler(messages.GuiUpdateMessage, values_only)


@dataclass
class _Transfer:
    uuid: str
    declared: int
    received: int = 0


@dataclass
class UploadLimit:
    """Refuses uploads over ``max_bytes`` before their parts are kept.

    An upload declares its size first: one over the limit, or one that would take the uploads
    in progress of all tabs together past ``max_total_bytes``, is refused at once and none of
    its parts is buffered. Each tab has one upload at a time (a new one drops the one before), and a
    part that would take it past its declared size or the limit ends it. ``on_refused(client_id,
    problem)`` tells the uploader; the browser's own progress notice is closed.
    """

    server: viser.ViserServer
    on_refused: Callable[[int, str], None]
    max_bytes: int = MAX_UPLOAD_BYTES
    max_parts: int = MAX_UPLOAD_PARTS
    max_total_bytes: int = MAX_UPLOADS_IN_PROGRESS_BYTES
    _uploads: dict[int, _Transfer] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        gui, websock = self.server.gui, self.server._websock_server
        self._viser_start = gui._handle_file_transfer_start
        self._viser_part = gui._handle_file_transfer_part
        self._buffers = gui._current_file_upload_states
        websock.unregister_handler(messages.FileTransferStartUpload, self._viser_start)
        websock.unregister_handler(messages.FileTransferPart, self._viser_part)
        websock.register_handler(messages.FileTransferStartUpload, self._start)
        websock.register_handler(messages.FileTransferPart, self._part)
        websock.on_client_disconnect(lambda connection: self._forget(connection.client_id))

    def _problem(self, client_id: int, message: messages.FileTransferStartUpload) -> str | None:
        name, size, parts = message.filename, message.size_bytes, message.part_count
        if not isinstance(name, str) or len(name) > MAX_FILENAME_CHARS:
            return f"the file name is longer than {MAX_FILENAME_CHARS} characters"
        if not isinstance(size, int) or size < 0:
            return f"{name}: the upload declares no valid size"
        if size > self.max_bytes:
            return f"{name} has {_mib(size)}; uploads are limited to {_mib(self.max_bytes)}"
        fewest = 0 if size == 0 else 1
        if not isinstance(parts, int) or not fewest <= parts <= self.max_parts:
            return f"{name}: the upload is split into {parts!r} parts ({fewest}..{self.max_parts})"
        others = sum(u.declared for c, u in self._uploads.items() if c != client_id)
        if others + size > self.max_total_bytes:
            return (
                f"{name}: other tabs' uploads in progress hold {_mib(others)} of the "
                f"{_mib(self.max_total_bytes)} the server takes at once; try again shortly"
            )
        return None

    def _start(self, client_id: int, message: messages.FileTransferStartUpload) -> None:
        problem = self._problem(client_id, message)
        if problem is not None:
            self._refuse(client_id, message.source_component_uuid, message.transfer_uuid, problem)
            return
        self._forget(client_id)
        self._viser_start(client_id, message)
        if message.transfer_uuid in self._buffers:
            self._uploads[client_id] = _Transfer(message.transfer_uuid, message.size_bytes)

    def _part(self, client_id: int, message: messages.FileTransferPart) -> None:
        upload = self._uploads.get(client_id)
        if upload is None or upload.uuid != message.transfer_uuid:
            return  # not this tab's upload in progress
        upload.received += len(message.content)
        if upload.received > min(upload.declared, self.max_bytes):
            self._forget(client_id)
            self._refuse(
                client_id,
                message.source_component_uuid,
                message.transfer_uuid,
                f"the upload sent more than the {upload.declared} bytes it declared",
            )
            return
        self._viser_part(client_id, message)
        if upload.uuid not in self._buffers:  # complete: viser has handed it over
            self._uploads.pop(client_id, None)

    def _forget(self, client_id: int) -> None:
        """Drop the tab's upload in progress and whatever viser buffered of it."""
        upload = self._uploads.pop(client_id, None)
        if upload is not None:
            self._buffers.pop(upload.uuid, None)

    def _refuse(self, client_id: int, button: str, transfer: str, problem: str) -> None:
        client = self.server.get_clients().get(client_id)
        if client is not None:
            # The browser disables the button until all bytes are acknowledged: acknowledge
            # them all (nothing is kept) and close its progress notice.
            connection = client._websock_connection
            connection.queue_message(
                messages.FileTransferPartAck(button, transfer, transferred_bytes=1, total_bytes=1)
            )
            connection.queue_message(messages.RemoveNotificationMessage(f"upload-{transfer}"))
        self.on_refused(client_id, problem)


def _mib(n: int) -> str:
    return f"{n / (1024 * 1024):.1f} MiB"
