"""Live connections (pymavlink ``mavutil``) and the MAVLink sample source.

URLs: ``udp://HOST:PORT`` listens (``udpin``), ``udpout://HOST:PORT`` sends to a peer first
(``udpout``: what a companion computer does to an autopilot that answers), ``tcp://HOST:PORT``
connects, ``serial:DEVICE[:BAUD]`` opens a serial port (default 921600 baud).
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")  # ODOMETRY (id 331) needs MAVLink 2: before mavutil

import queue  # noqa: E402
import socket  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from typing import Callable, Iterator  # noqa: E402

from pymavlink import mavutil  # noqa: E402

from ..errors import ConfigError  # noqa: E402
from .mavlink_codec import GNSS_TYPES, IMU_TYPES, ImuScale, decode  # noqa: E402
from .reorder import StreamCounters  # noqa: E402
from .samples import Arrival  # noqa: E402

DEFAULT_BAUD = 921600
_SCHEMES = {"udp": "udpin", "udpin": "udpin", "udpout": "udpout", "tcp": "tcp"}


def connection_spec(url: str, *, sending: bool = False) -> tuple[str, int]:
    """``(mavutil device string, baud)`` of a slamnav URL; ``sending``: ``udp://`` means
    ``udpout`` (replay, publish)."""
    if url.startswith("serial:"):
        dev, _, baud = url[len("serial:"):].rpartition(":")
        if not dev or not baud.isdigit():
            dev, baud = url[len("serial:"):], str(DEFAULT_BAUD)
        return dev, int(baud)
    scheme, sep, rest = url.partition("://")
    host, _, port = rest.rpartition(":")
    if not sep or scheme not in _SCHEMES or not host or not port.isdigit():
        raise ConfigError(f"not a connection URL: {url!r} (udp://HOST:PORT, udpout://HOST:PORT, "
                          f"tcp://HOST:PORT or serial:DEVICE[:BAUD])")
    kind = "udpout" if sending and scheme == "udp" else _SCHEMES[scheme]
    return f"{kind}:{host}:{port}", DEFAULT_BAUD


#: receive buffer asked for a listening UDP socket (the kernel caps it at net.core.rmem_max)
UDP_RCVBUF_BYTES = 8 << 20


def open_connection(url: str, *, sending: bool = False):
    dev, baud = connection_spec(url, sending=sending)
    conn = mavutil.mavlink_connection(dev, baud=baud, source_system=254, source_component=197)
    if dev.startswith("udpin:"):
        conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RCVBUF_BYTES)
    return conn


def mavlink_arrivals(conn, scale: ImuScale, counters: StreamCounters, *, idle_timeout_s: float,
                     start_timeout_s: float, stop: Callable[[], bool],
                     poll_s: float = 0.1) -> Iterator[Arrival | None]:
    """Decoded samples as they arrive; ``None`` every ``poll_s`` without one (a tick for the
    caller's flushing). Ends after ``idle_timeout_s`` without a message once the stream has
    started (``start_timeout_s`` before the first, 0: wait for ever) or when ``stop()``."""
    wanted = set(IMU_TYPES) | set(GNSS_TYPES)
    t_last, started = time.monotonic(), False
    while not stop():
        msg = conn.recv_match(blocking=True, timeout=poll_s)
        now = time.monotonic()
        if msg is None:
            limit = idle_timeout_s if started else start_timeout_s
            if limit > 0 and now - t_last > limit:
                return
            yield None
            continue
        t_last, started = now, True
        if msg.get_type() not in wanted:
            counters.other_messages += 1
            continue
        s = decode(msg, scale)
        if s is None:
            counters.gnss_without_fix += 1
            continue
        yield Arrival(s, now)


_END = object()


def threaded(arrivals: Iterator[Arrival | None], poll_s: float = 0.1) -> Iterator[Arrival | None]:
    """``arrivals`` read by a thread of their own into an unbounded queue, so that a pause of
    the consumer (the alignment, a slow step) never lets the socket overflow: what waits is the
    backlog, measured, not lost. Yields None every ``poll_s`` without an arrival."""
    q: queue.SimpleQueue = queue.SimpleQueue()
    failure: list[BaseException] = []

    def pump():
        try:
            for a in arrivals:
                if a is not None:
                    q.put(a)
        except BaseException as e:  # handed to the consumer, raised there
            failure.append(e)
        finally:
            q.put(_END)

    th = threading.Thread(target=pump, name="slamnav-live-source", daemon=True)
    th.start()
    while True:
        try:
            a = q.get(timeout=poll_s)
        except queue.Empty:
            yield None
            continue
        if a is _END:
            break
        yield a
    th.join()
    if failure:
        raise failure[0]
