"""``jaxaero fit CONFIG.toml``: identify aircraft parameters from flight logs.

The configuration (TOML, read with ``tomllib``)::

    method = "output_error"          # or "equation_error" (default output_error)
    params = ["Cm_alpha", "Cm_q", "Cm_de"]
    initial = "equation_error"       # optional: start output error from equation error
    signals = ["alpha", "q", "pitch", "az"]   # optional (default: all predictable)
    estimate_initial_state = true    # optional (default false)
    jac = "fwd"                      # or "rev"
    optimizer = "levenberg_marquardt"  # or "gauss_newton", "optax"
    model = "six_dof_sequential"     # or "six_dof_reference"

    [aircraft]
    name = "aerobatic"               # a built-in aircraft
    mass = 870.0                     # optional Aircraft overrides (mass, reference_area,
                                     # span, chord)
    [aircraft.aero]                  # LinearAero coefficients: start values
    Cm_alpha = -0.4

    [wind]                           # optional steady wind (m/s, NED), fixed or estimated
    north = 0.0
    east = 0.0
    down = 0.0
    estimate = false

    [[logs]]                         # one or more
    path = "flight.csv"              # relative to the configuration file
    format = "csv"                   # csv | parquet | jsbsim | ulog
    columns = { alpha = "AoA" }      # optional, signal -> column (csv, parquet, jsbsim)
    units = { alpha = "deg" }        # optional, signal -> unit
    t0 = 10.0                        # optional time window, s
    t1 = 40.0

The report is printed; with ``--out DIR`` it is also written to ``DIR/report.txt``
with the estimates in ``DIR/estimates.json`` and the plots.
"""

import argparse
import json
import sys
import tomllib
from pathlib import Path

TOP_KEYS = (
    "method",
    "params",
    "initial",
    "signals",
    "estimate_initial_state",
    "jac",
    "optimizer",
    "model",
    "aircraft",
    "wind",
    "logs",
)
AIRCRAFT_OVERRIDES = ("mass", "reference_area", "span", "chord")
FORMATS = ("csv", "parquet", "jsbsim", "ulog")
MODELS = ("six_dof_sequential", "six_dof_reference")
LOG_KEYS = ("path", "format", "columns", "units", "t0", "t1")
WIND_KEYS = ("north", "east", "down", "estimate")


def _aircraft_builders():
    from .aircraft import aerobatic

    return {"aerobatic": aerobatic}


