"""``jaxaero fit CONFIG.toml``: identify aircraft parameters from flight logs.

The configuration (TOML, read with ``tomllib``)::

    method = "output_error"          # or "equation_error" (default output_error)
    params = ["Cm_alpha", "Cm_q", "aircraft.aero.Cm_de"]   # short names or paths
                                     # into the model ("aircraft.inertia[0, 2]", …)
    initial = "equation_error"       # optional: start output error from equation error
    signals = ["alpha", "q", "pitch", "az"]   # optional (default: all predictable)
    estimate_initial_state = true    # optional (default false)
    jac = "fwd"                      # or "rev": identify's adjoint, diffrax.ForwardMode()
                                     # or diffrax.RecursiveCheckpointAdjoint()
    optimizer = "levenberg_marquardt"  # or "gauss_newton", "optax": identify's solver
                                     # (tolerances 1e-4; optax: Adam at 0.02)
    model = "six_dof_sequential"     # or "six_dof_reference"

    [aircraft]
    name = "aerobatic"               # a built-in aircraft
    mass = 870.0                     # optional Aircraft overrides (mass, reference_area,
                                     # span, chord)
    [aircraft.aero]                  # start values of the aerodynamic model's fields
    Cm_alpha = -0.4                  # (aircraft.aero.<key>; a list for an array field)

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

import numpy as np

from ..aircraft import aerobatic
from ..io import FlightLog
from ..models import SixDofReference, SixDofSequential
from ..wind import Constant
from ._identify import METHODS, identify
from ._options import ADJOINTS, SOLVER_NAMES, solver_named
from ._params import float_paths, resolve, substitute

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
LOG_KEYS = ("path", "format", "columns", "units", "t0", "t1")
WIND_KEYS = ("north", "east", "down", "estimate")
AIRCRAFT = {"aerobatic": aerobatic}
# Model name → constructor taking the aircraft (the models whose inputs a ``FlightLog``
# holds: a point mass's commanded roll rate is no log signal).
MODELS = {"six_dof_sequential": SixDofSequential, "six_dof_reference": SixDofReference}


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


# --- reading and checking the TOML configuration ----------------------------------------


def _choice(value, key, allowed):
    if value not in allowed:
        raise ValueError(f"{key} {value!r} is not allowed; choose one of {', '.join(allowed)}.")
    return value


def _check_keys(table: dict, name: str, allowed) -> None:
    """A ``ValueError`` naming the first key of ``table`` (``name``) not in ``allowed``."""
    unknown = [k for k in table if k not in allowed]
    if unknown:
        raise ValueError(
            f"unknown key {name}.{unknown[0]}; allowed keys of {name}: {', '.join(allowed)}."
        )


def _table(config, key, allowed):
    value = config.get(key, {})
    if not isinstance(value, dict):
        raise ValueError(f"{key} must be a table ([{key}]); got {type(value).__name__}.")
    _check_keys(value, key, allowed)
    return value


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _check_aircraft(config) -> None:
    """The [aircraft] table: a built-in name, known keys, positive overrides, and an
    [aircraft.aero] table of numbers (its keys are checked against the model's fields
    by ``_build_model``)."""
    if "aircraft" not in config:
        raise ValueError(
            f"the configuration needs an [aircraft] table with name = one of {', '.join(AIRCRAFT)}."
        )
    table = _table(config, "aircraft", ("name", "aero") + AIRCRAFT_OVERRIDES)
    if "name" not in table:
        raise ValueError(f"[aircraft] needs name = one of {', '.join(AIRCRAFT)}.")
    _choice(table["name"], "aircraft.name", tuple(AIRCRAFT))
    aero = table.get("aero", {})
    if not isinstance(aero, dict):
        raise ValueError("aircraft.aero must be a table ([aircraft.aero]) of coefficients.")
    for key, value in aero.items():
        if not (_is_number(value) or isinstance(value, list) and all(map(_is_number, value))):
            raise ValueError(f"aircraft.aero.{key} must be a number (or list); got {value!r}.")
    for key in AIRCRAFT_OVERRIDES:
        if key in table and not (_is_number(table[key]) and table[key] > 0):
            raise ValueError(f"aircraft.{key} must be a positive number; got {table[key]!r}.")


def _check_logs(config) -> None:
    """The [[logs]] entries: tables of known keys, each with a path and a known format."""
    logs = config.get("logs")
    if not logs:
        raise ValueError(
            "the configuration needs at least one [[logs]] entry with path = ... and "
            f"format = one of {', '.join(FORMATS)}."
        )
    if not isinstance(logs, list):
        raise ValueError("logs must be an array of tables ([[logs]] entries).")
    for k, entry in enumerate(logs):
        if not isinstance(entry, dict):
            raise ValueError(f"logs[{k}] must be a table ([[logs]]).")
        _check_keys(entry, f"logs[{k}]", LOG_KEYS)
        if "path" not in entry:
            raise ValueError(f"logs[{k}] needs path = the log file.")
        fmt = _choice(entry.get("format", "csv"), f"logs[{k}].format", FORMATS)
        for key in ("columns", "units"):
            if not isinstance(entry.get(key, {}), dict):
                raise ValueError(f"logs[{k}].{key} must be a table signal -> string.")
        if fmt == "ulog" and (entry.get("columns") or entry.get("units")):
            raise ValueError(f"logs[{k}]: columns/units do not apply to ulog files.")


def read_config(path) -> dict:
    """The TOML configuration at ``path``, checked, with the defaults filled in (the
    values as written: strings for the solver and the adjoint)."""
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
    defaults = dict(
        method="output_error",
        jac="fwd",
        optimizer="levenberg_marquardt",
        model="six_dof_sequential",
        estimate_initial_state=False,
    )
    config = defaults | config
    _choice(config["method"], "method", METHODS)
    _choice(config["jac"], "jac", tuple(ADJOINTS))
    _choice(config["optimizer"], "optimizer", SOLVER_NAMES)
    _choice(config["model"], "model", tuple(MODELS))
    initial = config.get("initial")
    if initial is not None and initial != "equation_error":
        raise ValueError(
            f'initial {initial!r} is not allowed; use "equation_error" or leave it out.'
        )
    params = config.get("params")
    if not params or not isinstance(params, list) or not all(isinstance(p, str) for p in params):
        raise ValueError(
            "params must be a non-empty list of names or paths, e.g. "
            'params = ["Cm_alpha", "aircraft.aero.Cm_q"].'
        )
    signals = config.get("signals")
    if signals is not None and not (
        isinstance(signals, list) and all(isinstance(s, str) for s in signals)
    ):
        raise ValueError('signals must be a list of signal names, e.g. ["alpha", "q"].')
    _table(config, "wind", WIND_KEYS)
    _check_aircraft(config)
    _check_logs(config)
    return config


# --- from the checked configuration to identify's arguments ---------------------------------


def _build_model(config, constructor):
    """The model ``constructor(aircraft)`` of the [aircraft] table, with its overrides set
    as ``identify`` sets parameters (paths ``aircraft.aero.<key>``, ``aircraft.<key>``)."""
    table = config["aircraft"]
    aircraft = AIRCRAFT[table["name"]]()
    model = constructor(aircraft)
    fields = [p.removeprefix("aircraft.aero.") for p in float_paths(model)]
    fields = [f for f in fields if "." not in f and "[" not in f]
    values = {}
    for key, value in table.get("aero", {}).items():
        if key not in fields:
            raise ValueError(
                f"unknown key aircraft.aero.{key}; the aerodynamic model "
                f"({type(aircraft.aero).__name__}) has {', '.join(fields)}."
            )
        values[f"aircraft.aero.{key}"] = value
    values.update({f"aircraft.{k}": table[k] for k in AIRCRAFT_OVERRIDES if k in table})
    if values:
        entries, _ = resolve(model, list(values))
        try:
            arrays = [
                np.broadcast_to(np.asarray(v, float).reshape(-1), (len(e.elements),))
                for e, v in zip(entries, values.values(), strict=True)
            ]
        except ValueError:
            raise ValueError(
                "an [aircraft.aero] list must have one value per element of its field."
            ) from None
        model = substitute(model, entries, arrays)
    return model


def _read_logs(config, base: Path):
    out = []
    for k, entry in enumerate(config["logs"]):
        path = Path(entry["path"])
        path = path if path.is_absolute() else base / path
        if not path.exists():
            raise ValueError(f"logs[{k}].path: no such file {str(path)!r}.")
        fmt = entry.get("format", "csv")
        columns, units = entry.get("columns") or None, entry.get("units") or None
        if fmt == "csv":
            log = FlightLog.from_csv(path, columns=columns, units=units)
        elif fmt == "parquet":
            log = FlightLog.from_parquet(path, columns=columns, units=units)
        elif fmt == "jsbsim":
            log = FlightLog.from_jsbsim_csv(path, columns=columns, units=units)
        else:
            log = FlightLog.from_ulog(path)
        if "t0" in entry or "t1" in entry:
            log = log.slice(
                float(entry.get("t0", log.time[0])), float(entry.get("t1", log.time[-1]))
            )
        out.append(log)
    return out


def run_config(path) -> "tuple[object, dict]":
    """Read and run a fit configuration; returns the ``IdentificationResult`` and the config."""
    config = read_config(path)
    model = _build_model(config, MODELS[config["model"]])
    logs = _read_logs(config, Path(path).parent)
    wind_table = config.get("wind", {})
    steady = [float(wind_table.get(k, 0.0)) for k in ("north", "east", "down")]
    result = identify(
        model,
        logs,
        config["params"],
        method=config["method"],
        initial=config.get("initial"),
        signals=config.get("signals"),
        wind=Constant(steady) if any(steady) else None,
        estimate_wind=bool(wind_table.get("estimate", False)),
        estimate_initial_state=bool(config["estimate_initial_state"]),
        # The configuration's names, as objects.
        solver=solver_named(config["optimizer"]),
        adjoint=ADJOINTS[config["jac"]],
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
        print(
            "jaxaero fit: the fit did not converge (see the report); try other start values, "
            'initial = "equation_error", or fewer params.',
            file=sys.stderr,
        )
        return 1
    return 0
