"""``jaxaero fit CONFIG.toml``: identify aircraft parameters from flight logs.

The configuration is TOML: what to fit (``params``, ``method``, …), the aircraft
(``[aircraft]``: a built-in one, DAVE-ML files, or a full description, read by
``jaxaero._config._aircraft``), an optional steady ``[wind]`` and one or more ``[[logs]]``.
Every value is checked by the configuration layer's validator (``jaxaero._config._keys``);
an error is one line, ``FILE: table.key: what is wrong``. ``docs/fit_toml.md`` lists every
key with its type, default and unit (a test keeps it in step with ``SCHEMA`` below).

The report is printed; with ``--out DIR`` it is also written to ``DIR/report.txt``
with the estimates in ``DIR/estimates.json`` and the plots.
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .._config._aircraft import aircraft_from_config, check_aircraft
from .._config._keys import ConfigError, Key, check, each, join, read_toml, value
from .._config._registry import EARTHS, MODELS
from ..io import FlightLog
from ..wind import Constant
from ._identify import METHODS, identify
from ._options import ADJOINTS, SOLVER_NAMES, solver_named

#: ``jaxaero fit --help`` (plain text: argparse prints it as it is).
DESCRIPTION = """Identify aircraft parameters from flight logs.

CONFIG.toml names the parameters to fit, the aircraft (a built-in one, DAVE-ML
files, or a full description: mass, inertia, geometry, stability derivatives,
propulsion) and the logs. A minimal file:

    params = ["Cm_alpha", "Cm_q", "Cm_de"]

    [aircraft]
    name = "aerobatic"

    [[logs]]
    path = "flight.csv"
    units = { alpha = "deg", q = "deg/s" }

