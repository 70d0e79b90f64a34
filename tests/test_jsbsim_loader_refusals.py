"""Three things ``ja.jsbsim.load`` refused that JSBSim itself accepts, each against JSBSim's
own reading of the same file (pip ``jsbsim``, live):

- a turboprop file with ``<idlen2>``/``<maxn2>`` (pogo-jsbsim's YT40-A-16): ``FGTurboProp``
  does not read them (``FGTurbine`` does); accepted and ignored;
- a ``<kinematic>`` whose ``<traverse>`` repeats a position (the Concorde's flaps):
  ``FGKinemat::Run`` never moves on the segment of length 0 and never uses its time; the
  kinematic flown 2 s beside JSBSim, up and down through both repeats; decreasing positions
  and a repeated first position above 0 stay refused;
- ``file=`` on ``<metrics>``, ``<mass_balance>`` and ``<aerodynamics>`` (F450, Short_S23):
  read as ``FGModel::Upload`` does, relative to the aircraft's folder; the glider so split
  has the vector field of the glider written in one file, and JSBSim reads the same
  numbers; a missing, malformed or wrong file is refused in one line naming both files.
"""

import re
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero.jsbsim._parse import parse

jsbsim = pytest.importorskip("jsbsim")

SHIPPED = Path(jsbsim.get_default_root_dir())
LINEAR = Path(__file__).resolve().parent / "jsbsim_linear" / "aircraft" / "linear" / "linear.xml"
AERO = "  <aerodynamics>\n"
IC = {"ic/h-sl-ft": 5000.0, "ic/vt-kts": 120.0, "ic/alpha-deg": 2.0, "ic/theta-deg": 2.0}


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / "aircraft" / name / f"{name}.xml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _fdm(root: Path, name: str, rate_hz: float = 120.0, **commands):
    """JSBSim with the aircraft ``name`` of ``root`` at `IC` (``commands`` set before
    ``run_ic``)."""
    fdm = jsbsim.FGFDMExec(str(root))
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / rate_hz)
    assert fdm.load_model(name)
    for k, v in {**IC, **commands}.items():
        fdm[k] = v
    assert fdm.run_ic()
    return fdm


def _refusal(path) -> str:
    with pytest.raises(ValueError) as info:
        ja.jsbsim.load(path)
    message = str(info.value)
    assert "\n" not in message, message
    return message


def _line_of(path: Path, text: str) -> int:
    return next(i for i, t in enumerate(path.read_text().splitlines(), 1) if text in t)


# -- 1. a turboprop file with FGTurbine's <idlen2>, <maxn2> ---------------------------------

POGO = SHIPPED / "aircraft" / "pogo-jsbsim" / "Engines"
_PROPULSION = (
    '  <propulsion>\n    <engine file="eng">\n      <thruster file="prop"><location '
    'unit="IN"><x>-40</x><y>0</y><z>0</z></location></thruster>\n    </engine>\n'
    "  </propulsion>\n"
)


def _turboprop_glider(root: Path, name: str, engine: str) -> Path:
    path = _write(root, name, LINEAR.read_text().replace(AERO, _PROPULSION + AERO, 1))
    (path.parent / "Engines").mkdir()
    (path.parent / "Engines" / "eng.xml").write_text(engine)
    (path.parent / "Engines" / "prop.xml").write_text((POGO / "Pogo_prop.xml").read_text())
    return path


def test_turboprop_ignores_the_core_speeds_as_fgturboprop_does(quiet, tmp_path):
    """The glider with pogo-jsbsim's YT40-A-16 turboprop (its ``<idlen2>`` and ``<maxn2>``
    refused before) loads, here and in JSBSim, and its engine is the same as with the two
    elements deleted; pogo-jsbsim itself is no longer refused for its engine file."""
    shipped = (POGO / "YT40-A-16.xml").read_text()
    assert "<idlen2>" in shipped and "<maxn2>" in shipped
    without = re.sub(r"\s*<(idlen2|maxn2)>[^<]*</\1>", "", shipped)
    assert "idlen2" not in without and "maxn2" not in without
    ours = ja.jsbsim.load(_turboprop_glider(tmp_path, "with", shipped))
    reference = ja.jsbsim.load(_turboprop_glider(tmp_path, "without", without))
    (engine,), (expected,) = ours.engines, reference.engines
    assert type(engine).__name__ == "TurboProp"
    a, b = jax.tree.leaves(engine), jax.tree.leaves(expected)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    fdm = _fdm(tmp_path, "with")  # JSBSim accepts the file as it is
    assert fdm["propulsion/engine/n1"] == 0.0
    message = _refusal("pogo-jsbsim")
    assert "YT40-A-16" not in message and "idlen2" not in message, message


# -- 2. a kinematic with repeated positions ---------------------------------------------------

