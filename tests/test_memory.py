"""slamnav/memory.py: freed heap pages go back to the operating system (glibc)."""

from slamnav.memory import release_freed_memory


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def test_freed_small_blocks_are_returned():
    """200 MB of 4 KB heap blocks, every 64th kept (the heap cannot shrink from its top): after
    the others are freed, their pages stay resident until the release returns them."""
    blocks = [bytearray(4000) for _ in range(50_000)]
    for b in blocks:
        b[::512] = b"\x01" * len(b[::512])  # touch every page
    keep = blocks[::64]
    del blocks
    before = _rss_bytes()
    assert release_freed_memory()
    after = _rss_bytes()
    assert before - after > 100e6, (before, after)
    assert len(keep) == 782
