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
relays the bytes both ways unchanged, one read of up to 64 KiB at a time, with back-pressure: a slow client
fills the SDK's per-client queue (the bridge's ``backlog``), not this process's memory.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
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


async def _pipe(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
    try:
        while data := await reader.read(65536):
            writer.write(data)
            await writer.drain()
    except (ConnectionError, OSError):
        pass
    finally:
        writer.close()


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
    _loop: asyncio.AbstractEventLoop | None = field(default=None, init=False, repr=False)
    _thread: threading.Thread | None = field(default=None, init=False, repr=False)
    _server: asyncio.Server | None = field(default=None, init=False, repr=False)

    def start(self) -> int:
        """Bind and serve on a thread of its own; returns the port. A port in use raises
        :class:`~traction_contract.errors.ParameterError` naming the host and port."""
        ready = threading.Event()
        failure: list[BaseException] = []

        def serve() -> None:
            loop = asyncio.new_event_loop()
            self._loop = loop
            try:
                self._server = loop.run_until_complete(
                    asyncio.start_server(self._connection, self.host, self.port, limit=MAX_HEAD_BYTES)
                )
                self.port = int(self._server.sockets[0].getsockname()[1])
            except OSError as exc:
                failure.append(exc)
                ready.set()
                loop.close()
                return
            ready.set()
            try:
                loop.run_forever()
            finally:
                loop.close()

        self._thread = threading.Thread(target=serve, name="foxglove-front", daemon=True)
        self._thread.start()
        ready.wait()
        if failure:
            raise ParameterError(f"bridge: cannot listen on {self.host}:{self.port}: {failure[0]}") from failure[0]
        return self.port

    def stop(self) -> None:
        """Close the listener and every relayed connection (idempotent)."""
        loop, thread = self._loop, self._thread
        if loop is None or thread is None or not thread.is_alive():
            return

        async def close() -> None:
            if self._server is not None:
                self._server.close()
            tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
            for t in tasks:
                t.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)
            loop.stop()

        asyncio.run_coroutine_threadsafe(close(), loop)
        thread.join(5.0)

    async def _connection(self, client_r: asyncio.StreamReader, client_w: asyncio.StreamWriter) -> None:
        upstream_w: asyncio.StreamWriter | None = None
        try:
            head = await asyncio.wait_for(client_r.readuntil(b"\r\n\r\n"), HANDSHAKE_TIMEOUT_S)
            head, answer = rewrite_request(head)
            try:
                upstream_r, upstream_w = await asyncio.open_connection("127.0.0.1", self.upstream_port)
            except OSError:
                client_w.write(UNAVAILABLE)
                await client_w.drain()
                return
            upstream_w.write(head)
            await upstream_w.drain()
            response = await asyncio.wait_for(upstream_r.readuntil(b"\r\n\r\n"), HANDSHAKE_TIMEOUT_S)
            if answer is not None:
                response = rewrite_response(response, answer)
            if response.startswith(b"HTTP/1.1 101"):
                self.served.append(answer or _served_name(head))
            client_w.write(response)
            await client_w.drain()
            await asyncio.gather(_pipe(client_r, upstream_w), _pipe(upstream_r, client_w))
        except (asyncio.IncompleteReadError, asyncio.LimitOverrunError, TimeoutError, ConnectionError, OSError):
            pass
        except asyncio.CancelledError:
            pass  # stop(): the task ends here, not with an error the streams' callback would report
        finally:
            for w in (client_w, upstream_w):
                if w is not None:
                    with contextlib.suppress(Exception):
                        w.close()


def _served_name(head: bytes) -> str:
    for line in head.split(b"\r\n"):
        offered = _offered(line)
        if offered:
            return next((name for name in offered if name in ACCEPTED), offered[0])
    return ""
