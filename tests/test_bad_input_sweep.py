"""Bad input to sweeps (issue 17): resumed chunk files, fingerprints, save times, write
errors, output paths, the lock against a second writer, seeds and keys.

One small sweep (``sweep_case.case()`` at 8 samples in chunks of 4, no saved paths) is
compiled once for the module; every refusal here is raised before anything is flown.
"""

import errno
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import equinox as eqx
import jax
import numpy as np
import pytest
import xarray as xr
from sweep_case import case

import jaxaero as ja
from jaxaero._sweep import _driver, _fingerprint, _store
from jaxaero._sweep._store import Store
from jaxaero.cli import main

TESTS = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def small():
    model, y0, wind, kw = case()
    kw = {**kw, "n": 8, "chunk_size": 4, "save_paths": False, "progress": False}
    return model, y0, wind, {**kw, "devices": jax.devices()}  # devices given: no cores hint


@pytest.fixture(scope="module")
def reference(small):
    model, y0, wind, kw = small
    return ja.sweep(model, y0, wind, **kw).dataset


def _same_data(a: xr.Dataset, b: xr.Dataset):
    assert set(a.data_vars) == set(b.data_vars)
    for name in [*a.data_vars, *a.coords]:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def _stop_after_first_chunk(chunk, done, n):
    raise KeyboardInterrupt


def _interrupted(small, out: Path, **changes):
    """A sweep of ``small`` stopped after its first chunk: chunk 0 is on disk, not chunk 1."""
    model, y0, wind, kw = small
    with pytest.raises(KeyboardInterrupt):
        ja.sweep(model, y0, wind, out=out, callback=_stop_after_first_chunk, **{**kw, **changes})
    partial = out.with_name(out.name + ".partial")
    assert (partial / "chunk_000000.nc").exists() and not (partial / "chunk_000001.nc").exists()
    return partial


def _one_line(e) -> str:
    text = str(e.value)
    assert "\n" not in text, text
    return text


# --------------------------------------------------------------------------------------
# 1, 2: chunk files checked on resume


@pytest.mark.slow
def test_resume_flies_again_a_chunk_file_copied_over_another(small, reference, tmp_path):
    """Chunk 0 copied over chunk 1: its samples are 0–3, not 4–7; resume flies chunk 1 again
    (naming it) and the result equals an uninterrupted run, not 4 fill values as failures."""
    model, y0, wind, kw = small
    out = tmp_path / "copied.nc"
    partial = _interrupted(small, out)
    shutil.copy(partial / "chunk_000000.nc", partial / "chunk_000001.nc")
    with pytest.warns(UserWarning, match=r"chunk_000001\.nc holds samples 0–3, not 4–7"):
        r = ja.sweep(model, y0, wind, out=out, resume=True, **kw)
    assert r.success.all()
    _same_data(r.dataset, reference)


def test_resume_flies_again_a_truncated_chunk_file(small, reference, tmp_path):
    """A truncated chunk file is found before flying and flown again; the sweep completes
    (before: it flew the rest, then failed to gather, advising to free disk space)."""
    model, y0, wind, kw = small
    out = tmp_path / "truncated.nc"
    partial = _interrupted(small, out)
    chunk = partial / "chunk_000000.nc"
    chunk.write_bytes(chunk.read_bytes()[:1000])
    flown = []
    with pytest.warns(UserWarning, match=r"chunk_000000\.nc is unreadable.*flying its 4 samples"):
        r = ja.sweep(model, y0, wind, out=out, resume=True,
                     callback=lambda c, d, n: flown.append(c), **kw)  # fmt: skip
    assert flown == [0, 1]
    _same_data(r.dataset, reference)


