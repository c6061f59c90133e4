"""The one timing helper every benchmark script uses."""

from __future__ import annotations

import time


def best_of(fn, repeats: int = 5) -> float:
    """The shortest wall time, in seconds, of ``repeats`` calls of ``fn()`` (the least disturbed run)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)
