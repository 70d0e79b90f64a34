"""Units and names in sweep results and plots: the file, the summary, circular inputs, plots.

One tiny sweep (8 flights of 2 s, chunks of 4, sensitivities, paths) is shared by every test
here; its default outcomes plus one user outcome with units (``climb``) and one without
(``mystery``). Unit strings are checked against pint with the UDUNITS reading of
cf_xarray's registry (``"m s-1"`` is ``m s**-1``): those tests skip where pint is not
installed.
"""

import functools
import math
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr

import jaxaero as ja
from jaxaero import sampling as s
from jaxaero._sweep._outcomes import DEFAULT_OUTCOMES, component_names, resolve_outcomes
from jaxaero._sweep._result import cartesian_sensitivities, rank_sensitivities
from jaxaero.plotting._plotting import sweep_figures, trajectory_figure

T1 = 2.0
TIGHT = dict(rtol=1e-10, atol=1e-10)
MODEL = ja.PointMassQuaternion(ja.aircraft.aerobatic())
CONTROLS = ja.PointMassInputs(alpha=0.05, throttle=0.6)
WIND = s.WindDistribution(
    steady=s.SteadyWind(speed=s.Uniform(2.0, 6.0), direction_rad=s.Uniform(0.0, 2 * math.pi)),
    shear=s.Shear(s.Normal(0.0, 0.005), 0.0),
    gust=s.Gust(amplitude=s.Normal(2.0, 1.0), length=s.Uniform(50.0, 100.0),
                start=s.Uniform(0.5, 1.5)),
    turbulence=s.Turbulence(sigma=s.Uniform(0.5, 1.5), length_scale=300.0, num_modes=4),
)  # fmt: skip
TS = jnp.linspace(0.0, T1, 11)


def y0(w):
    return MODEL.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=80.0, wind=w)


def climb(tr):
    return tr.altitude[-1] - tr.altitude[0]


def mystery(tr):
    return tr.airspeed[-1]


OUTCOMES = [*DEFAULT_OUTCOMES, ("climb", climb, "m"), ("mystery", mystery)]


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("units") / "sweep.nc"
    return ja.sweep(MODEL, y0, WIND, n=8, t1=T1, key=3, controls=CONTROLS, outcomes=OUTCOMES,
                    ts=TS, chunk_size=4, save_paths=True, sensitivities=True, out=out,
                    devices=jax.devices()[:1], progress=False, **TIGHT)  # fmt: skip


@pytest.fixture(scope="module")
def ds(written):
    with xr.open_dataset(written.path) as opened:
        yield opened.load()


def udunits():
    """pint's registry reading UDUNITS powers, as cf_xarray's ``cf_xarray.units.units`` does."""
    pint = pytest.importorskip("pint")
    powers = re.compile(r"(?<=[A-Za-z])(?![A-Za-z])(?<![0-9\-][eE])(?<![0-9\-])(?=[0-9\-])")
    return pint.UnitRegistry(preprocessors=[functools.partial(powers.sub, "**")])


def _text(values) -> list[str]:
    return [str(v) for v in np.asarray(values).ravel()]


# --------------------------------------------------------------------------------------
# The file


@pytest.mark.slow
def test_every_variable_has_a_long_name_and_numeric_ones_units(ds):
    """Text variables (labels, unit tables) need no units; the two variables whose units
    differ along an axis name, in ``ancillary_variables``, the text variable that holds them."""
    everything = {**ds.coords, **ds.data_vars}
    assert {"sample", "parameter", "outcome", "time", "result", "success"} <= set(everything)
    for name, var in everything.items():
        assert isinstance(var.attrs.get("long_name"), str) and var.attrs["long_name"], name
        if var.dtype.kind in "OUS":
            continue
        if "ancillary_variables" in var.attrs:
            table = ds[var.attrs["ancillary_variables"]]
            assert table.dims == var.dims[-table.ndim :], name
            assert "units" not in var.attrs, name
        else:
            assert isinstance(var.attrs.get("units"), str), name
    for name in ("result", "success"):
        codes = ds[name].attrs["flag_values"]
        assert len(ds[name].attrs["flag_meanings"].split()) == len(codes), name
    assert ds["result"].attrs["flag_meanings"].split()[0] == "successful"


