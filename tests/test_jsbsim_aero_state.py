"""``jaxaero.jsbsim``'s aerodynamic-state properties against JSBSim itself, live (pip
``jsbsim``): ``aero/cl-squared`` (JSBSim: last frame's lift coefficient squared; here the
current one) and ``aero/alphadot-rad_sec`` (JSBSim: last frame's α̇; here α̇ of the
equations of motion, ``load``'s default ``alphadot='model'``).

- cl-squared: the linear glider with its drag polar reading ``aero/cl-squared`` instead of
  writing C_L² out. Exact invariants: the model's vector field equals the original
  glider's (C_L² written out) to 1e-12; ``aero/cl-squared`` equals ``(L/(q̄ S))²`` of the
  same evaluation to 1e-12. Against JSBSim along its own flight: our drag on JSBSim's
  state equals JSBSim's drag with its last-frame C_L² replaced by the current one.
- alphadot: the glider with ``C_m_α̇`` in PITCH. The α̇ the moments see is the state
  derivative's α̇ (1e-12: one pass, the forces do not read it); flown 5 s through a pitch
  doublet against JSBSim at 120 and 1 200 Hz. A glider whose LIFT reads α̇ takes two
  passes, with the stated error.
- Shipped aircraft refused before by ``aero/cl-squared`` fly 1 s against JSBSim.
- Bad input: a lift that reads cl-squared is refused with file, element and line.
"""

import re
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero._frames import dcm_b_abar
from jaxaero.jsbsim._functions import Environment

jsbsim = pytest.importorskip("jsbsim")
from jsbsim_flight_case import ic_of  # noqa: E402

FT = 0.3048
LINEAR = Path(__file__).resolve().parent / "jsbsim_linear" / "aircraft" / "linear" / "linear.xml"
IC = {  # off-trim, with rates (as tests/test_jsbsim_import.py)
    "ic/lat-geod-deg": 45.0,
    "ic/long-gc-deg": 10.0,
    "ic/h-sl-ft": 3000.0 / FT,
    "ic/vt-fps": 50.0 / FT,
    "ic/alpha-deg": 3.0,
    "ic/beta-deg": 1.0,
    "ic/theta-deg": 1.0,
    "ic/phi-deg": 10.0,
    "ic/psi-true-deg": 30.0,
    "ic/p-rad_sec": 0.05,
    "ic/q-rad_sec": 0.02,
    "ic/r-rad_sec": -0.01,
}
TIMES = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 5.0])
SURFACES = {  # rad: an elevator doublet, an aileron doublet
    "fcs/elevator-pos-rad": np.array([0.0, 0.0, -0.05, 0.05, 0.0, 0.0]),
    "fcs/right-aileron-pos-rad": np.array([0.0, 0.02, 0.02, -0.02, -0.02, 0.0]),
}
#: The drag polar's C_L², written out in the glider's DRAG (its only <pow>).
POW = re.compile(r"<pow>.*?</pow>", re.S)
CLSQ = "<property>aero/cl-squared</property>"
CM_Q = "            <product>\n              <value>-12.0</value>"
ADOT = (
    "<product><value>{}</value><property>aero/alphadot-rad_sec</property>"
    "<property>aero/ci2vel</property></product>\n"
)


def write_variant(folder: Path, name: str, edit) -> Path:
    """The linear glider with ``edit(text)`` applied, as ``<folder>/aircraft/<name>/``."""
    path = folder / "aircraft" / name / f"{name}.xml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(edit(LINEAR.read_text()))
    return path


def with_cl_squared(text):
    assert len(POW.findall(text)) == 1
    return POW.sub(CLSQ, text)


def with_alphadot(cm_adot, cl_adot=None):
    def edit(text):
        assert text.count(CM_Q) == 1  # PITCH's C_m_q
        text = text.replace(CM_Q, "            " + ADOT.format(cm_adot) + CM_Q, 1)
        if cl_adot is not None:
            lift = "<value>0.1</value>"
            text = text.replace(lift, lift + ADOT.format(cl_adot), 1)
        return text

    return edit


