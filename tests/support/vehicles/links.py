"""Links for the scripted vehicles: one that loses, duplicates and reorders messages behind the
``Link`` seam (``LossyLink``), a scripted vehicle on a real UDP socket (``UdpVehicle``), and a
UDP relay that loses, duplicates and reorders datagrams both ways (``LossyProxy``)."""

from __future__ import annotations

import random
import socket
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Generic, TypeVar

from gpso.vehicle.link import Link, Message, TerrainServer
from tests.support.vehicles.autopilot import ScriptedAutopilot

A = TypeVar("A", bound=ScriptedAutopilot)


class WrappedLink:
    """A ``Link`` in front of ``inner`` (the faults are the subclass's): the same vehicle, the
    heartbeats it heard; the inner link answers terrain requests itself."""

    def __init__(self, inner: Link) -> None:
        self.inner, self.vehicle, self.heard = inner, inner.vehicle, inner.heard

    @property
    def terrain(self) -> TerrainServer | None:
        return self.inner.terrain

    @terrain.setter
    def terrain(self, server: TerrainServer | None) -> None:
        self.inner.terrain = server

    def send(self, msg: Message) -> None:
        self.inner.send(msg)

    def recv(self, types: Sequence[str], timeout: float) -> Message | None:
        return self.inner.recv(types, timeout)

    def drain(self, types: Sequence[str]) -> list[Message]:
        return self.inner.drain(types)

    def close(self) -> None:
        self.inner.close()


class LossyLink(WrappedLink):
    """``inner`` behind a link that drops, duplicates and reorders messages both ways (seeded):
    a reordered message arrives after the one sent next."""

    def __init__(
        self, inner: Link, seed: int, drop: float, duplicate: float, reorder: float = 0.0
    ) -> None:
        super().__init__(inner)
        self.rng = random.Random(seed)
        self.drop, self.duplicate, self.reorder = drop, duplicate, reorder
        self.late: deque[Message] = deque()
        self.held: Message | None = None

    def send(self, msg: Message) -> None:
        if self.rng.random() < self.drop:
            return
        if self.held is None and self.rng.random() < self.reorder:
            self.held = msg  # overtaken by the next message
            return
        self.inner.send(msg)
        if self.rng.random() < self.duplicate:
            self.inner.send(msg)
        if self.held is not None:
            late, self.held = self.held, None
            self.inner.send(late)

    def recv(self, types: Sequence[str], timeout: float) -> Message | None:
        while self.late:
            msg = self.late.popleft()
            if msg.get_type() in types:
                return msg
        while (msg := self.inner.recv(types, timeout)) is not None:
            if self.rng.random() < self.drop:
                continue
            if self.rng.random() < self.duplicate:
                self.late.append(msg)
            if self.rng.random() < self.reorder:  # comes after the next one
                self.late.append(msg)
                continue
            return msg
        if self.held is not None:  # nothing followed it: it arrives late, but arrives
            late, self.held = self.held, None
            self.inner.send(late)
        return None


class UdpVehicle(Generic[A]):
    """A scripted autopilot on a UDP port of 127.0.0.1, as a flight controller's UDP telemetry
    port is: it answers the address the ground station last wrote from, one MAVLink frame per
    datagram, and its clock runs in real time (50 ms steps)."""

    def __init__(self, autopilot: A, port: int) -> None:
        self.autopilot = autopilot
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.02)
        self.station: tuple[str, int] | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            try:
                data, self.station = self.sock.recvfrom(65536)
                self.autopilot.receive(data)
            except TimeoutError:
                pass
            now = time.monotonic()
            if (elapsed := int((now - last) * 1000)) >= 50:
                steps = elapsed // 50 * 50  # whole steps; the rest carries over (no drift)
                self.autopilot.advance(steps)
                last += steps / 1000
            frames = self.autopilot.frames()
            if self.station is not None:  # until a station has written, it has no address
                for frame in frames:
                    self.sock.sendto(frame, self.station)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.sock.close()


class LossyProxy:
    """A UDP relay on 127.0.0.1 that drops, duplicates and reorders datagrams both ways
    (seeded), between a ground station sending to ``port`` and a vehicle listening on
    ``vehicle_port``. A reordered datagram is sent after the next one in its direction (or
    after 0.1 s of silence)."""

    def __init__(
        self, vehicle_port: int, seed: int, drop: float, duplicate: float, reorder: float = 0.0
    ) -> None:
        self.rng = random.Random(seed)
        self.lock = threading.Lock()
        self.drop, self.duplicate, self.reorder = drop, duplicate, reorder
        self.outer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.outer.bind(("127.0.0.1", 0))
        self.port = self.outer.getsockname()[1]
        self.inner = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.inner.bind(("127.0.0.1", 0))
        self.vehicle = ("127.0.0.1", vehicle_port)
        self.station: tuple[str, int] | None = None
        self._stop = threading.Event()
        self._threads = [
            threading.Thread(target=self._pump, args=(up,), daemon=True) for up in (True, False)
        ]
        for t in self._threads:
            t.start()

    def _pump(self, up: bool) -> None:
        source = self.outer if up else self.inner
        sink = self.inner if up else self.outer
        source.settimeout(0.1)
        held: bytes | None = None
        while not self._stop.is_set():
            target = self.vehicle if up else self.station
            try:
                data, addr = source.recvfrom(65536)
            except (TimeoutError, OSError):
                if held is not None and target is not None:
                    sink.sendto(held, target)
                held = None
                continue
            if up:
                self.station = addr
            target = self.vehicle if up else self.station
            with self.lock:
                lost = self.rng.random() < self.drop
                copies = 2 if self.rng.random() < self.duplicate else 1
                late = held is None and self.rng.random() < self.reorder
            if target is None or lost:
                continue
            if late:
                held = data
                continue
            for _ in range(copies):
                sink.sendto(data, target)
            if held is not None:
                sink.sendto(held, target)
                held = None

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2)
        self.outer.close()
        self.inner.close()
