"""Allocation of the large, sparsely touched arrays (weights, trace positions).

Learners touch only the rows of features that are active, so their big
arrays are allocated lazily: an anonymous mapping whose pages are zero until
written and cost no memory before. numpy asks the kernel for 2 MiB
transparent huge pages on large arrays; for sparse access that makes every
first touch fault in (and zero) 2 MiB, so these arrays ask for ordinary
4 KiB pages instead (``MADV_NOHUGEPAGE``). ``prefault=True`` does the
opposite: huge pages, all written at once, so that a long offline replay on
a fresh learner never stops for a page fault.
"""

from __future__ import annotations

import mmap

import numpy as np

__all__ = ["lazy_zeros", "make_resident"]


def lazy_zeros(shape: tuple[int, ...], dtype=np.float64, prefault: bool = False) -> np.ndarray:
    """A zeroed array; lazily backed by 4 KiB pages unless ``prefault``."""
    shape = tuple(int(s) for s in shape)
    dtype = np.dtype(dtype)
    count = int(np.prod(shape, dtype=np.int64))
    nbytes = count * dtype.itemsize
    if prefault or nbytes < (1 << 22) or not hasattr(mmap, "MADV_NOHUGEPAGE"):
        a = np.zeros(shape, dtype=dtype)
        if prefault:
            a.fill(0)
        return a
    buf = mmap.mmap(-1, nbytes, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    buf.madvise(mmap.MADV_NOHUGEPAGE)
    return np.frombuffer(buf, dtype=dtype, count=count).reshape(shape)


def make_resident(a: np.ndarray) -> None:
    """Write every page of the C-contiguous array ``a`` now, its values unchanged.

    A page never written before is then resident: a later first touch costs no page fault.
    """
    if not a.flags.c_contiguous:
        raise ValueError("make_resident needs a C-contiguous array")
    pages = a.reshape(-1).view(np.uint8)[:: mmap.PAGESIZE]  # a view: a byte of every page
    np.bitwise_or(pages, 0, out=pages)  # a write (an assignment of a view to itself is skipped)
