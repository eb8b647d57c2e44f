"""The view server answers its own address only: ``Host`` and ``Origin`` checked per request.

A page served on 127.0.0.1 is still reachable from any web site the user visits: through DNS
rebinding (a site's name made to resolve to 127.0.0.1, so that the browser sends its requests
with that site's name in ``Host``) or a cross-site WebSocket (a page elsewhere opening
``ws://127.0.0.1:PORT``, which browsers allow, with its own ``Origin``). :class:`OwnAddressOnly`
wraps the server's ASGI application and refuses both before the application sees them: an
HTTP request with another ``Host`` (or ``Origin``) gets 403; a WebSocket upgrade is closed
before it is accepted (the client sees 403).

Examples:
    >>> sorted(allowed_hosts("127.0.0.1", 8765))
    ['127.0.0.1:8765', '[::1]:8765', 'localhost:8765']
"""

from __future__ import annotations

__all__ = ["OwnAddressOnly", "allowed_hosts"]

_LOOPBACK = ("127.0.0.1", "localhost", "::1", "[::1]")


def allowed_hosts(host: str, port: int) -> set[str]:
    """The ``Host`` values of the server's own address (every loopback name when on loopback)."""
    names = {host if ":" not in host or host.startswith("[") else f"[{host}]"}
    if host in _LOOPBACK:
        names |= {"127.0.0.1", "localhost", "[::1]"}
    return {f"{name}:{port}" for name in names}


class OwnAddressOnly:
    """ASGI middleware: pass requests whose ``Host`` and ``Origin`` name this server, refuse others.

    Args:
        app: The ASGI application served.
        host: The address the server binds.
        port: Its port.
    """

    def __init__(self, app, host: str, port: int):
        self.app = app
        self.hosts = allowed_hosts(host, int(port))
        self.origins = {f"{scheme}://{h}" for h in self.hosts for scheme in ("http", "https")}

    def allows(self, headers) -> bool:
        """Whether a request with these ``(name, value)`` byte headers is for this server."""
        found = {k.lower(): v.decode("latin-1") for k, v in headers}
        if found.get(b"host", "").lower() not in self.hosts:
            return False
        origin = found.get(b"origin")
        return origin is None or origin.lower() in self.origins

    async def __call__(self, scope, receive, send):
        """Serve ``scope`` if it is for this server; else 403 (HTTP) or close (WebSocket)."""
        kind = scope.get("type")
        if kind in ("http", "websocket") and not self.allows(scope.get("headers", [])):
            if kind == "websocket":
                await send({"type": "websocket.close", "code": 1008})
                return
            body = b"culture-sim view: this server answers its own address only\n"
            await send(
                {
                    "type": "http.response.start",
                    "status": 403,
                    "headers": [
                        (b"content-type", b"text/plain"),
                        (b"content-length", b"%d" % len(body)),
                    ],
                }
            )
            await send({"type": "http.response.body", "body": body})
            return
        await self.app(scope, receive, send)
