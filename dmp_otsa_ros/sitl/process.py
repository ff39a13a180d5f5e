"""
Find, start and stop an ArduPilot Copter SITL (``arducopter``) process. No ROS here.

Where the autopilot comes from (docs/interface.md, "The ArduPilot SITL used by tests"):

* the binary: ``$ARDUPILOT_SITL``, else ``arducopter`` on ``PATH``;
* its defaults file: ``$ARDUPILOT_DEFAULTS``, else ``copter.parm`` beside the binary.

:class:`SitlProcess` runs one instance in a temporary working directory of its own
(the SITL writes ``eeprom.bin``, ``logs/`` and ``terrain/`` into its cwd), on the
first free ``-I`` instance (ports ``5760 + 10 I``, ``5762 + 10 I``, ``5763 + 10 I``
on TCP and ``5501 + 10 I`` on UDP), with ``--wipe`` so that every start begins from
the defaults. It is stopped by its own PID (SIGTERM, then SIGKILL), never by name,
and its output is kept so that a failure message can show it.

MAVLink: ``SERIAL0`` (:attr:`SitlProcess.url`) is for the flight stack (the bridge);
``SERIAL1`` (:attr:`SitlProcess.gcs_url`) for a ground station (disturbances, a
pilot). The autopilot waits for a client on SERIAL0 before it runs, and accepts a
new one after a client goes away.
"""

from __future__ import annotations

import collections
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time
from typing import Mapping, Optional

__all__ = ['SitlNotFound', 'find_binary', 'find_defaults', 'how_to_get_sitl',
           'free_instance', 'SitlProcess']

BASE_TCP_PORTS = (5760, 5762, 5763)   # SERIAL0, SERIAL1, SERIAL2 of instance 0
BASE_UDP_PORTS = (5501,)              # the simulator's own input port
PORT_STEP = 10                        # -I N adds 10 N to every port


class SitlNotFound(RuntimeError):
    """No ``arducopter`` binary (or no defaults file) could be found."""


def how_to_get_sitl() -> str:
    """Return the sentence that tells a user how to provide an ArduPilot SITL."""
    return ('no ArduPilot SITL found: set ARDUPILOT_SITL to an arducopter SITL binary '
            '(and ARDUPILOT_DEFAULTS to its defaults file, else copter.parm beside it), or '
            'put arducopter on PATH; build one from the ArduPilot repository with '
            '`./waf configure --board sitl && ./waf copter` (what sim_vehicle.py builds)')


def find_binary(env: Optional[Mapping[str, str]] = None) -> Optional[str]:
    """Return the ``arducopter`` binary to run, or None (``$ARDUPILOT_SITL`` first)."""
    env = os.environ if env is None else env
    named = env.get('ARDUPILOT_SITL', '').strip()
    if named:
        path = os.path.abspath(os.path.expanduser(named))
        return path if os.path.isfile(path) and os.access(path, os.X_OK) else None
    return shutil.which('arducopter', path=env.get('PATH'))


def find_defaults(binary: str, env: Optional[Mapping[str, str]] = None) -> Optional[str]:
    """Find the defaults file: ``$ARDUPILOT_DEFAULTS``, else ``copter.parm`` by ``binary``."""
    env = os.environ if env is None else env
    named = env.get('ARDUPILOT_DEFAULTS', '').strip()
    path = (os.path.abspath(os.path.expanduser(named)) if named else
            os.path.join(os.path.dirname(os.path.realpath(binary)), 'copter.parm'))
    return path if os.path.isfile(path) else None


def _port_free(port: int, kind: int) -> bool:
    with socket.socket(socket.AF_INET, kind) as s:
        try:
            s.bind(('0.0.0.0', port))     # the SITL binds every interface: check those
        except OSError:
            return False
    return True


def free_instance(first: int = 0, count: int = 50) -> int:
    """Return the first ``-I`` instance from ``first`` whose ports are all free."""
    for instance in range(first, first + count):
        off = PORT_STEP * instance
        if all(_port_free(p + off, socket.SOCK_STREAM) for p in BASE_TCP_PORTS) and \
                all(_port_free(p + off, socket.SOCK_DGRAM) for p in BASE_UDP_PORTS):
            return instance
    raise RuntimeError(f'no free SITL instance among -I {first}..{first + count - 1}')