def test_units_are_the_physical_ones(ds):
    """Hand-derived: speeds m s-1, the direction rad, shear s-1, lengths m, times s; the
    sensitivity of a position to a speed is in s, to an angle in m rad-1, of the load
    factor to a speed in s m-1, to a shear gradient (s-1) of a position m s."""
    expected = {
        "wind_speed": "m s-1", "wind_direction": "rad", "wind_down": "m s-1",
        "shear_north": "s-1", "gust_amplitude": "m s-1", "gust_length": "m", "gust_start": "s",
        "turbulence_sigma": "m s-1", "turbulence_length_scale": "m",
        "final_north": "m", "final_east": "m", "final_altitude": "m", "min_altitude": "m",
        "max_load_factor": "1", "climb": "m", "mystery": "",
        "time": "s", "path_north": "m", "path_down": "m", "sample": "1", "num_steps": "1",
    }  # fmt: skip
    for name, units in expected.items():
        assert ds[name].attrs["units"] == units, name
    table = ds["parameter_units"].to_series()
    for p in ds["parameter"].values:
        assert table[p] == ds[p].attrs["units"], p
    sens = ds["sensitivity_units"]
    for (o, p), units in {
        ("final_north", "wind_speed"): "s",
        ("final_north", "wind_direction"): "m rad-1",
        ("max_load_factor", "wind_speed"): "s m-1",
        ("final_altitude", "shear_north"): "m s",
        ("min_altitude", "gust_length"): "1",
        ("mystery", "wind_speed"): "",
    }.items():
        assert sens.sel(outcome=o, parameter=p).item() == units, (o, p)


def test_units_parse_with_pint_and_sensitivity_units_are_exact(ds):
    """Every unit string parses; each sensitivity's unit equals, in pint's own algebra,
    the outcome's unit over the parameter's (radians kept apart from dimensionless)."""
    ureg = udunits()
    for var in {**ds.coords, **ds.data_vars}.values():
        if "units" in var.attrs and var.attrs["units"] != "":
            ureg.Unit(var.attrs["units"])
    for p, units in zip(ds["parameter"].values, _text(ds["parameter_units"]), strict=True):
        assert ureg.Unit(units) == ureg.Unit(ds[p].attrs["units"]), p
    unknown = 0
    for o in ds["outcome"].values:
        for p in ds["parameter"].values:
            units = ds["sensitivity_units"].sel(outcome=o, parameter=p).item()
            if ds[o].attrs["units"] == "":
                assert units == "", (o, p)
                unknown += 1
                continue
            quotient = ureg.Unit(ds[o].attrs["units"]) / ureg.Unit(ds[p].attrs["units"])
            assert ureg.Unit(units) == quotient, (o, p, units)
    assert unknown == len(ds["parameter"])  # the one outcome without units


def test_unknown_and_given_units_of_user_outcomes(ds):
    assert ds["climb"].attrs == {"long_name": "climb", "units": "m"}
    assert ds["mystery"].attrs["units"] == "" and "unknown" in ds["mystery"].attrs["comment"]
    (resolved,) = resolve_outcomes([("miss", ja.gate_miss(1.0, 0.0, 0.0, -1000.0))])
    assert resolved.units == "m" and "gate" in resolved.long_name
    ((_, _, units, long_name),) = resolve_outcomes({"v": (mystery, "m  s-1", "final speed")})
    assert (units, long_name) == ("m s-1", "final speed")
    with pytest.raises(ValueError, match=r"outcome 'v'.*'m s-1' \(not 'm/s'\)"):
        resolve_outcomes([("v", mystery, "m/s")])