Every key, with its type, default and unit, is described in docs/fit_toml.md
(in the jaxaero source tree). The report is printed; with --out DIR it is also
written to DIR/report.txt, with the estimates in DIR/estimates.json and plots.
Exit status 0 when the fit converged; on an error, one line on stderr and 1."""

FORMATS = ("csv", "parquet", "jsbsim", "ulog")
#: The models a fit may use: those flown by their surfaces, whose inputs a log holds (a
#: point mass's commanded roll rate is no log signal).
FIT_MODELS = MODELS.names("flies_surfaces")


def _non_empty(items, where):
    if not items:
        raise ConfigError(
            f"{where}: must be a non-empty list of names or paths, e.g. "
            'params = ["Cm_alpha", "aircraft.aero.Cm_q"]'
        )
    return items


def _sensor_errors(table, where):
    """``{signal: ["bias", "scale", "delay"]}``: each value a list of names (checked by
    ``identify``, which knows the fitted signals)."""
    return {k: tuple(value(v, Key("list", items="str"), join(where, k))) for k, v in table.items()}


LOG = {
    "path": Key("str", help="the log file, relative to the configuration file"),
    "format": Key("str", "csv", choices=FORMATS, what="log format"),
    "columns": Key("table", {}, convert=each("str"), help="signal = column name"),
    "units": Key("table", {}, convert=each("str"), help='signal = unit, e.g. alpha = "deg"'),
    "t0": Key("float", None, help="s"),
    "t1": Key("float", None, help="s"),
}
WIND = {
    "north": Key("float", 0.0, help="m/s"),
    "east": Key("float", 0.0, help="m/s"),
    "down": Key("float", 0.0, help="m/s"),
    "estimate": Key("bool", False),
}
#: The top level of the configuration (``[aircraft]``: ``jaxaero._config._aircraft.SCHEMA``).
SCHEMA = {
    "method": Key("str", "output_error", choices=METHODS, what="method"),
    "params": Key("list", None, items="str", convert=_non_empty),
    "initial": Key("str", None, choices=("equation_error",), what="initial method"),
    "signals": Key("list", None, items="str"),
    "estimate_initial_state": Key("bool", False),
    "segment_duration": Key("float", None, positive=True, finite=True, help="s"),
    "sensor_errors": Key("table", {}, convert=_sensor_errors),
    "jac": Key("str", "fwd", choices=tuple(ADJOINTS), what="jac"),
    "optimizer": Key("str", "levenberg_marquardt", choices=SOLVER_NAMES, what="optimizer"),
    "model": Key("str", "six_dof_sequential", choices=FIT_MODELS, what="model"),
    "earth": Key("str", "flat", choices=EARTHS, what="earth"),
    "latitude": Key("float", None, finite=True, help="deg"),
    "aircraft": Key("table", None),  # checked when the aircraft is built
    "wind": Key("table", {}, schema=WIND),
    "logs": Key("list", None, items=LOG),
}
NEEDED = {
    "params": 'params = ["Cm_alpha", ...], the parameters to fit',
    "aircraft": "an [aircraft] table (name = ..., an [aircraft.daveml] table or a description)",
    "logs": "at least one [[logs]] entry with path = ...",
}
NEEDS_ALL = (
    "params = [...], an [aircraft] table and [[logs]] entries (see jaxaero fit --help and "
    "docs/fit_toml.md)"
)


def add_fit_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``fit`` sub-command to an ``argparse`` subparsers object; returns its parser."""
    parser = subparsers.add_parser(
        "fit",
        help="identify aircraft parameters from flight logs (TOML configuration)",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("config", help="the TOML configuration file")
    parser.add_argument("--out", default=None, help="folder for the report, estimates and plots")
    parser.add_argument(
        "--overwrite", action="store_true", help="write into --out even if it is not empty"
    )
    parser.set_defaults(handler=fit_command)
    return parser


# --- reading and checking the TOML configuration ----------------------------------------


def _in_file(path, error: ValueError) -> ConfigError:
    return ConfigError(f"{path}: {error}")


def check_config(raw: dict) -> dict:
    """The parsed configuration checked against ``SCHEMA``, with the defaults filled in
    (``aircraft`` left as given: ``build_model`` builds it, after a first check here)."""
    config = check(raw, SCHEMA)
    if config["aircraft"] is not None:
        check_aircraft(config["aircraft"])
    for key, needed in NEEDED.items():
        if not config.get(key):
            raise ConfigError(f"{key}: missing; the configuration needs {needed}")
    for k, entry in enumerate(config["logs"]):
        if entry["format"] == "ulog" and (entry["columns"] or entry["units"]):
            raise ConfigError(f"logs[{k}]: columns and units do not apply to ulog files")
    return config


def read_config(path) -> dict:
    """The TOML configuration at ``path``, checked, with the defaults filled in (the
    values as written: strings for the solver and the adjoint). Errors are one line,
    ``FILE: table.key: what is wrong``; a file that is missing, empty, not UTF-8 or not
    TOML is named with the fix (``_keys.read_toml``)."""
    path = Path(path)
    raw = read_toml(path, "configuration", NEEDS_ALL)
    try:
        return check_config(raw)
    except ConfigError as e:
        raise _in_file(path, e) from None


# --- from the checked configuration to identify's arguments ---------------------------------


def build_model(config: dict, path):
    """The model (``config["model"]``) of the aircraft of the ``[aircraft]`` table; DAVE-ML
    paths are relative to the configuration file ``path``."""
    try:
        aircraft = aircraft_from_config(config["aircraft"], "aircraft", Path(path).parent)
    except ConfigError as e:
        raise _in_file(path, e) from None
    latitude = config.get("latitude")
    if latitude is not None and not -90.0 <= latitude <= 90.0:
        raise _in_file(path, ConfigError(f"latitude: must be within ±90 (deg); got {latitude}"))
    earth = EARTHS.resolve(config["earth"], "earth").make()(
        origin_latitude=float(np.radians(0.0 if latitude is None else latitude))
    )
    return MODELS.resolve(config["model"], "model").make()(aircraft, earth=earth)


def read_logs(config: dict, path) -> list:
    """The ``FlightLog`` of each ``[[logs]]`` entry, paths relative to the configuration
    file ``path``. A log that cannot be read (empty, not UTF-8, not a ULog, ...) is a
    one-line ``ValueError`` ``FILE: logs[k]: <the reader's message, naming the log>``."""
    out = []
    for k, entry in enumerate(config["logs"]):
        log_path = Path(entry["path"])
        log_path = log_path if log_path.is_absolute() else Path(path).parent / log_path
        if not log_path.is_file():
            raise ValueError(f"{path}: logs[{k}].path: no such file {str(log_path)!r}.")
        fmt = entry["format"]
        columns, units = entry["columns"] or None, entry["units"] or None
        try:
            if fmt == "csv":
                log = FlightLog.from_csv(log_path, columns=columns, units=units)
            elif fmt == "parquet":
                log = FlightLog.from_parquet(log_path, columns=columns, units=units)
            elif fmt == "jsbsim":
                log = FlightLog.from_jsbsim_csv(log_path, columns=columns, units=units)
            else:
                log = FlightLog.from_ulog(log_path)
        except ValueError as e:  # the readers' one-line errors, which name the log file
            raise ValueError(f"{path}: logs[{k}]: {e}") from None
        if entry["t0"] is not None or entry["t1"] is not None:
            t0 = log.time[0] if entry["t0"] is None else entry["t0"]
            t1 = log.time[-1] if entry["t1"] is None else entry["t1"]
            log = log.slice(float(t0), float(t1))
        out.append(log)
    return out


def run_config(path) -> "tuple[object, dict]":
    """Read and run a fit configuration; returns the ``IdentificationResult`` and the config."""
    config = read_config(path)
    model = build_model(config, path)
    logs = read_logs(config, path)
    wind = config["wind"]
    steady = [wind[k] for k in ("north", "east", "down")]
    result = identify(
        model,
        logs,
        config["params"],
        method=config["method"],
        initial=config["initial"],
        signals=config["signals"],
        wind=Constant(steady) if any(steady) else None,
        estimate_wind=wind["estimate"],
        estimate_initial_state=config["estimate_initial_state"],
        sensor_errors=config["sensor_errors"] or None,
        segment_duration=config["segment_duration"],
        # The configuration's names, as objects (filter error takes neither).
        **(
            {}
            if config["method"] == "filter_error"
            else dict(solver=solver_named(config["optimizer"]), adjoint=ADJOINTS[config["jac"]])
        ),
    )
    return result, config


def fit_command(args) -> int:
    """Run ``jaxaero fit``: print the report; returns the exit status (0: success).

    On a configuration or data error it prints one line ``jaxaero fit: <reason>`` to
    standard error and returns 1; a fit that ran but did not converge prints its report,
    says so on standard error and returns 1 too.
    """
    try:
        out = None if getattr(args, "out", None) is None else Path(args.out)
        if out is not None and out.exists() and any(out.iterdir()) and not args.overwrite:
            raise ValueError(f"{str(out)!r} is not empty; pass --overwrite to write into it.")
        result, _ = run_config(args.config)
        text = result.report(out_dir=out)
    except (ValueError, OSError, KeyError) as e:
        message = " ".join(str(e).split())
        print(f"jaxaero fit: {message}", file=sys.stderr)
        return 1
    print(text)
    if out is not None:
        (out / "report.txt").write_text(text + "\n")
        estimates = {
            k: {"value": np.asarray(v).tolist(), "stderr": np.asarray(result.stderr[k]).tolist()}
            for k, v in result.values.items()
        }
        (out / "estimates.json").write_text(json.dumps(estimates, indent=2) + "\n")
    if not result.success:
        for diagnostic in result.diagnostics:
            print(f"jaxaero fit: {diagnostic}", file=sys.stderr)
        if not result.diagnostics:
            print(
                "jaxaero fit: the fit did not converge (see the report); try other start "
                'values, initial = "equation_error", or fewer params.',
                file=sys.stderr,
            )
        return 1
    return 0
