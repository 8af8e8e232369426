"""The page a browser loads: viser's web client, titled for the planner, with a loading message.

viser serves its client's ``index.html`` as is (tab title "Viser", an empty root element until
the client has started, which under software WebGL takes seconds). The planner answers the
request for the page itself: the same file with the tab title ``TITLE`` and ``LOADING`` shown
in the root element until the client replaces it. Every other request goes on to viser.
"""

from __future__ import annotations

import functools
import gzip
import http
from pathlib import Path

import viser
from websockets.datastructures import Headers
from websockets.http11 import Request, Response

TITLE = "agv-mpc planner"
LOADING = "Loading the planner..."
PAGE_PATHS = ("/", "/index.html")
CLIENT_HTML = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"
LOADING_HTML = (
    '<div id="root"><p id="agv-loading" style="font: 18px sans-serif; margin: 2em; '
    f'color: #444">{LOADING}</p></div>'
)


@functools.cache
def page_bytes(gzipped: bool) -> bytes:
    """viser's client page with the planner's title and loading message."""
    html = CLIENT_HTML.read_text(encoding="utf-8")
    for old, new in (
        ("<title>Viser</title>", f"<title>{TITLE}</title>"),
        ('<div id="root"></div>', LOADING_HTML),
    ):
        if old not in html:
            raise RuntimeError(f"viser's client page has no {old!r}")
        html = html.replace(old, new, 1)
    data = html.encode("utf-8")
    return gzip.compress(data) if gzipped else data


def page_response(request: Request) -> Response | None:
    """The planner's page for a request of it, else None (viser answers)."""
    if request.headers.get("Upgrade", "").lower() == "websocket":
        return None
    if request.path.partition("?")[0] not in PAGE_PATHS:
        return None
    gzipped = "gzip" in request.headers.get("Accept-Encoding", "")
    body = page_bytes(gzipped)
    headers = Headers(
        {
            "Content-Type": "text/html; charset=utf-8",
            "Content-Length": str(len(body)),
            "Content-Encoding": "gzip" if gzipped else "identity",
            "Cache-Control": "no-cache",
        }
    )
    return Response(http.HTTPStatus.OK, "OK", headers, body)
