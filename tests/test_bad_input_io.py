"""Bad input files (issue 17): one line naming the file and the fix, never half a log in
silence, never a fit on a log too short for it.

- PX4 ULog cut short: inside its 16-byte header, a one-line ``ValueError`` (``jaxaero
  fit``: one line on stderr, not pyulog's ``ULogException`` traceback); inside the data,
  what is there is read with a ``FlightLogWarning`` naming the file and how much was read.
- CSV (``FlightLog.from_csv``, ``from_jsbsim_csv``) and TOML (``jaxaero fit``'s
  configuration, DAVE-ML files of its ``[aircraft.daveml]`` table) that are empty or not
  UTF-8.
- ``identify`` on a log of 3 samples, or on logs with fewer measured values than
  unknowns: refused before anything is compiled.

Nothing here compiles a model: every check comes first.
"""

import re
import warnings

import numpy as np
import pytest
from test_flight_log import _stamps, write_ulog

import jaxaero as ja
from jaxaero._identify import _cli
from jaxaero.io import FlightLog, FlightLogWarning

# --- PX4 ULog ------------------------------------------------------------------------------

US = _stamps(1_000_000, 10_000, 201)  # 100 Hz, 1 s .. 3 s since boot
TOPICS = {
    "vehicle_attitude": (
        [("uint64_t", "timestamp", 1), ("float", "q", 4)],
        [(u, 1.0, 0.0, 0.0, 0.0) for u in US],
    ),
    "vehicle_angular_velocity": (
        [("uint64_t", "timestamp", 1), ("float", "xyz", 3)],
        [(u, 0.1, 0.0, 0.0) for u in US],
    ),
}


@pytest.fixture(scope="module")
def ulog_bytes(tmp_path_factory):
    pytest.importorskip("pyulog")
    path = tmp_path_factory.mktemp("ulog") / "full.ulg"
    write_ulog(path, TOPICS)
    return path.read_bytes()


def _fit_config(tmp_path, log_name, fmt="csv"):
    config = tmp_path / "fit.toml"
    config.write_text(
        'params = ["Cm_q"]\n[aircraft]\nname = "aerobatic"\n'
        f'[[logs]]\npath = "{log_name}"\nformat = "{fmt}"\n'
    )
    return config


def _fit_stderr(config, capsys) -> str:
    args = type("Args", (), dict(config=str(config), out=None, overwrite=False))()
    assert _cli.fit_command(args) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    return err


def test_complete_ulog_reads_without_warning(ulog_bytes, tmp_path):
    path = tmp_path / "full.ulg"
    path.write_bytes(ulog_bytes)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log = FlightLog.from_ulog(path)
    assert log.time.size == len(US) and log.metadata["complete"]


def test_ulog_cut_in_its_header_is_one_line(ulog_bytes, tmp_path, capsys):
    # Before: pyulog.exceptions.ULogException: Invalid file format (Header too short), a
    # traceback from jaxaero fit, without the file's name.
    path = tmp_path / "cut.ulg"
    path.write_bytes(ulog_bytes[:10])
    with pytest.raises(ValueError, match=r"'.*cut\.ulg' is not a readable ULog file \(Invalid "
                       r"file format \(Header too short\); 10 bytes\)") as error:  # fmt: skip
        FlightLog.from_ulog(path)
    assert "\n" not in str(error.value)
    err = _fit_stderr(_fit_config(tmp_path, "cut.ulg", "ulog"), capsys)
    assert err.startswith(f"jaxaero fit: {tmp_path / 'fit.toml'}: logs[0]: '{path}' is not a "
                          "readable ULog file"), err  # fmt: skip


