"""``sweep``: fly one maneuver through many sampled wind fields, in chunks, to a file.

A sweep is planned (settings checked, the flight and the file's manifest built), run
(the chunks not yet on disk flown over every device, each written as it finishes) and
gathered (the chunks joined into one dataset or file).
"""

import contextlib
import dataclasses
import math
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path

import diffrax
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import require_type
from ..models import AbstractModel
from ..sampling import WindDistribution
from ._distributed import connect_collectives
from ._flight import (
    Flight,
    broadcast,
    chunk_inputs,
    outcome_sizes,
    run_chunk,
    sample_sharding,
    state_dtype,
    to_host,
)
from ._outcomes import component_names, resolve_outcomes
from ._progress import Progress, SweepInterrupted, hint_cores
from ._result import SweepResult
from ._store import Store, check_out, chunk_dataset, file_attrs, manifest, write_error

_EXAMPLES = {
    "solver": "diffrax.Tsit5()",
    "stepsize_controller": "diffrax.PIDController(rtol=1e-6, atol=1e-6, safety=0.8)",
    "adjoint": "diffrax.ForwardMode()",
}


def sweep(
    model: AbstractModel,
    y0,
    wind: WindDistribution,
    *,
    n: int,
    t1: float,
    key=0,
    controls=None,
    outcomes=None,
    t0: float = 0.0,
    ts=None,
    save_paths: bool = False,
    sensitivities: bool = False,
    chunk_size: int = 1000,
    out=None,
    overwrite: bool = False,
    resume: bool = False,
    progress: bool | None = None,
    callback: Callable[[int, int, int], None] | None = None,
    solver: diffrax.AbstractSolver | None = None,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    max_steps: int = 16384,
    stepsize_controller: diffrax.AbstractStepSizeController | None = None,
    dt0: float | None = None,
    adjoint: diffrax.AbstractAdjoint | None = None,
    devices=None,
    config: Mapping | None = None,
) -> SweepResult:
    """Fly ``model`` through ``n`` wind fields sampled from ``wind``; reduce each to outcomes.

    Each chunk of flights is sharded over every JAX device (across processes too, after
    ``jax.distributed.initialize``) and written to ``out`` as it finishes, so memory
    stays bounded for any ``n`` and a killed sweep resumes from what it wrote.

    **Arguments:**

    - ``model``: a jaxaero model (``PointMassQuaternion``, ``SixDofSequential``, …).
    - ``y0``: the initial state, or a function ``wind_field -> state`` (e.g.
      ``lambda w: model.initial_state(airspeed=90.0, wind=w)``, so that the start is
      air-relative in each sampled wind).
    - ``wind``: a ``jaxaero.sampling.WindDistribution``.
    - ``n``: number of samples (≥ 1). ``t1``, ``t0``: flight time span, s.
    - ``key``: an integer seed in 0 … 2**64 − 1 (the key ``jax.random.PRNGKey(seed)``
      gives with 64-bit integers, whether or not ``jax_enable_x64`` is on) or a key from
      ``jax.random.PRNGKey`` / ``jax.random.key``. Sample *i* depends only on ``(key, i)``,
      so the result does not depend on ``chunk_size`` or on the devices.
    - ``controls``: as for ``simulate`` (schedule, autopilot, constant inputs).
    - ``outcomes``: built-in names (``OUTCOMES``: ``"final_altitude"``,
      ``"min_altitude"``, ``"max_load_factor"``, …; each with its units), ``(name, fn)``
      or ``(name, fn, units[, long_name])`` tuples, or a dict ``name -> fn`` or
      ``name -> (fn, units[, long_name])``; ``fn(trajectory)`` returns a scalar or a
      vector (flattened to ``name_0``, ``name_1``, …). Units are CF strings (``"m"``,
      ``"m s-1"``, ``"1"``), unknown (``""``) if not given. Default: final north, east and
      altitude, minimum altitude, maximum load factor. Outcomes of a failed flight are NaN.
    - ``ts``: save times (default 201 points over ``[t0, t1]``): at least 2, increasing,
      within ``[t0, t1]`` and the last at ``t1`` (the ``final_*`` outcomes are read at the
      last save, so that they are the end of the flight); extrema and the saved paths use
      them.
    - ``save_paths``: also keep each flight's position at ``ts``.
    - ``sensitivities``: also compute, per sample, the Jacobian of the outcomes
      with respect to the wind parameters (``jax.jacfwd`` through the solver with
      ``diffrax.ForwardMode``; costs roughly one extra flight per parameter).
    - ``chunk_size``: samples flown at once (rounded up to a multiple of the number of
      devices); memory is bounded by it, not by ``n`` (plus at most 256 MB of finished
      chunks' results kept for the final gather, so that it need not read them back).
    - ``out``: NetCDF path to write, ending in ``.nc``, in an existing folder (default:
      keep in memory); checked before anything is flown. Refuses to replace an existing
      file unless ``overwrite``; ``resume`` continues an interrupted sweep from
      ``out.partial`` (or returns ``out`` if it is complete), after checking that the
      settings and the fingerprint of the inputs match: the model, wind distribution,
      ``y0``, controls, solver options, outcomes and times, arrays by value (functions,
      such as a lambda ``y0`` or outcome, by qualified name and the values they close
      over: their code is not fingerprinted). Each chunk file carries the run's
      fingerprint and its sample range; on resume one that is unreadable (truncated),
      from another run or of another range is flown again, with a warning naming it.
      While a sweep writes ``out`` it holds ``out.lock`` (its pid): a second sweep of
      the same ``out`` is refused; a lock left by a process that is gone is taken over,
      with a warning. A failed write names its cause (a full disk, the file-size limit,
      the chunk folder removed, or the error itself).
    - ``progress``: report on stderr (default ``None``, as ``True``): one line while the
      chunk program compiles, then a progress bar when stderr is a terminal, otherwise
      a plain line (``sweep: 400/1000 flights (40 %) in 12 s, ETA 18 s``) every tenth of
      the flights or 10 s. Rate and ETA leave compilation out. ``False``: nothing.
    - ``callback(chunk_index, samples_done, n)``: called after each finished chunk.
    - ``solver``, ``rtol``, ``atol``, ``max_steps``, ``stepsize_controller``, ``dt0``,
      ``adjoint``: passed to ``simulate`` unchanged (e.g.
      ``stepsize_controller=diffrax.PIDController(rtol=1e-3, atol=1e-3, safety=0.8)``, or
      ``diffrax.ConstantStepSize()`` with ``dt0`` for fixed steps). With
      ``sensitivities`` the adjoint is ``diffrax.ForwardMode()`` (the default then; no
      other works). They are part of the settings a resumed sweep must match.
    - ``devices``: devices to shard each chunk over (default ``jax.devices()``: all
      devices of all processes). With several processes every process must call
      ``sweep`` with the same arguments; process 0 writes ``out``. JAX makes one CPU
      device unless ``XLA_FLAGS=--xla_force_host_platform_device_count=K`` is set before
      it starts (the command line sets one per core); on one CPU device of a many-core
      machine ``sweep`` warns once, saying so (pass ``devices`` to silence it).
    - ``config``: a JSON-serialisable description stored in the file and checked on
      resume (the command line stores its whole TOML configuration here).

    **Returns:** a ``SweepResult`` (``.dataset``, ``.summary()``, statistics).

    **Raises:** ``ValueError`` (one line naming the argument and the fix) for arguments it
    cannot run with, before anything is flown; ``SweepInterrupted`` (a
    ``KeyboardInterrupt``) on Ctrl-C, saying how many flights are saved in
    ``out.partial`` and that ``resume=True`` finishes the sweep.
    """
    _check_sweep(model, wind, n, chunk_size, t0, t1, overwrite, resume)
    _check_simulate_options(solver, stepsize_controller, adjoint, dt0, sensitivities)
    _check_ts(ts, t0, t1)
    if out is not None and jax.process_count() == 1:
        check_out(Path(out))  # with several processes process 0 checks it, in Store.prepare
    key, seed = _key_and_seed(key)
    resolve_outcomes(outcomes)  # an unknown outcome is refused before the compiling line
    default_devices = devices is None
    devices = list(jax.devices() if devices is None else devices)
    report = Progress(int(n), show=(progress is None or bool(progress)) and _writer())
    if _will_fly(out, overwrite, resume):
        if default_devices:
            hint_cores()
        report.compiling(len(devices))
    flight = make_flight(
        model,
        y0,
        wind,
        key=key,
        controls=controls,
        outcomes=outcomes,
        t0=t0,
        t1=t1,
        ts=ts,
        save_paths=save_paths,
        sensitivities=sensitivities,
        solver=solver,
        rtol=rtol,
        atol=atol,
        max_steps=max_steps,
        stepsize_controller=stepsize_controller,
        dt0=dt0,
        adjoint=adjoint,
    )
    plan = _plan(
        flight,
        np.asarray(flight.ts),
        n=int(n),
        key=key,
        seed=seed,
        chunk_size=chunk_size,
        num_devices=len(devices),
        config=config,
    )
    store = None
    if out is not None:
        store = Store(Path(out), plan.manifest, overwrite=overwrite, resume=resume)
    try:
        # Across processes: every process in step, and the cross-process connections made
        # now, before a process that compiles longer than another can time out Gloo's
        # fixed 30 s rendezvous at the first gather (a no-op in one process).
        connect_collectives(devices)
        done = _chunks_done(store, plan.num_chunks)
        if done is None:
            return SweepResult.open(store.out) if _writer() else SweepResult(None, store.out)
        try:
            kept = _run(plan, store, done, devices, report=report, callback=callback)
            return _gather(plan, store, kept)
        except KeyboardInterrupt as e:
            raise _interrupted(plan, store, done).with_traceback(e.__traceback__) from None
    finally:
        if store is not None:
            store.release()  # out.lock, on success, error and Ctrl-C alike


