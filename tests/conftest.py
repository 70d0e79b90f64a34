"""Test configuration: float64 for the tests only (the library never changes JAX's config)."""

import ctypes
import gc
import os
import sys
from pathlib import Path

import jax
import pytest

jax.config.update("jax_enable_x64", True)

# Share compiled code between test runs (and CI runs on the same machine): JAX's persistent
# compilation cache, outside the checkout so that fresh clones reuse it.
_cache = os.environ.get("JAXAERO_TEST_CACHE", str(Path.home() / ".cache" / "jaxaero" / "jax"))
jax.config.update("jax_compilation_cache_dir", _cache)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


#: A worker's resident memory (GB) above which compiled programs are released after a file.
_RELEASE_ABOVE_GB = 1.5


def _resident_gb() -> float:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS"):
                    return int(line.split()[1]) / 1e6
    except OSError:  # not Linux: always release
        pass
    return float("inf")


@pytest.fixture(scope="module", autouse=True)
def _release_compiled_programs():
    """After a test file, once a worker holds more than 1.5 GB: drop JAX's compiled programs
    and hand the freed memory back.

    A pytest worker runs many files one after another, and every file compiles its own
    flights; without this a worker's memory grows with every program it has compiled
    (to about 6 GB over the suite). ``jax.clear_caches`` drops them (a later file that
    needs one again reads it from the persistent cache above or recompiles it), and
    glibc's ``malloc_trim`` returns the freed pages to the system, which plain ``free``
    keeps (measured on one 6-DoF file: 1.0 GB resident -> 0.44 GB with both, 0.78 GB
    with the trim alone). ``JAXAERO_TEST_KEEP_COMPILED=1`` keeps them (the baseline of
    ``benchmarks/bench_test_memory.py``).
    """
    yield
    if os.environ.get("JAXAERO_TEST_KEEP_COMPILED") == "1" or _resident_gb() < _RELEASE_ABOVE_GB:
        return  # below the threshold: keep them for the next files (no recompilation)
    jax.clear_caches()
    gc.collect()
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6").malloc_trim(0)
        except (OSError, AttributeError):  # not glibc (e.g. musl): nothing to trim
            pass


SHARED = Path(__file__).resolve().parent.parent.parent / "shared"


@pytest.fixture(scope="session")
def shared_dir():
    """``../shared`` beside the checkout, or None on a fresh clone without it."""
    return SHARED if SHARED.is_dir() else None
