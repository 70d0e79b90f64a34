"""Peak memory of each pytest worker, and the suite's duration, with and without the
release of compiled programs once a worker holds 1.2 GB (``tests/conftest.py``).

    python benchmarks/bench_test_memory.py                     # the whole suite, both ways
    python benchmarks/bench_test_memory.py -- -m "not slow"    # pytest arguments after --
    python benchmarks/bench_test_memory.py --no-baseline -- tests/test_six_dof.py

Polls the resident set size (``VmRSS``) of pytest and its xdist workers every second and
prints, per run, the wall time, the test summary line, each worker's peak and the test
files with the highest peaks (each file's own peak: ``tests/conftest.py`` resets the
kernel's high-water mark before a file and records it after, ``$JAXAERO_TEST_MEMORY_LOG``).
The baseline is the same command with ``JAXAERO_TEST_KEEP_COMPILED=1`` (programs kept).
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    kids = [int(k) for k in text.split()]
    return kids + [g for k in kids for g in _children(k)]


def _rss_gb(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1e6
    except OSError:
        pass
    return 0.0


def run(
    pytest_args: list[str], keep: bool, keep_log: str | None = None
) -> tuple[float, str, dict[int, float], list[tuple[float, str]]]:
    files = tempfile.NamedTemporaryFile("r", suffix=".txt", delete=False)
    env = {
        **os.environ,
        "JAXAERO_TEST_KEEP_COMPILED": "1" if keep else "0",
        "JAXAERO_TEST_MEMORY_LOG": files.name,
    }
    start = time.perf_counter()
    with tempfile.TemporaryFile("w+") as log:
        proc = subprocess.Popen(
            [sys.executable, "-m", "pytest", "-q", *pytest_args],
            cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        peaks: dict[int, float] = {}
        while proc.poll() is None:
            for pid in [proc.pid, *_children(proc.pid)]:
                peaks[pid] = max(peaks.get(pid, 0.0), _rss_gb(pid))
            time.sleep(1.0)
        log.seek(0)
        text = log.read()
    if keep_log is not None:
        Path(keep_log).write_text(text)
    lines = text.splitlines() or [f"pytest exited {proc.returncode}"]
    summary = next((ln for ln in reversed(lines) if " in " in ln and "passed" in ln), lines[-1])
    per_file = []
    for line in files.read().splitlines():
        name, peak, _, seconds = line.split()
        per_file.append((float(peak), name, float(seconds)))
    files.close()
    os.unlink(files.name)
    return time.perf_counter() - start, summary.strip("= "), peaks, sorted(per_file, reverse=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-baseline", action="store_true", help="skip the baseline run")
    parser.add_argument("--log", help="write pytest's output of the first run to this file")
    parser.add_argument(
        "--write-seconds",
        action="store_true",
        help="write each file's seconds (first run) to tests/file_seconds.txt, the order "
        "tests/conftest.py hands files to the workers in",
    )
    parser.add_argument("pytest_args", nargs="*", help="arguments for pytest (after --)")
    args = parser.parse_args()
    runs = [("programs released (above 1.2 GB after a file, 1.45 GB after a test)", False)]
    if not args.no_baseline:
        runs.append(("baseline: programs kept (JAXAERO_TEST_KEEP_COMPILED=1)", True))
    for k, (label, keep) in enumerate(runs):
        wall, summary, peaks, per_file = run(args.pytest_args, keep, args.log if k == 0 else None)
        workers = sorted((v for v in peaks.values() if v > 0.05), reverse=True)
        print(f"{label}: {wall:.0f} s wall; {summary}")
        print("  peak resident memory per process, GB: " + ", ".join(f"{v:.2f}" for v in workers))
        print("  highest peaks within one test file, GB: " + ", ".join(
            f"{name} {peak:.2f}" for peak, name, _ in per_file[:8]))  # fmt: skip
        if k == 0 and args.write_seconds:
            write_seconds(per_file)


def write_seconds(per_file) -> None:
    rows = sorted(((s, name) for _, name, s in per_file), reverse=True)
    text = (
        "# test file, seconds (one worker, 2-core VM): the order tests/conftest.py hands files "
        "to the\n# workers in; rewritten by benchmarks/bench_test_memory.py --no-baseline "
        "--write-seconds\n"
    )
    text += "".join(f"{name} {s:.1f}\n" for s, name in rows)
    (ROOT / "tests" / "file_seconds.txt").write_text(text)
    print(f"  wrote the seconds of {len(rows)} files to tests/file_seconds.txt")


if __name__ == "__main__":
    main()
