"""Timing shared by the benchmarks."""

import time

import jax


def best_interleaved(fns, repeats):
    """Best time of each of several functions, run in turn, so that machine load hits all alike."""
    times = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t = time.perf_counter()
            jax.block_until_ready(fn())
            times[name].append(time.perf_counter() - t)
    return {name: min(ts) for name, ts in times.items()}
