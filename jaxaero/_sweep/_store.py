"""A sweep on disk: the NetCDF result file, its chunk folder, manifest and resume.

While a sweep runs, ``OUT.partial/`` holds one NetCDF file per finished chunk (each
written to a temporary name and renamed, so a chunk file is either complete or absent)
and a ``manifest.json`` of the settings; when every chunk is done they are gathered into
``OUT`` (again written under a temporary name and renamed) and the folder is removed. A
disk that fills up therefore never leaves a corrupted file: the chunks finished before it
stay readable and ``resume=True`` carries on from them, once the settings match.

The manifest holds the settings and a fingerprint of every input that determines a
sample (``fingerprint``: model, wind, initial state, controls, solver options, outcomes,
times); each chunk file holds the run's fingerprint and its sample range, checked on
resume (a chunk that is unreadable, truncated, from another run or of another range is
flown again). ``OUT.lock`` (the writer's pid, created atomically) keeps a second sweep
from writing the same ``OUT`` at the same time.
"""

import contextlib
import dataclasses
import datetime
import errno
import hashlib
import importlib.metadata
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import diffrax
import jax
import numpy as np

from ..sampling._units import UNKNOWN, ratio
from ._fingerprint import fingerprint
from ._flight import Flight
from ._lock import Lock
from ._outcomes import component_info
from ._result_codes import codes_json

_MANIFEST = "manifest.json"
_MIN_FREE = 16 * 2**20
"""Free bytes beyond a failed write's size below which the disk counts as full."""
CACHE_BYTES = 256 * 2**20
"""Chunk results kept in memory for the final gather, which need not read them back."""


# --------------------------------------------------------------------------------------
# What a sweep was made with


def manifest(
    flight: Flight,
    *,
    n: int,
    chunk_size: int,
    key,
    seed: int | None,
    outcomes: Sequence[str],
    config: Mapping | None,
) -> dict:
    """The settings a resumed sweep must match (JSON), stored in the chunk folder and file."""
    return {
        "n": n,
        "chunk_size": chunk_size,
        # Sampled angles (wind direction) in radians since the sampling rework; a run
        # begun before it (degrees, no such key) must not be resumed into this one.
        "angle_unit": "rad",
        "key": [int(x) for x in np.asarray(key)],
        "seed": seed,
        "parameters": list(flight.wind.names),
        "outcomes": list(outcomes),
        "wind": flight.wind.to_config(),
        "t0": flight.t0,
        "t1": flight.t1,
        "num_times": len(flight.ts),
        "save_paths": flight.save_paths,
        "sensitivities": flight.sensitivities,
        # simulate's options (stepsize_controller None: simulate's default PID controller
        # with rtol, atol and the controls' breakpoints).
        "solver": _setting(flight.solver),
        "stepsize_controller": _setting(flight.stepsize_controller),
        "dt0": flight.dt0,
        "adjoint": _setting(
            diffrax.RecursiveCheckpointAdjoint() if flight.adjoint is None else flight.adjoint
        ),
        "rtol": flight.rtol,
        "atol": flight.atol,
        "max_steps": flight.max_steps,
        "config": json.loads(json.dumps(config, default=str)) if config is not None else None,
        # The attributes (units, long_name, circular pairs) of each parameter and outcome:
        # part of the settings, so that a resumed sweep does not mix differently described
        # chunks.
        "variables": variable_attrs(flight, outcomes),
        # Everything that determines a sample, hashed (values of every array included).
        "fingerprint": fingerprint(flight),
    }


def variable_attrs(flight: Flight, outcomes: Sequence[str]) -> dict[str, dict]:
    """``{name: NetCDF attributes}`` of each wind parameter and each scalar outcome.

    ``units`` (CF: ``"m s-1"``, ``"rad"``, ``"1"``; ``""`` unknown) and ``long_name``; the
    direction of a ``Polar`` pair (``wind_direction``) is marked circular and names its
    pair: ``circular_period`` (2π rad), ``polar_magnitude``, ``polar_components``,
    ``polar_sign`` (components = sign × magnitude × (cos, sin) of the direction).
    """
    wind = flight.wind
    units, long_names = wind.units(), wind.long_names()
    attrs = {name: {"units": units[name], "long_name": long_names[name]} for name in wind.names}
    for pair in wind.polar():
        attrs[pair.direction] |= {
            "circular_period": 2.0 * math.pi,
            "polar_magnitude": pair.magnitude,
            "polar_components": " ".join(pair.components),
            "polar_sign": int(pair.sign),
            "polar_long_names": json.dumps(pair.component_long_names()),
        }
    attrs |= component_info(flight.outcome_fns, list(outcomes))
    for a in attrs.values():
        if a["units"] == UNKNOWN:
            a["comment"] = (
                "units unknown: give them where the variable is defined (an outcome as "
                "(name, function, units); a parameter with Sampled(..., units={...}))"
            )
    return attrs