def test_resume_flies_again_a_chunk_file_of_another_run(small, reference, tmp_path):
    """A chunk file of the same range from a run with another seed: its fingerprint differs."""
    model, y0, wind, kw = small
    other = _interrupted(small, tmp_path / "other.nc", key=8)
    out = tmp_path / "mine.nc"
    partial = _interrupted(small, out)
    shutil.copy(other / "chunk_000000.nc", partial / "chunk_000000.nc")
    with pytest.warns(UserWarning, match=r"chunk_000000\.nc is from another run"):
        r = ja.sweep(model, y0, wind, out=out, resume=True, **kw)
    _same_data(r.dataset, reference)


# --------------------------------------------------------------------------------------
# 3: the fingerprint of what determines a sample


def _flight(small, model=None, **changes):
    m, y0, wind, kw = small
    drop = ("n", "chunk_size", "progress", "key", "devices")
    kw = {k: v for k, v in kw.items() if k not in drop}
    return _driver.make_flight(model or m, y0, wind, key=_driver.seed_key(7), **{**kw, **changes})


FINGERPRINT_SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
import jax
jax.config.update("jax_enable_x64", True)
import json
from sweep_case import case
from jaxaero._sweep import _driver
from jaxaero._sweep._fingerprint import fingerprint
model, y0, wind, kw = case()
kw = {{k: v for k, v in kw.items() if k not in ("n", "chunk_size", "key")}}
kw["save_paths"] = False
print(json.dumps(fingerprint(_driver.make_flight(model, y0, wind, key=_driver.seed_key(7), **kw))))
"""


def test_fingerprint_is_stable_and_sees_every_input(small):
    """Two separately built equal set-ups (here and in another process, with another hash
    seed) give the same fingerprint; a heavier aircraft changes only the model's part."""
    base = _fingerprint.fingerprint(_flight(small))
    model, y0, wind, _ = case()  # built again: equal, not the same objects
    assert base == _fingerprint.fingerprint(_flight((model, y0, wind, small[3])))
    code = FINGERPRINT_SCRIPT.format(tests=str(TESTS))
    env = {**os.environ, "PYTHONHASHSEED": "123"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=300, check=True)  # fmt: skip
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == base
    heavy = eqx.tree_at(lambda m: m.aircraft.mass, model, model.aircraft.mass * 1.01)
    changed = _fingerprint.fingerprint(_flight(small, model=heavy))
    assert [k for k in base if base[k] != changed[k]] == ["model"]
    controls = ja.PointMassInputs(alpha=0.05, throttle=0.7)
    changed = _fingerprint.fingerprint(_flight(small, controls=controls))
    assert [k for k in base if base[k] != changed[k]] == ["controls"]
    changed = _fingerprint.fingerprint(_flight(small, rtol=1e-7))
    assert [k for k in base if base[k] != changed[k]] == ["solver options"]


def test_digest_of_functions_and_objects():
    """Functions by qualified name and what they close over; no memory addresses."""
    digest = _fingerprint.digest

    def make(k):
        def f(x):
            return k * x

        return f

    assert digest(make(1.0)) == digest(make(1.0)) != digest(make(2.0))
    assert digest(lambda x: x) != digest(make(1.0))
    assert digest(object()) == digest(object())
    assert digest({"b": 1, "a": np.arange(3)}) == digest({"a": np.arange(3), "b": 1})
    assert digest(np.arange(3.0)) != digest(np.arange(3.0).astype(np.float32))


@pytest.mark.parametrize(
    "change, part",
    [
        ("mass", "model"),
        ("controls", "controls"),
        ("atol", "solver options"),
    ],
)
def test_resume_refuses_another_model_controls_or_tolerance(small, tmp_path, change, part):
    """Before: resumed and mixed into one file. Now: one line naming the part, and the fix."""
    model, y0, wind, kw = small
    out = tmp_path / "run.nc"
    _interrupted(small, out)
    changes = {
        "mass": dict(model=eqx.tree_at(lambda m: m.aircraft.mass, model, model.aircraft.mass * 2)),
        "controls": dict(controls=ja.PointMassInputs(alpha=0.06, throttle=0.6)),
        "atol": dict(atol=1e-7),
    }[change]
    m = changes.pop("model", model)
    with pytest.raises(ValueError, match=rf"different settings \(.*{part}.*\).*--overwrite") as e:
        ja.sweep(m, y0, wind, out=out, resume=True, **{**kw, **changes})
    assert "another out=" in _one_line(e)
    assert not (tmp_path / "run.nc.lock").exists()


