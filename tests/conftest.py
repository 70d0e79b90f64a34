"""Test configuration: float64, XLA's compile options and the compilation cache, for the
tests only (the library never changes JAX's config)."""

import ctypes
import gc
import os
import sys
import time
from pathlib import Path

# XLA's CPU compiler with its classic (non-"fusion emitter") code generation: the suite is
# mostly compilation (54 % of its worker time, measured with a per-compile log over the
# whole suite), and this halves the compile time of a 6-DoF flight (7.9 -> 4.2 s for one
# F-16 flight) with the same run time (256 vmapped 20-s F-16 flights: 0.44 vs 0.41 s);
# tests/test_point_mass.py alone: 112 -> 73 s. ``JAXAERO_TEST_XLA_DEFAULTS=1`` keeps XLA's
# defaults. Set before JAX starts its CPU backend (on first use, after this file).
_FAST_COMPILE = "--xla_cpu_use_fusion_emitters=false"
if os.environ.get("JAXAERO_TEST_XLA_DEFAULTS") != "1" and _FAST_COMPILE.split("=")[0] not in (
    os.environ.get("XLA_FLAGS", "")
):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " " + _FAST_COMPILE).strip()

# Runtime errors (``eqx.error_if``: simulate's input checks, diffrax's checks of the save
# times and of the solve) as NaN, not raised, for the suite: a raised runtime error is a
# host callback in the compiled program, and JAX never writes such a program to its
# persistent compilation cache (below), so every flight and every fit (each holds one) was
# compiled from scratch in every test process and after every release of compiled
# programs: 63 % of the suite's worker time, measured with a per-compile log (932 of
# 1 482 s over its first 42 tests). ``EQX_ON_ERROR`` is equinox's own, documented switch,
# read when equinox is imported (after this file). A result that would have raised is
# NaN instead, which every numerical assertion fails on; the tests of the runtime errors
# themselves are marked ``runtime_errors`` and run with equinox's default (``raise``:
# ``_runtime_errors`` below). ``EQX_ON_ERROR=raise pytest`` runs the whole suite so.
os.environ.setdefault("EQX_ON_ERROR", "nan")

import equinox._errors  # noqa: E402
import jax  # noqa: E402
import pytest  # noqa: E402

if equinox._errors.EQX_ON_ERROR != os.environ["EQX_ON_ERROR"]:  # imported before this file
    import warnings

    warnings.warn(
        f"equinox was imported before tests/conftest.py set EQX_ON_ERROR: the tests run with "
        f"{equinox._errors.EQX_ON_ERROR!r}, and programs with host callbacks are not cached.",
        stacklevel=1,
    )

jax.config.update("jax_enable_x64", True)

# Share compiled code between tests, test runs and CI runs on the same machine: JAX's
# persistent compilation cache, outside the checkout so that fresh clones reuse it. Every
# program is written, however quick to compile: after `_release` below, the tests compile
# the same small eager operations again and again (13 070 compiles under 0.5 s, 447 s of
# the suite's worker time repeating ones compiled before), and a read is faster than any
# compile. (Programs with host callbacks, e.g. ``eqx.error_if``, are never cached by JAX.)
_cache = os.environ.get("JAXAERO_TEST_CACHE", str(Path.home() / ".cache" / "jaxaero" / "jax"))
os.environ["JAXAERO_TEST_CACHE"] = _cache  # for the tests' subprocesses (tests/sweep_case.py)
jax.config.update("jax_compilation_cache_dir", _cache)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)


def _status_gb(field: str) -> float:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field):
                    return int(line.split()[1]) / 1e6
    except OSError:  # not Linux: always release
        pass
    return float("inf")


def _resident_gb() -> float:
    return _status_gb("VmRSS")


def _reset_peak() -> None:
    """Reset the kernel's peak resident size of this process (``VmHWM``), where allowed."""
    if os.environ.get("JAXAERO_TEST_MEMORY_LOG"):
        try:
            Path("/proc/self/clear_refs").write_text("5")
        except OSError:
            pass


def _record_peak(name: str, seconds: float) -> None:
    """Append this file's peak resident size to ``$JAXAERO_TEST_MEMORY_LOG`` (one line per
    file: name, peak GB, resident GB at its end, wall seconds); read by
    ``benchmarks/bench_test_memory.py``."""
    log = os.environ.get("JAXAERO_TEST_MEMORY_LOG")
    if not log:
        return
    peak = _status_gb("VmHWM")
    with open(log, "a") as f:
        f.write(f"{name} {peak:.3f} {_status_gb('VmRSS'):.3f} {seconds:.1f}\n")


#: A worker's resident memory (GB) above which compiled programs are released after the
#: last test of a file, and (``_RELEASE_WITHIN_FILE_GB``) after any test.
_RELEASE_ABOVE_GB = 1.2
_RELEASE_WITHIN_FILE_GB = 1.45
#: Within a file, a release also needs this much growth (GB) over what the worker held
#: right after its last release: where that floor is itself above 1.45 GB (late in the
#: suite, with programs read back from the persistent cache), releasing after every test
#: gains nothing and recompiles everything (measured: tests/test_daveml.py 10.7 s alone,
#: 314 s as the last file of a CI run, releasing after each of its 69 tests).
_RELEASE_GROWTH_GB = 0.25
_floor_gb = [0.0]