def make_flight(
    model,
    y0,
    wind,
    *,
    key,
    controls=None,
    outcomes=None,
    t0: float = 0.0,
    t1: float,
    ts=None,
    save_paths: bool = False,
    sensitivities: bool = False,
    solver=None,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    max_steps: int = 16384,
    stepsize_controller=None,
    dt0=None,
    adjoint=None,
) -> Flight:
    """The ``Flight`` that ``sweep`` flies for these arguments (``key`` a raw key)."""
    dtype = state_dtype(y0, wind, key)
    ts = jnp.linspace(t0, t1, 201, dtype=dtype) if ts is None else jnp.asarray(ts, dtype)
    return Flight(
        model=model,
        y0=y0,
        wind=wind,
        controls=controls,
        outcome_fns=resolve_outcomes(outcomes),
        ts=tuple(float(x) for x in np.asarray(ts)),
        t0=float(t0),
        t1=float(t1),
        dtype=jnp.dtype(dtype),
        solver=diffrax.Tsit5() if solver is None else solver,
        stepsize_controller=stepsize_controller,
        adjoint=diffrax.ForwardMode() if sensitivities and adjoint is None else adjoint,
        rtol=float(rtol),
        atol=float(atol),
        dt0=None if dt0 is None else float(dt0),
        max_steps=int(max_steps),
        save_paths=bool(save_paths),
        sensitivities=bool(sensitivities),
    )