# --------------------------------------------------------------------------------------
# 4: save times


@pytest.mark.parametrize(
    "ts, message",
    [
        ([0.0], "at least 2 save times"),
        ([0.0, 2.0], "end at t1"),
        ([0.0, 3.0, 2.0, 4.0], "increase"),
        ([-1.0, 4.0], r"in \[t0, t1\]"),
    ],
)
def test_save_times_that_do_not_end_the_flight_are_refused(small, ts, message):
    """Before: ts=[0.0] gave every final_* outcome the initial state, exit 0."""
    model, y0, wind, kw = small
    with pytest.raises(ValueError, match=rf"sweep\(ts=\.\.\.\).*{message}") as e:
        ja.sweep(model, y0, wind, **{**kw, "ts": np.asarray(ts)})
    _one_line(e)


def test_num_times_one_is_refused(tmp_path, capsys):
    config = tmp_path / "one.toml"
    config.write_text("[solver]\nnum_times = 1\n")
    for command in (["sweep", "--plots", "", "--out", str(tmp_path / "x.nc")],
                    ["simulate", "--out", str(tmp_path / "x.png")]):  # fmt: skip
        assert main([*command, "--config", str(config)]) == 1
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "solver.num_times: must be ≥ 2" in err, err
    assert not list(tmp_path.glob("x.*"))


# --------------------------------------------------------------------------------------
# 5: write errors name their cause


def _failing_write(monkeypatch, exc):
    real = Store.write_chunk

    def write(self, index, ds):
        if index == 1:
            raise exc
        real(self, index, ds)

    monkeypatch.setattr(Store, "write_chunk", write)


def test_hdf_error_with_a_full_disk_says_the_disk_is_full(small, tmp_path, monkeypatch):
    """netCDF4 raises RuntimeError('NetCDF: HDF error') without errno: the free space says
    why (before: the bare HDF error escaped)."""
    model, y0, wind, kw = small
    _failing_write(monkeypatch, RuntimeError("NetCDF: HDF error"))
    monkeypatch.setattr(_store, "_free_bytes", lambda path: 1000)
    with pytest.raises(RuntimeError, match=r"disk is full.*1 of 2 chunks.*free space") as e:
        ja.sweep(model, y0, wind, out=tmp_path / "full.nc", **kw)
    _one_line(e)
    assert not (tmp_path / "full.nc.lock").exists()


def test_other_write_errors_are_not_called_a_full_disk(small, tmp_path, monkeypatch):
    model, y0, wind, kw = small
    _failing_write(monkeypatch, RuntimeError("NetCDF: HDF error"))
    monkeypatch.setattr(_store, "_free_bytes", lambda path: 10**12)
    monkeypatch.setattr(_store, "_file_size_limit", lambda: None)
    with pytest.raises(RuntimeError, match="HDF error; not a full disk") as e:
        ja.sweep(model, y0, wind, out=tmp_path / "hdf.nc", **kw)
    assert "free space" not in _one_line(e)
    # The chunk folder removed while the sweep runs (e.g. by hand).
    out = tmp_path / "gone.nc"

    def remove(self, index, ds):
        shutil.rmtree(self.partial)
        raise OSError(errno.ENOENT, "No such file or directory")

    monkeypatch.setattr(Store, "write_chunk", remove)
    with pytest.raises(RuntimeError, match=r"gone\.nc\.partial was removed") as e:
        ja.sweep(model, y0, wind, out=out, **kw)
    assert "free space" not in _one_line(e)