def fly_jsbsim(root, name, rate_hz, t1, signals, sample_hz=10):
    """JSBSim's flight (J2 gravity) with ``SURFACES`` set before each frame to their value
    at its end; ``signals`` sampled at ``sample_hz``."""
    fdm = jsbsim.FGFDMExec(str(root))
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / rate_hz)
    assert fdm.load_model(name)
    fdm["simulation/gravity-model"] = 1

    def surfaces(t):
        for k, v in SURFACES.items():
            fdm[k] = np.interp(t, TIMES, v)
        fdm["fcs/left-aileron-pos-rad"] = -fdm["fcs/right-aileron-pos-rad"]

    for k, v in IC.items():
        fdm[k] = v
    surfaces(0.0)
    assert fdm.run_ic()
    rows, times = [[fdm[n] for n in signals]], [0.0]
    for i in range(1, int(round(t1 * rate_hz)) + 1):
        surfaces(i / rate_hz)
        fdm.run()
        if i % (rate_hz // sample_hz) == 0:
            rows.append([fdm[n] for n in signals])
            times.append(i / rate_hz)
    return np.array(times), np.array(rows)


def controls():
    return ja.controls.Schedule(TIMES, {k: jnp.asarray(v) for k, v in SURFACES.items()})


def sample_states(model, n=4):
    """A few states around the initial condition (with rates, sideslip, surfaces)."""
    y0 = model.initial_state_from_jsbsim(IC)
    out = []
    for k in range(n):
        out.append(
            (
                0.6 * k,
                y0.__class__(
                    y0.position,
                    y0.airspeed * (1 + 0.1 * k),
                    y0.q_o_abar,
                    y0.alpha + 0.02 * k,
                    y0.beta - 0.01 * k,
                    y0.body_rates + jnp.array([0.02, -0.05, 0.01]) * k,
                    y0.engine,
                ),
            )
        )
    return out


# -- aero/cl-squared ------------------------------------------------------------------------


def test_cl_squared_is_this_evaluations_lift_coefficient(tmp_path):
    """Exact: the glider whose drag reads ``aero/cl-squared`` has the vector field of the
    glider with C_L² written out (1e-12 relative: the same numbers, summed in another
    order), and the cl-squared it applied is ``(L/(q̄ S))²`` of the same evaluation."""
    ours = ja.jsbsim.load(write_variant(tmp_path, "clsq", with_cl_squared), earth=ja.WGS84())
    reference = ja.jsbsim.load(LINEAR, earth=ja.WGS84())
    assert "aero/cl-squared" in ours.reads
    wind, u = ja.wind.Calm(), controls()
    for t, y in sample_states(ours):
        a = jax.tree.leaves(ours.vector_field(t, y, wind, u))
        b = jax.tree.leaves(reference.vector_field(t, y, wind, u))
        for x, z in zip(a, b, strict=True):
            np.testing.assert_allclose(x, z, rtol=1e-12, atol=1e-12)
        clsq = ours.outputs(t, y, wind, u).inputs.aero["aero/cl-squared"]
        assert float(clsq) > 0.0
    # (L / q̄S)² of one evaluation, through the Aerodynamics alone.
    aero = ours.aircraft.aero
    props = {n: jnp.asarray(0.01 * i) for i, n in enumerate(sorted(aero.reads))}
    props.update({"aero/alpha-rad": 0.07, "aero/beta-rad": 0.02, "aero/qbar-psf": 31.0})
    props.update(aero.metrics)
    props.pop("aero/cl-squared")
    env = Environment(props, aero.functions)
    force, _ = aero.evaluate(env)
    wind_force = dcm_b_abar(jnp.asarray(0.07), jnp.asarray(0.02)).T @ force
    cl = -wind_force[2] / (31.0 * aero.metrics["metrics/Sw-sqft"])
    assert float(env.values["aero/cl-squared"]) == pytest.approx(float(cl) ** 2, rel=1e-12)


def test_cl_squared_drag_equals_jsbsim_with_the_current_lift(quiet, tmp_path):
    """Along JSBSim's own flight (120 Hz, 4 s, doublets) of the cl-squared glider: our drag
    on JSBSim's state, with cl-squared computed from this evaluation's lift, equals
    JSBSim's drag with its cl-squared (last frame's lift) replaced by the current
    ``(L/(q̄ S))²``: ``D_ours = D_JSBSim + 0.06 q̄ S (C_L² − cl-squared_JSBSim)``, to 1e-10
    of the drag (both are the same float64 operations; measured within 1e-14). The lag
    itself is up to 5 % of C_L² here (0.053 at 120 Hz), so the check is sharp."""
    path = write_variant(tmp_path, "clsq", with_cl_squared)
    aero = ja.jsbsim.aerodynamics(path)
    inputs = sorted(aero.reads - {"aero/cl-squared"})
    extra = ("aero/cl-squared", "forces/fwx-aero-lbs", "forces/fwz-aero-lbs", "aero/qbar-psf")
    _, rows = fly_jsbsim(tmp_path, "clsq", 120, 4.0, (*inputs, *extra), sample_hz=20)
    area = float(aero.metrics["metrics/Sw-sqft"])
    lags = []
    for row in rows[1:]:
        props = dict(zip(inputs, row[: len(inputs)], strict=True))
        clsq_jsb, drag_jsb, lift_jsb, qbar = row[len(inputs) :]
        force, _ = aero(props)  # cl-squared not given: computed
        alpha, beta = props["aero/alpha-rad"], props["aero/beta-rad"]
        wind_force = np.asarray(dcm_b_abar(jnp.asarray(alpha), jnp.asarray(beta)).T @ force)
        drag_ours, lift_ours = -wind_force[0], -wind_force[2]
        assert lift_ours == pytest.approx(lift_jsb, rel=1e-10)
        cl_now = lift_jsb / (qbar * area)
        expected = drag_jsb + 0.06 * qbar * area * (cl_now**2 - clsq_jsb)
        assert drag_ours == pytest.approx(expected, rel=1e-10)
        lags.append(abs(cl_now**2 - clsq_jsb) / cl_now**2)
    assert 1e-3 < max(lags) < 0.1, max(lags)  # measured 0.053


# -- aero/alphadot-rad_sec --------------------------------------------------------------------


def test_alphadot_is_the_state_derivative(tmp_path):
    """PITCH reads α̇ (C_m_α̇ = −12), the forces do not: one pass, and the α̇ the moments
    saw equals the α̇ of the vector field to 1e-12 rad/s at every sample state (and β̇
    too). With α̇ also in LIFT (C_L_α̇ = 2): the fixed point (``JSBSimModel``), exact here
    (the lift is affine in α̇): the moments' α̇ equals the vector field's to 1e-12 of it.
    (A second force pass at the first pass's α̇, as before the fixed point, left it off
    by ``k α̇``, ``k = q̄ S C_L_α̇ (c/2V) / (m V)``, ~1e-3 here; ``k`` is kept below to show
    that this tolerance is far inside that gap.)"""
    model = ja.jsbsim.load(write_variant(tmp_path, "adot", with_alphadot(-12.0)))
    assert model.alphadot == "model" and model.forces_read_rates == (False, False)
    two = ja.jsbsim.load(write_variant(tmp_path, "adot2", with_alphadot(-12.0, 2.0)))
    assert two.forces_read_rates == (True, True)
    wind, u = ja.wind.Calm(), controls()
    for t, y in sample_states(model):
        d = model.vector_field(t, y, wind, u)
        used = model.outputs(t, y, wind, u).inputs.aero
        assert abs(float(used["aero/alphadot-rad_sec"] - d.alpha)) < 1e-12
        assert abs(float(used["aero/betadot-rad_sec"] - d.beta)) < 1e-12
        assert float(used["aero/alphadot-deg_sec"]) == pytest.approx(np.rad2deg(float(d.alpha)))
        d2 = two.vector_field(t, y, wind, u)
        used2 = float(two.outputs(t, y, wind, u).inputs.aero["aero/alphadot-rad_sec"])
        ac = two.aircraft
        v = float(y.airspeed)
        qbar = 0.5 * 1.1 * v**2  # ρ ≤ 1.1 kg/m³ at 3 km: a bound
        k = qbar * float(ac.reference_area) * 2.0 * float(ac.chord) / (2 * v) / (float(ac.mass) * v)
        gap = abs(used2 - float(d2.alpha))
        assert gap <= 1e-12 * abs(float(d2.alpha)) + 1e-15, (gap, k, float(d2.alpha))
        assert 1e-12 < 0.01 * k  # the old gap, k α̇, is far outside the tolerance


@pytest.mark.slow
def test_alphadot_glider_flies_as_jsbsim(quiet, tmp_path):
    """5 s through a pitch doublet, C_m_α̇ = −12 in PITCH: α and q of jaxaero (Tsit5,
    rtol 1e-10) against JSBSim at 120 and 1 200 Hz. JSBSim converges at first order (its
    last-frame α̇ and its integrators), so its 1 200 Hz run is off its dt → 0 limit by
    about ``E = |J120 − J1200|/9``: jaxaero must be within ``0.2 |J120 − J1200|``
    (≈ 2 E) of J1200 (measured 0.11 and 0.105 of it: 5.4e-5 rad, 2.8e-4 rad/s). Flying the
    same file with ``alphadot='zero'`` misses it by more than 10-fold (measured 250-330):
    the term is exercised."""
    path = write_variant(tmp_path, "adot", with_alphadot(-12.0))
    signals = ("position/geod-alt-ft", "aero/alpha-rad", "velocities/q-rad_sec")
    t120, j120 = fly_jsbsim(tmp_path, "adot", 120, 5.0, signals)
    _, j1200 = fly_jsbsim(tmp_path, "adot", 1200, 5.0, signals)
    ic = {k: v for k, v in IC.items() if k != "ic/h-sl-ft"}
    ic["ic/geod-alt-ft"] = j1200[0, 0]
    gaps = {}
    for mode in ("model", "zero"):
        model = ja.jsbsim.load(path, earth=ja.WGS84(), alphadot=mode)
        y0 = model.initial_state_from_jsbsim(ic)
        traj = ja.simulate(model, y0, t1=5.0, ts=t120, controls=controls(), rtol=1e-10, atol=1e-10)
        assert bool(traj.success)
        ours = np.stack([np.asarray(traj.alpha), np.asarray(traj.aero_rates_b)[:, 1]], -1)
        gaps[mode] = np.abs(ours - j1200[:, 1:]).max(0)
    jsb = np.abs(j120[:, 1:] - j1200[:, 1:]).max(0)
    assert np.all(gaps["model"] <= 0.2 * jsb), (gaps, jsb)
    assert np.all(gaps["zero"] > 10 * gaps["model"]), gaps


# -- shipped aircraft -----------------------------------------------------------------------


@pytest.mark.slow
def test_shipped_glider_with_cl_squared_flies_as_jsbsim(quiet):
    """The SGS 2-33 sailplane (refused before: its drag reads ``aero/cl-squared``; it
    reads α̇ too) flies 1 s from JSBSim's initial condition; α, q and the airspeed
    against JSBSim at 120 and 1 200 Hz (WGS84 and J2 gravity in both): within
    ``0.3 |J120 − J1200|`` of J1200, about 3 times JSBSim's own first-order error there
    (measured 0.02, 0.11, 0.11 of it for α, q, V)."""
    name = "sgs233"
    ic = {"ic/h-sl-ft": 5000.0, "ic/vc-kts": 55.0, "ic/alpha-deg": 2.0, "ic/theta-deg": 0.0}
    signals = ("aero/alpha-rad", "velocities/q-rad_sec", "velocities/vt-fps")
    rows = {}
    for rate in (120, 1200):
        fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
        fdm.set_debug_level(0)
        fdm.set_dt(1.0 / rate)
        assert fdm.load_model(name)
        for k, v in ic.items():
            fdm[k] = v
        assert fdm.run_ic()
        altitude = fdm["position/geod-alt-ft"]
        for _ in range(rate):
            fdm.run()
        rows[rate] = np.array([fdm[n] for n in signals])
    model = ja.jsbsim.load(name, earth=ja.WGS84())
    assert "aero/cl-squared" in model.reads
    ic = {k: v for k, v in ic.items() if k != "ic/h-sl-ft"} | {"ic/geod-alt-ft": altitude}
    y0 = model.initial_state_from_jsbsim(ic)
    traj = ja.simulate(model, y0, t1=1.0, rtol=1e-9, atol=1e-9)
    assert bool(traj.success)
    ours = np.array(
        [float(traj.alpha[-1]), float(traj.aero_rates_b[-1, 1]), float(traj.airspeed[-1]) / FT]
    )
    jsb = np.abs(rows[120] - rows[1200])
    assert np.all(np.abs(ours - rows[1200]) <= 0.3 * jsb), (ours, rows, jsb)


# -- bad input ------------------------------------------------------------------------------


def _line_of(path, pattern):
    for i, line in enumerate(Path(path).read_text().splitlines(), 1):
        if re.search(pattern, line):
            return i
    raise AssertionError(pattern)


@pytest.mark.parametrize("through", [False, True])
def test_lift_reading_cl_squared_is_refused(tmp_path, through):
    """A LIFT that reads cl-squared (directly, or through a function of <aerodynamics>) is
    an algebraic loop: refused in one line naming file, element and line of the read."""
    lift = "<value>0.1</value>"
    read = "<property>aero/cl-squared</property>"
    function = (
        f'<function name="aero/cl2-copy"><product><value>1.0</value>{read}</product></function>\n  '
    )

    def edit(text):
        inner = "<property>aero/cl2-copy</property>" if through else read
        text = text.replace(lift, f"<sum>{lift}{inner}</sum>", 1)
        if through:
            text = text.replace('<axis name="LIFT">', function + '<axis name="LIFT">', 1)
        return text

    path = write_variant(tmp_path, "loop", edit)
    with pytest.raises(ValueError) as info:
        ja.jsbsim.load(path)
    message = str(info.value)
    assert "\n" not in message
    assert f"{str(path)!r}, line {_line_of(path, 'aero/cl-squared')}, <property>" in message
    assert "algebraic loop" in message and "LIFT" in message
    assert ("'aero/cl2-copy'" in message) == through


# -- FGAuxiliary's velocities and the pilot's load factors (the f16's FCS reads them) -------

F16 = dict(exclude_systems=("pushback", "hook"))
F16_IC = {"ic/h-sl-ft": 10000.0, "ic/vc-kts": 400.0, "ic/lat-geod-deg": 45.0,
          "ic/long-gc-deg": 10.0, "ic/psi-true-deg": 30.0, "ic/phi-deg": 10.0,
          "ic/theta-deg": 2.0}  # fmt: skip
WIND_NE_FPS = (30.0, -20.0)  # a steady wind: Earth-relative and air-relative differ
AUX = ("velocities/vc-kts", "velocities/vg-fps", "velocities/u-fps", "velocities/v-fps",
       "velocities/w-fps")  # fmt: skip
_LOADS = tuple(f"accelerations/n-pilot-{a}-norm" for a in "xyz")
_FRAME = ("position/geod-alt-ft", "position/lat-geod-rad", "position/long-gc-rad",
          "velocities/vt-fps", "aero/alpha-rad", "aero/beta-rad", "attitude/theta-rad",
          "attitude/phi-rad", "attitude/psi-rad", "velocities/p-rad_sec",
          "velocities/q-rad_sec", "velocities/r-rad_sec", "inertia/mass-slugs",
          *(f"forces/fb{a}-total-lbs" for a in "xyz"),
          *(f"accelerations/{a}idot-rad_sec2" for a in "pqr"),
          *(f"velocities/{a}i-rad_sec" for a in "pqr"), "velocities/mach", "atmosphere/P-psf",
          *AUX, *_LOADS)  # fmt: skip


def fly_f16_jsbsim(frames=240, every=40):
    """JSBSim's f16 at 120 Hz in the wind through sines of the three commands: the
    properties of ``_FRAME`` after every frame, kept every ``every`` (and the one before)."""
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / 120)
    assert fdm.load_model("f16")
    for k, v in F16_IC.items():
        fdm[k] = v
    fdm["propulsion/set-running"] = -1
    fdm["propulsion/fuel_freeze"] = 1
    assert fdm.run_ic()
    fdm["atmosphere/wind-north-fps"], fdm["atmosphere/wind-east-fps"] = WIND_NE_FPS
    out = []
    for i in range(1, frames + 1):
        fdm["fcs/elevator-cmd-norm"] = 0.2 * np.sin(i / 20)
        fdm["fcs/aileron-cmd-norm"] = 0.3 * np.sin(i / 13)
        fdm["fcs/rudder-cmd-norm"] = 0.3 * np.sin(i / 17)
        fdm.run()
        if i % every in (0, every - 1):
            out.append({n: fdm[n] for n in _FRAME})
    return out


