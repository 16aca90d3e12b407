"""Talking to Dask for ``gearsym sweep`` without trusting the peer or the terminal (issue 19):
the ``--scheduler`` address is checked and the peer's first frame probed before Dask reads
it, the local cluster's processes ignore Ctrl-C (which a terminal sends to the whole process
group), and the client takes Ctrl-C at a point of its own, never inside a Dask call."""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from .errors import GearsymError


def local_cluster(LocalCluster: type, workers: int) -> Any:
    """A local cluster whose processes ignore SIGINT: Ctrl-C reaches the whole process group,
    and only this process answers it (one line, exit 130) and stops the cluster; the
    workers print no traceback of their own. (Python keeps an ignored SIGINT ignored.)"""
    import os
    import signal
    import threading

    # The workers' own log (a cancelled task at Ctrl-C, a design's failure, which the client
    # reports in one paragraph; a heartbeat that races the shutdown) stays out of stderr;
    # what fails in a worker reaches the client as its exception.
    env = {"DASK_LOGGING__DISTRIBUTED": "critical"}
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update({k: v for k, v in env.items() if saved[k] is None})
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            dashboard_address=None)
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)


@contextmanager
def quiet_logs(*names: str, enabled: bool = True) -> Iterator[None]:
    """The loggers ``names`` at CRITICAL inside the block (restored after)."""
    import logging

    loggers = [logging.getLogger(n) for n in names] if enabled else []
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


class DeferredInterrupt:
    """While a sweep talks to Dask, Ctrl-C (SIGINT) sets a flag that :meth:`check` turns into
    ``KeyboardInterrupt`` at a point of gearsym's own: an interrupt inside Dask's calls
    leaves its event loop logging tracebacks. In the main thread only (signals)."""

    def __enter__(self) -> DeferredInterrupt:
        import signal
        import threading

        self.hit = threading.Event()
        self.main = threading.current_thread() is threading.main_thread()
        if self.main:
            self.previous = signal.signal(signal.SIGINT, lambda signum, frame: self.hit.set())
        return self

    def check(self) -> None:
        if self.hit.is_set():
            raise KeyboardInterrupt

    def __exit__(self, *exc) -> None:
        import signal

        if self.main:
            signal.signal(signal.SIGINT, self.previous)


_ADDRESS = re.compile(r"tcp://(?P<host>[A-Za-z0-9.-]{1,253}|\[[0-9A-Fa-f:.]{2,45}\])"
                      r":(?P<port>[0-9]{1,5})\Z")
#: A Dask scheduler's first message (its handshake) is a few hundred bytes: a peer whose
#: first frame announces more than this is not one, and is refused before Dask reads it.
MAX_HANDSHAKE_BYTES = 1 << 20
CONNECT_TIMEOUT_S = 10.0


def scheduler_address(address) -> tuple[str, int]:
    """``tcp://HOST:PORT`` (HOST a name, an IPv4 address or a bracketed IPv6 address; PORT
    1-65535), or an error that says so."""
    m = _ADDRESS.match(address) if isinstance(address, str) else None
    if m is None or not 1 <= int(m["port"]) <= 65535:
        raise GearsymError(f"--scheduler {address!r}: expected the address of a Dask "
                           "scheduler, tcp://HOST:PORT (PORT from 1 to 65535).")
    return m["host"].strip("[]"), int(m["port"])


def probe_scheduler(address: str) -> None:
    """Connect to ``address`` and read the first 8 bytes the peer sends (the byte count of
    a Dask handshake), within :data:`CONNECT_TIMEOUT_S`: a peer that sends nothing, closes,
    or announces more than :data:`MAX_HANDSHAKE_BYTES` is not a Dask scheduler, and Dask,
    which would allocate what it announces, never talks to it."""
    import socket
    import struct

    host, port = scheduler_address(address)
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S) as sock:
            head = _recv(sock, 8)
            size = struct.unpack("=Q", head)[0] if len(head) == 8 else 0
            body = _recv(sock, size) if 0 < size <= MAX_HANDSHAKE_BYTES else b""
    except (OSError, UnicodeError) as exc:
        raise GearsymError(f"--scheduler {address!r}: cannot connect "
                           f"({getattr(exc, 'strerror', None) or exc}).") from None
    ok = bool(body) and len(body) == size
    if ok:
        try:
            from distributed.protocol.utils import unpack_frames

            _, buffers = unpack_frames(memoryview(body), partial=True)
            ok = sum(buffers) <= MAX_HANDSHAKE_BYTES
        except Exception:  # noqa: BLE001 - any malformed frame: not a scheduler
            ok = False
    if not ok:
        raise GearsymError(f"--scheduler {address!r}: the peer is not a Dask scheduler (its "
                           "first message is not a Dask handshake).")


def _recv(sock, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = sock.recv(min(n - len(data), 1 << 16))
        if not chunk:
            break
        data += chunk
    return data


@contextmanager
def no_phantom_main() -> Iterator[None]:
    """Dask starts its workers with multiprocessing's spawn, which re-imports the main
    module from ``__main__.__file__``; a program read from stdin has ``"<stdin>"`` there, a
    file that does not exist, and every worker fails to start. The workers run
    gearsym's own functions, never the main module, so such a ``__file__`` is hidden
    while they start (a real script keeps it: it needs the ``__main__`` guard, README shows
    it)."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    hide = isinstance(path, str) and not os.path.exists(path)
    if hide:
        del main.__file__
    try:
        yield
    finally:
        if hide:
            main.__file__ = path


def connect(scheduler: str | None, workers: int | None, threads: int):
    """A Dask client and the local cluster it runs on (None on a scheduler): on the scheduler
    at ``scheduler`` (probed first with :func:`probe_scheduler`), else on a local cluster of
    ``workers`` processes, else on one worker of ``threads`` threads in this process (no
    spawn: a script without the ``__main__`` guard, or read from stdin, still runs)."""
    from distributed import Client, LocalCluster

    cluster = None
    try:
        if scheduler is None and workers is None:
            cluster = LocalCluster(n_workers=1, threads_per_worker=threads, processes=False,
                                   dashboard_address=None)
            return Client(cluster), cluster
        if scheduler is None:
            with no_phantom_main():
                cluster = local_cluster(LocalCluster, workers)
            return Client(cluster), cluster
        return Client(scheduler, timeout=10), None
    except (OSError, ValueError, TypeError) as exc:
        if cluster is not None:
            cluster.close()
        raise GearsymError(f"--scheduler {scheduler!r}: cannot connect ({exc}).") from None
