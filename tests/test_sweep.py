"""Monte Carlo sweeps: chunking, storage, resume, refusal, failures, statistics, sensitivities.

The multi-device and multi-process runs are in ``test_sweep_processes.py``. The sweep
here (``sweep_case.case()``) is small: 12 samples of a 4 s flight, chunks of 4.
"""

import errno
import json

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr
from sweep_case import case

import jaxaero as ja
from jaxaero import sampling as s
from jaxaero._sweep._store import Store


@pytest.fixture(scope="module")
def sweep_case():
    return case()


@pytest.fixture(scope="module")
def one_shot(sweep_case):
    model, y0, wind, kw = sweep_case
    return ja.sweep(model, y0, wind, **{**kw, "chunk_size": kw["n"]})


@pytest.fixture(scope="module")
def written(sweep_case, tmp_path_factory):
    model, y0, wind, kw = sweep_case
    out = tmp_path_factory.mktemp("sweep") / "result.nc"
    return ja.sweep(model, y0, wind, out=out, **kw)


def _data_equal(a: xr.Dataset, b: xr.Dataset):
    assert set(a.data_vars) == set(b.data_vars)
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    for name in a.coords:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


@pytest.mark.slow
def test_file_layout(written, sweep_case):
    """The result file opens with xarray, with everything the issue names along `sample`."""
    _, _, wind, kw = sweep_case
    with xr.open_dataset(written.path) as ds:
        assert ds.sizes["sample"] == kw["n"]
        np.testing.assert_array_equal(ds["sample"].values, np.arange(kw["n"]))
        for name in [*wind.names, "final_north", "final_east", "final_down", "min_altitude"]:
            assert ds[name].dims == ("sample",)
        assert ds["result"].dims == ("sample",)
        assert ds["path_north"].dims == ("sample", "time")
        assert ds.attrs["seed"] == 7
        assert json.loads(ds.attrs["parameters"]) == list(wind.names)
        assert json.loads(ds.attrs["manifest"])["n"] == kw["n"]
    assert not written.path.with_name("result.nc.partial").exists()


def test_parameters_are_the_distribution_samples(written, sweep_case):
    """Stored parameters are those `sample_parameters` draws for the key (reproducible).

    The sweep draws them inside its compiled chunk, this test eagerly: XLA's fusion may
    change the last bit of the transforms (rtol 1e-15)."""
    _, _, wind, kw = sweep_case
    params = wind.sample_parameters(jax.random.PRNGKey(kw["key"]), kw["n"])
    for name in wind.names:
        np.testing.assert_allclose(
            written.dataset[name].values, np.asarray(params[name]), rtol=1e-15, atol=1e-300
        )


@pytest.mark.slow
def test_chunked_equals_one_shot(written, one_shot):
    """Chunks of 4 vs one chunk of 12: each sample depends only on (key, index).

    Under vmap each element integrates with its own step sizes, so the chunking cannot
    change a flight; the comparison is exact up to the last bits of the batched
    arithmetic (rtol 1e-12).
    """
    a, b = written.dataset, one_shot.dataset
    for name in a.data_vars:
        if a[name].dtype.kind in "OUS":  # text (units): equal
            np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
        else:
            np.testing.assert_allclose(a[name].values, b[name].values, rtol=1e-12, err_msg=name)


@pytest.mark.slow
def test_outcomes_match_a_direct_simulation(written, sweep_case):
    """Sample 5 flown by hand with `simulate` through `wind.field` gives the stored outcomes."""
    model, y0, wind, kw = sweep_case
    key = jax.random.PRNGKey(kw["key"])
    i = 5
    params = {k: v[0] for k, v in wind.sample_parameters(key, 1, i).items()}
    field = wind.field(params, wind.sample_keys(key, 1, i)[0])
    tr = ja.simulate(model, y0(field), t1=kw["t1"], wind=field, controls=kw["controls"],
                     ts=kw["ts"])  # fmt: skip
    ds = written.dataset
    np.testing.assert_allclose(
        [ds["final_north"][i], ds["final_east"][i], ds["final_down"][i]],
        tr.position_n[-1],
        rtol=1e-10,
    )
    np.testing.assert_allclose(ds["max_load_factor"][i], jnp.max(tr.load_factor), rtol=1e-10)
    np.testing.assert_allclose(ds["path_north"][i], tr.position_n[:, 0], rtol=1e-10)