def run_fingerprint(manifest: dict) -> str:
    """One hash of a whole manifest: the ``fingerprint`` attribute of the run's files."""
    return hashlib.sha256(json.dumps(manifest, sort_keys=True).encode()).hexdigest()


def file_attrs(manifest: dict) -> dict:
    """The global attributes of a result (and chunk) file."""
    seed = manifest["seed"]
    return {
        "title": "jaxaero Monte Carlo sweep",
        "jaxaero_version": importlib.metadata.version("jaxaero"),
        "seed": -1 if seed is None else seed,
        "key": json.dumps(manifest["key"]),
        "n": manifest["n"],
        "chunk_size": manifest["chunk_size"],
        "parameters": json.dumps(manifest["parameters"]),
        "outcomes": json.dumps(manifest["outcomes"]),
        "config": json.dumps(manifest["config"]),
        "wind": json.dumps(manifest["wind"]),
        "manifest": json.dumps(manifest, sort_keys=True),
        "fingerprint": run_fingerprint(manifest),
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }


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
# A chunk as a dataset


def chunk_dataset(
    start: int,
    count: int,
    params: Mapping[str, np.ndarray],
    values: np.ndarray,
    aux: Mapping[str, np.ndarray],
    *,
    parameters: Sequence[str],
    outcomes: Sequence[str],
    ts: np.ndarray,
    scales: Mapping[str, float],
    attrs: dict,
):
    """The first ``count`` flights of a flown chunk (samples ``start, …``) as a dataset.

    ``params`` maps each wind parameter to its values, ``values`` holds the outcomes
    (sample, outcome); the saved paths and sensitivities are stored when ``aux`` has them.
    Every variable and coordinate has a ``long_name``, every numeric one its ``units``
    (from the manifest in ``attrs``) except the two whose units differ along an axis:
    ``parameter_scale`` (units in the text variable ``parameter_units``) and
    ``sensitivity`` (``sensitivity_units``, exact per outcome and parameter).
    """
    import xarray as xr

    described = json.loads(attrs["manifest"]).get("variables", {}) if "manifest" in attrs else {}

    def about(name: str) -> dict:
        return described.get(name, {"units": UNKNOWN, "long_name": name})

    data = {}
    for name in parameters:
        data[name] = ("sample", np.asarray(params[name])[:count], about(name))
    for i, name in enumerate(outcomes):
        data[name] = ("sample", np.asarray(values)[:count, i], about(name))
    code = np.asarray(aux["result"])[:count].astype(np.int32)
    codes = json.loads(codes_json())
    data["result"] = (
        "sample",
        code,
        {
            "long_name": (
                "result code of the flight (0 = successful; diffrax's codes, or a named "
                "termination from 101 on: see the codes attribute)"
            ),
            "units": "1",
            "flag_values": np.asarray([int(c) for c in codes], np.int32),
            "flag_meanings": " ".join(codes.values()),
            "codes": codes_json(),
        },
    )
    data["success"] = (
        "sample",
        (code == 0).astype(np.int8),
        {
            "long_name": "whether the flight succeeded (result == 0)",
            "units": "1",
            "flag_values": np.asarray([0, 1], np.int8),
            "flag_meanings": "failed successful",
        },
    )
    data["num_steps"] = (
        "sample",
        np.asarray(aux["num_steps"])[:count].astype(np.int64),
        {"long_name": "number of solver steps of the flight", "units": "1"},
    )
    coords = {
        "sample": (
            "sample",
            np.arange(start, start + count),
            {"long_name": "sample index (its draw depends on the key and it alone)", "units": "1"},
        ),
        "parameter": ("parameter", list(parameters), {"long_name": "sampled wind parameter"}),
        "outcome": ("outcome", list(outcomes), {"long_name": "outcome of a flight"}),
    }
    if "path" in aux:
        path = np.asarray(aux["path"])[:count]
        coords["time"] = (
            "time",
            np.asarray(ts),
            {"units": "s", "long_name": "time of the saved flight path"},
        )
        for i, comp in enumerate(("north", "east", "down")):
            data[f"path_{comp}"] = (
                ("sample", "time"),
                path[:, :, i],
                {"units": "m", "long_name": f"flight path, {comp} position (navigation frame)"},
            )
    parameter_units = [about(n)["units"] for n in parameters]
    if "sensitivity" in aux:
        data["sensitivity"] = (
            ("sample", "outcome", "parameter"),
            np.asarray(aux["sensitivity"])[:count],
            {
                "long_name": "sensitivity of each outcome to each wind parameter",
                "description": "d outcome / d parameter, by forward-mode AD through the solver",
                "ancillary_variables": "sensitivity_units",
                "comment": "units differ per (outcome, parameter): see sensitivity_units",
            },
        )
        data["sensitivity_units"] = (
            ("outcome", "parameter"),
            np.asarray(
                [[ratio(about(o)["units"], u) for u in parameter_units] for o in outcomes],
                dtype=str,
            ).reshape(len(outcomes), len(parameters)),
            {"long_name": "units of each sensitivity: outcome units per parameter unit"},
        )
    data["parameter_scale"] = (
        "parameter",
        np.asarray([scales[n] for n in parameters], float),
        {
            "long_name": "standard deviation of each parameter's distribution",
            "ancillary_variables": "parameter_units",
            "comment": "in each parameter's units: see parameter_units",
        },
    )
    data["parameter_units"] = (
        "parameter",
        np.asarray(parameter_units, dtype=str).reshape(len(parameters)),
        {"long_name": "units of each wind parameter"},
    )
    return xr.Dataset(data, coords=coords, attrs=attrs)


