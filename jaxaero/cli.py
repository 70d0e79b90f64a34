"""The ``jaxaero`` command line: ``sweep``, ``simulate`` and ``fit``.

    jaxaero sweep [--config FILE] [--n N] [--seed S] [--out PATH] [--overwrite] [--resume]
                  [--coordinator HOST:PORT --num-processes P --process-id I
                   [--distributed-timeout S]]
    jaxaero simulate [--config FILE] [--seed S] [--out PNG] [--overwrite]
    jaxaero fit CONFIG.toml [--out DIR] [--overwrite]

``jaxaero sweep`` with no arguments runs the built-in scenario (the aerobatic
aircraft flying a Half-Cuban Eight through 1 000 sampled shear + gust +
turbulence fields), prints a summary table and writes ``sweep.nc`` and PNG
plots in ``sweep_plots/``. ``jaxaero sweep --print-config`` prints that
scenario as TOML, to edit into your own ``--config`` file.

Exit status 0 on success; on a refusal or an error, one line on stderr saying
why, and status 1 (2 for a malformed command line). Ctrl-C: one line saying how many
flights are saved and that ``--resume`` finishes the sweep; status 130. Warnings (a
chunk file flown again on resume, a stale lock taken over) are one line each,
``jaxaero sweep: warning: ...``. The output paths are checked before anything is
flown: ``sweep --out`` a ``.nc`` file in an existing folder, ``simulate --out`` a
``.png`` file.

The help texts (``jaxaero sweep --help``) are plain text: no reStructuredText markup.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

import jax

from ._simulate import simulate
from ._sweep import OUTCOMES, SweepInterrupted, result_code, result_name, sweep
from ._sweep._distributed import DEFAULT_TIMEOUT
from ._sweep._distributed import check_arguments as check_processes
from ._sweep._distributed import start as start_processes
from ._sweep._driver import seed_key
from ._sweep._store import check_out
from .plotting import plot_sweep, plot_trajectory

_COMMANDS = {  # name: (help, description, epilog), plain text (argparse prints it as is)
    "sweep": (
        "Monte Carlo sweep of a maneuver through sampled wind fields",
        "Fly a maneuver through N sampled wind fields; write a NetCDF result file, a summary "
        "and plots. With no arguments: the built-in Half-Cuban Eight scenario.",
        "Progress goes to stderr: a line while the flight program compiles, then a bar on a "
        "terminal, or else a line every tenth of the flights or 10 s. Finished chunks are "
        "saved in OUT.partial as they finish; after Ctrl-C or a crash, rerun the same command "
        "with --resume to fly only the rest. On a CPU-only machine the sweep uses one XLA "
        "device per core (set XLA_FLAGS=--xla_force_host_platform_device_count=K to choose K).",
    ),
    "simulate": (
        "fly one flight of a scenario and plot it",
        "Fly the scenario once, through the mean of its wind distribution (one turbulence "
        "realisation from the seed), print its outcomes and plot it.",
        "The scenario is the one jaxaero sweep flies (--config FILE, or the built-in one; "
        "jaxaero sweep --print-config prints it).",
    ),
}


def _scenario_parser(sub, name: str) -> argparse.ArgumentParser:
    """The subcommand ``name`` of ``_COMMANDS``, on a scenario read from ``--config``."""
    summary, description, epilog = _COMMANDS[name]
    p = sub.add_parser(name, help=summary, description=description, epilog=epilog)
    p.add_argument("--config", type=Path, help="scenario TOML file (default: built-in scenario)")
    return p


def _sweep_parser(sub):
    p = _scenario_parser(sub, "sweep")
    p.add_argument("--n", type=int, help="number of wind fields (overrides [sweep] n)")
    p.add_argument("--seed", type=int, help="random seed (overrides [sweep] seed)")
    p.add_argument("--out", type=Path, help="result file, ending in .nc (overrides [output] path)")
    p.add_argument("--plots", type=str, help="plot folder, '' for none (overrides [output] plots)")
    p.add_argument("--chunk-size", type=int, help="flights per chunk (overrides [sweep])")
    p.add_argument("--overwrite", action="store_true", help="replace an existing result file")
    p.add_argument("--resume", action="store_true", help="finish an interrupted sweep")
    p.add_argument(
        "--no-progress", action="store_true", help="no progress on stderr (bar or lines)"
    )
    p.add_argument("--print-config", action="store_true", help="print the scenario TOML and exit")
    p.add_argument("--coordinator", help="HOST:PORT of process 0 (jax.distributed)")
    p.add_argument("--num-processes", type=int, help="number of processes (jax.distributed)")
    p.add_argument("--process-id", type=int, help="this process's index (jax.distributed)")
    p.add_argument(
        "--distributed-timeout",
        type=float,
        default=DEFAULT_TIMEOUT,
        metavar="SECONDS",
        help="how long each process waits for the coordinator and for the other processes "
        f"at start-up (default {DEFAULT_TIMEOUT} s)",
    )
    p.set_defaults(func=_sweep)


def _simulate_parser(sub):
    p = _scenario_parser(sub, "simulate")
    p.add_argument("--seed", type=int, help="turbulence realisation seed")
    p.add_argument("--out", type=Path, default=Path("flight.png"), help="plot file, ending in .png")
    p.add_argument("--overwrite", action="store_true", help="replace an existing plot")
    p.set_defaults(func=_simulate)


def _overrides(args) -> dict:
    sweep, output = {}, {}
    if getattr(args, "n", None) is not None:
        sweep["n"] = args.n
    if getattr(args, "seed", None) is not None:
        sweep["seed"] = args.seed
    if getattr(args, "chunk_size", None) is not None:
        sweep["chunk_size"] = args.chunk_size
    if getattr(args, "plots", None) is not None:
        output["plots"] = args.plots
    out = {}
    if sweep:
        out["sweep"] = sweep
    if output:
        out["output"] = output
    return out


def _enable_x64():
    # The command line is an application: it chooses double precision for its flights.
    jax.config.update("jax_enable_x64", True)


def _distributed(args):
    """``jax.distributed`` started (if asked for), the processes in step; one line if not.

    The processes meet on the coordinator's port, start ``jax.distributed`` and make their
    cross-process connections together, each wait bounded by --distributed-timeout, so
    that one compiling longer than another cannot time out Gloo's fixed 30 s rendezvous.
    """
    if check_processes(args.coordinator, args.num_processes, args.process_id):
        start_processes(
            args.coordinator, args.num_processes, args.process_id, timeout=args.distributed_timeout
        )


def _plot_files(folder: Path, prefix: str) -> list[Path]:
    names = ("trajectories", "footprint", "histograms", "sensitivity")
    return [folder / f"{prefix}_{k}.png" for k in names]


def _cpu_devices():
    """One XLA host device per core for a single-process sweep (unless XLA_FLAGS says otherwise).

    On a CPU-only machine XLA's intra-op threads leave cores idle on these small
    per-sample programs; sharding the batch over one device per core is faster (see
    benchmarks/bench_point_mass.py). Has no effect on GPU platforms, nor once JAX has
    started.
    """
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" not in flags:
        count = os.cpu_count() or 1
        os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={count}".strip()


def _sweep(args) -> int:
    from ._config import _scenario as scenario_mod

    if args.print_config:
        if args.config is not None:
            print(Path(args.config).read_text())
        else:
            print(scenario_mod.default_toml())
        return 0
    if args.overwrite and args.resume:
        raise ValueError("choose --overwrite or --resume, not both")
    if args.out is not None and not args.process_id:  # process 0 writes it
        check_out(args.out, "--out")  # before the scenario's trim compiles anything
    if args.coordinator is None:
        _cpu_devices()
    _distributed(args)
    _enable_x64()
    scen = scenario_mod.load(args.config, overrides=_overrides(args))
    out = Path(args.out) if args.out is not None else Path(scen.settings["output"]["path"])
    if args.out is None and jax.process_index() == 0:
        check_out(out, "[output] path")
    plots = scen.settings["output"]["plots"]
    plot_dir = Path(plots) if plots else None
    writer = jax.process_index() == 0
    if writer and plot_dir is not None and not (args.overwrite or args.resume):
        existing = [p for p in _plot_files(plot_dir, out.stem) if p.exists()]
        if existing:
            raise FileExistsError(
                f"{existing[0]} exists; pass --overwrite to replace the plots, or choose "
                "[output] plots"
            )
    if writer and out.exists() and not (args.overwrite or args.resume):
        raise FileExistsError(f"{out} exists; pass --overwrite to replace it, or --resume")

    t = time.perf_counter()
    result = sweep(
        scen.model,
        scen.initial_state,
        scen.wind,
        out=out,
        overwrite=args.overwrite,
        resume=args.resume,
        progress=not args.no_progress,
        **scen.sweep_kwargs(),
    )
    elapsed = time.perf_counter() - t
    if not writer:
        return 0
    n = result.dataset.sizes["sample"]
    print(result.summary())
    if result.dataset.attrs.get("chunk_size"):
        print(
            f"{n} flights in {elapsed:.1f} s (compilation included) on {len(jax.devices())} "
            f"device(s), {jax.process_count()} process(es)"
        )
    print(f"results: {out}")
    if plot_dir is not None:
        try:
            written = plot_sweep(
                result.dataset, plot_dir, prefix=out.stem, overwrite=args.overwrite or args.resume
            )
        except KeyboardInterrupt:
            raise KeyboardInterrupt(
                f"interrupted while plotting; {out} is complete; rerun with --resume to plot it"
            ) from None
        for p in written:
            print(f"plot: {p}")
    return 0


def _check_plot_path(path: Path):
    """Refuse a ``simulate --out`` that ``plot_trajectory`` could not write, before flying."""
    if path.is_dir():
        raise ValueError(
            f"--out: {path} is a folder; give a PNG file path (e.g. {path / 'flight.png'})"
        )
    if path.suffix.lower() != ".png":
        raise ValueError(f"--out: the plot is a PNG file and its name must end in .png; got {path}")


def _simulate(args) -> int:
    _check_plot_path(Path(args.out))
    if Path(args.out).exists() and not args.overwrite:
        raise FileExistsError(f"{args.out} exists; pass --overwrite to replace it")
    _enable_x64()
    from ._config import _scenario as scenario_mod

    overrides = {"sweep": {"seed": args.seed}} if args.seed is not None else None
    scen = scenario_mod.load(args.config, overrides=overrides)
    key = seed_key(scen.settings["sweep"]["seed"])
    field = scen.wind.field(scenario_mod.mean_parameters(scen.wind), key)
    ts = jax.numpy.linspace(0.0, scen.t1, scen.settings["solver"]["num_times"])
    s = scen.settings["solver"]
    tr = simulate(
        scen.model,
        scen.initial_state(field),
        t1=scen.t1,
        wind=field,
        controls=scen.controls,
        ts=ts,
        rtol=s["rtol"],
        atol=s["atol"],
        max_steps=s["max_steps"],
        throw=False,
    )
    if not bool(tr.success):
        print(f"the flight failed: {result_name(result_code(tr))}")
    for name in scen.settings["sweep"]["outcomes"]:
        value = OUTCOMES[name][0](tr)
        print(f"{name}: {jax.numpy.round(value, 3)}")
    title = (
        f"{scen.settings['aircraft']['name']} {scen.settings['maneuver']['name']} "
        f"({scen.settings['model']['type']}), mean wind"
    )
    for p in plot_trajectory(tr, args.out, title=title, overwrite=args.overwrite):
        print(f"plot: {p}")
    return 0 if bool(tr.success) else 1


def _interrupted(e: KeyboardInterrupt) -> str:
    """What a Ctrl-C kept and how to finish, in the command line's option names."""
    if isinstance(e, SweepInterrupted):
        return e.describe(resume="--resume", overwrite="--overwrite")
    return str(e) or "interrupted"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="jaxaero", description="Differentiable flight simulation through wind, in JAX."
    )
    sub = parser.add_subparsers(dest="command", metavar="{sweep,simulate,fit}")
    _sweep_parser(sub)
    _simulate_parser(sub)
    from ._identify import add_fit_parser, fit_command

    add_fit_parser(sub)
    sub.choices["fit"].set_defaults(func=fit_command)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2

    def show(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split()).removeprefix("sweep: ")
        print(f"jaxaero {args.command}: warning: {text}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = show  # one line each, as the errors
            return int(args.func(args) or 0)
    except KeyboardInterrupt as e:
        print(f"jaxaero: {_interrupted(e)}", file=sys.stderr)
        return 130
    except (ValueError, FileExistsError, FileNotFoundError, RuntimeError, OSError) as e:
        message = " ".join(str(e).split())
        print(f"jaxaero {args.command}: error: {message}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