def _will_fly(out, overwrite: bool, resume: bool) -> bool:
    """Whether the sweep flies (not when ``out`` exists: complete, resumed, or refused)."""
    return out is None or overwrite or not Path(out).exists()


def _writer() -> bool:
    """Whether this process writes the results (process 0)."""
    return jax.process_index() == 0


# --------------------------------------------------------------------------------------
# Plan


def _check_sweep(model, wind, n, chunk_size, t0, t1, overwrite, resume):
    """Raise ``ValueError`` for arguments ``sweep`` cannot run with, saying what to pass."""
    require_type(model, AbstractModel, "sweep(model, ...): model must be a jaxaero model")
    require_type(
        wind, WindDistribution, "sweep(..., wind): wind must be a jaxaero.sampling.WindDistribution"
    )
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"sweep(n=...): the number of samples must be an integer ≥ 1; got {n!r}.")
    if (
        isinstance(chunk_size, bool)
        or not isinstance(chunk_size, int | np.integer)
        or chunk_size < 1
    ):
        raise ValueError(f"sweep(chunk_size=...): must be an integer ≥ 1; got {chunk_size!r}.")
    if not float(t1) > float(t0):
        raise ValueError(f"sweep: t1 must be greater than t0; got t0={t0}, t1={t1}.")
    if overwrite and resume:
        raise ValueError("sweep: choose overwrite=True or resume=True, not both.")


