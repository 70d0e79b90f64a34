"""What a sweep tells its user: the compiling line, progress with and without a terminal,
what Ctrl-C kept, and the hint about idle CPU cores.

The sweeps are ``sweep_case.case()`` cut to 8 samples in chunks of 4 (one compilation for
the module); the timing rules are checked on ``Progress`` with a fake clock.
"""

import io
import re
import sys
import warnings
from pathlib import Path

import jax
import numpy as np
import pytest
import xarray as xr
from sweep_case import case

import jaxaero as ja
from jaxaero._sweep import _driver, _progress
from jaxaero._sweep._progress import Progress, SweepInterrupted
from jaxaero._sweep._store import Store

TIME = r"[\d.]+ s|\d+ min \d\d s|\d+ h \d\d min"
LINE = re.compile(rf"sweep: (\d+)/(\d+) flights \((\d+) %\) in (?:{TIME})(, ETA (?:{TIME}))?$")


@pytest.fixture(scope="module")
def small():
    model, y0, wind, kw = case()
    return model, y0, wind, {**kw, "n": 8, "chunk_size": 4}


@pytest.fixture(scope="module")
def reference(small):
    model, y0, wind, kw = small
    return ja.sweep(model, y0, wind, progress=False, **kw).dataset


@pytest.fixture(autouse=True)
def no_cores_hint(monkeypatch):
    """The hint is its own test's business; the other tests read stderr without it."""
    monkeypatch.setattr(_progress, "_cores_hint_given", True)


def _same_data(a: xr.Dataset, b: xr.Dataset):
    assert set(a.data_vars) == set(b.data_vars)
    for name in [*a.data_vars, *a.coords]:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


class _Terminal(io.StringIO):
    def isatty(self):
        return True


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


# --------------------------------------------------------------------------------------
# Progress


@pytest.mark.slow
def test_without_a_terminal_plain_lines_follow_the_compiling_line(small, reference, capsys):
    """stderr captured (not a terminal): compiling, compiled, then one line per chunk here
    (each chunk is half of the sweep), no carriage returns; the result is unchanged."""
    model, y0, wind, kw = small
    capsys.readouterr()
    result = ja.sweep(model, y0, wind, **kw)
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = err.splitlines()
    assert lines[0].startswith("sweep: compiling the flight program for ")
    assert lines[1].startswith("sweep: compiled") and lines[1].endswith("flying 8 of 8 flights")
    progress = [LINE.match(line) for line in lines[2:]]
    assert all(progress), lines
    assert [(m[1], m[2], m[3]) for m in progress] == [("4", "8", "50"), ("8", "8", "100")]
    assert progress[0][4] and not progress[1][4]  # an ETA until the end
    _same_data(result.dataset, reference)


def test_on_a_terminal_a_bar_starts_after_compiling(small, reference, monkeypatch):
    model, y0, wind, kw = small
    tty = _Terminal()
    monkeypatch.setattr(sys, "stderr", tty)
    result = ja.sweep(model, y0, wind, **kw)
    text = tty.getvalue()
    before_bar, _, bar = text.partition("\r")
    assert before_bar.splitlines()[0].startswith("sweep: compiling")
    assert before_bar.splitlines()[1].startswith("sweep: compiled")
    assert "8/8" in bar and "flight" in bar
    assert not LINE.search(text)  # no plain lines on a terminal
    _same_data(result.dataset, reference)


def test_progress_false_prints_nothing(small, capsys):
    model, y0, wind, kw = small
    capsys.readouterr()
    ja.sweep(model, y0, wind, progress=False, **kw)
    assert capsys.readouterr() == ("", "")


def test_rate_and_eta_leave_out_compilation():
    """Compiling takes 100 s, then 4 of 8 flights take 2 s: ETA 2 s (4 left at 2 flights/s)."""
    clock, out = _Clock(), io.StringIO()
    p = Progress(8, show=True, stream=out, clock=clock)
    p.compiling(2)
    clock.t = 100.0
    p.started()
    clock.t = 102.0
    p.update(4)
    clock.t = 104.0
    p.update(4)
    assert out.getvalue().splitlines() == [
        "sweep: compiling the flight program for 2 device(s) (progress starts after it) ...",
        "sweep: compiled in 1 min 40 s; flying 8 of 8 flights",
        "sweep: 4/8 flights (50 %) in 2.0 s, ETA 2.0 s",
        "sweep: 8/8 flights (100 %) in 4.0 s",
    ]


