"""The DCA1000's UDP packet records: each payload with its sequence number and byte count.

The DCA1000 sends the LVDS stream as UDP packets. Each carries a 10-byte header, a
little-endian ``uint32`` sequence number (1 for the first packet of a capture) and a
little-endian 48-bit count of the stream bytes sent before this packet, followed by the
payload (a fixed size, 1456 bytes by default; the last packet of a capture may be shorter).
mmWave Studio's ``adc_data_Raw_k.bin`` files and UDP recorders store the packets as received,
header and all; TI's ``Packet_Reorder_Zerofill`` turns them into a headerless stream. Reading
the packets here does the same job without losing track: a lost packet leaves a hole at its
byte count (zero-filled and flagged), a late packet goes back to its place, a duplicate is
dropped. Nothing is shifted into the next chirp.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ValidationError


class FileBytes:
    """A file read by offset, sliced like a ``uint8`` array: ``f[a:b]``.

    Unlike a memory map, the pages read do not stay mapped into the process, so its
    resident memory stays that of one frame however much of a long capture is read.
    """

    def __init__(self, path) -> None:
        self.path = str(path)
        self._fh = open(self.path, "rb", buffering=0)  # noqa: SIM115 (closed in close())
        self._fh.seek(0, 2)
        self.size = self._fh.tell()

    def __getitem__(self, item: slice) -> np.ndarray:
        a, b, _ = item.indices(self.size)
        out = np.empty(max(b - a, 0), np.uint8)
        view, got = memoryview(out), 0
        self._fh.seek(a)
        while got < out.size:
            k = self._fh.readinto(view[got:])
            if not k:
                raise ValidationError(f"{self.path}: shorter than it was ({a + got} bytes)")
            got += k
        return out

    def close(self) -> None:
        """Close the file (idempotent)."""
        self._fh.close()

    def __del__(self) -> None:
        fh = getattr(self, "_fh", None)
        if fh is not None:
            fh.close()


#: Header: sequence number (4 bytes) + byte count (6 bytes).
HEADER_BYTES = 10
#: The DCA1000's default payload size.
DEFAULT_PAYLOAD = 1456


@dataclass(frozen=True)
class PacketIndex:
    """Where each byte of the stream is in the file.

    ``counts`` (sorted) are the stream offsets of the packets kept, ``starts`` their payloads'
    offsets in the file and ``lengths`` their payload sizes; the stream covers ``begin`` to
    ``end`` bytes. ``lost``, ``reordered`` and ``duplicates`` count what was found.
    """

    counts: np.ndarray
    starts: np.ndarray
    lengths: np.ndarray
    begin: int
    end: int
    payload: int
    lost: int
    reordered: int
    duplicates: int

    def read(self, mm: np.ndarray, a: int, b: int) -> tuple[np.ndarray, list[tuple[int, int]]]:
        """Stream bytes ``[a, b)`` as ``uint8`` and the sub-ranges no packet filled."""
        out = np.zeros(b - a, np.uint8)
        filled = np.zeros(b - a, bool)
        lo = max(int(np.searchsorted(self.counts, a, side="right")) - 1, 0)
        hi = int(np.searchsorted(self.counts, b, side="left"))
        for k in range(lo, hi):
            c, n, s = int(self.counts[k]), int(self.lengths[k]), int(self.starts[k])
            x0, x1 = max(c, a), min(c + n, b)
            if x1 > x0:
                out[x0 - a : x1 - a] = mm[s + x0 - c : s + x1 - c]
                filled[x0 - a : x1 - a] = True
        holes = []
        if not filled.all():
            edges = np.flatnonzero(np.diff(np.concatenate([[1], filled.view(np.int8), [1]])))
            holes = [(a + int(i), a + int(j)) for i, j in edges.reshape(-1, 2)]
        return out, holes


def _headers(mm, record: int, n: int, start: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Sequence numbers and byte counts of ``n`` records of ``record`` bytes from ``start``.

    Read in blocks of records, so a file of any size costs a few megabytes.
    """
    parts = []
    step = max(1, 2**22 // record)
    for k in range(0, n, step):
        m = min(step, n - k)
        block = mm[start + k * record : start + (k + m) * record]
        if block.size < m * record:  # the last record of the file may be short
            block = np.concatenate([block, np.zeros(m * record - block.size, np.uint8)])
        parts.append(block.reshape(m, record)[:, :HEADER_BYTES])
    h = np.concatenate(parts).astype(np.uint64) if parts else np.zeros((0, 10), np.uint64)
    seq = h[:, 0] | h[:, 1] << 8 | h[:, 2] << 16 | h[:, 3] << 24
    count = np.zeros(n, np.uint64)
    for i in range(6):
        count |= h[:, 4 + i] << np.uint64(8 * i)
    return seq.astype(np.int64), count.astype(np.int64)


def looks_like_packets(mm: np.ndarray, payload: int = DEFAULT_PAYLOAD) -> bool:
    """True when the file starts with consistent DCA1000 packet headers.

    The first records (up to four) must have sequence numbers from 1 and byte counts of
    ``(sequence - 1) x payload``: ADC samples do not fall into that pattern by chance.
    """
    record = HEADER_BYTES + payload
    n = min(mm.size // record, 4)
    if n == 0:
        return False
    seq, count = _headers(mm, record, n)
    return bool((seq >= 1).all() and (count == (seq - 1) * payload).all())


def index_packets(mm: np.ndarray, path: object, payload: int = DEFAULT_PAYLOAD) -> PacketIndex:
    """Index a file of DCA1000 packet records (see the module docstring).

    Raises
    ------
    ValidationError
        A record whose header does not fit the payload size (a file that is not packets,
        or packets of another size), or a file that ends inside a header.
    """
    record = HEADER_BYTES + payload
    full, tail = divmod(mm.size, record)
    n = full + (1 if tail else 0)
    if tail and tail <= HEADER_BYTES:
        raise ValidationError(
            f"{path}: ends {tail} bytes into a packet header (a truncated packet file, or "
            f"packets of another size than {payload} bytes)"
        )
    seq, count = _headers(mm, record, n)
    lengths = np.full(n, payload, np.int64)
    if tail:
        lengths[-1] = tail - HEADER_BYTES
    bad = np.nonzero((seq < 1) | (count != (seq - 1) * payload))[0]
    if bad.size:
        k = int(bad[0])
        raise ValidationError(
            f"{path}: packet record {k} (file offset {k * record}) has sequence number "
            f"{seq[k]} and byte count {count[k]}; a DCA1000 packet of {payload}-byte payloads "
            f"would have byte count (sequence - 1) x {payload}. Not a packet file, or packets "
            "of another size (packet_bytes=)"
        )
    starts = np.arange(n, dtype=np.int64) * record + HEADER_BYTES
    reordered = int(np.count_nonzero(np.diff(seq) < 0))
    order = np.argsort(seq, kind="stable")
    seq, count, lengths, starts = seq[order], count[order], lengths[order], starts[order]
    keep = np.concatenate([[True], np.diff(seq) != 0])
    duplicates = int(np.count_nonzero(~keep))
    seq, count, lengths, starts = seq[keep], count[keep], lengths[keep], starts[keep]
    lost = int(seq[-1] - seq[0] + 1 - seq.size)
    return PacketIndex(
        counts=count,
        starts=starts,
        lengths=lengths,
        begin=int(count[0]),
        end=int(count[-1] + lengths[-1]),
        payload=payload,
        lost=lost,
        reordered=reordered,
        duplicates=duplicates,
    )