def _check_simulate_options(solver, stepsize_controller, adjoint, dt0, sensitivities):
    """Raise ``ValueError`` for options ``simulate`` would not take, saying what to pass."""
    for name, value, kind in (
        ("solver", solver, diffrax.AbstractSolver),
        ("stepsize_controller", stepsize_controller, diffrax.AbstractStepSizeController),
        ("adjoint", adjoint, diffrax.AbstractAdjoint),
    ):
        if value is not None and not isinstance(value, kind):
            raise ValueError(
                f"sweep({name}=...): must be a diffrax.{kind.__name__} (e.g. "
                f"{_EXAMPLES[name]}) or None for simulate's default; got {type(value).__name__}."
            )
    if dt0 is not None and not float(dt0) > 0:
        raise ValueError(f"sweep(dt0=...): the initial (or fixed) step must be > 0 s; got {dt0!r}.")
    if sensitivities and adjoint is not None and not isinstance(adjoint, diffrax.ForwardMode):
        raise ValueError(
            "sweep(sensitivities=True): the Jacobian is taken in forward mode, which needs "
            "adjoint=diffrax.ForwardMode(); leave adjoint unset (that is the default then)."
        )


def _check_ts(ts, t0, t1):
    """Raise ``ValueError`` unless ``ts`` (if given) are ≥ 2 increasing times ending at ``t1``."""
    if ts is None:
        return
    try:
        times = np.asarray(ts, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"sweep(ts=...): must be a 1-D array of save times, s; got {type(ts).__name__}."
        ) from None
    hint = "e.g. ts=jnp.linspace(t0, t1, 201)"
    if times.ndim != 1 or times.size < 2:
        raise ValueError(
            f"sweep(ts=...): give at least 2 save times, the last at t1 (the final_* outcomes "
            f"are read at the last save; {hint}); got {times.size} time(s)."
        )
    if not np.all(np.isfinite(times)) or not np.all(np.diff(times) > 0):
        raise ValueError(f"sweep(ts=...): the save times must be finite and increase ({hint}).")
    tol = 8 * float(np.finfo(np.float32).eps) * max(1.0, abs(float(t0)), abs(float(t1)))
    if times[0] < float(t0) - tol or abs(times[-1] - float(t1)) > tol:
        raise ValueError(
            f"sweep(ts=...): the save times must lie in [t0, t1] and end at t1 = {float(t1):g} s "
            f"(the final_* outcomes are read at the last save; {hint}); got "
            f"{times[0]:g} … {times[-1]:g} s."
        )


SEED_LIMIT = 2**64
"""Integer seeds are 0 … 2**64 − 1: the two 32-bit words of a raw ``uint32[2]`` key."""


def seed_key(seed: int) -> jax.Array:
    """The raw ``uint32[2]`` key of an integer seed: ``[seed >> 32, seed & (2**32 − 1)]``.

    That is ``jax.random.PRNGKey(seed)`` with 64-bit integers, built without it, so that a
    seed gives the same key whether or not ``jax_enable_x64`` is on (without it
    ``PRNGKey`` keeps only the low 32 bits: seeds 0 and 2**32 would draw the same
    samples) and for seeds ≥ 2**63, which ``PRNGKey`` cannot take.
    """
    seed = int(seed)
    return jnp.asarray(np.asarray([seed >> 32, seed & 0xFFFFFFFF], dtype=np.uint32))