def test_default_outcomes_report_altitude_and_old_names_still_work(ds):
    """The defaults end with final altitude (= −down on this flat Earth, from the saved
    path), not final down; ``final_position`` still gives north, east, down."""
    names = component_names(resolve_outcomes(None), [1] * len(DEFAULT_OUTCOMES), [])
    assert names == ["final_north", "final_east", "final_altitude", "min_altitude",
                     "max_load_factor"]  # fmt: skip
    np.testing.assert_allclose(ds["final_altitude"], -ds["path_down"][:, -1], rtol=1e-12)
    np.testing.assert_allclose(ds["final_north"], ds["path_north"][:, -1], rtol=1e-12)
    old = component_names(resolve_outcomes(["final_position"]), [3], [])
    assert old == ["final_north", "final_east", "final_down"]


def test_sampled_parameters_carry_units_and_the_polar_pair():
    assert WIND.units()["gust_start"] == "s" and WIND.units()["shear_north"] == "s-1"
    (pair,) = WIND.polar()
    assert (pair.magnitude, pair.direction, pair.components, pair.sign) == (
        "wind_speed", "wind_direction", ("wind_north", "wind_east"), -1.0,
    )  # fmt: skip
    own = s.Sampled(lambda a, b: a, units={"a": "m2 s-1"}, long_names={"a": "circulation"},
                    a=1.0, b=s.Normal(0.0, 1.0))  # fmt: skip
    assert own.units() == {"a": "m2 s-1", "b": ""}
    assert own.long_names() == {"a": "circulation", "b": "b"}
    with pytest.raises(ValueError, match="units 'km/h'"):
        s.Sampled(lambda a: a, units={"a": "km/h"}, a=1.0)
    with pytest.raises(ValueError, match="not parameters"):
        s.Sampled(lambda a: a, units={"z": "m"}, a=1.0)
    with pytest.raises(ValueError, match="units are 'rad'"):
        s.Sampled(lambda r, t: r, units={"t": "degree"}, polar=s.Polar("r", "t"), r=1.0, t=0.0)
    with pytest.raises(ValueError, match="wind_north"):
        s.WindDistribution(steady=s.SteadyWind(1.0, direction_rad=0.0),
                           wind=s.Sampled(dict, north=1.0))  # fmt: skip


# --------------------------------------------------------------------------------------
# The summary


def test_summary_has_a_units_column_matching_the_dataset(written, ds):
    lines = written.summary().splitlines()
    header = next(i for i, line in enumerate(lines) if line.split()[:2] == ["outcome", "units"])
    rows = {}
    for line in lines[header + 1 : header + 1 + len(written.outcomes)]:
        tokens = line.split()
        rows[tokens[0]] = " ".join(tokens[1:-5])  # the last five are the numbers
        np.testing.assert_allclose(float(tokens[-5]), ds[tokens[0]].mean(), atol=1e-3)
    assert list(rows) == written.outcomes
    for name, units in rows.items():
        assert units == (ds[name].attrs["units"] or "?"), name
    ranked = {line.split(":")[0].strip(): line for line in lines if ": wind" in line}
    assert " m," in ranked["final_north"] or ranked["final_north"].endswith(" m")


# --------------------------------------------------------------------------------------
# The circular input


def test_direction_is_ranked_as_wind_components(ds):
    """No linear derivative per radian of the direction is ranked; the steady wind enters as
    its north and east components, scaled by their standard deviation over the samples."""
    ranking = rank_sensitivities(ds)
    for ranked in ranking.values():
        names = [p for p, _ in ranked]
        assert "wind_direction" not in names and "wind_speed" not in names
        assert {"wind_north", "wind_east"} <= set(names)
    north = -ds["wind_speed"].values * np.cos(ds["wind_direction"].values)
    cart = cartesian_sensitivities(ds)
    np.testing.assert_allclose(
        cart["parameter_scale"].sel(parameter="wind_north"), np.std(north, ddof=1), rtol=1e-12
    )
    effect = dict(ranking["final_north"])["wind_north"]
    sens = cart["sensitivity"].sel(outcome="final_north", parameter="wind_north").values
    np.testing.assert_allclose(effect, np.mean(np.abs(sens)) * np.std(north, ddof=1), rtol=1e-12)
    assert cart["sensitivity_units"].sel(outcome="final_north", parameter="wind_north") == "s"


