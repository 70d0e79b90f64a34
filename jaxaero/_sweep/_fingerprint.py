"""Fingerprints of a sweep: what determines a sample, hashed on the host.

A resumed sweep must not mix runs: ``fingerprint`` hashes every input of a flight
(model, wind distribution, initial state, controls, solver options, outcomes, times)
part by part, so that a refused resume names the part that differs.
"""

import dataclasses
import enum
import functools
import hashlib
import types
from collections.abc import Mapping

import diffrax
import jax
import numpy as np

from ._flight import Flight

FINGERPRINT_PARTS = ("model", "wind", "y0", "controls", "solver options", "outcomes", "times")
"""The parts of ``fingerprint``, named as a refused resume names them."""


def fingerprint(flight: Flight) -> dict[str, str]:
    """A SHA-256 per part of everything that determines a sample: ``{part: hex digest}``.

    The parts (``FINGERPRINT_PARTS``): the model, the wind distribution, the initial
    state ``y0``, the controls, the solver options (solver, step-size controller,
    adjoint, ``rtol``, ``atol``, ``dt0``, ``max_steps``), the outcomes, and the times
    (``ts``, ``t0``, ``t1``, dtype). Each is hashed over its structure (types by qualified
    name, module fields by name, static ones included) and the dtype, shape and bytes of
    every array leaf, on the host, so that equal inputs give equal digests in any process.

    Functions (a ``y0`` or outcome given as a lambda, a control law's callables) are
    hashed by qualified name (``case.<locals>.y0``; without the module, which is
    ``__main__`` in a script run and its name when imported) and the values they close
    over (their defaults and closure cells, hashed the same way); their code is not: a
    function edited under the same name keeps its fingerprint. Other objects that are
    neither arrays, numbers, strings, containers, dataclasses (equinox modules) nor pytree
    nodes count by type (and their ``repr`` when it holds no memory address).
    """
    adjoint = diffrax.RecursiveCheckpointAdjoint() if flight.adjoint is None else flight.adjoint
    parts = {
        "model": flight.model,
        "wind": flight.wind,
        "y0": flight.y0,
        "controls": flight.controls,
        "solver options": (
            flight.solver,
            flight.stepsize_controller,
            adjoint,
            flight.rtol,
            flight.atol,
            flight.dt0,
            flight.max_steps,
        ),
        "outcomes": flight.outcome_fns,
        "times": (flight.ts, flight.t0, flight.t1, str(jax.numpy.dtype(flight.dtype))),
    }
    return {name: digest(value) for name, value in parts.items()}


def digest(x) -> str:
    """The SHA-256 (hex) of ``x``'s structure and array values (see ``fingerprint``)."""
    h = hashlib.sha256()
    _feed(h, x, set(), 0)
    return h.hexdigest()


def _qualname(x) -> str:
    """``x.__qualname__`` without the module: a script's function is ``__main__.f`` when run
    and ``script.f`` when imported, and must hash the same in both."""
    return getattr(x, "__qualname__", None) or getattr(x, "__name__", None) or type(x).__qualname__


def _token(h, *items):
    for item in items:
        data = item if isinstance(item, bytes) else str(item).encode()
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)


def _feed(h, x, active: set, depth: int):
    """Add ``x`` to the hash ``h`` (``active``: the containers being hashed, for cycles)."""
    if depth > 200 or id(x) in active:
        _token(h, "cycle", type(x).__qualname__)
        return
    if x is None or isinstance(x, bool | int | float | complex | str | bytes):
        _token(h, type(x).__name__, repr(x))
        return
    if isinstance(x, jax.Array | np.ndarray | np.generic):
        try:
            a = np.asarray(x)
        except Exception:  # e.g. an array not addressable from this process
            _token(h, "array", getattr(x, "dtype", "?"), getattr(x, "shape", "?"))
            return
        if a.dtype.kind == "O":
            _token(h, "object array", a.shape)
            for v in a.ravel().tolist():
                _feed(h, v, active, depth + 1)
            return
        _token(h, "array", a.dtype.str, a.shape, np.ascontiguousarray(a).tobytes())
        return
    if isinstance(x, np.dtype):
        _token(h, "dtype", x.str)
        return
    if isinstance(x, type):
        _token(h, "type", _qualname(x))
        return
    if isinstance(x, enum.Enum):
        _token(h, "enum", _qualname(type(x)), x.name)
        return
    active.add(id(x))
    try:
        _feed_container(h, x, active, depth)
    finally:
        active.discard(id(x))


def _feed_container(h, x, active: set, depth: int):
    def feed(v):
        _feed(h, v, active, depth + 1)

    if isinstance(x, tuple | list):
        _token(h, "sequence", _qualname(type(x)), len(x))
        for v in x:
            feed(v)
    elif isinstance(x, Mapping):
        _token(h, "mapping", _qualname(type(x)), len(x))
        for k in sorted(x, key=repr):
            feed(k)
            feed(x[k])
    elif isinstance(x, set | frozenset):
        _token(h, "set", len(x), *sorted(digest(v) for v in x))
    elif isinstance(x, functools.partial):
        _token(h, "partial", _qualname(type(x)))
        feed(x.func)
        feed(x.args)
        feed(dict(x.keywords))
    elif isinstance(x, types.MethodType):
        _token(h, "method", _qualname(x.__func__))
        feed(x.__self__)
    elif isinstance(x, types.FunctionType):
        _token(h, "function", _qualname(x))
        feed(x.__defaults__)
        feed(x.__kwdefaults__)
        cells = []
        for cell in x.__closure__ or ():
            try:
                cells.append(cell.cell_contents)
            except ValueError:  # an empty cell
                cells.append(None)
        feed(tuple(cells))
    elif dataclasses.is_dataclass(x):
        fields = dataclasses.fields(x)
        _token(h, "dataclass", _qualname(type(x)), len(fields))
        for f in fields:
            _token(h, f.name)
            feed(getattr(x, f.name, None))
    else:
        children, _ = jax.tree_util.tree_flatten(x, is_leaf=lambda y: y is not x)
        if not (len(children) == 1 and children[0] is x):
            _token(h, "pytree", _qualname(type(x)), len(children))
            for v in children:
                feed(v)
        elif callable(x) and hasattr(x, "__qualname__"):
            _token(h, "callable", _qualname(x))
        else:
            text = repr(x)
            _token(h, "object", _qualname(type(x)), "" if " at 0x" in text else text)
