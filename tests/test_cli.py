"""The ``jaxaero`` command line: the default scenario end to end, refusals and bad input."""

import re
import shutil
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import xarray as xr

from jaxaero._config import _scenario as scenario
from jaxaero._sweep._store import Store
from jaxaero.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """`jaxaero sweep` on the built-in scenario at N = 6 (chunks of 3)."""
    folder = tmp_path_factory.mktemp("cli")
    out, plots = folder / "default.nc", folder / "plots"
    argv = ["sweep", "--n", "6", "--chunk-size", "3", "--out", str(out), "--plots", str(plots)]
    code = main([*argv, "--no-progress"])
    return code, out, plots


@pytest.mark.slow
def test_default_scenario_writes_readable_outputs(default_run, capsys):
    code, out, plots = default_run
    assert code == 0
    with xr.open_dataset(out) as ds:
        assert ds.sizes["sample"] == 6
        for name in (
            "wind_speed",
            "gust_amplitude",
            "turbulence_sigma",
            "final_north",
            "min_altitude",
            "max_load_factor",
            "result",
            "sensitivity",
            "path_down",
        ):
            assert name in ds, name  # fmt: skip
        assert (ds["result"].values == 0).all()
        # A Half-Cuban Eight: up over the top (≥ 150 m climb) and back out heading south.
        climb = (-ds["path_down"].values).max(axis=1) - 1000.0
        assert (climb > 150.0).all()
        assert np.isfinite(ds["sensitivity"].values).all()
    for name in ("trajectories", "footprint", "histograms", "sensitivity"):
        png = plots / f"default_{name}.png"
        assert png.read_bytes()[:8] == PNG and png.stat().st_size > 10_000


def test_refuses_existing_output(default_run, capsys):
    _, out, plots = default_run
    before = out.read_bytes()
    capsys.readouterr()
    code = main(["sweep", "--n", "6", "--out", str(out), "--plots", str(plots)])
    err = capsys.readouterr().err.strip()
    assert code == 1
    assert len(err.splitlines()) == 1 and "exists" in err and "--overwrite" in err
    assert out.read_bytes() == before


def test_resume_of_complete_result_reprints_it(default_run, capsys):
    _, out, plots = default_run
    capsys.readouterr()
    code = main(["sweep", "--n", "6", "--chunk-size", "3", "--out", str(out), "--plots",
                 str(plots), "--resume", "--no-progress"])  # fmt: skip
    assert code == 0
    assert "6 flights, 6 succeeded" in capsys.readouterr().out


CHEAP = """
[sweep]
outcomes = ["min_altitude", "max_load_factor"]
save_paths = false
sensitivities = false

[maneuver]
name = "level"
duration = 2.0

[solver]
num_times = 11

[wind.steady]
speed = {uniform = {low = 0.0, high = 8.0}}
direction = {uniform = {low = 0.0, high = 360.0}}
"""


@pytest.mark.slow
def test_interrupted_sweep_says_what_is_saved_and_resume_finishes(tmp_path, monkeypatch, capsys):
    """Ctrl-C while chunk 1 is written: the message names the flights of chunk 0 (counted in
    its file) and the chunk folder; --resume then ends with an uninterrupted run's data.

    A short level flight through a steady wind; the three runs share one loaded scenario
    (the loader memoised), so that the scenario's trim and the flight program run and
    compile once.
    """
    config = tmp_path / "cheap.toml"
    config.write_text(CHEAP)
    load, loaded = scenario.load, {}

    def memoised(path, overrides=None):
        key = (str(path), repr(overrides))
        if key not in loaded:
            loaded[key] = load(path, overrides=overrides)
        return loaded[key]

    monkeypatch.setattr(scenario, "load", memoised)

    def argv(out):
        return ["sweep", "--config", str(config), "--n", "6", "--chunk-size", "3", "--out",
                str(out), "--plots", "", "--no-progress"]  # fmt: skip

    assert main(argv(tmp_path / "whole.nc")) == 0
    out, partial = tmp_path / "cut.nc", tmp_path / "cut.nc.partial"
    real = Store.write_chunk

    def write(self, index, ds):
        if index == 1:
            raise KeyboardInterrupt
        real(self, index, ds)

    monkeypatch.setattr(Store, "write_chunk", write)
    capsys.readouterr()
    assert main(argv(out)) == 130
    err = capsys.readouterr().err
    assert not out.exists()
    assert sorted(p.name for p in partial.glob("chunk_*.nc")) == ["chunk_000000.nc"]
    saved = xr.load_dataset(partial / "chunk_000000.nc").sizes["sample"]
    assert 0 < saved < 6
    assert err == (
        f"jaxaero: interrupted; {saved} of 6 flights are saved in {partial}; rerun with "
        "--resume to finish\n"
    )
    monkeypatch.setattr(Store, "write_chunk", real)
    assert main([*argv(out), "--resume"]) == 0
    assert not partial.exists()
    with xr.open_dataset(out) as a, xr.open_dataset(tmp_path / "whole.nc") as b:
        assert set(a.data_vars) == set(b.data_vars)
        for name in a.data_vars:
            np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


