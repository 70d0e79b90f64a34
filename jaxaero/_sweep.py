"""Monte Carlo sweeps: fly one maneuver through many sampled wind fields.

``sweep`` samples wind fields from a ``jaxaero.sampling.WindDistribution``,
flies them in chunks (so memory stays bounded for any N), shards each chunk
over every JAX device (across processes too, after
``jax.distributed.initialize``), reduces each flight to scalar outcomes,
optionally takes the Jacobian of the outcomes with respect to the wind
parameters, and writes everything to a NetCDF file as it goes. A killed
sweep resumes from what it wrote.

On disk, while a sweep runs, ``OUT.partial/`` holds one NetCDF file per
finished chunk (each written to a temporary name and renamed, so a chunk
file is either complete or absent) and a ``manifest.json``; when every chunk
is done they are gathered into ``OUT`` (again written under a temporary name
and renamed) and the directory is removed. A disk that fills up therefore
never leaves a corrupted file: the chunks finished before it stay readable
and ``resume=True`` carries on from them.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import errno
import hashlib
import json
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .models import AbstractModel
from .sampling import WindDistribution
from ._simulate import Trajectory, simulate

__all__ = [
    "OUTCOMES",
    "SweepResult",
    "gate_miss",
    "result_name",
    "sweep",
]


# --------------------------------------------------------------------------------------
# Outcomes


def _final_position(tr: Trajectory):
    return tr.position_ned[-1]


def _interp_time(tr: Trajectory, values, time):
    return jnp.interp(jnp.asarray(time, tr.ts.dtype), tr.ts, values)


def gate_miss(time: float, north: float, east: float, down: float) -> Callable:
    """An outcome: distance (m) at ``time`` (s) from the gate point ``(north, east, down)``.

    The position is interpolated linearly between the saved times ``ts``, so save
    densely enough around the gate.
    """
    point = np.asarray([north, east, down], dtype=float)

    def miss(tr: Trajectory):
        p = jnp.stack([_interp_time(tr, tr.position_ned[:, i], time) for i in range(3)])
        return jnp.linalg.norm(p - jnp.asarray(point, p.dtype))

    return miss


OUTCOMES: dict[str, tuple[Callable[[Trajectory], Any], tuple[str, ...] | None]] = {
    "final_position": (_final_position, ("final_north", "final_east", "final_down")),
    "final_north": (lambda tr: tr.position_ned[-1, 0], None),
    "final_east": (lambda tr: tr.position_ned[-1, 1], None),
    "final_down": (lambda tr: tr.position_ned[-1, 2], None),
    "final_altitude": (lambda tr: tr.altitude[-1], None),
    "final_airspeed": (lambda tr: tr.airspeed[-1], None),
    "min_altitude": (lambda tr: jnp.min(tr.altitude), None),
    "max_altitude": (lambda tr: jnp.max(tr.altitude), None),
    "min_airspeed": (lambda tr: jnp.min(tr.airspeed), None),
    "max_airspeed": (lambda tr: jnp.max(tr.airspeed), None),
    "max_load_factor": (lambda tr: jnp.max(tr.load_factor), None),
    "min_load_factor": (lambda tr: jnp.min(tr.load_factor), None),
    "max_alpha": (lambda tr: jnp.max(tr.alpha), None),
    "max_abs_beta": (lambda tr: jnp.max(jnp.abs(tr.beta)), None),
}
"""Built-in outcomes by name: ``name -> (function of a Trajectory, component names)``.