class SitlProcess:
    """
    One ``arducopter`` SITL process; use as a context manager or call start/stop.

    Parameters
    ----------
    binary, defaults : str, optional
        Default: :func:`find_binary` and :func:`find_defaults`; :class:`SitlNotFound`
        when there is none.
    instance : int, optional
        ``-I``; default :func:`free_instance`.
    speedup : float
        ``--speedup``; 1 for a ROS graph on wall time.
    model : str
        ``--model`` (``quad``: ArduPilot's built-in 3 kg quadrotor).

    """

    def __init__(self, binary: Optional[str] = None, defaults: Optional[str] = None,
                 instance: Optional[int] = None, speedup: float = 1.0, model: str = 'quad'):
        self.binary = binary or find_binary()
        if self.binary is None:
            raise SitlNotFound(how_to_get_sitl())
        self.defaults = defaults or find_defaults(self.binary)
        if self.defaults is None:
            raise SitlNotFound(f'no defaults file for {self.binary}: set ARDUPILOT_DEFAULTS '
                               'or put copter.parm beside the binary')
        self.instance = free_instance() if instance is None else int(instance)
        self.speedup, self.model = float(speedup), model
        self.workdir: Optional[str] = None
        self.proc: Optional[subprocess.Popen] = None
        self._lines: collections.deque = collections.deque(maxlen=200)
        self._reader: Optional[threading.Thread] = None

    # -- addresses ----------------------------------------------------------------------
    def port(self, serial: int) -> int:
        """Return the TCP port of ``SERIAL<serial>`` (0, 1 or 2)."""
        return BASE_TCP_PORTS[serial] + PORT_STEP * self.instance

    @property
    def url(self) -> str:
        """Return the pymavlink URL of SERIAL0 (the flight stack's link)."""
        return f'tcp:127.0.0.1:{self.port(0)}'

    @property
    def gcs_url(self) -> str:
        """Return the pymavlink URL of SERIAL1 (a ground station's link)."""
        return f'tcp:127.0.0.1:{self.port(1)}'

    # -- life cycle -----------------------------------------------------------------------
    def command(self) -> list:
        """Return the command line that :meth:`start` runs."""
        return [self.binary, '--model', self.model, '--speedup', f'{self.speedup:g}',
                '--defaults', self.defaults, '-I', str(self.instance), '--wipe']

    def start(self, timeout: float = 20.0) -> 'SitlProcess':
        """Start the process; return once SERIAL0 accepts connections (RuntimeError if not)."""
        if self.proc is not None:
            raise RuntimeError('SITL already started')
        self.workdir = tempfile.mkdtemp(prefix=f'sitl-I{self.instance}-')
        self.proc = subprocess.Popen(self.command(), cwd=self.workdir, stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        self._reader = threading.Thread(target=self._read_output, daemon=True,
                                        name=f'sitl-I{self.instance}-output')
        self._reader.start()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f'SITL exited with status {self.proc.returncode} at '
                                   f'start-up:\n{self.output()}')
            if any(f'TCP port {self.port(0)}' in line for line in list(self._lines)):
                return self
            time.sleep(0.05)
        self.stop()
        raise RuntimeError(f'SITL did not open TCP port {self.port(0)} within {timeout:g} s:'
                           f'\n{self.output()}')

    def _read_output(self) -> None:
        for raw in iter(self.proc.stdout.readline, b''):
            self._lines.append(raw.decode('utf-8', 'replace').rstrip())

    def output(self, lines: int = 40) -> str:
        """Return the last ``lines`` lines the process printed."""
        return '\n'.join(list(self._lines)[-lines:])

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout: float = 5.0) -> Optional[int]:
        """SIGTERM the process by its PID (SIGKILL after ``timeout``); remove the workdir."""
        code = None
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.send_signal(signal.SIGTERM)
                try:
                    self.proc.wait(timeout)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait(timeout)
            code = self.proc.returncode
            if self._reader is not None:
                self._reader.join(2.0)       # it ends at the pipe's end of file
            if self.proc.stdout is not None:
                self.proc.stdout.close()
            self.proc = None
        if self.workdir is not None:
            shutil.rmtree(self.workdir, ignore_errors=True)
            self.workdir = None
        return code

    def __enter__(self) -> 'SitlProcess':
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