def test_zero_wind_speed_gives_nan_not_a_crash(ds):
    calm = ds.copy(deep=True)
    calm["wind_speed"][0] = 0.0
    cart = cartesian_sensitivities(calm)
    components = cart["sensitivity"].sel(parameter=["wind_north", "wind_east"])
    assert np.isnan(components.isel(sample=0)).all()
    assert np.isfinite(components.isel(sample=slice(1, None))).all()
    ranked = rank_sensitivities(calm)["final_north"]
    assert {p for p, _ in ranked[-2:]} == {"wind_north", "wind_east"}  # NaN ranks last


def _flight(params, controls=CONTROLS):
    """One flight of the sweep's kind (same program: one compilation for every test here)."""
    field = WIND.field(params, WIND.sample_keys(jax.random.PRNGKey(3), 1, 2)[0])
    return ja.simulate(MODEL, y0(field), t1=T1, wind=field, controls=controls, ts=TS, **TIGHT)


def _sample_2():
    return {k: v[0] for k, v in WIND.sample_parameters(jax.random.PRNGKey(3), 1, 2).items()}


@pytest.mark.slow
def test_component_sensitivities_equal_finite_differences(ds):
    """d outcome / d v_N and d v_E of sample 2 by the chain rule vs central differences of
    flights whose steady wind is (v_N ± h, v_E) and (v_N, v_E ± h), speed and direction
    from the inverse map V = |v|, ψ = atan2(−v_E, −v_N). With h = 0.01 m/s the
    truncation error (h² times the third derivative over 6) and the solver's
    (1e-10 · 160 m / 2h ≈ 1e-6 m per m/s) are far below the tolerance, but the flights
    cross the gust's edges (kinks that the AD tangent steps over: test_sweep's
    finite-difference test measured 1e-5 to 4e-4 of the norm); tolerance 1e-3 of the norm.
    """
    params = _sample_2()
    v_n = -params["wind_speed"] * jnp.cos(params["wind_direction"])
    v_e = -params["wind_speed"] * jnp.sin(params["wind_direction"])

    def final(north, east):
        polar = {"wind_speed": jnp.hypot(north, east), "wind_direction": jnp.arctan2(-east, -north)}
        tr = _flight({**params, **polar})
        return np.asarray([tr.position_n[-1, 0], tr.position_n[-1, 1], tr.altitude[-1]])

    cart = cartesian_sensitivities(ds)
    outcomes = ["final_north", "final_east", "final_altitude"]
    h = 1e-2
    for component, (dn, de) in (("wind_north", (h, 0.0)), ("wind_east", (0.0, h))):
        fd = (final(v_n + dn, v_e + de) - final(v_n - dn, v_e - de)) / (2 * h)
        ad = cart["sensitivity"].sel(sample=2, outcome=outcomes, parameter=component).values
        assert np.linalg.norm(ad - fd) <= 1e-3 * np.linalg.norm(fd), (component, ad, fd)
    # A point mass drifts with the air: about T1 metres per m/s of wind along it.
    assert abs(fd[1] - T1) < 0.2 * T1


# --------------------------------------------------------------------------------------
# Plots