Extrema are taken over the saved times ``ts``, so their resolution is that of ``ts``."""


def _resolve_outcomes(outcomes) -> tuple[tuple[str, Callable], ...]:
    """``[(name, fn)]`` with vector-valued built-ins kept whole (expanded after evaluation)."""
    if outcomes is None:
        outcomes = ["final_position", "min_altitude", "max_load_factor"]
    if isinstance(outcomes, str):
        outcomes = [outcomes]
    items: list[tuple[str, Callable]] = []
    if isinstance(outcomes, Mapping):
        iterable = outcomes.items()
    else:
        iterable = []
        for entry in outcomes:
            if isinstance(entry, str):
                if entry not in OUTCOMES:
                    raise ValueError(
                        f"sweep(outcomes=...): unknown outcome {entry!r}; built-in outcomes are "
                        f"{sorted(OUTCOMES)}, or pass a dict name -> function(trajectory)."
                    )
                iterable.append((entry, OUTCOMES[entry][0]))
            elif isinstance(entry, tuple) and len(entry) == 2 and callable(entry[1]):
                iterable.append(entry)
            else:
                raise ValueError(
                    "sweep(outcomes=...): each entry must be a built-in outcome name or a "
                    f"(name, function) pair; got {entry!r}."
                )
    for name, fn in iterable:
        if not isinstance(name, str) or not name.isidentifier():
            raise ValueError(
                f"sweep(outcomes=...): outcome names must be identifiers (letters, digits, _); "
                f"got {name!r}."
            )
        if not callable(fn):
            raise ValueError(f"sweep(outcomes=...): outcome {name!r} must be callable(trajectory).")
        items.append((name, fn))
    if not items:
        raise ValueError("sweep(outcomes=...): give at least one outcome.")
    return tuple(items)


def _component_names(name: str, size: int) -> tuple[str, ...]:
    if name in OUTCOMES and OUTCOMES[name][1] is not None and len(OUTCOMES[name][1]) == size:
        return OUTCOMES[name][1]
    if size == 1:
        return (name,)
    return tuple(f"{name}_{i}" for i in range(size))


# --------------------------------------------------------------------------------------
# Result codes


def result_name(code: int) -> str:
    """The diffrax result name of an integer result code (``0`` → ``"successful"``)."""
    names = list(getattr(diffrax.RESULTS, "_name_to_item", {}))
    code = int(code)
    return names[code] if 0 <= code < len(names) else f"code {code}"


def _result_code(result) -> Array:
    return jnp.asarray(getattr(result, "_value", result), jnp.int32)


Array = jax.Array


# --------------------------------------------------------------------------------------
# The per-sample flight and the compiled chunk


class _Flight(eqx.Module):
    """Everything that defines one flight, except the sampled wind (static parts hashed)."""

    model: AbstractModel
    y0: Any
    wind: WindDistribution
    controls: Any
    outcome_fns: tuple = eqx.field(static=True)
    # Times as static Python floats: constants in the compiled chunk (traced times made
    # the chunk program ~13 % slower than the same flight with its times closed over).
    ts: tuple = eqx.field(static=True)
    t0: float = eqx.field(static=True)
    t1: float = eqx.field(static=True)
    dtype: Any = eqx.field(static=True)
    # simulate's options. Solver, step-size controller and adjoint are modules: their
    # arrays (e.g. a controller's step_ts) are traced, their other leaves static.
    solver: Any
    stepsize_controller: Any
    adjoint: Any
    rtol: float = eqx.field(static=True)
    atol: float = eqx.field(static=True)
    dt0: float | None = eqx.field(static=True)
    max_steps: int = eqx.field(static=True)
    save_paths: bool = eqx.field(static=True)
    sensitivities: bool = eqx.field(static=True)

    def outcome_list(self, params, key):
        """Each outcome, flattened, and the auxiliary per-flight data."""
        field = self.wind.field(params, key)
        y0 = self.y0(field) if callable(self.y0) else self.y0
        tr = simulate(
            self.model,
            y0,
            t0=jnp.asarray(self.t0, self.dtype),
            t1=jnp.asarray(self.t1, self.dtype),
            wind=field,
            controls=self.controls,
            ts=jnp.asarray(self.ts, self.dtype),
            solver=self.solver,
            rtol=self.rtol,
            atol=self.atol,
            dt0=self.dt0,
            max_steps=self.max_steps,
            throw=False,
            adjoint=self.adjoint,
            stepsize_controller=self.stepsize_controller,
        )
        values = tuple(jnp.ravel(jnp.asarray(fn(tr), tr.ts.dtype)) for _, fn in self.outcome_fns)
        aux = {"result": _result_code(tr.result), "num_steps": tr.stats["num_steps"]}
        if self.save_paths:
            aux["path"] = tr.position_ned
        return values, aux

    def _outcomes(self, params, key):
        values, aux = self.outcome_list(params, key)
        return jnp.concatenate(values), aux

    def __call__(self, params, key):
        if self.sensitivities:
            jac, (values, aux) = jax.jacfwd(
                lambda p: (lambda v, a: (v, (v, a)))(*self._outcomes(p, key)), has_aux=True
            )(params)
            aux["sensitivity"] = jnp.stack([jac[name] for name in self.wind.names], axis=-1)
        else:
            values, aux = self._outcomes(params, key)
        ok = aux["result"] == 0
        nan = jnp.asarray(jnp.nan, values.dtype)
        # A failed flight's outcomes are NaN, never numbers that look plausible.
        values = jnp.where(ok, values, nan)
        if self.sensitivities:
            aux["sensitivity"] = jnp.where(ok, aux["sensitivity"], nan)
        return params, values, aux


@eqx.filter_jit
def _run_chunk(flight: _Flight, params, keys):
    return jax.vmap(flight)(params, keys)


def _chunk_inputs(wind: WindDistribution, key, start: int, size: int, sharding):
    """One chunk's parameters and keys, drawn on the host and laid out over the devices.

    Drawing them outside the sharded computation keeps every number independent of the
    device layout (XLA may fuse the transforms differently inside a sharded program).
    """
    params = jax.tree.map(np.asarray, wind.sample_parameters(key, size, start))
    keys = np.asarray(wind.sample_keys(key, size, start))

    def place(x):
        return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])

    return jax.tree.map(place, params), place(keys)


def _one_sample(wind: WindDistribution, key):
    params = wind.sample_parameters(key, 1, 0)
    keys = wind.sample_keys(key, 1, 0)
    return jax.tree.map(lambda x: x[0], (params, keys))


def _outcome_sizes(flight: _Flight, key) -> list[int]:
    """The flattened size of each outcome (traced, not run)."""
    values, _ = eqx.filter_eval_shape(flight.outcome_list, *_one_sample(flight.wind, key))
    return [int(np.prod(v.shape)) for v in values]


def _setting(x):
    """A JSON description of a ``simulate`` option for the manifest: equal iff the option is.

    Modules (solvers, step-size controllers, adjoints) by type and fields, arrays by value
    (or a hash when large), functions by qualified name; non-finite floats as strings (so
    that the description equals itself after a JSON round trip).
    """
    if isinstance(x, np.generic):
        x = x.item()
    if x is None or isinstance(x, bool | int | str):
        return x
    if isinstance(x, float):
        return x if math.isfinite(x) else repr(x)
    if isinstance(x, jax.Array | np.ndarray):
        a = np.asarray(x)
        value = (
            [_setting(v) for v in a.ravel().tolist()]
            if a.size <= 64
            else hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()
        )
        return {"dtype": str(a.dtype), "shape": list(a.shape), "value": value}
    if isinstance(x, tuple | list):
        return [_setting(v) for v in x]
    if isinstance(x, Mapping):
        return {str(k): _setting(v) for k, v in x.items()}
    name = f"{type(x).__module__}.{type(x).__qualname__}"
    if dataclasses.is_dataclass(x):
        return {
            "type": name,
            **{f.name: _setting(getattr(x, f.name)) for f in dataclasses.fields(x)},
        }
    if callable(x):
        return f"{getattr(x, '__module__', '')}.{getattr(x, '__qualname__', type(x).__qualname__)}"
    return {"type": name}


# --------------------------------------------------------------------------------------
# Storage


_MANIFEST = "manifest.json"


def _chunk_file(directory: Path, index: int) -> Path:
    return directory / f"chunk_{index:06d}.nc"


def _fsync_dir(path: Path):
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _temporary(path: Path) -> str:
    """A new empty file beside ``path`` with the permissions a plain ``open`` would give."""
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    return tmp


def _atomic_netcdf(ds, path: Path):
    """Write ``ds`` to ``path`` via a temporary file in the same folder and a rename."""
    tmp = _temporary(path)
    try:
        ds.to_netcdf(tmp, engine="netcdf4")
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise
    _fsync_dir(path.parent)


def _disk_error(exc: OSError, partial: Path, done: int, total: int) -> RuntimeError:
    reason = "the disk is full" if exc.errno in (errno.ENOSPC, errno.EDQUOT) else str(exc)
    return RuntimeError(
        f"sweep: could not write results ({reason}). {done} of {total} chunks are finished and "
        f"kept, readable, in {partial}; free space and rerun with resume=True (--resume) to "
        "finish the sweep."
    )


_CACHE_BYTES = 256 * 2**20  # chunk results kept in memory for the final gather


class _Store:
    """The result file ``out`` and its ``out.partial`` chunk directory."""

    def __init__(self, out: Path, manifest: dict, *, overwrite: bool, resume: bool):
        self.out = out
        self.partial = out.with_name(out.name + ".partial")
        self.manifest = manifest
        self.overwrite = overwrite
        self.resume = resume
        self._cache: dict = {}
        self._cached_bytes = 0

    def prepare(self, num_chunks: int) -> tuple[str, np.ndarray]:
        """Returns ``("complete" | "run", done mask)``; raises on refusal."""
        done = np.zeros(num_chunks, bool)
        if self.overwrite:
            # The old result stays until the new one replaces it (atomically) at the end.
            if self.partial.exists():
                shutil.rmtree(self.partial)
        elif self.out.exists():
            if not self.resume:
                raise FileExistsError(
                    f"sweep: {self.out} exists; pass overwrite=True (--overwrite) to replace it, "
                    "or choose another output path."
                )
            self._check_complete_file()
            return "complete", done | True
        elif self.partial.exists() and not self.resume:
            raise FileExistsError(
                f"sweep: an unfinished sweep is in {self.partial}; pass resume=True (--resume) to "
                "finish it, or overwrite=True (--overwrite) to start again."
            )
        if self.partial.exists():
            self._check_manifest()
            for i in range(num_chunks):
                done[i] = _chunk_file(self.partial, i).exists()
        else:
            self.out.parent.mkdir(parents=True, exist_ok=True)
            self.partial.mkdir()
            tmp = self.partial / (_MANIFEST + ".tmp")
            tmp.write_text(json.dumps(self.manifest, indent=1, sort_keys=True))
            os.replace(tmp, self.partial / _MANIFEST)
        return "run", done

    def _mismatch(self, found: dict, where: Path):
        keys = [k for k in self.manifest if k != "created" and found.get(k) != self.manifest[k]]
        if keys:
            raise ValueError(
                f"sweep: cannot resume from {where}: it was made with different settings "
                f"({', '.join(keys)}). Rerun with the same configuration, or pass overwrite=True "
                "(--overwrite) to start again."
            )

    def _check_manifest(self):
        path = self.partial / _MANIFEST
        try:
            found = json.loads(path.read_text())
        except (OSError, ValueError) as e:
            raise ValueError(f"sweep: cannot resume: {path} is unreadable ({e}).") from None
        self._mismatch(found, self.partial)

    def _check_complete_file(self):
        import xarray as xr

        with xr.open_dataset(self.out) as ds:
            found = json.loads(ds.attrs.get("manifest", "{}"))
        self._mismatch(found, self.out)

    def write_chunk(self, index: int, ds):
        _atomic_netcdf(ds, _chunk_file(self.partial, index))
        # Keep what this run wrote, up to _CACHE_BYTES, for the final gather (which would
        # otherwise read every chunk file back); chunks from an earlier run come from disk.
        if self._cached_bytes + ds.nbytes <= _CACHE_BYTES:
            self._cache[index] = ds
            self._cached_bytes += ds.nbytes

    def read_chunk(self, index: int):
        import xarray as xr

        if index in self._cache:
            return self._cache[index]
        return xr.load_dataset(_chunk_file(self.partial, index))

    def finish(self, num_chunks: int, attrs: dict):
        """Gather the chunk files into ``out`` (bounded memory: one chunk at a time)."""
        import netCDF4

        tmp = _temporary(self.out)
        try:
            first = self.read_chunk(0)
            n = self.manifest["n"]
            with netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
                for dim, size in first.sizes.items():
                    nc.createDimension(dim, n if dim == "sample" else size)
                variables = {}
                for name, var in {**first.coords, **first.data_vars}.items():
                    if var.dtype.kind in "OU":
                        v = nc.createVariable(name, str, var.dims)
                    else:
                        fill = np.nan if var.dtype.kind == "f" else None
                        v = nc.createVariable(name, var.dtype, var.dims, fill_value=fill)
                    v.setncatts({k: _attr(x) for k, x in var.attrs.items()})
                    variables[name] = v
                    if "sample" not in var.dims:
                        v[...] = np.asarray(var.values)
                nc.setncatts({k: _attr(x) for k, x in attrs.items()})
                for i in range(num_chunks):
                    chunk = first if i == 0 else self.read_chunk(i)
                    s = int(chunk["sample"].values[0])
                    e = s + chunk.sizes["sample"]
                    for name, var in {**chunk.coords, **chunk.data_vars}.items():
                        if "sample" in var.dims:
                            assert var.dims[0] == "sample"
                            variables[name][s:e] = np.asarray(var.values)
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
            os.replace(tmp, self.out)
        except BaseException:
            with contextlib.suppress(OSError):
                os.remove(tmp)
            raise
        _fsync_dir(self.out.parent)
        shutil.rmtree(self.partial)


def _attr(x):
    if isinstance(x, bool | np.bool_):
        return int(x)
    return x


# --------------------------------------------------------------------------------------
# Results


class SweepResult:
    """The outcome of a ``sweep``: an ``xarray.Dataset`` plus statistics.

    ``dataset`` has dimension ``sample`` (N) with one variable per wind parameter
    and per outcome, ``result`` (diffrax result code, 0 = success) and
    ``success``; optionally ``path_north/east/down`` (``sample``, ``time``) and
    ``sensitivity`` (``sample``, ``outcome``, ``parameter``) with
    ``parameter_scale``. Statistics use the successful samples only.
    """

    def __init__(self, dataset, path: Path | None = None):
        self.dataset = dataset
        self.path = path

    @classmethod
    def open(cls, path) -> SweepResult:
        """Open a sweep result file (lazily; ``xarray.open_dataset``)."""
        import xarray as xr

        return cls(xr.open_dataset(path), Path(path))

    @property
    def parameters(self) -> list[str]:
        return json.loads(self.dataset.attrs["parameters"])

    @property
    def outcomes(self) -> list[str]:
        return json.loads(self.dataset.attrs["outcomes"])

    @property
    def success(self) -> np.ndarray:
        return np.asarray(self.dataset["result"].values) == 0

    def outcome_matrix(self, names: Sequence[str] | None = None, *, successful=True) -> np.ndarray:
        """Outcomes as an array (samples, outcomes)."""
        names = self.outcomes if names is None else list(names)
        m = np.stack([np.asarray(self.dataset[n].values) for n in names], axis=-1)
        return m[self.success] if successful else m

    def failures(self) -> dict[str, int]:
        """Number of failed samples per diffrax result name."""
        codes, counts = np.unique(np.asarray(self.dataset["result"].values), return_counts=True)
        return {result_name(c): int(k) for c, k in zip(codes, counts, strict=True) if c != 0}

    def failed_samples(self) -> np.ndarray:
        """Indices of the samples whose flight failed."""
        return np.asarray(self.dataset["sample"].values)[~self.success]

    def mean(self) -> dict[str, float]:
        m = self.outcome_matrix()
        return dict(zip(self.outcomes, np.mean(m, axis=0), strict=True))

    def covariance(self, names: Sequence[str] | None = None) -> np.ndarray:
        """Sample covariance of the outcomes ``names`` (default all)."""
        return np.atleast_2d(np.cov(self.outcome_matrix(names), rowvar=False))

    def percentiles(self, q=(1, 5, 50, 95, 99)) -> dict[str, np.ndarray]:
        m = self.outcome_matrix()
        p = np.percentile(m, q, axis=0)
        return {name: p[:, i] for i, name in enumerate(self.outcomes)}

    def dispersion_ellipse(self, x="final_north", y="final_east", confidence=0.95):
        """``(center, semi_axes (major, minor), angle of the major axis from x, rad)``.

        The ellipse of the fitted 2-D Gaussian holding ``confidence`` of the mass
        (``jaxaero.plotting.dispersion_ellipse``).
        """
        from .plotting import dispersion_ellipse

        return dispersion_ellipse(self.outcome_matrix([x, y]), confidence)

    def sensitivity_ranking(self) -> dict[str, list[tuple[str, float]]]:
        """Per outcome, the parameters ranked by mean |d outcome / d parameter| × its std.

        In outcome units per standard deviation of the parameter
        (``jaxaero.plotting.rank_sensitivities``; fixed parameters are left out).
        Empty if the sweep did not compute sensitivities.
        """
        from .plotting import rank_sensitivities

        if "sensitivity" not in self.dataset:
            return {}
        return rank_sensitivities(self.dataset)

    def summary(self, top: int = 3) -> str:
        """A text table: per outcome mean, std, percentiles; failures; top sensitivities."""
        n = self.dataset.sizes["sample"]
        ok = self.success
        lines = [f"{n} flights, {int(ok.sum())} succeeded, {int((~ok).sum())} failed"]
        for name, count in self.failures().items():
            lines.append(f"  failed with {name}: {count}")
        if ok.any():
            m = self.outcome_matrix()
            p = np.percentile(m, [1, 50, 99], axis=0)
            header = (
                f"{'outcome':>18s} {'mean':>11s} {'std':>10s} {'p1':>11s} {'median':>11s} "
                f"{'p99':>11s}"
            )
            lines.append(header)
            for i, name in enumerate(self.outcomes):
                std = m[:, i].std(ddof=1) if len(m) > 1 else 0.0
                lines.append(
                    f"{name:>18s} {m[:, i].mean():11.3f} {std:10.3f}"
                    f" {p[0, i]:11.3f} {p[1, i]:11.3f} {p[2, i]:11.3f}"
                )
        ranking = self.sensitivity_ranking()
        if ranking:
            lines.append("most sensitive wind parameters (outcome change per std of parameter):")
            for name, ranked in ranking.items():
                best = ", ".join(f"{p} {v:.3g}" for p, v in ranked[:top])
                lines.append(f"{name:>18s}: {best}")
        return "\n".join(lines)

    def __repr__(self):
        return f"SweepResult({self.dataset.sizes['sample']} samples, path={self.path})"


# --------------------------------------------------------------------------------------
# The sweep


def _key_and_seed(key):
    if isinstance(key, int | np.integer):
        return jax.random.PRNGKey(int(key)), int(key)
    key = jnp.asarray(key)
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    if key.shape != (2,) or key.dtype != jnp.uint32:
        raise ValueError(
            "sweep(key=...): pass an integer seed or a key from jax.random.PRNGKey(seed); got "
            f"an array of shape {key.shape} and dtype {key.dtype}."
        )
    return key, None


def _mesh_sharding(devices):
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    mesh = Mesh(np.asarray(devices), ("sample",))
    return NamedSharding(mesh, PartitionSpec("sample"))


def _gather(x) -> np.ndarray:
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        return np.asarray(multihost_utils.process_allgather(x, tiled=True))
    return np.asarray(x)


def _broadcast(x: np.ndarray) -> np.ndarray:
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        return np.asarray(multihost_utils.broadcast_one_to_all(x))
    return x


def _chunk_dataset(
    flight, names, outcome_names, start, count, params, values, aux, ts, scales, attrs
):
    import xarray as xr

    sample = np.arange(start, start + count)
    data = {}
    for name in names:
        data[name] = ("sample", np.asarray(params[name])[:count])
    for i, name in enumerate(outcome_names):
        data[name] = ("sample", np.asarray(values)[:count, i])
    code = np.asarray(aux["result"])[:count].astype(np.int32)
    data["result"] = (
        "sample",
        code,
        {"description": "diffrax result code; 0 = successful", "codes": _codes_attr()},
    )
    data["success"] = ("sample", (code == 0).astype(np.int8))
    data["num_steps"] = ("sample", np.asarray(aux["num_steps"])[:count].astype(np.int64))
    coords = {"sample": sample, "parameter": list(names), "outcome": list(outcome_names)}
    if flight.save_paths:
        path = np.asarray(aux["path"])[:count]
        coords["time"] = ("time", np.asarray(ts), {"units": "s"})
        for i, comp in enumerate(("north", "east", "down")):
            data[f"path_{comp}"] = (("sample", "time"), path[:, :, i], {"units": "m"})
    if flight.sensitivities:
        data["sensitivity"] = (
            ("sample", "outcome", "parameter"),
            np.asarray(aux["sensitivity"])[:count],
            {"description": "d outcome / d parameter, by forward-mode AD through the solver"},
        )
    data["parameter_scale"] = (
        "parameter",
        np.asarray([scales[n] for n in names], float),
        {"description": "standard deviation of each parameter's distribution"},
    )
    return xr.Dataset(data, coords=coords, attrs=attrs)


_EXAMPLES = {
    "solver": "diffrax.Tsit5()",
    "stepsize_controller": "diffrax.PIDController(rtol=1e-6, atol=1e-6, safety=0.8)",
    "adjoint": "diffrax.ForwardMode()",
}


def _codes_attr() -> str:
    return json.dumps({i: result_name(i) for i in range(len(diffrax.RESULTS._name_to_item))})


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

    **Arguments:**

    - ``model``: a jaxaero model (``PointMassQuaternion``, ``SixDofSequential``, …).
    - ``y0``: the initial state, or a function ``wind_field -> state`` (e.g.
      ``lambda w: model.initial_state(airspeed=90.0, wind=w)``, so that the start is
      air-relative in each sampled wind).
    - ``wind``: a ``jaxaero.sampling.WindDistribution``.
    - ``n``: number of samples (≥ 1). ``t1``, ``t0``: flight time span, s.
    - ``key``: integer seed or ``jax.random.PRNGKey``. Sample *i* depends only on
      ``(key, i)``, so the result does not depend on ``chunk_size`` or on the devices.
    - ``controls``: as for ``simulate`` (schedule, autopilot, constant inputs).
    - ``outcomes``: built-in names (``OUTCOMES``: ``"final_position"``,
      ``"min_altitude"``, ``"max_load_factor"``, …) and/or ``(name, fn)`` pairs or a
      dict ``name -> fn(trajectory)`` returning a scalar or a vector (flattened to
      ``name_0``, ``name_1``, …). Default: final position, minimum altitude,
      maximum load factor. Outcomes of a failed flight are NaN.
    - ``ts``: save times (default 201 points over ``[t0, t1]``); extrema and the
      saved paths use them.
    - ``save_paths``: also keep each flight's position at ``ts``.
    - ``sensitivities``: also compute, per sample, the Jacobian of the outcomes
      with respect to the wind parameters (``jax.jacfwd`` through the solver with
      ``diffrax.ForwardMode``; costs roughly one extra flight per parameter).
    - ``chunk_size``: samples flown at once (rounded up to a multiple of the number of
      devices); memory is bounded by it, not by ``n`` (plus at most 256 MB of finished
      chunks' results kept for the final gather, so that it need not read them back).
    - ``out``: NetCDF path to write (default: keep in memory). Refuses to replace an
      existing file unless ``overwrite``; ``resume`` continues an interrupted sweep
      from ``out.partial`` (or returns ``out`` if it is complete), after checking that
      the settings match.
    - ``progress``: show a progress bar (default: when stderr is a terminal).
    - ``callback(chunk_index, samples_done, n)``: called after each finished chunk.
    - ``solver``, ``rtol``, ``atol``, ``max_steps``, ``stepsize_controller``, ``dt0``,
      ``adjoint``: passed to ``simulate`` unchanged (e.g.
      ``stepsize_controller=diffrax.PIDController(rtol=1e-3, atol=1e-3, safety=0.8)``, or
      ``diffrax.ConstantStepSize()`` with ``dt0`` for fixed steps). With
      ``sensitivities`` the adjoint is ``diffrax.ForwardMode()`` (the default then; no
      other works). They are part of the settings a resumed sweep must match.
    - ``devices``: devices to shard each chunk over (default ``jax.devices()``: all
      devices of all processes). With several processes every process must call
      ``sweep`` with the same arguments; process 0 writes ``out``.
    - ``config``: a JSON-serialisable description stored in the file and checked on
      resume (the command line stores its whole TOML configuration here).

    **Returns:** a ``SweepResult`` (``.dataset``, ``.summary()``, statistics).
    """
    if not isinstance(model, AbstractModel):
        raise ValueError(
            f"sweep(model, ...): model must be a jaxaero model; got {type(model).__name__}."
        )
    if not isinstance(wind, WindDistribution):
        raise ValueError(
            "sweep(..., wind): wind must be a jaxaero.sampling.WindDistribution; got "
            f"{type(wind).__name__}."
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
    n = int(n)
    key, seed = _key_and_seed(key)
    outcome_fns = _resolve_outcomes(outcomes)
    devices = list(jax.devices() if devices is None else devices)
    ndev = len(devices)
    chunk = min(int(chunk_size), n)
    chunk = ndev * math.ceil(chunk / ndev)
    num_chunks = math.ceil(n / chunk)

    if callable(y0):
        state = eqx.filter_eval_shape(lambda p, k: y0(wind.field(p, k)), *_one_sample(wind, key))
    else:
        state = y0
    dtype = jnp.result_type(*[x.dtype for x in jax.tree.leaves(state) if hasattr(x, "dtype")])
    ts = jnp.linspace(t0, t1, 201, dtype=dtype) if ts is None else jnp.asarray(ts, dtype)
    flight = _Flight(
        model=model,
        y0=y0,
        wind=wind,
        controls=controls,
        outcome_fns=outcome_fns,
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
    sizes = _outcome_sizes(flight, key)
    outcome_names: list[str] = []
    for (name, _), size in zip(outcome_fns, sizes, strict=True):
        outcome_names.extend(_component_names(name, size))
    if len(set(outcome_names)) != len(outcome_names) or set(outcome_names) & set(wind.names):
        raise ValueError(
            f"sweep: outcome names {outcome_names} repeat each other or a wind parameter name "
            f"({list(wind.names)}); rename them."
        )
    names = list(wind.names)
    scales = {k: float(v) for k, v in wind.scales().items()}

    manifest = {
        "n": n,
        "chunk_size": chunk,
        "key": [int(x) for x in np.asarray(key)],
        "seed": seed,
        "parameters": names,
        "outcomes": outcome_names,
        "wind": wind.to_config(),
        "t0": float(t0),
        "t1": float(t1),
        "num_times": int(ts.shape[0]),
        "save_paths": bool(save_paths),
        "sensitivities": bool(sensitivities),
        # simulate's options (stepsize_controller None: simulate's default PID controller
        # with rtol, atol and the controls' breakpoints).
        "solver": _setting(flight.solver),
        "stepsize_controller": _setting(stepsize_controller),
        "dt0": flight.dt0,
        "adjoint": _setting(
            diffrax.RecursiveCheckpointAdjoint() if flight.adjoint is None else flight.adjoint
        ),
        "rtol": flight.rtol,
        "atol": flight.atol,
        "max_steps": flight.max_steps,
        "config": json.loads(json.dumps(config, default=str)) if config is not None else None,
    }
    fingerprint = hashlib.sha256(json.dumps(manifest, sort_keys=True).encode()).hexdigest()
    attrs = {
        "title": "jaxaero Monte Carlo sweep",
        "jaxaero_version": _version(),
        "seed": -1 if seed is None else seed,
        "key": json.dumps(manifest["key"]),
        "n": n,
        "chunk_size": chunk,
        "parameters": json.dumps(names),
        "outcomes": json.dumps(outcome_names),
        "config": json.dumps(manifest["config"]),
        "wind": json.dumps(manifest["wind"]),
        "manifest": json.dumps(manifest, sort_keys=True),
        "fingerprint": fingerprint,
        "created": _now(),
    }

    writer = jax.process_index() == 0
    store = None if out is None else _Store(Path(out), manifest, overwrite=overwrite, resume=resume)
    # Process 0 decides what is left to do; the others follow (they may not see its disk).
    status = np.zeros(num_chunks + 1, np.int32)
    error = None
    if writer and store is not None:
        try:
            state, done = store.prepare(num_chunks)
            status[:-1] = done
            status[-1] = 1 if state == "complete" else 0
        except (FileExistsError, ValueError, OSError) as e:
            error = e
            status[-1] = -1
    status = _broadcast(status)
    if status[-1] == -1:
        raise (
            error
            if error is not None
            else RuntimeError("sweep: process 0 refused to run the sweep (see its message).")
        )
    if status[-1] == 1:
        return SweepResult.open(store.out) if writer else SweepResult(None, store.out)
    done = status[:-1].astype(bool)

    sharding = _mesh_sharding(devices)
    in_memory = [] if store is None else None
    show = progress if progress is not None else sys.stderr.isatty()
    bar = _progress_bar(n, show and writer)
    bar.update(int(sum(min(chunk, n - i * chunk) for i in range(num_chunks) if done[i])))
    single = jax.process_count() == 1

    def finish(i: int, outputs):
        """Bring one flown chunk to the host, write it, report it."""
        start = i * chunk
        count = min(chunk, n - start)
        params, values, aux = jax.tree.map(_gather, outputs)
        write_error = None
        if writer:
            ds = _chunk_dataset(
                flight, names, outcome_names, start, count, params, values, aux, ts, scales, attrs
            )
            if store is not None:
                try:
                    store.write_chunk(i, ds)
                except OSError as e:
                    write_error = _disk_error(e, store.partial, int(done.sum()), num_chunks)
            else:
                in_memory.append(ds)
        if store is not None and not single:
            # Every process stops if process 0 could not write (no one waits in a collective).
            failed = _broadcast(np.asarray([write_error is not None], np.int32))[0]
            if failed and write_error is None:
                write_error = RuntimeError("sweep: process 0 could not write the results.")
        if write_error is not None:
            bar.close()
            raise write_error
        done[i] = True
        bar.update(count)
        if callback is not None:
            callback(i, start + count, n)

    # With one process, chunk i+1 is dispatched (JAX runs it asynchronously) before chunk i
    # is gathered and written, so the host's work overlaps the devices'. Only one chunk is
    # ever running (several programs with cross-device collectives in flight at once can
    # starve each other of XLA:CPU threads). With several processes the gather is itself a
    # collective, so chunks go strictly one at a time.
    pending = None
    for i in range(num_chunks):
        if done[i]:
            continue
        params, keys = _chunk_inputs(wind, key, i * chunk, chunk, sharding)
        if pending is not None:
            jax.block_until_ready(pending[1])
        outputs = _run_chunk(flight, params, keys)
        if pending is not None:
            finish(*pending)
        pending = (i, outputs)
        if not single:
            finish(*pending)
            pending = None
    if pending is not None:
        finish(*pending)
    bar.close()
    if not writer:
        return SweepResult(None, None if store is None else store.out)
    if store is None:
        import xarray as xr

        ds = xr.concat(in_memory, dim="sample", data_vars="minimal", coords="minimal")
        ds.attrs.update(attrs)
        return SweepResult(ds)
    try:
        store.finish(num_chunks, attrs)
    except OSError as e:
        raise _disk_error(e, store.partial, num_chunks, num_chunks) from e
    return SweepResult.open(store.out)


def _version() -> str:
    from . import __version__

    return __version__


class _NoBar:
    def update(self, k):
        pass

    def close(self):
        pass


def _progress_bar(total: int, show: bool):
    if not show:
        return _NoBar()
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="flight", desc="sweep", dynamic_ncols=True)


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