#: Positions 0, 0, 0.5, 0.5, 1.5 (times 0, 7, 0.5, 9, 0.5): 1/s from 0 to 0.5, 2/s above;
#: the 7 s and 9 s of the segments of length 0 are never used by JSBSim.
KINEMATIC = """  <flight_control name="fcs">
    <channel name="flaps">
      <kinematic name="flaps">
        <input>fcs/flap-cmd-norm</input>
        <traverse>
          <setting><position>0</position><time>0</time></setting>
          <setting><position>0</position><time>7</time></setting>
          <setting><position>0.5</position><time>0.5</time></setting>
          <setting><position>0.5</position><time>9</time></setting>
          <setting><position>1.5</position><time>0.5</time></setting>
        </traverse>
      </kinematic>
    </channel>
  </flight_control>
"""
#: The flap command: 1 from the first frame, 0 from the frame after 1.25 s (120 Hz frames).
TIMES = np.array([0.0, 1 / 120, 1.25, 1.25 + 1 / 120, 2.0])
COMMAND = np.array([0.0, 1.0, 1.0, 0.0, 0.0])
#: Samples on the constant-rate motions and the hold (the ends of the motions excluded,
#: where ours approaches at the tracking gain): up at 1/s to 0.5, 2/s to 1.5 (at 1 s),
#: held, down at 2/s from 1.25 s to 0.5, then 1/s.
SAMPLES = np.array([0.0, 0.25, 0.5, 0.75, 1.25, 1.5, 1.75, 2.0])
EXPECTED = np.array([0.0, 0.25, 0.5, 1.0, 1.5, 1.0, 0.5, 0.25])


def test_kinematic_with_repeated_positions_flies_as_jsbsims(quiet, tmp_path):
    """JSBSim (120 Hz) moves the kinematic at 1/s and 2/s, never at the 0/7 and 0/9 of its
    segments of length 0 (to 1e-12 of the exact motion); ours (tracking gain 1e4 1/s), on
    the same command, equals it within 1e-5 (``2 r/k`` is 4e-4; measured 1.1e-6: ours starts
    each motion about 3e-7 s (up) and 5e-7 s (down) late, tracking the one-frame ramp of the
    command at the gain)."""
    path = _write(tmp_path, "kin", LINEAR.read_text().replace(AERO, KINEMATIC + AERO, 1))
    model = ja.jsbsim.load(path, tracking_gain=1e4)
    ((_, component),) = model.dynamic
    assert component.kind == "kinematic"
    np.testing.assert_array_equal(component.detents, [0.0, 0.5, 1.5])
    np.testing.assert_array_equal(component.times, [0.0, 0.5, 0.5])
    fdm = _fdm(tmp_path, "kin", **{"fcs/flap-cmd-norm": 0.0})
    frames = np.rint(SAMPLES * 120).astype(int)
    theirs = [fdm["fcs/flaps"]]
    for i in range(1, frames[-1] + 1):
        fdm["fcs/flap-cmd-norm"] = float(np.interp(i / 120, TIMES, COMMAND))
        fdm.run()
        if i in frames:
            theirs.append(fdm["fcs/flaps"])
    np.testing.assert_allclose(theirs, EXPECTED, rtol=0, atol=1e-12)
    y0 = model.initial_state_from_jsbsim(IC)
    controls = ja.controls.Schedule(TIMES, {"fcs/flap-cmd-norm": jnp.asarray(COMMAND)})
    traj = ja.simulate(
        model, y0, t1=float(SAMPLES[-1]), ts=SAMPLES, controls=controls, rtol=1e-10, atol=1e-10
    )
    assert bool(traj.success)
    ours = np.asarray(traj.inputs.fcs["fcs/flaps"])
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-5)


def test_concorde_is_no_longer_refused_for_its_flaps():
    """The Concorde's flap kinematic (positions 0, 0, 5, 12.5 …) loads; what refuses the
    aircraft now is elsewhere."""
    message = _refusal("Concorde")
    assert "traverse" not in message and "positions" not in message, message


def _kinematic(settings) -> str:
    """`KINEMATIC` with these (position, time) settings."""
    start, end = KINEMATIC.index("<setting>"), KINEMATIC.index("\n        </traverse>")
    body = "".join(
        f"<setting><position>{p}</position><time>{t}</time></setting>" for p, t in settings
    )
    return KINEMATIC[:start] + body + KINEMATIC[end:]


@pytest.mark.parametrize(
    "settings, words",
    [
        (((0, 0), (1, 1), (0.5, 1)), "must not decrease"),
        (((0.5, 0), (0.5, 1), (1, 1)), "first position 0.5 is repeated and above 0"),
        (((0, 0), (0, 1)), "two distinct positions"),
    ],
)
def test_kinematic_jsbsim_would_get_wrong_is_refused(tmp_path, settings, words):
    """Decreasing positions (JSBSim assumes them ascending), a repeated first position above
    0 (JSBSim's output starts at 0 on a segment of length 0: it stays there) and a single
    distinct position: one line naming the ``<traverse>`` and its line."""
    path = _write(tmp_path, "bad", LINEAR.read_text().replace(AERO, _kinematic(settings) + AERO))
    message = _refusal(path)
    assert words in message, message
    assert f"{str(path)!r}, line {_line_of(path, '<traverse>')}, <traverse>" in message, message