def _state_of(model, frame, wind):
    return model.initial_state_from_jsbsim(ic_of(frame), wind=wind)


def test_auxiliary_velocities_equal_jsbsim(quiet):
    """``velocities/vc-kts`` (the compressible pitot formula, FGAuxiliary's), ``vg-fps``
    (horizontal Earth-relative speed) and ``u-fps``, ``v-fps``, ``w-fps`` (Earth-relative
    body axes, FGPropagate's) on JSBSim's own f16 states in a 36 ft/s wind equal JSBSim's
    of the same frame. The pitot formula on JSBSim's own Mach and pressure: 1e-12 relative
    (sub- and supersonic); on this package's air data: 5e-6 relative (its US76 pressure and
    speed of sound at the geodetic height against JSBSim's atmosphere at its height along
    the radius: 2.9e-6 measured). The velocities: 1e-6 ft/s (the state's float round trip
    through Euler angles)."""
    from jaxaero.jsbsim._auxiliary import FPS_TO_KTS, calibrated_airspeed_fps

    model = ja.jsbsim.load("f16", **F16)
    north, east = WIND_NE_FPS
    wind = ja.wind.Constant(jnp.array([north, east, 0.0]) * FT)
    frames = fly_f16_jsbsim()
    for frame in frames:
        vc = calibrated_airspeed_fps(frame["velocities/mach"], frame["atmosphere/P-psf"])
        np.testing.assert_allclose(vc * FPS_TO_KTS, frame["velocities/vc-kts"], rtol=1e-12)
        got = model.flight_properties(_state_of(model, frame, wind), wind)
        np.testing.assert_allclose(got["velocities/vc-kts"], frame["velocities/vc-kts"],
                                   rtol=5e-6)  # fmt: skip
        for k in AUX[1:]:
            np.testing.assert_allclose(got[k], frame[k], rtol=0, atol=1e-6, err_msg=k)
    # The wind matters: Earth-relative u differs from the air-relative one by metres/s.
    assert abs(got["velocities/u-fps"] - got["velocities/u-aero-fps"]) > 10.0


