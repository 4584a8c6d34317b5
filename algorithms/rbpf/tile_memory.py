"""Memory for the tile pool that grows in place.

The pool grows often and sometimes by a lot at once (the hybrid method's
batch update adds tens of thousands of fused tiles to robot a's pool).
numpy's resize reallocates and zero-fills the new part, faulting the new
pages in one by one (or as huge pages that may make the kernel compact
memory first). Here the pool lives in an anonymous mapping of reserved
address space (no memory is committed for it) and growing commits the new
pages in one `madvise(MADV_POPULATE_WRITE)` call, several times faster
for an ap_hill join's growth; the rows never move. Measured side by side in tests/benchmarks/RESULTS.md (Hybrid,
"Integration"; RBPF, "pool memory").

Fallbacks: where address space cannot be reserved (strict overcommit, an
address-space limit), a numpy array grown by resize; on kernels before
5.14 (no populate call), the pages fault in on first write.
"""

from __future__ import annotations

import mmap

import numpy as np

_MAP_NORESERVE = 0x4000  # Linux; absent from Python's mmap module before 3.13
_MADV_POPULATE_WRITE = 23  # Linux 5.14+
RESERVED_BYTES = 1 << 36  # 64 GiB of address space per pool, not memory
# False: every pool is a numpy array grown by resize (the benchmark's side
# by side comparison sets it).
MAPPED = True


class GrowingRows:
    """An array of `rows` rows of `row_shape` whose row count grows in place:
    `array` is the current view, `grow(rows)` returns a longer one over the
    same memory (rows already there keep their content, new rows are
    zero)."""

    def __init__(self, rows: int, row_shape: tuple[int, ...], dtype, reserved_bytes: int = RESERVED_BYTES):
        self.row_shape = tuple(int(v) for v in row_shape)
        self.dtype = np.dtype(dtype)
        self.row_bytes = int(np.prod(self.row_shape)) * self.dtype.itemsize
        self._map: mmap.mmap | None = None
        self._committed = 0  # bytes grown into (populated, or left to fault in)
        rows = max(int(rows), 0)
        if MAPPED:
            size = max(int(reserved_bytes), _page_ceil(rows * self.row_bytes))
            try:
                self._map = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS | _MAP_NORESERVE)
            except (OSError, ValueError):
                self._map = None
            if self._map is not None:
                try:
                    self._map.madvise(mmap.MADV_HUGEPAGE)  # fewer, larger pages to commit
                except (OSError, AttributeError):
                    pass
        if self._map is None:
            self.array = np.zeros((rows,) + self.row_shape, self.dtype)
        else:
            self.array = self._view(0)
            self.grow(rows)

    @property
    def mapped(self) -> bool:
        return self._map is not None

    def _view(self, rows: int) -> np.ndarray:
        assert self._map is not None
        flat = np.frombuffer(self._map, self.dtype, count=rows * self.row_bytes // self.dtype.itemsize)
        return flat.reshape((rows,) + self.row_shape)

    def grow(self, rows: int, populate: bool = True) -> np.ndarray:
        """The view grown to `rows` rows (as it is if it has that many).
        Without `populate`, the new pages are left to fault in when first
        written (for rows that may never be)."""
        rows = int(rows)
        if rows <= len(self.array):
            return self.array
        if self._map is None:
            self.array.resize((rows,) + self.row_shape, refcheck=False)
            return self.array
        need = rows * self.row_bytes
        if need > len(self._map):
            return self._move_to_larger(rows)
        if need > self._committed:
            start = self._committed
            end = min(_page_ceil(need), len(self._map))
            if populate:
                try:
                    self._map.madvise(_MADV_POPULATE_WRITE, start, end - start)
                except OSError:
                    pass  # older kernel: the pages fault in on first write
            self._committed = end
        self.array = self._view(rows)
        return self.array

    def _move_to_larger(self, rows: int) -> np.ndarray:
        old = self.array
        bigger = GrowingRows(rows, self.row_shape, self.dtype, reserved_bytes=2 * rows * self.row_bytes)
        bigger.array[: len(old)] = old
        self.__dict__.update(bigger.__dict__)
        return self.array

    # A mapping cannot be pickled or deep-copied: copies carry the rows.
    def __reduce__(self):
        return _rebuild, (self.array.copy(), self.row_shape, self.dtype.str)


def _rebuild(array: np.ndarray, row_shape, dtype) -> GrowingRows:
    out = GrowingRows(len(array), row_shape, dtype)
    out.array[:] = array
    return out


def _page_ceil(n: int) -> int:
    return -(-int(n) // mmap.PAGESIZE) * mmap.PAGESIZE