# -- 3. file= on <metrics>, <mass_balance>, <aerodynamics> ----------------------------------


def _section(text: str, tag: str) -> str:
    start = text.index(f"  <{tag}>")
    end = text.index(f"</{tag}>", start) + len(f"</{tag}>")
    return text[start:end]


def _split_glider(root: Path, name: str = "split") -> Path:
    """The linear glider with its metrics in ``Metrics.xml``, its mass balance in ``Mass``
    (``.xml`` appended, as JSBSim does) and its aerodynamics in ``Systems/aero.xml``, which
    declares ``aero/test-value`` 2, overridden to 3 by the aircraft file's element."""
    text = LINEAR.read_text()
    folder = root / "aircraft" / name
    (folder / "Systems").mkdir(parents=True)
    for tag, file, element in (
        ("metrics", "Metrics.xml", '<metrics file="Metrics.xml"/>'),
        ("mass_balance", "Mass.xml", '<mass_balance file="Mass"/>'),
        (
            "aerodynamics",
            "Systems/aero.xml",
            '<aerodynamics file="Systems/aero.xml">\n'
            '    <property value="3.0">aero/test-value</property>\n  </aerodynamics>',
        ),
    ):
        section = _section(text, tag)
        body = section.strip()
        if tag == "aerodynamics":
            body = body.replace(
                "<aerodynamics>",
                '<aerodynamics>\n    <property value="2.0">aero/test-value</property>',
                1,
            )
        (folder / file).write_text(f'<?xml version="1.0"?>\n{body}\n')
        text = text.replace(section, "  " + element, 1)
    return _write(root, name, text)


def test_sections_in_their_own_files_are_the_same_aircraft(quiet, tmp_path):
    """The split glider has the vector field of the glider in one file (exactly: the same
    numbers), the element's ``<property>`` overrides the file's as in JSBSim, and JSBSim
    reads the split files to the same wing area, weight and inertia."""
    path = _split_glider(tmp_path)
    split, whole = ja.jsbsim.load(path), ja.jsbsim.load(LINEAR)
    y = whole.initial_state_from_jsbsim(IC)

    def controls(t, y):
        return {"fcs/elevator-cmd-norm": -0.1, "fcs/aileron-cmd-norm": 0.05}

    wind = ja.wind.Calm()
    a = jax.tree.leaves(split.vector_field(0.0, y, wind, controls))
    b = jax.tree.leaves(whole.vector_field(0.0, y, wind, controls))
    assert len(a) == len(b)
    for x, z in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, z)
    parsed = parse(path, None)
    assert parsed.aero_declared["aero/test-value"] == 3.0
    assert parsed.functions.keys() == parse(LINEAR, None).functions.keys()
    fdm, reference = _fdm(tmp_path, "split"), _fdm(LINEAR.parents[2], "linear")
    assert fdm["aero/test-value"] == 3.0
    for name in ("metrics/Sw-sqft", "metrics/bw-ft", "inertia/weight-lbs", "inertia/ixx-slugs_ft2"):
        assert fdm[name] == reference[name] > 0, name


def test_shipped_aircraft_with_section_files_are_no_longer_refused_for_them():
    """F450 (metrics, mass balance, propulsion, aerodynamics in files) and Short_S23
    (``<aerodynamics file="Systems/datcom_aero.xml"/>``): what refuses them now is
    elsewhere."""
    for name in ("F450", "Short_S23"):
        message = _refusal(name)
        assert "file=" not in message, (name, message)


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda folder: (folder / "Metrics.xml").unlink(), "is missing (looked for"),
        (lambda folder: (folder / "Metrics.xml").write_text("<metrics><wingarea>"), "malformed"),
        (lambda folder: (folder / "Metrics.xml").write_text("<mass_balance/>"), "holds a"),
    ],
    ids=["missing", "malformed", "wrong element"],
)
def test_bad_section_file_is_named_with_the_referring_element(tmp_path, change, words):
    """A ``<metrics file=...>`` whose file is missing, malformed or another section: one
    line naming the aircraft file, the line of its ``<metrics>`` and the metrics file."""
    path = _split_glider(tmp_path)
    change(path.parent)
    message = _refusal(path)
    assert words in message, message
    where = f"{str(path)!r}, line {_line_of(path, '<metrics file=')}, <metrics>"
    assert message.startswith(where), message
    assert str(path.parent / "Metrics.xml") in message, message
