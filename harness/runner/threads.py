"""One core per worker: the native thread pools of a worker process.

NumPy's OpenBLAS, OpenCV's own OpenBLAS, OpenCV's parallel loops and torch's OpenMP each
start one thread per core by default. With ``--workers 2`` on 2 cores that is 2 threads per
pool in each of 2 processes, and a BLAS call or a parallel OpenCV loop in one worker waits on
threads that the other worker's record is using. Each worker therefore caps every pool at
``threads`` before it runs its first record (Ray does the same for its tasks by setting
``OMP_NUM_THREADS=1``, but only for OpenMP). The agent may still raise its own torch threads
in ``setup``; the InteractionNet agent sets 1 (``agents/interactionnet/settings.py``).

Measured in ``benchmarks/worker_threads.py`` (docs/performance.md). The cap changes no
result: the records of a run are the same with and without it (``tests/harness/runner``).
"""

from __future__ import annotations

import cv2
from threadpoolctl import threadpool_info, threadpool_limits


def limit_native_threads(threads: int) -> None:
    """Cap this process's BLAS and OpenMP pools (threadpoolctl) and OpenCV at ``threads``.

    Lasts for the life of the process (a worker calls it once, before its first record).
    """
    if threads < 1:
        raise ValueError(f"native threads must be >= 1, got {threads}")
    threadpool_limits(limits=threads)
    cv2.setNumThreads(threads)


def native_threads() -> dict[str, int]:
    """The largest thread count of each kind of native pool loaded in this process:
    ``{"blas": n, "openmp": n, "opencv": n}`` (a kind that is not loaded is left out)."""
    counts: dict[str, int] = {"opencv": cv2.getNumThreads()}
    for pool in threadpool_info():
        api = pool["user_api"]
        counts[api] = max(counts.get(api, 0), int(pool["num_threads"]))
    return counts