def test_resumed_rate_counts_only_this_runs_flights():
    """4 of 12 saved earlier; 4 more in 8 s: 0.5 flight/s, so 4 left take 8 s."""
    clock, out = _Clock(), io.StringIO()
    p = Progress(12, show=True, stream=out, clock=clock)
    p.compiling(1)
    clock.t = 30.0
    p.started(4)
    clock.t = 38.0
    p.update(4)
    lines = out.getvalue().splitlines()
    assert lines[1] == "sweep: compiled in 30 s; flying 8 of 12 flights (4 saved earlier)"
    assert lines[2] == "sweep: 8/12 flights (66 %) in 8.0 s, ETA 8.0 s"


def test_plain_lines_every_tenth_or_ten_seconds():
    """1 flight a second of 1000: a line each 10 s (tenths are 100 s apart); 1 flight every
    0.01 s: a line each tenth (10 s are 1000 flights apart); always one at the end."""
    clock, out = _Clock(), io.StringIO()
    p = Progress(1000, show=True, stream=out, clock=clock)
    p.started()
    for _ in range(50):
        clock.t += 1.0
        p.update(1)
    done = [int(LINE.match(x)[1]) for x in out.getvalue().splitlines()[1:]]
    assert done == [10, 20, 30, 40, 50]

    clock, out = _Clock(), io.StringIO()
    p = Progress(1000, show=True, stream=out, clock=clock)
    p.started()
    for _ in range(1000):
        clock.t += 0.01
        p.update(1)
    done = [int(LINE.match(x)[1]) for x in out.getvalue().splitlines()[1:]]
    assert done == list(range(100, 1001, 100))


# --------------------------------------------------------------------------------------
# Ctrl-C


def test_interrupt_after_the_first_chunk_says_what_is_saved(
    small, reference, tmp_path, monkeypatch
):
    """Ctrl-C while chunk 1 is written: chunk 0 (samples 0–3) is on disk, and resume=True
    flies the rest to the uninterrupted result."""
    model, y0, wind, kw = small
    out = tmp_path / "cut.nc"
    partial = tmp_path / "cut.nc.partial"
    real = Store.write_chunk

    def write(self, index, ds):
        if index == 1:
            raise KeyboardInterrupt
        real(self, index, ds)

    monkeypatch.setattr(Store, "write_chunk", write)
    with pytest.raises(KeyboardInterrupt) as info:
        ja.sweep(model, y0, wind, out=out, progress=False, **kw)
    e = info.value
    assert isinstance(e, SweepInterrupted) and (e.saved, e.total, e.partial) == (4, 8, partial)
    assert str(e) == (
        f"sweep: interrupted; 4 of 8 flights are saved in {partial}; rerun with resume=True "
        "to finish"
    )
    assert not out.exists()
    chunks = sorted(p.name for p in partial.glob("chunk_*.nc"))
    assert chunks == ["chunk_000000.nc"]
    np.testing.assert_array_equal(xr.load_dataset(partial / chunks[0])["sample"], np.arange(4))
    monkeypatch.setattr(Store, "write_chunk", real)
    resumed = ja.sweep(model, y0, wind, out=out, resume=True, progress=False, **kw)
    _same_data(resumed.dataset, reference)


def _interrupt_at_once(*args, **kwargs):
    raise KeyboardInterrupt