def _release() -> None:
    jax.clear_caches()
    gc.collect()
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6").malloc_trim(0)
        except (OSError, AttributeError):  # not glibc (e.g. musl): nothing to trim
            pass
    _floor_gb[0] = _resident_gb()


def _path(item) -> str:
    return item.nodeid.split("::")[0]


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item, nextitem):
    """After a test's teardown: drop JAX's compiled programs and hand the freed memory back,
    once the worker holds more than 1.2 GB and the next test is in another file (or more
    than 1.45 GB, whatever comes next).

    A pytest worker runs many tests one after another, and they compile their own flights
    and fits; without this a worker's memory grows with every program it has compiled (to
    about 6 GB over the suite; released only between files, one heavy file still reached
    3 GB: one test can compile 0.6 GB of programs). ``jax.clear_caches`` drops them, and
    glibc's ``malloc_trim`` returns the freed pages to the system, which plain ``free``
    keeps (measured on one 6-DoF file: 1.0 GB resident -> 0.44 GB with both, 0.78 GB with
    the trim alone). Within a file the tests share programs (fixtures, parametrised cases
    of one flight), and a release there makes the next test read them back from the
    persistent cache, or compile them again where they are not in it (a ``runtime_errors``
    test's, which hold host callbacks; any program on a cold cache): released after every
    test above 1.2 GB (an earlier rule, when every flight held a callback; a worker's floor
    after a release is 1.1-1.5 GB late in the suite, so that was after nearly every test),
    the NESC DAVE-ML cases 2-10 each recompiled the flight case 1 had compiled (test 10:
    0.3 -> 32 s), and each release itself took 1-2.5 s. Hence the growth condition below.
    ``JAXAERO_TEST_KEEP_COMPILED=1`` keeps everything (the baseline of
    ``benchmarks/bench_test_memory.py``).
    """
    yield
    if os.environ.get("JAXAERO_TEST_KEEP_COMPILED") == "1":
        return
    resident = _resident_gb()
    last_of_file = nextitem is None or _path(nextitem) != _path(item)
    within = max(_RELEASE_WITHIN_FILE_GB, _floor_gb[0] + _RELEASE_GROWTH_GB)
    if resident > within or (last_of_file and resident > _RELEASE_ABOVE_GB):
        _release()


@pytest.fixture(autouse=True)
def _runtime_errors(request, monkeypatch):
    """A test marked ``runtime_errors`` (it checks that an ``eqx.error_if`` raises) runs
    with equinox's default, ``raise``. JAX's compiled programs are dropped before and
    after it: a program traced in one mode must not serve the other (the mode is read
    when a program is traced, and is not part of JAX's cache keys)."""
    if request.node.get_closest_marker("runtime_errors") is None or (
        equinox._errors.EQX_ON_ERROR == "raise"
    ):
        yield
        return
    jax.clear_caches()
    monkeypatch.setattr(equinox._errors, "EQX_ON_ERROR", "raise")
    yield
    monkeypatch.undo()
    jax.clear_caches()


@pytest.fixture(scope="module", autouse=True)
def _record_file_peak(request):
    """With ``$JAXAERO_TEST_MEMORY_LOG`` set: each file's own peak memory, logged."""
    _reset_peak()
    start = time.perf_counter()
    yield
    _record_peak(request.module.__name__, time.perf_counter() - start)


#: Each test file's measured seconds (``tests/file_seconds.txt``: name, seconds), for
#: ordering; a file not listed counts as ``_UNLISTED_SECONDS``.
_SECONDS_FILE = Path(__file__).with_name("file_seconds.txt")
_UNLISTED_SECONDS = 20.0


def _file_seconds() -> dict:
    try:
        lines = _SECONDS_FILE.read_text().splitlines()
    except OSError:
        return {}
    rows = (line.split() for line in lines if line.strip() and not line.startswith("#"))
    return {name: float(seconds) for name, seconds in rows}


def pytest_collection_modifyitems(config, items):
    """The longest test files first, each file's tests in their own order.

    ``pytest-xdist`` (``--dist loadfile --no-loadscope-reorder``, pyproject.toml) hands the
    files to the workers in this order, one at a time as they finish: longest first leaves
    short files for the end, so the workers finish together instead of one running the
    last long file alone (measured: the last 6 % of the suite's wall time on one worker,
    with xdist's own order by number of tests). The seconds come from a whole-suite run
    (``python benchmarks/bench_test_memory.py --no-baseline --write-seconds``)."""
    seconds = _file_seconds()
    first = {}
    for k, item in enumerate(items):
        first.setdefault(item.nodeid.split("::")[0], k)

    def key(item):
        path = item.nodeid.split("::")[0]
        return (-seconds.get(Path(path).stem, _UNLISTED_SECONDS), first[path])

    items.sort(key=key)


@pytest.fixture(scope="module")
def quiet():
    """JSBSim without its console output (debug level 0, errors only) for a test file."""
    import jsbsim  # only the JSBSim comparisons need it

    base = jsbsim.FGJSBBase()
    level, logger = base.debug_lvl, jsbsim.get_logger()
    base.debug_lvl = 0
    jsbsim.set_logger(jsbsim.DefaultLogger(jsbsim.LogLevel.ERROR))
    yield
    jsbsim.set_logger(logger)
    base.debug_lvl = level


SHARED = Path(__file__).resolve().parent.parent.parent / "shared"


@pytest.fixture(scope="session")
def shared_dir():
    """``../shared`` beside the checkout, or None on a fresh clone without it."""
    return SHARED if SHARED.is_dir() else None
