"""Plots: the dispersion ellipse and sensitivity ranking against analytic values; files written."""

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr
from matplotlib.image import imread

import jaxaero as ja
from jaxaero.plotting import dispersion_ellipse, plot_sweep, plot_trajectory, rank_sensitivities

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def assert_png(path, min_bytes=10_000):
    """A real PNG with something drawn on it: signature, size, and more than a few colours."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, path
    assert len(data) > min_bytes, (path, len(data))
    image = imread(path)
    colours = np.unique(image.reshape(-1, image.shape[-1]), axis=0)
    assert len(colours) > 10, (path, len(colours))


def wrap_half_turn(angle):
    """An ellipse's axis is a line: angles are equal modulo π."""
    return (angle + math.pi / 2) % math.pi - math.pi / 2


# ---------------------------------------------------------------------------------------------
# dispersion_ellipse


@pytest.mark.parametrize("confidence", [0.5, 0.95])
def test_dispersion_ellipse_of_a_known_gaussian(confidence):
    """Axes σ₁ = 3, σ₂ = 1 rotated by 0.5 rad, 20 000 samples.

    Analytic: semi-axes σᵢ √(−2 ln(1−p)), angle 0.5 rad. Sampling errors at n = 20 000:
    the relative error of a sample std is 1/√(2n) = 0.5 %, of the major-axis angle
    σ₁σ₂/((σ₁²−σ₂²)√n) = 2.7e-3 rad, of the mean σ/√n ≤ 0.02; tolerances 2 % (4σ),
    0.015 rad (5σ) and 0.1 (5σ). The fraction of a fresh sample inside the ellipse must be
    p within 4 binomial standard deviations √(p(1−p)/n) ≤ 3.5e-3 (plus the ellipse's own
    fitting error, smaller): 0.015.
    """
    rng = np.random.default_rng(0)
    n = 20_000
    sigma, angle, mean = np.array([3.0, 1.0]), 0.5, np.array([100.0, -50.0])
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    cov = rotation @ np.diag(sigma**2) @ rotation.T
    points = rng.multivariate_normal(mean, cov, size=n)
    center, semi_axes, fitted_angle = dispersion_ellipse(points, confidence)

    radius = math.sqrt(-2.0 * math.log(1.0 - confidence))
    from scipy.stats import chi2  # the closed form is the chi-square (2 dof) quantile

    np.testing.assert_allclose(radius**2, chi2.ppf(confidence, 2), rtol=1e-12)
    np.testing.assert_allclose(center, mean, atol=0.1)
    np.testing.assert_allclose(semi_axes, radius * sigma, rtol=0.02)
    assert abs(wrap_half_turn(fitted_angle - angle)) < 0.015
    assert -math.pi / 2 < fitted_angle <= math.pi / 2

    fresh = rng.multivariate_normal(mean, cov, size=n) - center
    c, s = math.cos(fitted_angle), math.sin(fitted_angle)
    u = (c * fresh[:, 0] + s * fresh[:, 1]) / semi_axes[0]
    v = (-s * fresh[:, 0] + c * fresh[:, 1]) / semi_axes[1]
    np.testing.assert_allclose(np.mean(u**2 + v**2 <= 1.0), confidence, atol=0.015)


def test_dispersion_ellipse_angle_convention():
    """Points on the line y = −x: major axis at −45°, minor axis ~0 (exact up to round-off)."""
    t = np.linspace(-1.0, 1.0, 11)
    _, semi_axes, angle = dispersion_ellipse(np.stack([t, -t], axis=1), 0.95)
    np.testing.assert_allclose(angle, -math.pi / 4, atol=1e-12)
    assert semi_axes[1] < 1e-7 * semi_axes[0]