@pytest.mark.parametrize("command", ["sweep", "simulate"])
def test_help_is_plain_text(command, capsys):
    """--help prints no reStructuredText (``literals``, :func:`roles`, `links`_)."""
    with pytest.raises(SystemExit) as exit_:
        main([command, "--help"])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith(f"usage: jaxaero {command}")
    assert "`" not in text and not re.search(r":[a-z]+:", text), text
    assert "--config" in text


@pytest.mark.parametrize(
    "toml, message",
    [
        ("[sweep]\nn = 0\n", "sweep.n: must be positive"),
        ("[sweep]\nsamples = 10\n", "sweep.samples: unknown key; allowed:"),
        ("[model]\ntype = 'rocket'\n", "model.type: 'rocket' is not allowed; allowed values:"),
        (
            "[wind.gust]\namplitude = {normal = {mean = 1.0, std = -2.0}}\nlength = 50.0\n"
            "start = 1.0\n",
            "std",
        ),
        (
            "[wind.steady]\nspeed = {gaussian = {mean = 1.0}}\ndirection = 0.0\n",
            "wind.steady.speed",
        ),
        ("[sweep\nn = 3\n", "not valid TOML"),
        ("[sweep]\noutcomes = ['final_posn']\n", "unknown outcome 'final_posn'"),
    ],
)
def test_bad_configuration_is_one_clear_line(tmp_path, capsys, toml, message):
    config = tmp_path / "bad.toml"
    config.write_text(toml)
    code = main(["sweep", "--config", str(config), "--out", str(tmp_path / "x.nc")])
    err = capsys.readouterr().err.strip()
    assert code == 1
    assert len(err.splitlines()) == 1, err
    assert message in err, err
    assert not (tmp_path / "x.nc").exists()


def test_n_zero_and_partial_distributed_options(tmp_path, capsys):
    assert main(["sweep", "--n", "0", "--out", str(tmp_path / "x.nc")]) == 1
    assert "sweep.n: must be positive" in capsys.readouterr().err
    assert main(["sweep", "--coordinator", "localhost:1234", "--out", str(tmp_path / "y.nc")]) == 1
    assert "go together" in capsys.readouterr().err


def test_printed_config_is_the_default_scenario():
    """`--print-config` TOML parses and builds the same settings as no configuration."""
    exe = shutil.which("jaxaero") or f"{sys.executable} -m jaxaero.cli"
    text = subprocess.run([*exe.split(), "sweep", "--print-config"], capture_output=True,
                          text=True, check=True).stdout  # fmt: skip
    printed = scenario.build(tomllib.loads(text))
    default = scenario.load(None)
    assert printed.settings == default.settings
    assert printed.t1 == default.t1


@pytest.mark.slow
def test_simulate_plots_one_flight(tmp_path, capsys):
    png = tmp_path / "flight.png"
    assert main(["simulate", "--out", str(png)]) == 0
    out = capsys.readouterr().out
    assert "max_load_factor" in out
    assert png.read_bytes()[:8] == PNG
    assert main(["simulate", "--out", str(png)]) == 1
    assert "--overwrite" in capsys.readouterr().err