@pytest.mark.parametrize("mach", [0.3, 0.9, 1.5, 2.2])
def test_calibrated_airspeed_equals_jsbsim_above_mach_one(quiet, mach):
    """JSBSim's own ``velocities/vc-kts`` at its trim-free start at 30 000 ft and Mach
    ``mach`` (above 1: Rayleigh's pitot formula and the fixed-point inversion) equals the
    formula on JSBSim's Mach and pressure to 1e-12 relative."""
    from jaxaero.jsbsim._auxiliary import FPS_TO_KTS, calibrated_airspeed_fps

    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    assert fdm.load_model("f16")
    fdm["ic/h-sl-ft"], fdm["ic/mach"] = 30000.0, mach
    assert fdm.run_ic()
    vc = calibrated_airspeed_fps(fdm["velocities/mach"], fdm["atmosphere/P-psf"])
    np.testing.assert_allclose(vc * FPS_TO_KTS, fdm["velocities/vc-kts"], rtol=1e-12)


@pytest.mark.parametrize(
    ("altitude_ft", "vc_kts"), [(0.0, 120.0), (10000.0, 400.0), (30000.0, 500.0), (30000.0, 800.0)]
)
def test_calibrated_airspeed_start_equals_jsbsim(quiet, altitude_ft, vc_kts):
    """``initial_state_from_jsbsim`` with ``ic/vc-kts`` starts at JSBSim's own true airspeed
    for that calibrated one (``FGInitialCondition``: the standard day's sea level, and
    Rayleigh's pitot formula where a Mach number exceeds 1: at 30 000 ft and 800 kt both
    do). Tolerance 5e-6 relative: both invert the same formulas, but the two atmospheres
    (US 1976 in SI here, in English units in JSBSim) differ in the pressure ratio to their
    own sea level's by up to 4.2e-6 (at 30 000 ft; 1.3e-6 at 10 000 ft). Measured: 7e-13 at
    sea level, 5e-7 at 10 000 ft, 1.6e-6 and 2.1e-6 at 30 000 ft; the subsonic formula this
    replaced was 0.76 % off at 30 000 ft and 500 kt (local Mach 1.25)."""
    model = ja.jsbsim.load("f16", **F16)
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    assert fdm.load_model("f16")
    fdm["ic/h-sl-ft"], fdm["ic/vc-kts"] = altitude_ft, vc_kts
    assert fdm.run_ic()
    ic = {"ic/h-sl-ft": altitude_ft, "ic/vc-kts": vc_kts}
    airspeed = float(model.initial_state_from_jsbsim(ic).airspeed)
    np.testing.assert_allclose(airspeed / FT, fdm["velocities/vt-fps"], rtol=5e-6)


