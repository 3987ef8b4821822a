"""t4t-ar's own stylesheet and script on viser's page: contrast, focus rings, names for unnamed controls,
keyboard shortcuts, the live status region and the speech caption.

viser offers no option to add page-wide styles or a script, and several of its controls (icon buttons, the
slider, folder headers) have no accessible name or keyboard handling. The request handler that already checks
every request (viewer/access.py) therefore serves two files of ours and links them from viser's index.html;
everything else on the page is viser's own.
"""

from __future__ import annotations

import gzip
import http
from collections.abc import Callable
from pathlib import Path
from urllib.parse import urlsplit

from websockets.datastructures import Headers
from websockets.http11 import Request, Response

STATIC = Path(__file__).parent / "static"
ASSETS = {"/t4t-ar/viewer.css": ("viewer.css", "text/css; charset=utf-8"),
          "/t4t-ar/viewer.js": ("viewer.js", "application/javascript; charset=utf-8")}
PAGE_TITLE = "t4t-ar viewer"
_PAGES = ("/", "/index.html")
_HEAD = (b'<link rel="stylesheet" href="/t4t-ar/viewer.css" />'
         b'<script src="/t4t-ar/viewer.js" defer></script></head>')


def with_page_assets(process_request: Callable | None) -> Callable:
    """viser's request handler, with our two files served and linked from its page."""

    def serve(connection, request: Request) -> Response | None:
        path = urlsplit(request.path).path
        if path in ASSETS:
            return _asset(*ASSETS[path])
        response = process_request(connection, request) if process_request is not None else None
        if path in _PAGES and response is not None and response.status_code == http.HTTPStatus.OK:
            return _page(response)
        return response

    return serve


def page_html(viser_html: bytes) -> bytes:
    """viser's index.html with our title and our two files linked in its head."""
    html = viser_html.replace(b"<title>Viser</title>", f"<title>{PAGE_TITLE}</title>".encode(), 1)
    if b"</head>" not in html:
        raise ValueError("viser's index.html has no </head>: the viewer's page cannot link its assets")
    return html.replace(b"</head>", _HEAD, 1)


def _page(response: Response) -> Response:
    body = response.body
    if response.headers.get("Content-Encoding") == "gzip":
        body = gzip.decompress(body)
    return _ok(page_html(body), "text/html; charset=utf-8")


def _asset(name: str, content_type: str) -> Response:
    return _ok((STATIC / name).read_bytes(), content_type)


def _ok(body: bytes, content_type: str) -> Response:
    headers = Headers({"Content-Type": content_type, "Content-Length": str(len(body)), "Content-Encoding": "identity"})
    return Response(http.HTTPStatus.OK, "OK", headers, body)
