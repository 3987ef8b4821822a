"""Who may talk to the viewer: only its own page, opened at the address printed with its token.

Every HTTP request and every WebSocket handshake is checked before viser sees it: the Host must be an address
of this server (so a hostile site's name, re-pointed at 127.0.0.1, gets nothing), a WebSocket's Origin must be
the page's own, and the token printed in the URL (as Jupyter does) must come with the request, in the URL or in
the cookie the page receives with it. A refused request gets a 403 and not a byte of the scene.
"""

from __future__ import annotations

import contextlib
import functools
import hmac
import http
import ipaddress
import secrets
import socket
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs, urlsplit

from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from t4t_ar.viewer.page_assets import with_page_assets

MAX_CLIENT_MESSAGE_BYTES = 1024 * 1024
"""A message from a browser larger than this closes its connection (viser's own limit is 50 MB)."""
TOKEN_PARAMETER = "token"
REFUSED = ("t4t-ar: this viewer answers only the address it printed, token included (open that address, or ask "
           "whoever started it)\n")
# The token must not leave in a Referer, the page must not be framed by another site, and nothing is cached.
PAGE_HEADERS = {"Referrer-Policy": "no-referrer", "X-Frame-Options": "DENY", "Cache-Control": "no-store",
                "Content-Security-Policy": "frame-ancestors 'none'", "X-Content-Type-Options": "nosniff"}

_serve_lock = threading.Lock()


def new_token() -> str:
    """A random token for the printed URL."""
    return secrets.token_urlsafe(24)


def is_loopback(host: str) -> bool:
    """Whether `host` is this machine only (localhost, 127.0.0.0/8, ::1)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class PageAccess:
    """The rules for one viewer: served on `host`, with `token` required (None: no token, loopback only)."""

    host: str
    token: str | None

    def cookie_name(self, port: int) -> str:
        """The cookie that carries the token: one per port, since browsers share cookies across a host's ports."""
        return f"t4t-ar-token-{port}"

    @functools.cached_property
    def names(self) -> frozenset[str]:
        """Host names this server answers to (found once: the machine's name may need a DNS lookup)."""
        if is_loopback(self.host):
            return frozenset({"localhost", "127.0.0.1", "[::1]"})
        if self.host in ("0.0.0.0", "::", ""):
            return frozenset({"localhost", socket.gethostname().lower(), socket.getfqdn().lower()})
        return frozenset({self.host.lower(), f"[{self.host.lower()}]"})

    def refusal(self, request: Request, port: int) -> str | None:
        """Why `request`, arriving on `port`, is refused; None when it may pass."""
        host = _single(request, "Host")
        if host is None or not self._our_host(host, port):
            return f"Host {host!r} is not this viewer's address"
        if (_single(request, "Upgrade") or "").lower() == "websocket":
            origin = _single(request, "Origin")
            if origin != f"http://{host}":
                return f"Origin {origin!r} is not this viewer's page"
        if self.token is not None and not self._has_token(request, port, self.token):
            return "no valid token"
        return None

    def _our_host(self, host: str, port: int) -> bool:
        name, _, given_port = host.rpartition(":")
        if not name or given_port != str(port):
            return False
        name = name.lower()
        if name in self.names:
            return True
        # Served on all interfaces, the page may be opened at any of this machine's IP addresses; a name that is
        # not ours is refused, which stops DNS rebinding.
        return self.host in ("0.0.0.0", "::", "") and _is_ip_literal(name)

    def _has_token(self, request: Request, port: int, token: str) -> bool:
        given = parse_qs(urlsplit(request.path).query).get(TOKEN_PARAMETER, [])
        cookies = _cookies(_single(request, "Cookie") or "")
        candidates = [*given, cookies.get(self.cookie_name(port), "")]
        return any(hmac.compare_digest(c.encode(), token.encode()) for c in candidates if c)

    def guard(self, process_request: Callable | None) -> Callable:
        """viser's request handler with these rules in front of it; answered pages get the token's cookie."""

        def checked(connection, request: Request) -> Response | None:
            port = connection.local_address[1]
            reason = self.refusal(request, port)
            if reason is not None:
                return Response(http.HTTPStatus.FORBIDDEN, "Forbidden",
                                Headers({"Content-Type": "text/plain; charset=utf-8", **PAGE_HEADERS}),
                                REFUSED.encode())
            response = process_request(connection, request) if process_request is not None else None
            if response is not None:
                for name, value in PAGE_HEADERS.items():
                    response.headers[name] = value
                if self.token is not None:
                    response.headers["Set-Cookie"] = (f"{self.cookie_name(port)}={self.token}; Path=/; HttpOnly; "
                                                      "SameSite=Strict")
            return response

        return checked


@contextlib.contextmanager
def guarded_websockets(access: PageAccess) -> Iterator[None]:
    """While open, servers started by viser check every request with `access` first (and take small messages),
    and serve the page with t4t-ar's stylesheet and script (viewer/page_assets.py).

    viser builds its websockets server inside its own thread and offers no hook for the handshake, so the one
    call that creates it is wrapped while a ViserServer is being constructed (it has bound its port on return).
    """
    import websockets.asyncio.server as websockets_server

    original = websockets_server.serve

    def serve(handler, *args, process_request=None, **kwargs):
        kwargs["max_size"] = MAX_CLIENT_MESSAGE_BYTES
        return original(handler, *args, process_request=access.guard(with_page_assets(process_request)),
                        **kwargs)

    # websockets' serve is a class, which mypy will not see replaced; the patch is the point.
    with _serve_lock:
        websockets_server.serve = serve  # type: ignore[misc,assignment]
        try:
            yield
        finally:
            websockets_server.serve = original  # type: ignore[misc]


def _single(request: Request, name: str) -> str | None:
    """The header's value when it is given once; None when missing or repeated (a repeat is never trusted)."""
    values = request.headers.get_all(name)
    return values[0] if len(values) == 1 else None


def _cookies(header: str) -> dict[str, str]:
    jar = SimpleCookie()
    try:
        jar.load(header)
    except CookieError:
        return {}
    return {name: morsel.value for name, morsel in jar.items()}


def _is_ip_literal(name: str) -> bool:
    try:
        ipaddress.ip_address(name.strip("[]"))
        return True
    except ValueError:
        return False