def _key_and_seed(key) -> tuple[jax.Array, int | None]:
    """``sweep(key=...)`` as a raw ``uint32[2]`` key, and the seed when an integer was given."""
    usage = (
        "pass an integer seed in 0 … 2**64 − 1 (e.g. key=0) or a key from jax.random.PRNGKey(seed)"
    )
    if isinstance(key, bool | np.bool_):
        raise ValueError(f"sweep(key=...): {usage}; got the boolean {key!r}.")
    if isinstance(key, int | np.integer):
        if not 0 <= int(key) < SEED_LIMIT:
            raise ValueError(f"sweep(key=...): {usage}; got {int(key)}, out of that range.")
        return seed_key(int(key)), int(key)
    if key is None or isinstance(key, str | bytes | float | complex | np.floating):
        raise ValueError(f"sweep(key=...): {usage}; got the {type(key).__name__} {key!r}.")
    try:
        key = jnp.asarray(key)
    except (TypeError, ValueError):
        raise ValueError(f"sweep(key=...): {usage}; got a {type(key).__name__}.") from None
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    if key.shape != (2,) or key.dtype != jnp.uint32:
        raise ValueError(
            "sweep(key=...): pass an integer seed or a key from jax.random.PRNGKey(seed); got "
            f"an array of shape {key.shape} and dtype {key.dtype}."
        )
    return key, None


@dataclasses.dataclass(frozen=True)
class _Plan:
    """A checked sweep: what to fly, in which chunks, and what the files record."""

    flight: Flight
    ts: np.ndarray
    key: jax.Array
    n: int
    chunk_size: int
    num_chunks: int
    outcomes: list[str]
    scales: dict[str, float]
    manifest: dict
    attrs: dict

    def start(self, index: int) -> int:
        """The first sample of chunk ``index``."""
        return index * self.chunk_size

    def count(self, index: int) -> int:
        """The number of samples in chunk ``index`` (the last one may be short)."""
        return min(self.chunk_size, self.n - self.start(index))


def _plan(flight: Flight, ts, *, n, key, seed, chunk_size, num_devices, config) -> _Plan:
    """Chunks of ``chunk_size`` rounded up to a multiple of ``num_devices``; outcome names."""
    chunk = num_devices * math.ceil(min(int(chunk_size), n) / num_devices)
    outcomes = component_names(
        flight.outcome_fns, outcome_sizes(flight, key), parameters=flight.wind.names
    )
    record = manifest(
        flight, n=n, chunk_size=chunk, key=key, seed=seed, outcomes=outcomes, config=config
    )
    return _Plan(
        flight=flight,
        ts=ts,
        key=key,
        n=n,
        chunk_size=chunk,
        num_chunks=math.ceil(n / chunk),
        outcomes=outcomes,
        scales={k: float(v) for k, v in flight.wind.scales().items()},
        manifest=record,
        attrs=file_attrs(record),
    )


# --------------------------------------------------------------------------------------
# Run


def _chunks_done(store: Store | None, num_chunks: int) -> np.ndarray | None:
    """Which chunks are on disk already; ``None`` if the result file is complete.

    Process 0 decides (the others may not see its disk) and tells the others; a refusal
    (existing file, other settings, another sweep's lock) raises on every process. What
    the store noted (chunk files to fly again, a stale lock taken over) is warned.
    """
    status = np.zeros(num_chunks + 1, np.int32)
    error = None
    if _writer() and store is not None:
        try:
            state, done = store.prepare(num_chunks)
            status[:-1] = done
            status[-1] = 1 if state == "complete" else 0
        except (FileExistsError, ValueError, OSError) as e:
            error = e
            status[-1] = -1
        for note in store.notes:
            warnings.warn(note, UserWarning, stacklevel=3)
    status = broadcast(status)
    if status[-1] == -1:
        raise (
            error
            if error is not None
            else RuntimeError("sweep: process 0 refused to run the sweep (see its message).")
        )
    return None if status[-1] == 1 else status[:-1].astype(bool)


def _saved(plan: _Plan, done: np.ndarray) -> int:
    """The number of flights in the chunks ``done``."""
    return int(sum(plan.count(i) for i in range(plan.num_chunks) if done[i]))


def _interrupted(plan: _Plan, store: Store | None, done: np.ndarray) -> SweepInterrupted:
    """What a Ctrl-C leaves: the flights in the chunk files written (``done``), and where."""
    if store is None:
        return SweepInterrupted(0, plan.n, None)
    out_exists = _writer() and store.out.exists()
    return SweepInterrupted(_saved(plan, done), plan.n, store.partial, out_exists)


