"""
The bytes of a serialized ROS 2 message (little-endian CDR), read and written field by field.

rclpy can hand a subscriber the serialized bytes of a message (``raw=True``) and
publish bytes (``Publisher.publish(b)``). Building the Python message from
them, or converting a Python message into rmw's C struct, is most of what a
100 Hz node pays per message in rclpy (benchmarks/README.md): a nav_msgs/Odometry
taken as bytes and read here costs a fraction of taking the message. This
module knows only the encoding; which fields a message has, and what is checked,
is in :mod:`dmp_otsa_ros.ros.convert`.

The encoding is the one of rmw_fastrtps_cpp (and every Jazzy rmw): a 4-byte
encapsulation header (``00 01`` = CDR little endian, two option bytes), then the
fields in declaration order, each aligned to its own size *counted from the end of
the header*: integers of 4 bytes, float64 of 8; a string is a uint32 length that
counts its terminating NUL, its UTF-8 bytes and the NUL; a sequence is a uint32
count and its elements; a fixed array is its elements. Padding bytes carry no
value (Fast-CDR leaves them as it finds them), so they are skipped when read and
written as zeros.
"""

from __future__ import annotations

import struct
from typing import Tuple

__all__ = ['HEADER', 'Layout', 'Malformed', 'Reader']

HEADER = b'\x00\x01\x00\x00'         # CDR little endian, no options
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')


class Malformed(ValueError):
    """The bytes are not a message of the expected type (truncated, not CDR, bad UTF-8)."""


class Reader:
    """
    Read a little-endian CDR message from its start, field by field.

    Every read that runs past the end, and bytes that are not little-endian CDR,
    raise :class:`Malformed` (the caller names the message).
    """

    __slots__ = ('data', 'pos')

    def __init__(self, data: bytes):
        """Start after the header of ``data``; :class:`Malformed` if it is not LE CDR."""
        if len(data) < 4 or data[0] != 0 or data[1] != 1:
            raise Malformed(f'not a little-endian CDR message (header {data[:4].hex()!r})')
        self.data = data
        self.pos = 4

    def _take(self, size: int, align: int) -> int:
        """Align, reserve ``size`` bytes and return where they start."""
        pos = self.pos + (-(self.pos - 4) % align)
        end = pos + size
        if end > len(self.data):
            raise Malformed(f'message ends after {len(self.data)} bytes: '
                            f'{end} needed (truncated or of another type)')
        self.pos = end
        return pos

    def u32(self) -> int:
        """Read a uint32 (a sequence count, a string length)."""
        return _U32.unpack_from(self.data, self._take(4, 4))[0]

    def stamp(self) -> Tuple[int, int]:
        """Read a builtin_interfaces/Time: ``(sec, nanosec)``."""
        return _STAMP.unpack_from(self.data, self._take(8, 4))

    def string(self) -> str:
        """Read a UTF-8 text field."""
        size = self.u32()
        if size == 0:                # an empty string is written as length 1 and a NUL;
            return ''                # length 0 is tolerated as well
        start = self._take(size, 1)
        try:
            return self.data[start:start + size - 1].decode('utf-8')
        except UnicodeDecodeError as exc:
            raise Malformed(f'a string is not UTF-8: {exc}') from None

    def skip_string(self) -> None:
        """Step over a string."""
        size = self.u32()
        if size:
            self._take(size, 1)

    def doubles(self, count: int) -> tuple:
        """Read ``count`` float64 (a fixed array, or consecutive float64 fields)."""
        return struct.unpack_from(f'<{count}d', self.data, self._take(8 * count, 8))


class Layout:
    """
    A message of fixed shape (strings given once) as one :class:`struct.Struct`.

    Built field by field in declaration order; :meth:`pack` takes the values of the
    variable fields only, in the same order, and returns the whole message, header
    included. The constant ones (the strings, the sequence counts) are kept. Padding
    is written as zeros.
    """

    def __init__(self):
        """Start an empty layout (the header only)."""
        self._fmt = ['<4s']
        self._size = 0                # bytes after the header
        self._slots = []              # per struct item: None (a value to fill) or a constant
        self._struct = None

    def _align(self, n: int) -> None:
        pad = -self._size % n
        if pad:
            self._fmt.append(f'{pad}x')
            self._size += pad

    def stamp(self) -> 'Layout':
        """Add a builtin_interfaces/Time: two values to fill, ``sec`` and ``nanosec``."""
        self._align(4)
        self._fmt.append('iI')
        self._size += 8
        self._slots += [None, None]
        return self

    def count(self, n: int) -> 'Layout':
        """Add a constant uint32: a sequence count."""
        self._align(4)
        self._fmt.append('I')
        self._size += 4
        self._slots.append(n)
        return self

    def string(self, text: str) -> 'Layout':
        """Add a constant string."""
        raw = text.encode('utf-8') + b'\x00'
        self.count(len(raw))
        self._fmt.append(f'{len(raw)}s')
        self._size += len(raw)
        self._slots.append(raw)
        return self

    def doubles(self, n: int, value=None) -> 'Layout':
        """Add ``n`` float64 to fill, or ``n`` constant ones (``value``)."""
        self._align(8)
        self._fmt.append(f'{n}d')
        self._size += 8 * n
        self._slots += [value] * n if value is not None else [None] * n
        return self

    def compile(self) -> 'Layout':
        """Fix the layout; :meth:`pack` may be called after this."""
        self._struct = struct.Struct(''.join(self._fmt))
        segments = []               # runs of constants (a tuple) and of values (their count)
        for slot in [HEADER] + self._slots:
            fill = slot is None
            if segments and isinstance(segments[-1], int) == fill:
                segments[-1] = segments[-1] + 1 if fill else segments[-1] + (slot,)
            else:
                segments.append(1 if fill else (slot,))
        self._segments = tuple(segments)
        self._n_values = sum(s for s in segments if isinstance(s, int))
        return self

    @property
    def size(self) -> int:
        """Return the message's size in bytes, header included."""
        return 4 + self._size

    def pack(self, *values) -> bytes:
        """Return the message with ``values`` in the variable fields, in declaration order."""
        if len(values) != self._n_values:
            raise TypeError(f'{self._n_values} values expected, {len(values)} given')
        args, i = [], 0
        for segment in self._segments:
            if segment.__class__ is int:
                args += values[i:i + segment]
                i += segment
            else:
                args += segment
        return self._struct.pack(*args)
