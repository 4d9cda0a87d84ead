"""The samples of one channel as read, block by block, before assembly.

Per block only its time, rate, counter, length and the offset of its first
sample are kept (``array`` buffers, no Python object per block); the samples
sit in float32 chunks allocated as they are needed and freed front to back as
:func:`pipeline.io.assemble.assemble_channel` copies them out.
"""

from __future__ import annotations

from array import array
from bisect import bisect_right

import numpy as np

#: Samples per storage chunk of a :class:`BlockLog`: the first, and the most.
#: 32 MB of float32 is the largest size below which the C allocator may serve
#: memory from its heap: a chunk this large is mapped on its own, so freeing it
#: gives the memory back to the system at once.
CHUNK_MIN = 1 << 16
CHUNK_MAX = 1 << 23

class BlockLog:
    """The blocks of one channel as read, in file order.

    Kept compact: per block only its time, rate, counter, length and the
    offset of its first sample in the channel's sample sequence (``array``
    buffers, no Python object per block); the float32 samples in chunks of up
    to ``CHUNK_MAX`` samples, each chunk allocated as it is needed (a chunk's
    pages are taken as they are written). :func:`assemble_channel` frees the
    chunks as it places their samples, so a channel's blocks and its
    assembled arrays are not held in full at once.
    """

    def __init__(self) -> None:
        self.t0_ns = array("q")
        self.rate_hz = array("d")
        self.seq = array("Q")
        self.start = array("q")
        self.size = array("q")
        self.source = array("q")  # the publisher (MCAP channel id) of each block
        self.sensor = ""
        self.n_samples = 0  # samples held: the offset of the next block's first
        self._chunks: list[np.ndarray | None] = []
        self._chunk_at: list[int] = []  # offset of each chunk's first sample
        self._released = 0  # chunks freed, from the front

    def add(self, t0_ns: int, rate_hz: float, seq: int, samples: np.ndarray,
            sensor: str = "", source: int = 0) -> None:
        """Append one block (``source``: its publisher, an MCAP channel id)."""
        s = np.asarray(samples, dtype=np.float32).ravel()
        self.t0_ns.append(int(t0_ns))
        self.rate_hz.append(float(rate_hz))
        self.seq.append(int(seq) & 0xFFFFFFFFFFFFFFFF)
        self.start.append(self.n_samples)
        self.size.append(s.size)
        self.source.append(int(source))
        self._store(s)
        if sensor and not self.sensor:
            self.sensor = str(sensor)

    def add_many(self, t0_ns: np.ndarray, rate_hz: np.ndarray, seq: np.ndarray,
                 sizes: np.ndarray, samples: np.ndarray, sensor: str = "",
                 source: np.ndarray | None = None) -> None:
        """Append blocks given as arrays (as :meth:`add` one by one would).

        ``samples`` holds the blocks' samples back to back, ``sizes[i]`` of block
        ``i``; ``source[i]`` its publisher (0 for all when None).
        """
        sizes = np.asarray(sizes, dtype=np.int64)
        starts = np.zeros(sizes.size, dtype=np.int64)
        if sizes.size > 1:
            np.cumsum(sizes[:-1], out=starts[1:])
        self.t0_ns.frombytes(np.asarray(t0_ns, dtype=np.int64).tobytes())
        self.rate_hz.frombytes(np.asarray(rate_hz, dtype=np.float64).tobytes())
        self.seq.frombytes(np.asarray(seq, dtype=np.uint64).tobytes())
        self.start.frombytes((starts + self.n_samples).tobytes())
        self.size.frombytes(sizes.tobytes())
        src = np.zeros(sizes.size, np.int64) if source is None else source
        self.source.frombytes(np.asarray(src, dtype=np.int64).tobytes())
        self._store(np.asarray(samples, dtype=np.float32).ravel())
        if sensor and not self.sensor:
            self.sensor = str(sensor)

    def _store(self, s: np.ndarray) -> None:
        done = 0
        while done < s.size:
            if not self._chunks or self._free() == 0:
                # doubling from CHUNK_MIN: a short log takes little, a long one
                # soon gets chunks large enough to go back to the system when freed
                cap = min(CHUNK_MAX, max(CHUNK_MIN, self.n_samples))
                self._chunks.append(np.empty(cap, dtype=np.float32))
                self._chunk_at.append(self.n_samples)
            chunk = self._chunks[-1]
            at = self.n_samples - self._chunk_at[-1]
            n = min(s.size - done, chunk.size - at)
            chunk[at:at + n] = s[done:done + n]
            done += n
            self.n_samples += n

    def _free(self) -> int:
        return self._chunk_at[-1] + self._chunks[-1].size - self.n_samples

    def __len__(self) -> int:
        return len(self.size)

    def pieces(self, a: int, b: int, piece: int | None = None):
        """Samples ``a`` to ``b`` (offsets) as views ``(offset, view)``, in order.

        A view never spans two chunks, nor more than ``piece`` samples.

        Raises
        ------
        ValueError
            The range reaches samples already released.
        """
        c = max(0, bisect_right(self._chunk_at, a) - 1)
        while a < b:
            chunk = self._chunks[c]
            if chunk is None:
                raise ValueError("samples already released")
            lo = a - self._chunk_at[c]
            n = min(b - a, chunk.size - lo, piece or b - a)
            yield a, chunk[lo:lo + n]
            a += n
            if lo + n == chunk.size:
                c += 1

    def samples(self, k: int) -> np.ndarray:
        """Samples of block ``k`` (a view, or a copy when it spans two chunks)."""
        a, n = self.start[k], self.size[k]
        parts = [v for _, v in self.pieces(a, a + n)]
        if len(parts) == 1:
            return parts[0]
        return np.concatenate(parts) if parts else np.zeros(0, dtype=np.float32)

    def all_samples(self) -> np.ndarray:
        """Every sample held, in file order (a copy)."""
        return np.concatenate([np.zeros(0, np.float32)]
                              + [v for _, v in self.pieces(0, self.n_samples)])

    def release(self, before: int | None = None) -> None:
        """Free the chunks holding only samples before offset ``before`` (all if None).

        Chunks go front to back: a chunk after one still needed stays.
        """
        c = self._released
        while c < len(self._chunks) and (
                before is None or self._chunk_at[c] + self._chunks[c].size <= before):
            self._chunks[c] = None
            c += 1
        self._released = c