def _run(
    plan: _Plan, store: Store | None, done: np.ndarray, devices, *, report: Progress, callback
) -> list:
    """Fly the chunks not ``done``; each is written to ``store`` (or kept, returned) at once.

    With one process, chunk i+1 is dispatched (JAX runs it asynchronously) before chunk i
    is gathered and written, so the host's work overlaps the devices'. Only one chunk is
    ever running (several programs with cross-device collectives in flight at once can
    starve each other of XLA:CPU threads). With several processes the gather is itself a
    collective, so chunks go strictly one at a time.

    ``done`` is updated as chunks are written (it says what an interrupt leaves on disk).
    The first chunk's call compiles the program; ``report`` starts its clock after it.
    """
    kept = []
    sharding = sample_sharding(devices)

    def finish(index: int, outputs):
        _write(plan, store, index, outputs, kept, int(done.sum()))
        done[index] = True
        report.update(plan.count(index))
        if callback is not None:
            callback(index, plan.start(index) + plan.count(index), plan.n)

    single = jax.process_count() == 1
    pending = None
    first = True
    with contextlib.closing(report):
        for i in range(plan.num_chunks):
            if done[i]:
                continue
            params, keys = chunk_inputs(
                plan.flight.wind, plan.key, plan.start(i), plan.chunk_size, sharding
            )
            if pending is not None:
                jax.block_until_ready(pending[1])
            outputs = run_chunk(plan.flight, params, keys)
            if first:
                report.started(_saved(plan, done))
                first = False
            if pending is not None:
                finish(*pending)
            pending = (i, outputs)
            if not single:
                finish(*pending)
                pending = None
        if pending is not None:
            finish(*pending)
    return kept


def _write(plan: _Plan, store: Store | None, index: int, outputs, kept: list, num_done: int):
    """Bring one flown chunk to the host; process 0 writes it to ``store`` or keeps it.

    A failed write raises on every process (so that none waits in a collective).
    """
    params, values, aux = jax.tree.map(to_host, outputs)
    error = None
    if _writer():
        ds = chunk_dataset(
            plan.start(index),
            plan.count(index),
            params,
            values,
            aux,
            parameters=plan.flight.wind.names,
            outcomes=plan.outcomes,
            ts=plan.ts,
            scales=plan.scales,
            attrs=plan.attrs,
        )
        if store is None:
            kept.append(ds)
        else:
            try:
                store.write_chunk(index, ds)
            except (OSError, RuntimeError) as e:  # netCDF4: RuntimeError('NetCDF: HDF error')
                error = write_error(e, store.partial, num_done, plan.num_chunks, ds.nbytes)
    if store is not None and jax.process_count() > 1:
        failed = broadcast(np.asarray([error is not None], np.int32))[0]
        if failed and error is None:
            error = RuntimeError("sweep: process 0 could not write the results.")
    if error is not None:
        raise error


# --------------------------------------------------------------------------------------
# Gather


def _gather(plan: _Plan, store: Store | None, kept: list) -> SweepResult:
    """The result: the chunks kept in memory joined, or the chunk files joined into ``out``.

    Only process 0 holds the data; the others get a ``SweepResult`` without a dataset.
    """
    if not _writer():
        return SweepResult(None, None if store is None else store.out)
    if store is None:
        import xarray as xr

        ds = xr.concat(kept, dim="sample", data_vars="minimal", coords="minimal")
        ds.attrs.update(plan.attrs)
        return SweepResult(ds)
    try:
        store.finish(plan.n, plan.num_chunks, plan.attrs)
    except (OSError, RuntimeError) as e:  # netCDF4: RuntimeError('NetCDF: HDF error')
        raise write_error(
            e, store.partial, plan.num_chunks, plan.num_chunks, _size(store, plan)
        ) from e
    return SweepResult.open(store.out)


def _size(store: Store, plan: _Plan) -> int:
    """About the bytes of the whole result file (to tell a full disk from other causes)."""
    try:
        return int(store.read_chunk(0).nbytes) * plan.num_chunks
    except Exception:
        return 0