def add_fit_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``fit`` sub-command to an ``argparse`` subparsers object; returns its parser."""
    parser = subparsers.add_parser(
        "fit",
        help="identify aircraft parameters from flight logs (TOML configuration)",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument("config", help="the TOML configuration file")
    parser.add_argument("--out", default=None, help="folder for the report, estimates and plots")
    parser.add_argument(
        "--overwrite", action="store_true", help="write into --out even if it is not empty"
    )
    parser.set_defaults(handler=fit_command)
    return parser


def _choice(value, key, allowed):
    if value not in allowed:
        raise ValueError(f"{key} {value!r} is not allowed; choose one of {', '.join(allowed)}.")
    return value


def _table(config, key, allowed):
    value = config.get(key, {})
    if not isinstance(value, dict):
        raise ValueError(f"{key} must be a table ([{key}]); got {type(value).__name__}.")
    unknown = [k for k in value if k not in allowed]
    if unknown:
        raise ValueError(
            f"unknown key {key}.{unknown[0]}; allowed keys of [{key}]: {', '.join(allowed)}."
        )
    return value


def _build_aircraft(config):
    from ._identify_params import LINEAR_AERO_NAMES, substitute

    if "aircraft" not in config:
        raise ValueError(
            "the configuration needs an [aircraft] table with name = one of "
            f"{', '.join(_aircraft_builders())}."
        )
    table = _table(config, "aircraft", ("name", "aero") + AIRCRAFT_OVERRIDES)
    builders = _aircraft_builders()
    if "name" not in table:
        raise ValueError(f"[aircraft] needs name = one of {', '.join(builders)}.")
    aircraft = builders[_choice(table["name"], "aircraft.name", tuple(builders))]()
    aero = table.get("aero", {})
    if not isinstance(aero, dict):
        raise ValueError("aircraft.aero must be a table ([aircraft.aero]) of coefficients.")
    for key, value in aero.items():
        if key not in LINEAR_AERO_NAMES:
            raise ValueError(
                f"unknown key aircraft.aero.{key}; allowed LinearAero coefficients: "
                f"{', '.join(LINEAR_AERO_NAMES)}."
            )
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise ValueError(f"aircraft.aero.{key} must be a number; got {value!r}.")
    overrides = {k: table[k] for k in AIRCRAFT_OVERRIDES if k in table}
    for key, value in overrides.items():
        if not isinstance(value, int | float) or isinstance(value, bool) or value <= 0:
            raise ValueError(f"aircraft.{key} must be a positive number; got {value!r}.")
    values = {**aero, **overrides}
    if values:
        aircraft = substitute(aircraft, list(values), [float(v) for v in values.values()])
    return aircraft


def _read_logs(config, base: Path):
    from .io import FlightLog

    logs = config.get("logs")
    if not logs:
        raise ValueError(
            "the configuration needs at least one [[logs]] entry with path = ... and "
            f"format = one of {', '.join(FORMATS)}."
        )
    if not isinstance(logs, list):
        raise ValueError("logs must be an array of tables ([[logs]] entries).")
    out = []
    for k, entry in enumerate(logs):
        if not isinstance(entry, dict):
            raise ValueError(f"logs[{k}] must be a table ([[logs]]).")
        unknown = [key for key in entry if key not in LOG_KEYS]
        if unknown:
            raise ValueError(
                f"unknown key logs[{k}].{unknown[0]}; allowed keys: {', '.join(LOG_KEYS)}."
            )
        if "path" not in entry:
            raise ValueError(f"logs[{k}] needs path = the log file.")
        fmt = _choice(entry.get("format", "csv"), f"logs[{k}].format", FORMATS)
        for key in ("columns", "units"):
            if not isinstance(entry.get(key, {}), dict):
                raise ValueError(f"logs[{k}].{key} must be a table signal -> string.")
        path = Path(entry["path"])
        path = path if path.is_absolute() else base / path
        if not path.exists():
            raise ValueError(f"logs[{k}].path: no such file {str(path)!r}.")
        columns, units = entry.get("columns") or None, entry.get("units") or None
        if fmt == "csv":
            log = FlightLog.from_csv(path, columns=columns, units=units)
        elif fmt == "parquet":
            log = FlightLog.from_parquet(path, columns=columns, units=units)
        elif fmt == "jsbsim":
            log = FlightLog.from_jsbsim_csv(path, columns=columns, units=units)
        else:
            if columns or units:
                raise ValueError(f"logs[{k}]: columns/units do not apply to ulog files.")
            log = FlightLog.from_ulog(path)
        if "t0" in entry or "t1" in entry:
            log = log.slice(
                float(entry.get("t0", log.time[0])), float(entry.get("t1", log.time[-1]))
            )
        out.append(log)
    return out


def run_config(path) -> "tuple[object, dict]":
    """Read and run a fit configuration; returns the ``IdentificationResult`` and the config."""
    from ._identify import JACOBIANS, METHODS, OPTIMIZERS, identify
    from .models import SixDofReference, SixDofSequential
    from .wind import Constant

    path = Path(path)
    try:
        config = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"no such configuration file {str(path)!r}.") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{str(path)!r} is not valid TOML: {e}.") from None
    unknown = [k for k in config if k not in TOP_KEYS]
    if unknown:
        raise ValueError(
            f"unknown key {unknown[0]!r}; allowed top-level keys: {', '.join(TOP_KEYS)}."
        )
    method = _choice(config.get("method", "output_error"), "method", METHODS)
    jac = _choice(config.get("jac", "fwd"), "jac", JACOBIANS)
    optimizer = _choice(config.get("optimizer", "levenberg_marquardt"), "optimizer", OPTIMIZERS)
    model_name = _choice(config.get("model", "six_dof_sequential"), "model", MODELS)
    initial = config.get("initial")
    if initial is not None and initial != "equation_error":
        raise ValueError(
            f'initial {initial!r} is not allowed; use "equation_error" or leave it out.'
        )
    aircraft = _build_aircraft(config)
    logs = _read_logs(config, path.parent)
    params = config.get("params")
    if not params or not isinstance(params, list) or not all(isinstance(p, str) for p in params):
        raise ValueError(
            'params must be a non-empty list of names, e.g. params = ["Cm_alpha", "Cm_q"].'
        )
    signals = config.get("signals")
    if signals is not None and not (
        isinstance(signals, list) and all(isinstance(s, str) for s in signals)
    ):
        raise ValueError('signals must be a list of signal names, e.g. ["alpha", "q"].')
    wind_table = _table(config, "wind", WIND_KEYS)
    steady = [float(wind_table.get(k, 0.0)) for k in ("north", "east", "down")]
    wind = Constant(steady) if any(steady) else None
    model = (SixDofSequential if model_name == "six_dof_sequential" else SixDofReference)(aircraft)
    result = identify(
        model,
        logs,
        params,
        method=method,
        initial=initial,
        signals=signals,
        wind=wind,
        estimate_wind=bool(wind_table.get("estimate", False)),
        estimate_initial_state=bool(config.get("estimate_initial_state", False)),
        jac=jac,
        optimizer=optimizer,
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
            n: {"value": result.values[n], "stderr": result.stderr[n]} for n in result.param_names
        }
        (out / "estimates.json").write_text(json.dumps(estimates, indent=2) + "\n")
    if not result.success:
        print(
            "jaxaero fit: the fit did not converge (see the report); try other start values, "
            'initial = "equation_error", or fewer params.',
            file=sys.stderr,
        )
        return 1
    return 0
