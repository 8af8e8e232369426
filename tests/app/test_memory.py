"""app.memory: freed heap memory goes back to the operating system."""

import gc
import sys
from pathlib import Path

import pytest

from app.memory import _TRIM, release_freed_memory


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise AssertionError("no VmRSS")


@pytest.mark.skipif(_TRIM is None or not sys.platform.startswith("linux"), reason="glibc only")
def test_trimming_returns_the_pages_of_a_fragmented_heap():
    # 200 000 blocks of 2 kB (malloc's heap, not mmap), nine in ten freed: the survivors pin
    # the heap, so the freed 360 MB stay resident until the free pages are trimmed.
    blocks = [bytes(2000) for _ in range(200_000)]
    kept = blocks[::10]
    del blocks
    gc.collect()
    before = rss_mb()
    release_freed_memory()
    after = rss_mb()
    assert before - after > 200.0, (before, after)
    assert len(kept) == 20_000