FSIZE_SCRIPT = """
import resource, sys
import numpy as np, xarray as xr
from pathlib import Path
from jaxaero._sweep._store import Store, write_error
out = Path(sys.argv[1])
store = Store(out, {{"n": 1000, "chunk_size": 1000}}, overwrite=False, resume=False)
store.partial.mkdir()
resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, resource.RLIM_INFINITY))
ds = xr.Dataset({{"x": ("sample", np.random.default_rng(0).normal(size=100_000))}})
try:
    store.write_chunk(0, ds)
except (OSError, RuntimeError) as e:
    print(type(e).__name__, "|", write_error(e, store.partial, 0, 1, ds.nbytes))
"""


def test_file_size_limit_is_named(tmp_path):
    """A real netCDF4 write past ``ulimit -f`` (a subprocess): named, not 'NetCDF: HDF error'."""
    script = FSIZE_SCRIPT.format(limit=64 * 1024)
    proc = subprocess.run([sys.executable, "-c", script, str(tmp_path / "big.nc")],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    kind, message = proc.stdout.strip().split(" | ")
    assert "file-size limit (ulimit -f: 65.5 kB" in message, (kind, message)
    assert "free space" not in message
    assert not list((tmp_path / "big.nc.partial").glob("*.tmp"))


# --------------------------------------------------------------------------------------
# 5, 8, 9: output paths checked before flying


@pytest.mark.parametrize(
    "name, message",
    [
        ("folder", "is a folder"),
        ("missing/x.nc", "does not exist"),
        ("result.txt", "must end in .nc"),
    ],
)
def test_bad_out_is_refused_before_compiling(small, tmp_path, capsys, name, message):
    model, y0, wind, kw = small
    (tmp_path / "folder").mkdir()
    with pytest.raises(ValueError, match=rf"sweep\(out=\.\.\.\): .*{message}") as e:
        ja.sweep(model, y0, wind, out=tmp_path / name, **{**kw, "progress": True})
    _one_line(e)
    assert "compiling" not in capsys.readouterr().err
    code = main(["sweep", "--out", str(tmp_path / name), "--n", "4", "--plots", ""])
    err = capsys.readouterr().err.strip()
    assert code == 1 and len(err.splitlines()) == 1 and "--out: " in err and message in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder"]


def test_simulate_refuses_a_plot_path_that_is_not_png(tmp_path, capsys, monkeypatch):
    """Before: flew, then failed in the plot. Now: refused first, naming the suffix."""
    from jaxaero import cli

    monkeypatch.setattr(cli, "simulate", lambda *a, **k: pytest.fail("flew"))
    assert main(["simulate", "--out", str(tmp_path / "flight.txt")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "must end in .png" in err and "--out" in err, err
    assert main(["simulate", "--out", str(tmp_path)]) == 1
    assert "is a folder" in capsys.readouterr().err


# --------------------------------------------------------------------------------------
# 5: one writer at a time


def test_a_second_writer_is_refused_and_a_stale_lock_taken_over(small, reference, tmp_path):
    model, y0, wind, kw = small
    out = tmp_path / "locked.nc"
    lock = tmp_path / "locked.nc.lock"
    import socket

    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock.write_text(f"{sleeper.pid} {socket.gethostname()}\n")
        with pytest.raises(FileExistsError, match=rf"another sweep \(pid {sleeper.pid}") as e:
            ja.sweep(model, y0, wind, out=out, overwrite=True, **kw)
        assert str(lock) in _one_line(e)
        assert lock.read_text().split()[0] == str(sleeper.pid)  # not taken
    finally:
        sleeper.kill()
        sleeper.wait()
    with pytest.warns(UserWarning, match=rf"took over the stale lock .*pid {sleeper.pid}"):
        r = ja.sweep(model, y0, wind, out=out, overwrite=True, **kw)
    _same_data(r.dataset, reference)
    assert not lock.exists()


def test_the_lock_is_released_on_interrupt(small, reference, tmp_path):
    model, y0, wind, kw = small
    out = tmp_path / "cut.nc"
    _interrupted(small, out)
    assert not (tmp_path / "cut.nc.lock").exists()
    r = ja.sweep(model, y0, wind, out=out, resume=True, **kw)
    _same_data(r.dataset, reference)
    assert not (tmp_path / "cut.nc.lock").exists()


# --------------------------------------------------------------------------------------
# 6, 7: seeds and keys


@pytest.mark.parametrize(
    "key, shown",
    [
        (2**64, str(2**64)),
        (-1, "-1"),
        ("abc", "str 'abc'"),
        (1.5, "float 1.5"),
        (True, "boolean True"),
        (None, "NoneType None"),
    ],
)
def test_bad_keys_are_one_line(small, key, shown):
    model, y0, wind, kw = small
    with pytest.raises(ValueError, match=r"sweep\(key=\.\.\.\): pass an integer seed") as e:
        ja.sweep(model, y0, wind, **{**kw, "key": key})
    assert shown in _one_line(e)


def test_seed_keys_do_not_depend_on_x64():
    """Seeds above 2**32 are not folded onto small ones (PRNGKey without x64 keeps the low
    32 bits); below 2**63 they equal PRNGKey's keys with x64 (on in the tests)."""
    for seed in (0, 7, 2**32, 2**63 - 1):
        np.testing.assert_array_equal(_driver.seed_key(seed), jax.random.PRNGKey(seed))
    np.testing.assert_array_equal(_driver.seed_key(2**64 - 1), [2**32 - 1, 2**32 - 1])


@pytest.mark.parametrize("command", ["sweep", "simulate"])
def test_seed_out_of_range_on_the_command_line(tmp_path, capsys, command):
    out = tmp_path / ("x.nc" if command == "sweep" else "x.png")
    plots = ["--plots", ""] if command == "sweep" else []
    assert main([command, "--seed", str(2**64), "--out", str(out), *plots]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "sweep.seed: must be an integer in 0 … 2**64 − 1" in err
    assert not out.exists()


def test_toml_seed_out_of_range(tmp_path, capsys):
    config = tmp_path / "seed.toml"
    config.write_text(f"[sweep]\nseed = {2**64}\n")
    assert main(["sweep", "--config", str(config), "--out", str(tmp_path / "x.nc"),
                 "--plots", ""]) == 1  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "seed.toml: sweep.seed" in err, err


def test_scenario_toml_not_utf8_or_empty(tmp_path):
    """A Latin-1 scenario is one line naming the file and the encoding; an empty one is
    the defaults (every key has one)."""
    from jaxaero._config import _scenario
    from jaxaero._config._keys import ConfigError

    config = tmp_path / "latin.toml"
    config.write_bytes(
        "[initial]\n# vitesse en m/s, d\u00e9part\nairspeed = 80.0\n".encode("latin-1")
    )
    with pytest.raises(ConfigError, match=r"latin.toml' is not UTF-8 text: byte 0xe9 at line 2"):
        _scenario.load(config)
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    assert _scenario.load(empty).settings["initial"]["airspeed"] == 90.0


def test_scenario_level_flight_below_stall_says_why(tmp_path):
    """A level scenario at 10 m/s (the aerobatic aircraft stalls near 38 m/s) is refused in
    one line with trim's reason and the stall speed, not a generic "could not trim"."""
    from jaxaero._config import _scenario
    from jaxaero._config._keys import ConfigError

    config = tmp_path / "slow.toml"
    config.write_text('[initial]\nairspeed = 10.0\n[maneuver]\nname = "level"\n')
    with pytest.raises(ConfigError) as info:
        _scenario.load(config)
    message = str(info.value)
    assert message.startswith(f"configuration: {config}: initial: ") and "\n" not in message
    assert "stall speed here is about" in message and "higher airspeed" in message, message