def test_statistics(written):
    """Mean, covariance, percentiles, ellipse against numpy on the stored outcomes."""
    r = written
    m = np.stack([r.dataset[k].values for k in r.outcomes], axis=-1)
    assert r.success.all()
    np.testing.assert_allclose(list(r.mean().values()), m.mean(axis=0))
    np.testing.assert_allclose(r.covariance(), np.cov(m, rowvar=False))
    np.testing.assert_allclose(r.percentiles([50])["min_altitude"], np.median(m[:, 3]))
    center, semi, angle = r.dispersion_ellipse("final_north", "final_east", 0.95)
    pts = m[:, :2]
    np.testing.assert_allclose(center, pts.mean(axis=0))
    cov = np.cov(pts, rowvar=False)
    # The ellipse boundary point along the major axis has Mahalanobis radius² = χ²₂(0.95).
    p = semi[0] * np.array([np.cos(angle), np.sin(angle)])
    np.testing.assert_allclose(p @ np.linalg.solve(cov, p), 5.991464547, rtol=1e-9)
    text = r.summary()
    assert "12 flights, 12 succeeded, 0 failed" in text and "min_altitude" in text


def test_refuses_to_overwrite(written, sweep_case):
    model, y0, wind, kw = sweep_case
    before = written.path.read_bytes()
    with pytest.raises(FileExistsError, match="overwrite"):
        ja.sweep(model, y0, wind, out=written.path, **kw)
    assert written.path.read_bytes() == before


def test_resume_of_a_complete_file_checks_settings(written, sweep_case):
    model, y0, wind, kw = sweep_case
    again = ja.sweep(model, y0, wind, out=written.path, resume=True, **kw)
    assert again.dataset.sizes["sample"] == kw["n"]
    with pytest.raises(ValueError, match="different settings"):
        ja.sweep(model, y0, wind, out=written.path, resume=True, **{**kw, "key": 8})


def test_disk_full_keeps_finished_chunks(sweep_case, written, tmp_path, monkeypatch):
    """A write that fails with ENOSPC: earlier chunks stay readable; resume completes the run."""
    model, y0, wind, kw = sweep_case
    out = tmp_path / "full.nc"
    real = Store.write_chunk

    def failing(self, index, ds):
        if index == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(self, index, ds)

    monkeypatch.setattr(Store, "write_chunk", failing)
    with pytest.raises(RuntimeError, match="disk is full.*2 of 3 chunks"):
        ja.sweep(model, y0, wind, out=out, **kw)
    assert not out.exists()
    partial = tmp_path / "full.nc.partial"
    chunks = sorted(partial.glob("chunk_*.nc"))
    assert [c.name for c in chunks] == ["chunk_000000.nc", "chunk_000001.nc"]
    assert not list(partial.glob("*.tmp"))
    for c in chunks:
        assert xr.load_dataset(c).sizes["sample"] == 4
    with pytest.raises(FileExistsError, match="resume"):
        ja.sweep(model, y0, wind, out=out, **kw)
    monkeypatch.setattr(Store, "write_chunk", real)
    resumed = ja.sweep(model, y0, wind, out=out, resume=True, **kw)
    _data_equal(resumed.dataset, written.dataset)


@pytest.mark.slow
def test_failed_flights_are_reported_per_element(sweep_case):
    """A step budget that only calm flights meet: the rough ones fail, flagged and NaN."""
    model, y0, _, kw = sweep_case
    wind = s.WindDistribution(
        turbulence=s.Turbulence(sigma=s.Uniform(0.01, 4.0), length_scale=s.Fixed(100.0),
                                num_modes=4),
    )  # fmt: skip
    r = ja.sweep(model, y0, wind, **{**kw, "max_steps": 12, "save_paths": False})
    ok = r.success
    assert 0 < ok.sum() < len(ok), "the step budget should split the batch"
    codes = r.dataset["result"].values
    assert set(codes[~ok]) == {1}  # diffrax max_steps_reached
    assert r.failures() == {"max_steps_reached": int((~ok).sum())}
    assert np.isnan(r.dataset["final_north"].values[~ok]).all()
    assert np.isfinite(r.dataset["final_north"].values[ok]).all()
    assert f"failed with max_steps_reached: {(~ok).sum()}" in r.summary()
    np.testing.assert_array_equal(r.failed_samples(), np.flatnonzero(~ok))