# --------------------------------------------------------------------------------------
# Files written whole or not at all


@contextlib.contextmanager
def _replacing(path: Path) -> Iterator[str]:
    """A temporary file beside ``path`` to write; it replaces ``path`` if the block succeeds.

    The file has the permissions a plain ``open`` would give; it is synced before the
    rename and the folder after it. If the block raises, the temporary file is removed.
    """
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise
    with contextlib.suppress(OSError):
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _chunk_file(directory: Path, index: int) -> Path:
    return directory / f"chunk_{index:06d}.nc"


def _attr(x):
    """A NetCDF attribute value (NetCDF has no booleans)."""
    if isinstance(x, bool | np.bool_):
        return int(x)
    return x


def check_out(out: Path, name: str = "sweep(out=...)") -> None:
    """Raise ``ValueError`` (one line, naming ``name``) for a result path no sweep can write.

    Refused before anything is flown: a folder, a name not ending in ``.nc``, a folder
    that does not exist or cannot be written, and a ``OUT.partial`` that is not a folder.
    """
    out = Path(out)
    if out.is_dir():
        raise ValueError(
            f"{name}: {out} is a folder; give the path of the result file, ending in .nc "
            f"(e.g. {out / 'sweep.nc'})."
        )
    if out.suffix.lower() != ".nc":
        raise ValueError(
            f"{name}: the result file is NetCDF and its name must end in .nc; got {out}."
        )
    parent = out.parent
    if not parent.is_dir():
        raise ValueError(
            f"{name}: the folder {parent} does not exist (or is not a folder); create it "
            "first, or choose another path."
        )
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(
            f"{name}: cannot write in {parent} (permission denied); choose another path."
        )
    partial = out.with_name(out.name + ".partial")
    if partial.exists() and not partial.is_dir():
        raise ValueError(
            f"{name}: {partial} (where a sweep keeps its finished chunks) exists and is not a "
            "folder; move it away, or choose another path."
        )


def _free_bytes(path: Path) -> int | None:
    """Free bytes on the file system of ``path`` (or of its nearest existing folder)."""
    for p in (path, *path.parents):
        if p.exists():
            try:
                return shutil.disk_usage(p).free
            except OSError:
                return None
    return None


def _file_size_limit() -> int | None:
    """This process's file-size limit in bytes (``ulimit -f``), ``None`` if unlimited."""
    try:
        import resource
    except ImportError:  # not on Windows
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    return None if soft == resource.RLIM_INFINITY else int(soft)