def test_interrupt_before_any_flight_is_saved(small, reference, tmp_path, monkeypatch):
    """Ctrl-C in the first chunk (while it compiles): nothing saved, and the message says so;
    in memory (no out) nothing could be; with overwrite the earlier file is named, intact."""
    model, y0, wind, kw = small
    out = tmp_path / "early.nc"
    run_chunk = _driver.run_chunk
    monkeypatch.setattr(_driver, "run_chunk", _interrupt_at_once)
    with pytest.raises(SweepInterrupted) as info:
        ja.sweep(model, y0, wind, out=out, progress=False, **kw)
    assert info.value.saved == 0
    assert str(info.value) == (
        "sweep: interrupted before any flight was saved; rerun with resume=True (or "
        "overwrite=True) to start again"
    )
    assert not list(out.with_name("early.nc.partial").glob("chunk_*"))

    with pytest.raises(SweepInterrupted, match="kept in memory only"):
        ja.sweep(model, y0, wind, progress=False, **kw)

    old = tmp_path / "old.nc"
    reference.to_netcdf(old)
    before = old.read_bytes()
    with pytest.raises(SweepInterrupted) as info:
        ja.sweep(model, y0, wind, out=old, overwrite=True, progress=False, **kw)
    assert info.value.out_exists
    assert f"{old} still holds the earlier result; rerun with overwrite=True" in str(info.value)
    assert old.read_bytes() == before

    monkeypatch.setattr(_driver, "run_chunk", run_chunk)
    resumed = ja.sweep(model, y0, wind, out=out, resume=True, progress=False, **kw)
    _same_data(resumed.dataset, reference)


def test_interrupted_overwrite_names_the_earlier_file():
    partial = Path("/d/r.nc.partial")
    e = SweepInterrupted(4, 8, partial, out_exists=True)
    assert e.describe("--resume", "--overwrite") == (
        f"interrupted; 4 of 8 flights are saved in {partial}; /d/r.nc still holds the earlier "
        "result, which --resume would find first: move it away and rerun with --resume to "
        "finish, or rerun with --overwrite to start again"
    )


# --------------------------------------------------------------------------------------
# CPU cores


def test_cores_hint_once_on_one_cpu_device(small, reference, monkeypatch):
    """One CPU device, 8 cores, no XLA_FLAGS: one warning (one line, at the caller's line)
    over two sweeps, naming the flag with the core count; the results are unchanged."""
    model, y0, wind, kw = small
    one = jax.devices()[:1]
    monkeypatch.setattr(jax, "devices", lambda *a, **k: list(one))
    monkeypatch.setattr(_progress.os, "cpu_count", lambda: 8)
    monkeypatch.delenv("XLA_FLAGS", raising=False)
    monkeypatch.setattr(_progress, "_cores_hint_given", False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = ja.sweep(model, y0, wind, progress=False, **kw)
        second = ja.sweep(model, y0, wind, progress=False, **kw)
    hints = [w for w in caught if "CPU device" in str(w.message)]
    assert len(hints) == 1, [str(w.message) for w in caught]
    message = str(hints[0].message)
    assert "\n" not in message
    assert "XLA_FLAGS=--xla_force_host_platform_device_count=8" in message
    assert hints[0].filename == __file__
    _same_data(first.dataset, reference)
    _same_data(second.dataset, reference)


def _hints() -> int:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _progress.hint_cores()
    return len(caught)


@pytest.mark.parametrize(
    "cores, devices, flags",
    [
        (1, 1, ""),  # nothing more to use
        (8, 2, ""),  # several devices already
        (8, 1, "--xla_force_host_platform_device_count=1"),  # the user chose one
    ],
)
def test_no_cores_hint_when_told_otherwise(monkeypatch, cores, devices, flags):
    real = jax.devices()[:1]
    monkeypatch.setattr(jax, "devices", lambda *a, **k: real * devices)
    monkeypatch.setattr(_progress.os, "cpu_count", lambda: cores)
    monkeypatch.setenv("XLA_FLAGS", flags)
    monkeypatch.setattr(_progress, "_cores_hint_given", False)
    assert _hints() == 0
    monkeypatch.setattr(_progress.os, "cpu_count", lambda: 8)
    monkeypatch.setattr(jax, "devices", lambda *a, **k: list(real))
    monkeypatch.delenv("XLA_FLAGS")
    assert _hints() == 1  # the same process without the condition: the hint


def test_no_cores_hint_when_devices_are_passed(small, reference, monkeypatch):
    model, y0, wind, kw = small
    one = jax.devices()[:1]
    monkeypatch.setattr(jax, "devices", lambda *a, **k: list(one))
    monkeypatch.setattr(_progress.os, "cpu_count", lambda: 8)
    monkeypatch.delenv("XLA_FLAGS", raising=False)
    monkeypatch.setattr(_progress, "_cores_hint_given", False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = ja.sweep(model, y0, wind, progress=False, devices=one, **kw)
    assert not [w for w in caught if "CPU device" in str(w.message)]
    _same_data(r.dataset, reference)