def test_ulog_cut_in_its_data_warns_with_what_was_read(ulog_bytes, tmp_path):
    # Before: half the log, 0.98 s of 2 s, without a word.
    path = tmp_path / "cut.ulg"
    path.write_bytes(ulog_bytes[: len(ulog_bytes) // 2])
    with pytest.warns(FlightLogWarning) as caught:
        log = FlightLog.from_ulog(path)
    (message,) = [str(w.message) for w in caught]
    assert message.startswith(f"'{path}' ends in the middle of a message"), message
    assert f"of {len(ulog_bytes) // 2})" in message and "cut short" in message
    assert f"read {log.time[-1] - log.time[0]:.6g} s of data" in message
    assert f"{log.time.size} samples" in message and log.time.size < len(US)
    assert not log.metadata["complete"]
    assert caught[0].filename == __file__  # attributed to the caller's line


def test_ulog_cut_before_any_data_says_so(ulog_bytes, tmp_path):
    path = tmp_path / "cut.ulg"
    path.write_bytes(ulog_bytes[:100])  # inside the format definitions
    with pytest.raises(ValueError, match=r"has none of the topics read .* it has: no data; the "
                       r"file ends in the middle of a message"):  # fmt: skip
        FlightLog.from_ulog(path)


# --- CSV -----------------------------------------------------------------------------------

LATIN_1 = "time,alpha\n0,0.1\n1,0.2\n# pilote: Jos\xe9\n".encode("latin-1")


@pytest.mark.parametrize(
    "content, message",
    [
        (b"", r"is empty: a CSV file needs a header line"),
        (b"\n  \n", r"is empty \(blank lines only\)"),
        (LATIN_1, r"is not UTF-8 text: byte 0xe9 at line 4, column 14 \(offset 36\) cannot be "
                  r"decoded; save it as UTF-8, or pass read_csv_kwargs=\{'encoding': 'latin-1'\}"),
        ("time,alpha\n0,1\n1,2\n".encode("utf-16"), r"is UTF-16 text, not UTF-8; save it as "
                                                    r"UTF-8, or pass read_csv_kwargs="),
        (b"time,alpha\n", r"has 0 rows of samples under its header; a log needs at least two"),
        (b"time,alpha\n0,1\n1,2,3\n", r"is not a well-formed CSV table \(Error tokenizing"),
    ],
)  # fmt: skip
def test_bad_csv_is_one_line_naming_the_file(tmp_path, content, message):
    # Before: pandas' EmptyDataError "No columns to parse from file", a UnicodeDecodeError
    # "'utf-8' codec can't decode byte 0xe9 ...", FlightLog's "time must be a 1-D array
    # of at least two sample times": none naming the file.
    path = tmp_path / "flight.csv"
    path.write_bytes(content)
    with pytest.raises(ValueError) as error:
        FlightLog.from_csv(path)
    text = str(error.value)
    assert text.startswith(f"'{path}' ") and "\n" not in text, text
    assert re.search(message, text), text


def test_latin_1_csv_reads_with_its_encoding(tmp_path):
    path = tmp_path / "flight.csv"
    path.write_bytes(LATIN_1)
    log = FlightLog.from_csv(path, read_csv_kwargs={"encoding": "latin-1", "comment": "#"})
    np.testing.assert_array_equal(log["alpha"], [0.1, 0.2])


def test_bad_jsbsim_csv_is_one_line_naming_the_file(tmp_path):
    path = tmp_path / "jsbsim.csv"
    path.write_bytes(b"")
    with pytest.raises(ValueError, match=r"is empty: a JSBSim CSV file needs"):
        FlightLog.from_jsbsim_csv(path)
    path.write_bytes(b"Time,Alpha (deg)\n0,1\n0.1,\xb0\n")
    with pytest.raises(ValueError, match=r"is not UTF-8 text: byte 0xb0 at line 3, column 5 "
                       r"\(offset 25\) cannot be decoded; save it as UTF-8\.$"):  # fmt: skip
        FlightLog.from_jsbsim_csv(path)


def test_fit_on_an_empty_csv_log_is_one_line(tmp_path, capsys):
    (tmp_path / "flight.csv").write_bytes(b"")
    err = _fit_stderr(_fit_config(tmp_path, "flight.csv"), capsys)
    assert f"logs[0]: '{tmp_path / 'flight.csv'}' is empty" in err, err


# --- TOML ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "content, message",
    [
        (b"", r"is empty; it needs params = \[\.\.\.\], an \[aircraft\] table and \[\[logs\]\]"),
        (b"  \n\n", r"is empty"),
        ('params = ["Cm_q"]  # Jos\xe9\n'.encode("latin-1"),
         r"is not UTF-8 text: byte 0xe9 at line 1, column 25 cannot be decoded; TOML files "
         r"are UTF-8: save it as UTF-8\.$"),
        ('params = ["Cm_q"]\n'.encode("utf-16"), r"is UTF-16 text; TOML files are UTF-8"),
    ],
)  # fmt: skip
def test_bad_fit_toml_is_one_line_naming_the_file(tmp_path, capsys, content, message):
    # Before: UnicodeDecodeError "'utf-8' codec can't decode byte 0xe9 ..." (a traceback
    # from jaxaero fit), and for an empty file "params: missing".
    config = tmp_path / "fit.toml"
    config.write_bytes(content)
    err = _fit_stderr(config, capsys)
    assert err.startswith(f"jaxaero fit: '{config}' "), err
    assert re.search(message, err.strip()), err


def test_fit_toml_with_a_utf8_byte_order_mark_is_read(tmp_path):
    # Notepad's UTF-8 with BOM is still UTF-8: read, not "Invalid statement (line 1)".
    config = tmp_path / "fit.toml"
    config.write_bytes(b'\xef\xbb\xbfparams = ["Cm_q"]\n[aircraft]\nname = "aerobatic"\n'
                       b'[[logs]]\npath = "flight.csv"\n')  # fmt: skip
    assert _cli.read_config(config)["params"] == ["Cm_q"]


@pytest.mark.parametrize("text", ['"false"', '"true"', "0"])
def test_estimate_initial_state_must_be_a_toml_boolean(tmp_path, text):
    # bool("false") is True: a quoted or numeric value is refused, not taken as true.
    config = tmp_path / "fit.toml"
    config.write_text(f'params = ["Cm_q"]\nestimate_initial_state = {text}\n')
    with pytest.raises(ValueError, match=r"estimate_initial_state: must be true or false"):
        _cli.read_config(config)


def test_empty_daveml_file_is_named(tmp_path, capsys):
    # Before: "malformed XML (no element found)".
    (tmp_path / "aero.dml").write_bytes(b"")
    (tmp_path / "inertia.dml").write_bytes(b"")
    config = tmp_path / "fit.toml"
    config.write_text('params = ["Cm_q"]\n[aircraft]\n[aircraft.daveml]\naero = "aero.dml"\n'
                      'inertia = "inertia.dml"\n[[logs]]\npath = "flight.csv"\n')  # fmt: skip
    err = _fit_stderr(config, capsys)
    assert f"aircraft.daveml.aero: '{tmp_path / 'aero.dml'}' is empty" in err, err


# --- identify: logs too short for the fit ---------------------------------------------------


def _steady_log(n, name="short"):
    """``n`` samples of steady flight at 20 Hz: every signal the 6-DoF initial state and
    inputs need (no simulation; the checks come before anything is compiled)."""
    t = np.arange(n) / 20.0
    values = dict(airspeed=50.0, alpha=0.05, beta=0.0, p=0.0, q=0.0, r=0.0, roll=0.0,
                  pitch=0.05, yaw=0.0, altitude=1000.0, ax=0.5, ay=0.0, az=-9.8,
                  elevator=-0.02, aileron=0.0, rudder=0.0, throttle=0.3)  # fmt: skip
    return FlightLog(t, {k: np.full(n, v) for k, v in values.items()}, name=name)


@pytest.fixture(scope="module")
def model():
    return ja.SixDofSequential(ja.aircraft.aerobatic())


@pytest.mark.parametrize("method", ["output_error", "equation_error"])
def test_three_sample_log_is_refused(model, method):
    # Before: output error, a numpy broadcasting error from the first-sample check (and 6
    # samples "converged", no diagnostic, Cm_q = -12851 for -12.4); equation error was
    # refused below its 5-sample differentiation window only.
    with pytest.raises(ValueError) as error:
        ja.identify(model, _steady_log(3), ["Cm_alpha", "Cm_q", "Cm_de"], method=method)
    text = str(error.value)
    assert "\n" not in text
    assert text == (
        "identify: log 0 ('short') has 3 samples from its first complete initial state "
        "(t = 0 s) on; a fit needs at least 10 per log (MIN_SAMPLES): use a longer log, or "
        "leave this one out."
    )


def test_fewer_measured_values_than_unknowns_is_refused(model):
    # 12 samples of one signal (12 values) for 3 derivatives, 9 initial-state offsets and
    # the noise level of alpha: 13 unknowns. Before: no such check; the fit ran.
    with pytest.raises(ValueError) as error:
        ja.identify(model, _steady_log(12), ["Cm_alpha", "Cm_q", "Cm_de"], signals=["alpha"],
                    estimate_initial_state=True)  # fmt: skip
    assert str(error.value) == (
        "identify: the logs hold 12 valid measured values (log 0 ('short'): 12 samples x 1 "
        "signal) for 12 free parameters and 1 noise level (one per fitted signal); a fit "
        "needs more measured values than unknowns: fit fewer params, more signals, or longer "
        "logs."
    )
