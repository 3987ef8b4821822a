"""Only the viewer's own page talks to it: a real `t4t-ar view` refuses WebSockets from other origins, without the
token or under another host name, before a byte of the scene is sent; its own page, with the token, gets it."""

from __future__ import annotations

import http.client
import socket
import time
from urllib.parse import urlsplit

import pytest
import viser
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from t4t_ar.viewer.access import PageAccess
from viewer_process import viewer_process

SUBPROTOCOL = f"viser-v{viser.__version__}"


def _socket(url: str, origin: str | None, with_token: bool = True, host: str | None = None,
            cookie: str | None = None):
    """A WebSocket to the viewer at `url`; `host`: under another name that resolves to it (DNS rebinding)."""
    parts = urlsplit(url)
    address = f"ws://{host or parts.netloc}/" + (f"?{parts.query}" if with_token else "")
    headers = {"Cookie": cookie} if cookie is not None else {}
    return connect(address, sock=socket.create_connection((parts.hostname, parts.port)), origin=origin,
                   subprotocols=[SUBPROTOCOL], additional_headers=headers, open_timeout=10)


def _bytes_received(connection, seconds: float = 3.0) -> int:
    total, deadline = 0, time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            message = connection.recv(timeout=0.5)
        except TimeoutError:
            continue
        total += len(message)
    return total


def _get(url: str, path: str, host: str | None = None, cookie: str | None = None) -> http.client.HTTPResponse:
    parts = urlsplit(url)
    connection = http.client.HTTPConnection(parts.hostname, parts.port, timeout=10)
    headers = {"Host": host} if host is not None else {}
    if cookie is not None:
        headers["Cookie"] = cookie
    connection.request("GET", path, headers=headers)
    return connection.getresponse()


@pytest.fixture
def served(raw_recording, free_port, tmp_path):
    palettes = tmp_path / "palettes"
    palettes.mkdir()
    with viewer_process("view", str(raw_recording), "--port", str(free_port), "--palettes", str(palettes)) as viewer:
        viewer.page_origin = f"http://127.0.0.1:{free_port}"
        viewer.palettes = palettes
        yield viewer


def test_a_websocket_from_another_origin_or_without_the_token_gets_nothing(served):
    url, port = served.url, urlsplit(served.url).port
    refused = [
        dict(origin="http://evil.example"),
        dict(origin=f"http://evil.example:{port}", host=f"evil.example:{port}"),  # DNS rebinding to 127.0.0.1
        dict(origin=None),
        dict(origin=served.page_origin, with_token=False),
        dict(origin=served.page_origin, with_token=False, cookie=f"t4t-ar-token-{port}=guessed"),
    ]
    for attempt in refused:
        with pytest.raises(InvalidStatus) as refusal:
            _socket(url, **attempt)
        assert refusal.value.response.status_code == 403, attempt
        assert b"scene" not in refusal.value.response.body
    assert list(served.palettes.iterdir()) == []

    with _socket(url, origin=served.page_origin) as own_page:  # the page itself, with its token, is served
        assert _bytes_received(own_page) > 10_000


def test_the_page_needs_the_token_and_hands_it_on_as_a_cookie(served):
    url, port = served.url, urlsplit(served.url).port
    query = "/?" + urlsplit(url).query
    assert _get(url, "/").status == 403
    assert _get(url, "/?token=wrong").status == 403
    assert _get(url, query, host=f"evil.example:{port}").status == 403

    page = _get(url, query)
    assert page.status == 200 and b"<html" in page.read().lower()
    cookie = page.getheader("Set-Cookie")
    assert cookie.startswith(f"t4t-ar-token-{port}=") and "HttpOnly" in cookie and "SameSite=Strict" in cookie
    assert page.getheader("Referrer-Policy") == "no-referrer" and page.getheader("X-Frame-Options") == "DENY"

    jar = cookie.split(";")[0]
    assert _get(url, "/", cookie=jar).status == 200  # a reload without the query still works
    with _socket(url, origin=served.page_origin, with_token=False, cookie=jar) as page_socket:
        assert _bytes_received(page_socket, 2.0) > 10_000


def test_the_rules_for_each_kind_of_address():
    from websockets.datastructures import Headers
    from websockets.http11 import Request

    def request(host, origin=None, path="/?token=abc"):
        headers = Headers({"Host": host, "Upgrade": "websocket"} if origin is not None else {"Host": host})
        if origin is not None:
            headers["Origin"] = origin
        return Request(path, headers)

    loopback = PageAccess("127.0.0.1", "abc")
    assert loopback.refusal(request("localhost:8080", "http://localhost:8080"), 8080) is None
    assert loopback.refusal(request("[::1]:8080", "http://[::1]:8080"), 8080) is None
    assert "Host" in loopback.refusal(request("localhost:8081"), 8080)
    assert "Origin" in loopback.refusal(request("localhost:8080", "http://127.0.0.1:8080"), 8080)
    assert "Host" in loopback.refusal(request("192.168.1.5:8080"), 8080)

    everywhere = PageAccess("0.0.0.0", "abc")
    assert everywhere.refusal(request("192.168.1.5:8080", "http://192.168.1.5:8080"), 8080) is None
    assert "Host" in everywhere.refusal(request("evil.example:8080", "http://evil.example:8080"), 8080)

    kiosk = PageAccess("127.0.0.1", None)
    assert kiosk.refusal(request("localhost:8080", "http://localhost:8080", path="/"), 8080) is None
    assert "Origin" in kiosk.refusal(request("localhost:8080", "http://evil.example", path="/"), 8080)