def test_dispersion_ellipse_rejects_bad_input():
    points = np.random.default_rng(1).normal(size=(10, 2))
    with pytest.raises(ValueError, match="strictly between 0 and 1"):
        dispersion_ellipse(points, 1.0)
    with pytest.raises(ValueError, match="at least 3 points"):
        dispersion_ellipse(points[:2], 0.9)
    with pytest.raises(ValueError, match=r"shape \(n, 2\)"):
        dispersion_ellipse(points[:, :1], 0.9)
    with pytest.raises(ValueError, match="NaN or inf"):
        dispersion_ellipse(np.vstack([points, [np.inf, 0.0]]), 0.9)


# ---------------------------------------------------------------------------------------------
# A synthetic sweep dataset with jaxaero.sweep's schema


PARAMETERS = ["wind_speed", "gust_amplitude", "shear", "direction"]
OUTCOMES = ["final_north", "final_east", "final_down", "max_load_factor"]
SCALE = np.array([2.0, 0.5, 10.0, 0.0])  # direction is fixed


def synthetic_sweep(n=64, t=21, *, paths=True, sensitivity=True, outcomes=OUTCOMES, seed=0):
    """Samples 0 and 5 fail (result 2 and 4): their outcomes and paths are inf after the failure.

    Sensitivities |d outcome / d parameter| are constant over the successful samples (sign
    alternating, so that the absolute value matters) and huge for the failed ones (which must
    not count). For final_north: |S| = (1, 3, 0.2, 7) per unit, times σ = (2, 0.5, 10, 0):
    effects (2, 1.5, 2, 0) → shear = wind_speed = 2 (ties by name), gust 1.5, direction
    fixed (left out). The unscaled |S| would rank them direction, gust, wind_speed, shear.
    """
    rng = np.random.default_rng(seed)
    result = np.zeros(n, dtype=np.int64)
    result[[0, 5]] = [2, 4]
    success = (result == 0).astype(np.int8)
    data = {}
    for name, scale in zip(PARAMETERS, SCALE, strict=True):
        data[name] = ("sample", 5.0 + scale * rng.standard_normal(n))
    cov = [[400.0, 150.0], [150.0, 100.0]]
    north_east = rng.multivariate_normal([2000.0, 300.0], cov, size=n)
    scalars = {
        "final_north": north_east[:, 0],
        "final_east": north_east[:, 1],
        "final_down": -500.0 + 5.0 * rng.standard_normal(n),
        "max_load_factor": 3.0 + 0.2 * rng.standard_normal(n),
    }
    for name in outcomes:
        values = scalars[name].copy()
        values[~success.astype(bool)] = np.inf
        data[name] = ("sample", values)
    data["result"] = ("sample", result)
    data["success"] = ("sample", success)
    coords = {"sample": np.arange(n), "parameter": PARAMETERS, "outcome": list(outcomes)}
    if paths:
        time = np.linspace(0.0, 20.0, t)
        coords["time"] = time
        speed = 90.0 + rng.standard_normal((n, 1))
        heading = 0.1 * rng.standard_normal((n, 1))
        north = speed * time * np.cos(heading)
        east = speed * time * np.sin(heading)
        down = -1000.0 + 25.0 * time + 0.0 * heading
        for sample in np.flatnonzero(~success.astype(bool)):
            north[sample, t // 2 :] = np.inf
            east[sample, t // 2 :] = np.inf
            down[sample, t // 2 :] = np.inf
        data["path_north"] = (("sample", "time"), north)
        data["path_east"] = (("sample", "time"), east)
        data["path_down"] = (("sample", "time"), down)
    if sensitivity:
        base = np.ones((len(outcomes), len(PARAMETERS)))
        base[0] = [1.0, 3.0, 0.2, 7.0]
        base[1] = [0.5, 1.0, 0.01, 1.0]  # final_east: effects (1, 0.5, 0.1): wind, gust, shear
        signs = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)[:, None, None]
        sens = signs * base[None]
        sens[~success.astype(bool)] = 1e9
        data["sensitivity"] = (("sample", "outcome", "parameter"), sens)
        data["parameter_scale"] = ("parameter", SCALE)
    attrs = {"parameters": json.dumps(PARAMETERS), "outcomes": json.dumps(list(outcomes))}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def test_rank_sensitivities_scales_by_std_and_ignores_failures():
    """Exact arithmetic on the constructed dataset (rtol 1e-12: sums of equal numbers)."""
    ranking = rank_sensitivities(synthetic_sweep())
    assert list(ranking) == OUTCOMES
    north = ranking["final_north"]
    assert [p for p, _ in north] == ["shear", "wind_speed", "gust_amplitude"]
    np.testing.assert_allclose([v for _, v in north], [2.0, 2.0, 1.5], rtol=1e-12)
    east = ranking["final_east"]
    assert [p for p, _ in east] == ["wind_speed", "gust_amplitude", "shear"]
    np.testing.assert_allclose([v for _, v in east], [1.0, 0.5, 0.1], rtol=1e-12)
    # σ = (2, 0.5, 10) with |S| = 1: shear, wind_speed, gust_amplitude.
    assert [p for p, _ in ranking["final_down"]] == ["shear", "wind_speed", "gust_amplitude"]


def test_rank_sensitivities_needs_sensitivities():
    with pytest.raises(ValueError, match="no 'sensitivity'"):
        rank_sensitivities(synthetic_sweep(sensitivity=False))
    with pytest.raises(ValueError, match="xarray.Dataset"):
        rank_sensitivities({"sensitivity": 1})


# ---------------------------------------------------------------------------------------------
# plot_sweep


def test_plot_sweep_writes_the_four_plots(tmp_path):
    ds = synthetic_sweep()
    paths = plot_sweep(ds, tmp_path / "plots", prefix="run")
    names = ["trajectories", "footprint", "histograms", "sensitivity"]
    assert paths == [tmp_path / "plots" / f"run_{n}.png" for n in names]
    for path in paths:
        assert_png(path)
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == sorted(p.name for p in paths)


def test_plot_sweep_skips_absent_data(tmp_path):
    ds = synthetic_sweep(paths=False, sensitivity=False, outcomes=["final_down", "max_load_factor"])
    paths = plot_sweep(ds, tmp_path)
    assert paths == [tmp_path / "sweep_histograms.png"]
    assert_png(paths[0])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep_histograms.png"]
    # footprint=None skips the footprint even when the outcomes exist.
    paths = plot_sweep(synthetic_sweep(paths=False), tmp_path / "b", footprint=None)
    assert [p.name for p in paths] == ["sweep_histograms.png", "sweep_sensitivity.png"]


def test_plot_sweep_with_every_sample_failed_draws_only_the_paths(tmp_path):
    ds = synthetic_sweep(sensitivity=False)
    ds["success"][:] = 0
    ds["result"][:] = 2
    paths = plot_sweep(ds, tmp_path)
    assert [p.name for p in paths] == ["sweep_trajectories.png"]
    assert_png(paths[0])


def test_plot_sweep_refuses_to_overwrite(tmp_path):
    ds = synthetic_sweep(paths=False, sensitivity=False)
    existing = tmp_path / "sweep_histograms.png"
    existing.write_bytes(b"keep me")
    with pytest.raises(FileExistsError, match=r"sweep_histograms\.png.*overwrite=True"):
        plot_sweep(ds, tmp_path)
    assert existing.read_bytes() == b"keep me"
    assert not (tmp_path / "sweep_footprint.png").exists()  # nothing written on refusal
    paths = plot_sweep(ds, tmp_path, overwrite=True)
    assert [p.name for p in paths] == ["sweep_footprint.png", "sweep_histograms.png"]
    assert_png(existing)


def test_plot_sweep_rejects_bad_options(tmp_path):
    ds = synthetic_sweep(paths=False, sensitivity=False)
    with pytest.raises(ValueError, match="confidence"):
        plot_sweep(ds, tmp_path, confidence=0.0)
    with pytest.raises(ValueError, match="two outcome names"):
        plot_sweep(ds, tmp_path, footprint="final_north")
    with pytest.raises(ValueError, match="neither 'success' nor 'result'"):
        plot_sweep(ds.drop_vars(["success", "result"]), tmp_path)
    assert list(tmp_path.iterdir()) == []


NO_GLOBAL_STATE = """
import sys
sys.path.insert(0, {tests!r})
import jaxaero.plotting
assert "matplotlib" not in sys.modules, "importing jaxaero.plotting loaded matplotlib"
from test_plotting import synthetic_sweep
paths = jaxaero.plotting.plot_sweep(synthetic_sweep(), {out!r})
assert len(paths) == 4
assert "matplotlib.pyplot" not in sys.modules, "plot_sweep imported pyplot"
print("ok")
"""


def test_plotting_leaves_matplotlib_global_state_alone(tmp_path):
    """In a fresh interpreter: no matplotlib at import, no pyplot (global figures, backend)."""
    code = NO_GLOBAL_STATE.format(tests=str(Path(__file__).parent), out=str(tmp_path))
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


# ---------------------------------------------------------------------------------------------
# plot_trajectory


@pytest.fixture(scope="module")
def flight():
    model = ja.PointMassQuaternion(ja.aircraft.aerobatic())
    y0 = model.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=90.0)
    controls = ja.controls.ConstantInputs(
        ja.PointMassInputs(alpha=0.1, roll_rate=0.5, throttle=1.0)
    )
    return ja.simulate(model, y0, t1=2.0, ts=jnp.linspace(0.0, 2.0, 41), controls=controls)


@pytest.fixture(scope="module")
def flight_png(flight, tmp_path_factory):
    out = tmp_path_factory.mktemp("flight") / "flight.png"
    assert plot_trajectory(flight, out, title="2 s roll") == [out]
    return out


@pytest.mark.slow
def test_plot_trajectory_of_a_real_flight(flight, flight_png):
    assert flight.success and np.ptp(np.asarray(flight.bank)) > 0.5  # it does roll
    assert_png(flight_png)
    with pytest.raises(FileExistsError, match="overwrite=True"):
        plot_trajectory(flight, flight_png)
    with pytest.raises(ValueError, match=r"ending in \.png"):
        plot_trajectory(flight, flight_png.with_suffix(".pdf"))
    with pytest.raises(ValueError, match="jaxaero.Trajectory"):
        plot_trajectory(flight.position_n, flight_png, overwrite=True)


@pytest.mark.slow
def test_plot_trajectory_batch_and_six_dof_panels(flight, flight_png, tmp_path):
    """A batch of two (the second failed half-way: inf samples) and 6-DoF fields filled in."""
    n = flight.ts.shape[0]
    rates = jnp.stack([jnp.full(n, 0.1), jnp.zeros(n), jnp.linspace(0.0, 0.2, n)], axis=1)
    outputs = dataclasses.replace(flight.outputs, body_rates=rates, euler=0.5 * rates)
    six_dof_like = dataclasses.replace(flight, outputs=outputs)
    failed = dataclasses.replace(
        six_dof_like,
        outputs=dataclasses.replace(
            outputs,
            airspeed=flight.airspeed.at[n // 2 :].set(jnp.inf),
            position_n=flight.position_n.at[n // 2 :].set(jnp.inf),
        ),
        result=diffrax.RESULTS.max_steps_reached,
    )
    batch = jax.tree.map(lambda *xs: jnp.stack(xs), six_dof_like, failed)
    paths = plot_trajectory(batch, tmp_path / "batch.png")
    assert [p.name for p in paths] == ["batch_0.png", "batch_1.png"]
    for path in paths:
        assert_png(path)
    # Two more panels (body rates, Euler angles) make a taller figure.
    assert imread(paths[0]).shape[0] > imread(flight_png).shape[0]