@pytest.mark.slow
def test_sensitivities_equal_finite_differences(sweep_case):
    """Forward-mode Jacobian through the solver vs finite differences on a direct simulation.

    With solver tolerances 1e-11 the differences carry a solver error of about
    rtol·|x|/h ≈ 1e-11 · 300 m / h, so h cannot be small; h = 1e-2 of each parameter's
    scale with the fourth-order five-point stencil keeps both that error (≈ 1e-6 per
    unit) and the O(h⁴) truncation small. The 1−cos gust is only C¹ in position, so the
    vector field (which holds the wind gradient) has kinks at the gust edges that the
    step-size controller does not see: the AD tangent of a step across one is off by
    O(step × jump). Measured: 1.5e-9 relative for a flight inside a gust (no edge
    crossed), 1e-5 to 4e-4 of the sensitivity's norm here (edges crossed); the test
    allows 1e-3 of the norm, ample for ranking parameters.
    """
    model, y0, wind, kw = sweep_case
    tight = dict(rtol=1e-11, atol=1e-11)
    kw = {**kw, "n": 2, "chunk_size": 2, "sensitivities": True, "save_paths": False, **tight}
    r = ja.sweep(model, y0, wind, **kw)
    sens = r.dataset["sensitivity"].values  # sample, outcome, parameter
    assert sens.shape == (2, len(r.outcomes), len(wind.names))
    key = jax.random.PRNGKey(kw["key"])
    params = {k: v[1] for k, v in wind.sample_parameters(key, 2).items()}
    field_key = wind.sample_keys(key, 2)[1]

    def final(p):
        field = wind.field(p, field_key)
        tr = ja.simulate(model, y0(field), t1=kw["t1"], wind=field, controls=kw["controls"],
                         ts=kw["ts"], **tight)  # fmt: skip
        return np.asarray(tr.position_n[-1])

    scales = wind.scales()
    for name in ["wind_speed", "gust_amplitude", "turbulence_sigma"]:
        h = 1e-2 * scales[name]
        f = {k: final({**params, name: params[name] + k * h}) for k in (-2, -1, 1, 2)}
        fd = (f[-2] - 8 * f[-1] + 8 * f[1] - f[2]) / (12 * h)
        col = wind.names.index(name)
        error = np.linalg.norm(sens[1, :3, col] - fd)
        assert error <= 1e-3 * np.linalg.norm(fd), (name, sens[1, :3, col], fd)
    ranking = r.sensitivity_ranking()
    assert set(ranking) == set(r.outcomes)
    values = [v for _, v in ranking["final_north"]]
    assert values == sorted(values, reverse=True)


def test_bad_input(sweep_case, tmp_path):
    model, y0, wind, kw = sweep_case
    with pytest.raises(ValueError, match="integer ≥ 1"):
        ja.sweep(model, y0, wind, **{**kw, "n": 0})
    with pytest.raises(ValueError, match="chunk_size"):
        ja.sweep(model, y0, wind, **{**kw, "chunk_size": -3})
    with pytest.raises(ValueError, match="unknown outcome 'final_posn'"):
        ja.sweep(model, y0, wind, **{**kw, "outcomes": ["final_posn"]})
    with pytest.raises(ValueError, match="WindDistribution"):
        ja.sweep(model, y0, ja.wind.Constant((1.0, 0.0, 0.0)), **kw)
    with pytest.raises(ValueError, match="not both"):
        ja.sweep(model, y0, wind, out=tmp_path / "x.nc", overwrite=True, resume=True, **kw)
    with pytest.raises(ValueError, match="std"):
        s.Normal(0.0, -1.0)


def test_overwrite_replaces_only_when_the_new_result_is_complete(written, sweep_case, tmp_path):
    """overwrite=True: the old file stays until the new sweep's file replaces it."""
    import shutil

    model, y0, wind, kw = sweep_case
    out = tmp_path / "old.nc"
    shutil.copy(written.path, out)

    def interrupt(chunk, done, n):
        assert out.exists()  # the old result is still there while the new one runs
        if chunk == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ja.sweep(model, y0, wind, out=out, overwrite=True, callback=interrupt,
                 **{**kw, "key": 8})  # fmt: skip
    assert xr.load_dataset(out).attrs["seed"] == 7
    new = ja.sweep(model, y0, wind, out=out, overwrite=True, **{**kw, "key": 8})
    assert new.dataset.attrs["seed"] == 8
    assert not np.array_equal(new.dataset["wind_speed"].values, written.dataset["wind_speed"])


# --------------------------------------------------------------------------------------
# simulate's options forwarded by sweep


def _small(kw, n=3):
    return {**kw, "n": n, "chunk_size": n, "save_paths": False}


def _direct(sweep_case, kw, i, **options):
    """Sample ``i`` of the sweep flown by hand with ``simulate`` and ``options``."""
    model, y0, wind, _ = sweep_case
    key = jax.random.PRNGKey(kw["key"])
    params = {k: v[0] for k, v in wind.sample_parameters(key, 1, i).items()}
    field = wind.field(params, wind.sample_keys(key, 1, i)[0])
    return ja.simulate(model, y0(field), t1=kw["t1"], wind=field, controls=kw["controls"],
                       ts=kw["ts"], **options)  # fmt: skip


