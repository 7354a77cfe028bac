"""The bridge's front door: both names of the Foxglove WebSocket subprotocol on one port.

The Foxglove WebSocket protocol is served under two subprotocol names: ``foxglove.sdk.v1`` (foxglove_bridge
3.x, foxglove-sdk, the current Foxglove app) and ``foxglove.websocket.v1`` (Foxglove's reference client
``@foxglove/ws-protocol``, Lichtblick before its late-2025 releases, older apps). They are one protocol: the
same JSON operations and the same binary opcodes. foxglove-sdk 0.30.3's server accepts a handshake under
``foxglove.sdk.v1`` (and ``foxglove.sdk.v1.1``) only, answers HTTP 400 to the older name, and has no option
to change that.

:class:`SubprotocolFront` therefore listens on the operator's host and port and passes every connection to
the SDK's server, which listens on an ephemeral loopback port. It reads the client's HTTP upgrade request;
when the client offers only the older name, it asks the SDK's server for the newer one
(:func:`rewrite_request`) and answers the client under the name it asked for (:func:`rewrite_response`;
``Sec-WebSocket-Accept`` depends on the key alone, so the handshake stays valid). After the handshake it
relays the bytes both ways unchanged (:func:`_relay`: blocking reads of up to 64 KiB on two threads per
viewer, a short read followed by a 2 ms pause so that a burst of small frames costs one iteration), with
back-pressure: a slow client fills the SDK's per-client queue (the bridge's ``backlog``), not this process's
memory.
"""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from dataclasses import dataclass, field

from traction_contract.errors import ParameterError

#: the subprotocol names (module docstring)
CURRENT = "foxglove.sdk.v1"
LEGACY = "foxglove.websocket.v1"
#: what the SDK's server accepts as it is
ACCEPTED = (CURRENT, "foxglove.sdk.v1.1")
#: the longest HTTP upgrade request or response head read, bytes
MAX_HEAD_BYTES = 16 * 1024
#: how long a client has to send its upgrade request, s
HANDSHAKE_TIMEOUT_S = 10.0
#: the relay's read size, bytes
RELAY_BYTES = 1 << 16
#: the relay's pause after a short read, s (module docstring)
COALESCE_S = 0.002
_PROTOCOL_HEADER = b"sec-websocket-protocol"
#: the answer when the SDK's server is gone (the bridge is stopping)
UNAVAILABLE = b"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"


def _offered(line: bytes) -> list[str] | None:
    name, sep, value = line.partition(b":")
    if not sep or name.strip().lower() != _PROTOCOL_HEADER:
        return None
    return [v.strip() for v in value.decode("latin-1").split(",") if v.strip()]


def rewrite_request(head: bytes) -> tuple[bytes, str | None]:
    """The upgrade request to pass to the SDK's server, and the name to answer the client with.

    Parameters
    ----------
    head
        The client's request head, up to and including the blank line.

    Returns
    -------
    tuple
        ``(head, None)`` unchanged when the client offers a name the SDK accepts (or none of the protocol's);
        ``(head with Sec-WebSocket-Protocol: foxglove.sdk.v1, "foxglove.websocket.v1")`` when it offers only
        the older name.
    """
    lines = head.split(b"\r\n")
    for i, line in enumerate(lines):
        offered = _offered(line)
        if offered is None:
            continue
        if any(name in ACCEPTED for name in offered) or LEGACY not in offered:
            return head, None
        lines[i] = b"Sec-WebSocket-Protocol: " + CURRENT.encode()
        return b"\r\n".join(lines), LEGACY
    return head, None


def rewrite_response(head: bytes, answer: str) -> bytes:
    """The SDK server's response head with its ``Sec-WebSocket-Protocol`` set to ``answer``."""
    lines = head.split(b"\r\n")
    for i, line in enumerate(lines):
        if _offered(line) is not None:
            lines[i] = b"Sec-WebSocket-Protocol: " + answer.encode()
    return b"\r\n".join(lines)


def _read_head(sock: socket.socket, timeout_s: float) -> tuple[bytes, bytes]:
    """An HTTP head (up to its blank line, at most :data:`MAX_HEAD_BYTES`) and the bytes read after it."""
    sock.settimeout(timeout_s)
    data = b""
    while b"\r\n\r\n" not in data:
        chunk = sock.recv(4096)
        if not chunk or len(data) > MAX_HEAD_BYTES:
            raise ConnectionError("no complete HTTP head")
        data += chunk
    sock.settimeout(None)
    end = data.index(b"\r\n\r\n") + 4
    return data[:end], data[end:]


