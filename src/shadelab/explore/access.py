"""Who may drive the explorer, and which files it reads: requests that name this server, from
its own page, with the session's token; files inside the root folder (``confined``).

Under DNS rebinding a page of another site reaches 127.0.0.1 with that site's name in ``Host``
and ``Origin``, so comparing the two proves nothing. Instead every request must name this
server in ``Host`` (127.0.0.1, localhost or [::1] with its port, or the address it listens on;
listening on every address, 0.0.0.0 or ::, any IP address with its port, since no other site
can put an address in ``Host``), a WebSocket must come with an ``Origin`` of that same host,
as must any request that is not GET or HEAD, and every request but those of the page's
static files (code and styles, the same for every session) must carry the session's token,
``?token=`` in the address the server prints, a random secret that the page passes on to its
WebSocket (as Jupyter's token). Whatever is refused gets a 403 and one line saying why
(``server.guarded``).
"""

import ipaddress
import re
import secrets
from pathlib import Path
from urllib.parse import parse_qs

from ..scene.fields import SceneError, quoted

LOOPBACK = ("127.0.0.1", "localhost", "::1")
WILDCARDS = ("0.0.0.0", "::")
PUBLIC = "/static/"         # the page's code and styles: no token needed
SAFE_METHODS = ("GET", "HEAD")
_HOST = re.compile(r"(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+)(?::([0-9]{1,5}))?")


class Access:
    """The rules of one session: the server listens on ``host``:``port``; ``token`` (default:
    a new random one) is the secret its addresses carry."""

    def __init__(self, host, port, token=None):
        self.port = port
        self.token = token or secrets.token_urlsafe(24)
        self.names = {*LOOPBACK, host.lower().strip("[]")}
        self.any_address = host in WILDCARDS

    def url(self, host, path="/"):
        """The address of ``path`` on ``host``, with the token (what the server prints)."""
        return f"http://{host if ':' not in host else f'[{host}]'}:{self.port}{path}?token={self.token}"

    def refusal(self, scope):
        """Why the request of the ASGI ``scope`` is refused (one line), or None."""
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", ())}
        host = headers.get("host")
        if host is None:
            return "refused: the request has no Host header"
        if self.named(host) is None:
            return (f"refused: the Host header names {_shown(host)}, not this server (the explorer answers "
                    f"only to {', '.join(self.hosts())}: another site's name there is a DNS rebinding attack)")
        websocket = scope["type"] == "websocket"
        if websocket or scope.get("method", "GET") not in SAFE_METHODS:
            origin = headers.get("origin")
            what = "a WebSocket" if websocket else f"a {scope.get('method')} request"
            if origin is None:
                return f"refused: {what} needs an Origin header (this server's own page sends one)"
            if self.origin_host(origin) != self.named(host):
                return f"refused: {what} from the page of {_shown(origin)}, not of this server"
        if not scope.get("path", "/").startswith(PUBLIC):
            given = parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token", [""])[-1]
            if not secrets.compare_digest(given.encode("utf-8", "replace"), self.token.encode()):
                return (f"refused: {'a wrong' if given else 'no'} token: open the address the server printed "
                        f"when it started (http://HOST:{self.port}/?token=...)")
        return None

    def named(self, host):
        """``host`` (a Host header) as (name, port) when it names this server, else None."""
        match = _HOST.fullmatch(host.strip())
        if match is None:
            return None
        name, port = match.group(1).lower().strip("[]"), int(match.group(2) or 80)
        if port != self.port:
            return None
        if name in self.names or (self.any_address and _is_address(name)):
            return name, port
        return None

    def origin_host(self, origin):
        """(name, port) of an Origin header ``http://host:port`` when it names this server, else None."""
        scheme, _, host = origin.partition("://")
        return self.named(host) if scheme.lower() == "http" else None

    def hosts(self):
        named = sorted(self.names, key=lambda n: (n not in LOOPBACK, n))
        hosts = [f"[{n}]:{self.port}" if ":" in n else f"{n}:{self.port}" for n in named if n not in WILDCARDS]
        return hosts + ([f"any IP address:{self.port}"] if self.any_address else [])


def _is_address(name):
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


def _shown(text):
    """A header's value quoted on one line, at most 80 characters of it."""
    return repr(text[:80] + ("..." if len(text) > 80 else ""))


def confined(root, path, field, shown=None):
    """``path`` (relative to ``root`` unless absolute) resolved, refused unless inside ``root``
    (and refused if it holds a character that is not printable, a NUL or a line break)."""
    if any(not c.isprintable() for c in str(path)):
        raise SceneError(f"refused: {quoted(shown or path)} holds a character that is not printable", field)
    root = Path(root).resolve()
    resolved = (root / path).resolve()
    if not resolved.is_relative_to(root):
        raise SceneError(f"refused: {quoted(shown or path)} is outside the scene folder {quoted(root)} "
                         "(the explorer reads no file outside it)", field)
    return resolved
