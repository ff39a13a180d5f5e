"""
Byte relays between a bridge and the fake autopilot's UDP port, that a test can cut.

:class:`TcpRelay` serves TCP on 127.0.0.1 (as ArduPilot SITL does on 5760);
:class:`PtyRelay` is a serial port: a pseudo-terminal reached through a symlink
(as udev's ``/dev/serial/by-id/...``), so a new pty after a cut has the same path.
``cut()`` closes the bridge's side (and refuses reconnects), ``restore()`` opens
it again. Each relay runs one thread; everything stays on 127.0.0.1.
"""

from __future__ import annotations

import os
import select
import socket
import threading
import tty


class _Relay:
    def __init__(self, udp_port: int):
        self.udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.udp.connect(('127.0.0.1', udp_port))
        self.udp.setblocking(False)
        self.lock = threading.Lock()
        self.cuts = 0
        self._running = True
        self._thread = threading.Thread(target=self._run, daemon=True, name=type(self).__name__)

    def _start(self):
        self._thread.start()

    def close(self):
        self._running = False
        self._thread.join(timeout=2.0)
        with self.lock:
            self._close_side()
        self.udp.close()

    def cut(self):
        """Close the bridge's side; reconnecting fails until :meth:`restore`."""
        with self.lock:
            self._close_side()
            self.cuts += 1

    def _run(self):
        while self._running:
            with self.lock:
                readable = [self.udp] + self._side_fds()
            try:
                ready, _, _ = select.select(readable, [], [], 0.01)
            except (OSError, ValueError):
                continue                  # a descriptor closed by cut() meanwhile
            with self.lock:
                for fd in ready:
                    try:
                        if fd is self.udp:
                            data = self.udp.recv(65536)
                            self._to_side(data)
                        else:
                            self._from_side(fd)
                    except (BlockingIOError, InterruptedError):
                        pass
                    except OSError:
                        pass              # closed meanwhile, or nobody connected yet


class TcpRelay(_Relay):
    """TCP on 127.0.0.1:``port`` <-> the fake's UDP port."""

    def __init__(self, udp_port: int):
        super().__init__(udp_port)
        self.listener = self._listen(0)
        self.port = self.listener.getsockname()[1]
        self.client = None
        self.accepted = 0
        self._start()

    @property
    def url(self) -> str:
        return f'tcp:127.0.0.1:{self.port}'

    @staticmethod
    def _listen(port: int):
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(('127.0.0.1', port))
        sock.listen(1)
        sock.setblocking(False)
        return sock

    def restore(self):
        with self.lock:
            if self.listener is None:
                self.listener = self._listen(self.port)

    def _close_side(self):
        for sock in (self.client, self.listener):
            if sock is not None:
                sock.close()
        self.client = self.listener = None

    def _side_fds(self):
        return [s for s in (self.listener, self.client) if s is not None]

    def _to_side(self, data: bytes):
        if self.client is not None:
            self.client.sendall(data)

    def _from_side(self, sock):
        if sock is self.listener:
            client, _ = self.listener.accept()
            client.setblocking(False)
            if self.client is not None:
                self.client.close()
            self.client = client
            self.accepted += 1
            return
        data = sock.recv(65536)
        if not data:                      # the bridge closed it
            sock.close()
            self.client = None
            return
        self.udp.send(data)


class PtyRelay(_Relay):
    """A pseudo-terminal at ``path`` (a symlink to its slave) <-> the fake's UDP port."""

    def __init__(self, udp_port: int, directory: str):
        super().__init__(udp_port)
        self.path = os.path.join(directory, 'ttyFAKE0')
        self.master = self.slave = None
        self._open_pty()
        self._start()

    @property
    def url(self) -> str:
        return f'{self.path}:115200'

    def _open_pty(self):
        master, slave = os.openpty()
        tty.setraw(slave)                # no echo, no line editing: bytes pass unchanged
        os.set_blocking(master, False)
        self.master, self.slave = master, slave
        tmp = self.path + '.new'
        os.symlink(os.ttyname(slave), tmp)
        os.replace(tmp, self.path)

    def restore(self):
        with self.lock:
            if self.master is None:
                self._open_pty()

    def _close_side(self):
        for fd in (self.master, self.slave):
            if fd is not None:
                os.close(fd)
        self.master = self.slave = None
        if os.path.lexists(self.path):
            os.unlink(self.path)

    def _side_fds(self):
        return [] if self.master is None else [self.master]

    def _to_side(self, data: bytes):
        if self.master is not None:
            os.write(self.master, data)

    def _from_side(self, fd):
        self.udp.send(os.read(fd, 65536))