def _relay(source: socket.socket, sink: socket.socket) -> None:
    """Copy ``source`` to ``sink`` until either closes. Blocking calls (the GIL is released in them); after a
    short read it waits :data:`COALESCE_S`, so that a burst of small WebSocket frames costs one iteration,
    not one each (the relay's CPU is bounded by 1 / COALESCE_S iterations a second; a viewer sees the data at
    most that much later)."""
    buffer = bytearray(RELAY_BYTES)
    view = memoryview(buffer)
    try:
        while n := source.recv_into(buffer):
            sink.sendall(view[:n])
            if n < RELAY_BYTES // 4:
                time.sleep(COALESCE_S)
    except OSError:
        pass
    finally:
        for sock in (source, sink):
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)


@dataclass
class SubprotocolFront:
    """Listens on ``host:port`` and relays every connection to the SDK's server on ``upstream_port``.

    Parameters
    ----------
    host, port
        Where the operator's viewer connects (``port`` 0: an ephemeral port, :attr:`port` after
        :meth:`start`).
    upstream_port
        The SDK's server, on 127.0.0.1.
    """

    host: str
    port: int
    upstream_port: int
    #: the subprotocol each accepted client asked for, in the order they came
    served: list[str] = field(default_factory=list)
    _listener: socket.socket | None = field(default=None, init=False, repr=False)
    _open: set[socket.socket] = field(default_factory=set, init=False, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False)

    def start(self) -> int:
        """Bind and accept on a thread of its own; returns the port. A port in use raises
        :class:`~traction_contract.errors.ParameterError` naming the host and port."""
        try:
            listener = socket.create_server((self.host, self.port), family=_family(self.host), reuse_port=False)
        except OSError as exc:
            raise ParameterError(f"bridge: cannot listen on {self.host}:{self.port}: {exc}") from exc
        self._listener = listener
        self.port = int(listener.getsockname()[1])
        threading.Thread(target=self._accept, name="foxglove-front", daemon=True).start()
        return self.port

    def stop(self) -> None:
        """Close the listener and every relayed connection (idempotent)."""
        listener, self._listener = self._listener, None
        if listener is not None:
            with contextlib.suppress(OSError):
                listener.shutdown(socket.SHUT_RDWR)
            listener.close()
        with self._lock:
            for sock in self._open:
                with contextlib.suppress(OSError):
                    sock.shutdown(socket.SHUT_RDWR)
            self._open.clear()

    def _accept(self) -> None:
        listener = self._listener
        while listener is not None:
            try:
                client, _addr = listener.accept()
            except OSError:
                return  # stopped
            threading.Thread(target=self._connection, args=(client,), name="foxglove-front-client", daemon=True).start()

    def _connection(self, client: socket.socket) -> None:
        upstream: socket.socket | None = None
        try:
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            head, rest = _read_head(client, HANDSHAKE_TIMEOUT_S)
            head, answer = rewrite_request(head)
            try:
                upstream = socket.create_connection(("127.0.0.1", self.upstream_port), timeout=HANDSHAKE_TIMEOUT_S)
            except OSError:
                client.sendall(UNAVAILABLE)
                return
            upstream.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            upstream.sendall(head + rest)
            response, early = _read_head(upstream, HANDSHAKE_TIMEOUT_S)
            if answer is not None:
                response = rewrite_response(response, answer)
            if response.startswith(b"HTTP/1.1 101"):
                self.served.append(answer or _served_name(head))
            client.sendall(response + early)
            with self._lock:
                self._open.update((client, upstream))
            back = threading.Thread(target=_relay, args=(client, upstream), name="foxglove-front-in", daemon=True)
            back.start()
            _relay(upstream, client)
            back.join()
        except (ConnectionError, OSError):
            pass
        finally:
            with self._lock:
                self._open.difference_update((client, upstream))
            for sock in (client, upstream):
                if sock is not None:
                    sock.close()


def _family(host: str) -> socket.AddressFamily:
    return socket.AF_INET6 if ":" in host else socket.AF_INET


def _served_name(head: bytes) -> str:
    for line in head.split(b"\r\n"):
        offered = _offered(line)
        if offered:
            return next((name for name in offered if name in ACCEPTED), offered[0])
    return ""