def test_pilot_load_factors_equal_jsbsim(quiet):
    """``pilot_load_factors`` (``(F/m + ω̇ × r + ω × (ω × r))/g₀`` at the eyepoint ``r``
    from this package's c.g.) with JSBSim's own forces, mass and ω̇ of one frame and its
    inertial rates of the next equals JSBSim's ``accelerations/n-pilot-*-norm`` of that
    next frame (JSBSim's FGAuxiliary reads the accelerations one frame behind) to 1e-7
    (float noise; the ω̇ × r and ω × (ω × r) terms are about 1e-2 here)."""
    from jaxaero.jsbsim._auxiliary import pilot_load_factors

    model = ja.jsbsim.load("f16", **F16)
    frames = fly_f16_jsbsim()
    for before, frame in zip(frames[::2], frames[1::2], strict=True):
        force = np.array([before[f"forces/fb{a}-total-lbs"] for a in "xyz"])
        omega = np.array([frame[f"velocities/{a}i-rad_sec"] for a in "pqr"])
        omega_dot = np.array([before[f"accelerations/{a}idot-rad_sec2"] for a in "pqr"])
        got = pilot_load_factors(
            jnp.asarray(force / before["inertia/mass-slugs"]), jnp.asarray(omega),
            jnp.asarray(omega_dot), model.eyepoint_ft, 32.174049,
        )  # fmt: skip
        for k in _LOADS:
            np.testing.assert_allclose(got[k], frame[k], rtol=0, atol=1e-7, err_msg=k)