def _size(nbytes: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if nbytes >= scale:
            return f"{nbytes / scale:.1f} {unit}"
    return f"{int(nbytes)} bytes"


def write_error(exc: Exception, partial: Path, done: int, total: int, nbytes: int = 0):
    """The error of a failed write (of about ``nbytes``), naming its cause and what is kept.

    netCDF4 reports a full disk or a file-size limit as ``RuntimeError('NetCDF: HDF
    error')``, without an errno, so the cause is looked up: the chunk folder gone (removed
    while the sweep ran), the free space (``shutil.disk_usage``) against the size of the
    write, this process's file-size limit (``ulimit -f``) against it; else the error's own
    text (and that the disk is not full).
    """
    code = getattr(exc, "errno", None)
    text = " ".join(str(exc).split()) or type(exc).__name__
    kept = f"{done} of {total} chunks are finished and kept, readable, in {partial}"
    resume = "rerun with resume=True (--resume) to finish the sweep"
    if not partial.is_dir():
        return RuntimeError(
            f"sweep: could not write results: the chunk folder {partial} was removed while the "
            f"sweep ran (by another program, or by hand), and the chunks it held with it "
            f"({text}); rerun to fly them again."
        )
    free, limit = _free_bytes(partial), _file_size_limit()
    if code in (errno.ENOSPC, errno.EDQUOT) or (free is not None and free < nbytes + _MIN_FREE):
        where = f"{_size(free)} free" if free is not None else "no space left"
        return RuntimeError(
            f"sweep: could not write results: the disk is full ({where} on the file system of "
            f"{partial}; {text}). {kept}; free space and {resume}."
        )
    if code == errno.EFBIG or (
        code is None and limit is not None and limit < 2 * nbytes + _MIN_FREE
    ):
        return RuntimeError(
            f"sweep: could not write results: a file reached this process's file-size limit "
            f"(ulimit -f: {_size(limit or 0)}; {text}). {kept}; raise the limit (ulimit -f "
            f"unlimited) and {resume}."
        )
    space = f", {_size(free)} free on the disk" if free is not None else ""
    return RuntimeError(
        f"sweep: could not write results ({text}; not a full disk{space}). {kept}; fix the "
        f"cause and {resume}."
    )


# --------------------------------------------------------------------------------------
# The store


class Store:
    """The result file ``out``, its ``out.partial`` chunk folder and its ``out.lock``."""

    def __init__(
        self,
        out: Path,
        manifest: dict,
        *,
        overwrite: bool,
        resume: bool,
        cache_bytes: int = CACHE_BYTES,
    ):
        self.out = out
        self.partial = out.with_name(out.name + ".partial")
        self.manifest = manifest
        self.overwrite = overwrite
        self.resume = resume
        self.cache_bytes = cache_bytes
        self.lock = Lock(out.with_name(out.name + ".lock"))
        self.notes: list[str] = []
        """What ``prepare`` found worth saying (chunks flown again, a stale lock taken over)."""
        self._cache: dict = {}
        self._cached_bytes = 0

    def prepare(self, num_chunks: int) -> tuple[str, np.ndarray]:
        """Returns ``("complete" | "run", done mask)``; raises on refusal.

        Takes ``out.lock`` first (held until ``release``; already released when the
        result is complete or the sweep is refused). On resume, each chunk file is
        checked (readable, this run's fingerprint, its own sample range); one that is not
        is removed, to be flown again, with a note in ``notes``.
        """
        check_out(self.out)
        self.lock.acquire()
        try:
            state, done = self._prepare(num_chunks)
        except BaseException:
            self.release()
            raise
        finally:
            self.notes.extend(self.lock.notes)
        if state == "complete":
            self.release()
        return state, done

    def release(self):
        """Release ``out.lock`` (when this store holds it)."""
        self.lock.release()

    def _prepare(self, num_chunks: int) -> tuple[str, np.ndarray]:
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
                done[i] = self._check_chunk(i)
        else:
            self.partial.mkdir()
            with _replacing(self.partial / _MANIFEST) as tmp:
                Path(tmp).write_text(json.dumps(self.manifest, indent=1, sort_keys=True))
        return "run", done

    def _range(self, index: int) -> tuple[int, int]:
        """The first sample and the number of samples of chunk ``index``."""
        start = index * int(self.manifest["chunk_size"])
        return start, min(int(self.manifest["chunk_size"]), int(self.manifest["n"]) - start)

    def _check_chunk(self, index: int) -> bool:
        """Whether chunk file ``index`` exists and is this run's; a bad one is removed."""
        import xarray as xr

        path = _chunk_file(self.partial, index)
        if not path.exists():
            return False
        start, count = self._range(index)
        problem = None
        try:
            ds = xr.load_dataset(path, engine="netcdf4")
        except Exception as e:  # truncated, not NetCDF, unreadable
            problem = f"is unreadable ({' '.join(str(e).split()) or type(e).__name__})"
        else:
            samples = ds["sample"].values if "sample" in ds.coords else np.zeros(0)
            if ds.attrs.get("fingerprint") != run_fingerprint(self.manifest):
                problem = "is from another run (its fingerprint differs)"
            elif not np.array_equal(samples, np.arange(start, start + count)) or (
                int(ds.attrs.get("sample_start", -1)),
                int(ds.attrs.get("sample_count", -1)),
            ) != (start, count):
                held = f"{samples[0]}–{samples[-1]}" if samples.size else "none"
                problem = f"holds samples {held}, not {start}–{start + count - 1}"
        if problem is None:
            self._keep(index, ds)
            return True
        with contextlib.suppress(FileNotFoundError):
            os.remove(path)
        self.notes.append(
            f"sweep: chunk file {path} {problem}; flying its {count} samples "
            f"({start}–{start + count - 1}) again."
        )
        return False

    def _mismatch(self, found: dict, where: Path):
        keys = [
            k
            for k in self.manifest
            if k not in ("created", "fingerprint") and found.get(k) != self.manifest[k]
        ]
        mine, theirs = self.manifest.get("fingerprint", {}), found.get("fingerprint")
        if not isinstance(theirs, Mapping):
            keys.append("fingerprint (made by an older jaxaero)")
        else:
            keys += [part for part in mine if theirs.get(part) != mine[part]]
        if keys:
            raise ValueError(
                f"sweep: cannot resume from {where}: it was made with different settings "
                f"({', '.join(keys)}). Rerun with the same set-up, or pass overwrite=True "
                "(--overwrite) to start again, or choose another out= (--out)."
            )

    def _check_manifest(self):
        path = self.partial / _MANIFEST
        try:
            found = json.loads(path.read_text())
        except (OSError, ValueError) as e:
            raise ValueError(
                f"sweep: cannot resume: {path} is unreadable ({e}); pass overwrite=True "
                "(--overwrite) to start again."
            ) from None
        self._mismatch(found, self.partial)

    def _check_complete_file(self):
        import xarray as xr

        try:
            with xr.open_dataset(self.out) as ds:
                found = json.loads(ds.attrs.get("manifest", "{}"))
        except Exception as e:
            text = " ".join(str(e).split()) or type(e).__name__
            raise ValueError(
                f"sweep: cannot resume: {self.out} is not a readable sweep result ({text}); "
                "pass overwrite=True (--overwrite) to replace it, or choose another out= (--out)."
            ) from None
        self._mismatch(found, self.out)

    def _keep(self, index: int, ds):
        """Keep chunk ``index``'s dataset, up to ``cache_bytes``, for the final gather."""
        if index not in self._cache and self._cached_bytes + ds.nbytes <= self.cache_bytes:
            self._cache[index] = ds
            self._cached_bytes += ds.nbytes

    def write_chunk(self, index: int, ds):
        """Write chunk ``index`` into the chunk folder, marked with its sample range."""
        start, count = self._range(index)
        ds = ds.assign_attrs(sample_start=start, sample_count=count, chunk_index=index)
        with _replacing(_chunk_file(self.partial, index)) as tmp:
            ds.to_netcdf(tmp, engine="netcdf4")
        # Keep what this run wrote, up to cache_bytes, for the final gather (which would
        # otherwise read every chunk file back); chunks from an earlier run come from disk.
        self._keep(index, ds)

    def read_chunk(self, index: int):
        import xarray as xr

        if index in self._cache:
            return self._cache[index]
        return xr.load_dataset(_chunk_file(self.partial, index))

    def finish(self, n: int, num_chunks: int, attrs: dict):
        """Gather the ``n`` samples of the chunk files into ``out``, one chunk at a time."""
        import netCDF4

        first = self.read_chunk(0)
        with _replacing(self.out) as tmp, netCDF4.Dataset(tmp, "w", format="NETCDF4") as nc:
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
        shutil.rmtree(self.partial)