def test_sweep_plot_axes_carry_units(ds):
    figures = sweep_figures(ds)
    assert list(figures) == ["trajectories", "footprint", "histograms", "sensitivity"]

    (ax,) = figures["footprint"].axes
    assert ax.get_xlabel() == "final east position (m)"
    assert ax.get_ylabel() == "final north position (m)"
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    (ellipse,) = [t for t in legend if "ellipse" in t]
    assert re.fullmatch(r"95 % confidence ellipse \(semi-axes [0-9.e+]+ m, [0-9.e+]+ m\)", ellipse)

    shown = [a for a in figures["histograms"].axes if a.get_visible()]
    assert [a.get_title() for a in shown] == list(ds["outcome"].values)
    for a in shown:
        units = ds[a.get_title()].attrs["units"]
        assert a.get_xlabel().endswith(f"({units or 'units unknown'})"), a.get_xlabel()
        if units not in ("", "1"):
            assert all(t.get_text().endswith(f" {units}") for t in a.get_legend().get_texts())

    bars = [a for a in figures["sensitivity"].axes if a.get_visible()]
    assert [a.get_title() for a in bars] == list(ds["outcome"].values)
    for a in bars:
        units = ds[a.get_title()].attrs["units"] or "units unknown"
        assert a.get_xlabel().endswith(f"({units})"), a.get_xlabel()
        ticks = {t.get_text() for t in a.get_yticklabels()}
        assert any(t.startswith("wind_north (σ ") and t.endswith(" m s-1)") for t in ticks)


def test_sweep_trajectories_are_to_scale_with_nominal_path_and_start(ds):
    (ax,) = sweep_figures(ds)["trajectories"].axes
    spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    np.testing.assert_allclose(spans, spans[0], rtol=1e-12)
    box = ax.get_box_aspect()
    np.testing.assert_allclose(box, box[0], rtol=1e-12)
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == (
        "east (m)", "north (m)", "altitude (m)",
    )  # fmt: skip
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "start" in labels
    (nominal,) = [line for line in ax.get_lines() if "nominal" in (line.get_label() or "")]
    sample = int(re.search(r"sample (\d+)", nominal.get_label()).group(1))
    paths = np.stack([ds[f"path_{c}"].values for c in ("north", "east", "down")], axis=-1)
    distance = np.sum((paths - np.median(paths, axis=0)) ** 2, axis=(1, 2))
    assert sample == int(np.argmin(distance))
    np.testing.assert_allclose(nominal.get_data_3d()[1], ds["path_north"][sample])


@pytest.fixture(scope="module")
def rolling_flight():
    """Sample 2's wind and a 2 rad/s roll for 2 s: the bank passes ±180° (wraps) once."""
    return _flight(_sample_2(), ja.PointMassInputs(alpha=0.05, roll_rate=2.0, throttle=0.6))


def test_trajectory_figure_unwraps_bank_drops_zero_sideslip_and_is_to_scale(rolling_flight):
    tr = rolling_flight
    bank = np.asarray(tr.bank)
    assert np.max(np.abs(np.diff(bank))) > math.pi  # the raw bank does wrap
    fig = trajectory_figure(tr, title="roll")
    panels = {a.get_ylabel(): a for a in fig.axes if a.name != "3d"}
    assert not any("sideslip" in label for label in panels)  # identically 0 for a point mass
    assert np.all(np.asarray(tr.beta) == 0.0)
    east = [line.get_ydata() for line in panels["wind (m/s)"].get_lines()][1]
    np.testing.assert_allclose(east, np.asarray(tr.wind_o)[:, 1])
    (line,) = panels["bank, unwrapped (deg)"].get_lines()
    shown = line.get_ydata()
    assert np.max(np.abs(np.diff(shown))) < 30.0 and np.max(shown) > 200.0
    np.testing.assert_allclose(np.radians(shown), np.unwrap(bank), rtol=1e-12)
    (ax3d,) = [a for a in fig.axes if a.name == "3d"]
    spans = [np.ptp(lim) for lim in (ax3d.get_xlim(), ax3d.get_ylim(), ax3d.get_zlim())]
    np.testing.assert_allclose(spans, spans[0], rtol=1e-12)
    box = ax3d.get_box_aspect()
    np.testing.assert_allclose(box, box[0], rtol=1e-12)