def test_pilot_load_factors_are_this_evaluations():
    """The load factors the f16's FCS sees are this evaluation's: ``inputs.aero``'s
    ``accelerations/n-pilot-*-norm`` equal the formula with the same evaluation's specific
    force (``outputs.specific_force_b``) and the vector field's ω̇ (1e-12)."""
    from jaxaero.jsbsim._auxiliary import pilot_load_factors

    model = ja.jsbsim.load("f16", **F16)
    wind = ja.wind.Constant(jnp.array([10.0, -5.0, 1.0]))
    state = model.initial_state(altitude=3000.0, airspeed=200.0, alpha=0.05, beta=0.02,
                                euler=jnp.array([0.2, 0.05, 0.3]),
                                body_rates=jnp.array([0.1, 0.05, -0.03]))  # fmt: skip

    def controls(t, y):
        return {"fcs/elevator-cmd-norm": -0.1, "fcs/rudder-cmd-norm": 0.1}

    out = model.outputs(0.0, state, wind, controls)
    d = model.vector_field(0.0, state, wind, controls)
    want = pilot_load_factors(
        out.specific_force_b / FT, state.body_rates, d.body_rates, model.eyepoint_ft, 32.174049
    )
    for k in _LOADS:
        np.testing.assert_allclose(out.inputs.aero[k], want[k], rtol=0, atol=1e-12)
    assert abs(out.inputs.aero["accelerations/n-pilot-z-norm"]) > 0.1


def test_forces_reading_pilot_load_factors_are_refused(tmp_path):
    """A moment that reads ``accelerations/n-pilot-z-norm`` with no FCS state between is
    an algebraic loop: refused in one line naming file, element and line."""
    read = "<property>accelerations/n-pilot-z-norm</property>"

    def edit(text):
        assert text.count(CM_Q) == 1
        return text.replace(CM_Q, f"            <product><value>0.01</value>{read}</product>\n"
                            + CM_Q, 1)  # fmt: skip

    path = write_variant(tmp_path, "nz", edit)
    with pytest.raises(ValueError) as info:
        ja.jsbsim.load(path)
    message = str(info.value)
    assert "\n" not in message
    assert f"{str(path)!r}, line {_line_of(path, 'n-pilot-z-norm')}, <property>" in message
    assert "algebraic loop" in message