@pytest.mark.slow
def test_stepsize_controller_is_forwarded(sweep_case):
    """A PID controller with safety 0.8 (the README's advice for the F-16) reaches simulate.

    Per sample, the step count equals that of ``simulate`` with the same controller
    exactly, and the default controller (safety 0.9) takes other step counts. The
    outcomes are not bit-identical: the sweep builds each wind field inside its batched
    program, ``simulate`` here gets it built eagerly, and last-bit differences grow where
    steps straddle the gust's kinks (measured: up to 1.4e-10 relative with this
    controller, 1.9e-11 with the default one); rtol 1e-9.
    """
    model, y0, wind, kw = sweep_case
    kw = _small(kw)
    controller = diffrax.PIDController(rtol=1e-6, atol=1e-6, safety=0.8)
    r = ja.sweep(model, y0, wind, stepsize_controller=controller, **kw)
    default = ja.sweep(model, y0, wind, **kw)
    assert r.success.all()
    for i in range(kw["n"]):
        tr = _direct(sweep_case, kw, i, stepsize_controller=controller)
        assert int(r.dataset["num_steps"][i]) == int(tr.stats["num_steps"])
        ds = r.dataset
        np.testing.assert_allclose(
            [ds["final_north"][i], ds["final_east"][i], ds["final_down"][i]],
            tr.position_n[-1],
            rtol=1e-9,
        )
        np.testing.assert_allclose(ds["min_altitude"][i], jnp.min(tr.altitude), rtol=1e-9)
    steps, default_steps = r.dataset["num_steps"].values, default.dataset["num_steps"].values
    assert not np.array_equal(steps, default_steps), (steps, default_steps)


@pytest.mark.slow
def test_fixed_step_sweep(sweep_case):
    """``ConstantStepSize`` with ``dt0 = 0.05`` s over 4 s: (t1 − t0)/dt0 = 80 steps each."""
    model, y0, wind, kw = sweep_case
    kw = _small(kw)
    r = ja.sweep(model, y0, wind, stepsize_controller=diffrax.ConstantStepSize(), dt0=0.05, **kw)
    assert r.success.all()
    np.testing.assert_array_equal(r.dataset["num_steps"].values, [80] * kw["n"])


@pytest.mark.slow
def test_resume_refuses_other_simulate_options(sweep_case, tmp_path):
    """An interrupted sweep resumed with another controller or dt0 is refused, not mixed."""
    model, y0, wind, kw = sweep_case
    kw = {**_small(kw, n=4), "chunk_size": 2}
    out = tmp_path / "fixed.nc"
    fixed = dict(stepsize_controller=diffrax.ConstantStepSize(), dt0=0.05)

    def interrupt(chunk, done, n):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ja.sweep(model, y0, wind, out=out, callback=interrupt, **fixed, **kw)
    for other in (
        dict(fixed, dt0=0.1),
        dict(stepsize_controller=diffrax.PIDController(rtol=1e-6, atol=1e-6), dt0=0.05),
        dict(fixed, solver=diffrax.Heun()),
    ):
        with pytest.raises(ValueError, match="different settings"):
            ja.sweep(model, y0, wind, out=out, resume=True, **other, **kw)
    resumed = ja.sweep(model, y0, wind, out=out, resume=True, **fixed, **kw)
    np.testing.assert_array_equal(resumed.dataset["num_steps"].values, [80] * kw["n"])


def test_bad_simulate_options(sweep_case):
    model, y0, wind, kw = sweep_case
    kw = _small(kw)
    with pytest.raises(ValueError, match="diffrax.AbstractStepSizeController"):
        ja.sweep(model, y0, wind, stepsize_controller="pid", **kw)
    with pytest.raises(ValueError, match="needs dt0"):
        ja.sweep(model, y0, wind, stepsize_controller=diffrax.ConstantStepSize(), **kw)
    with pytest.raises(ValueError, match="ForwardMode"):
        ja.sweep(model, y0, wind, sensitivities=True,
                 adjoint=diffrax.RecursiveCheckpointAdjoint(), **kw)  # fmt: skip


@pytest.mark.slow
def test_resume_refuses_a_run_begun_in_degrees(sweep_case, tmp_path):
    """A sweep interrupted before wind directions were sampled in radians (its manifest has no
    ``angle_unit``) is not resumed into a radian run: its chunks would mix the two units."""
    model, y0, wind, kw = sweep_case
    kw = {**_small(kw, n=4), "chunk_size": 2}
    out = tmp_path / "old.nc"

    def interrupt(chunk, done, n):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ja.sweep(model, y0, wind, out=out, callback=interrupt, **kw)
    path = out.with_name(out.name + ".partial") / "manifest.json"
    old = json.loads(path.read_text())
    assert old.pop("angle_unit") == "rad"
    path.write_text(json.dumps(old))
    with pytest.raises(ValueError, match=r"different settings \(angle_unit\)"):
        ja.sweep(model, y0, wind, out=out, resume=True, **kw)
