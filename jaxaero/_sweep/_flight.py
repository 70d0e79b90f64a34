"""One sampled flight reduced to its outcomes, and a chunk of them flown over the devices."""

from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import multihost_utils
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from .._simulate import simulate
from ..models import AbstractModel
from ..sampling import WindDistribution
from ._result_codes import result_code


class Flight(eqx.Module):
    """Everything that defines one flight, except the sampled wind (static parts hashed)."""

    model: AbstractModel
    y0: Any
    wind: WindDistribution
    controls: Any
    # ``Resolved(name, fn, units, long_name)`` per outcome (``_outcomes.resolve_outcomes``).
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
        values = tuple(jnp.ravel(jnp.asarray(o.fn(tr), tr.ts.dtype)) for o in self.outcome_fns)
        # diffrax's code, or the named termination's (ground contact, …): 0 = success.
        aux = {"result": result_code(tr), "num_steps": tr.stats["num_steps"]}
        if self.save_paths:
            aux["path"] = tr.position_n
        return values, aux

    def _outcomes(self, params, key):
        values, aux = self.outcome_list(params, key)
        return jnp.concatenate(values), aux

    def __call__(self, params, key):
        """``(params, outcomes, aux)`` of one sample; a failed flight's outcomes are NaN."""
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
def run_chunk(flight: Flight, params, keys):
    """A chunk of flights, batched with ``vmap`` (laid out as ``params`` and ``keys`` are)."""
    return jax.vmap(flight)(params, keys)


def one_sample(wind: WindDistribution, key):
    """The parameters and key of sample 0 (to trace shapes with)."""
    params = wind.sample_parameters(key, 1, 0)
    keys = wind.sample_keys(key, 1, 0)
    return jax.tree.map(lambda x: x[0], (params, keys))


def state_dtype(y0, wind: WindDistribution, key):
    """The floating dtype of the initial state (``y0`` itself or ``y0(wind field)``)."""
    if callable(y0):
        state = eqx.filter_eval_shape(lambda p, k: y0(wind.field(p, k)), *one_sample(wind, key))
    else:
        state = y0
    return jnp.result_type(*[x.dtype for x in jax.tree.leaves(state) if hasattr(x, "dtype")])


def outcome_sizes(flight: Flight, key) -> list[int]:
    """The flattened size of each outcome (traced, not run)."""
    values, _ = eqx.filter_eval_shape(flight.outcome_list, *one_sample(flight.wind, key))
    return [int(np.prod(v.shape)) for v in values]


def sample_sharding(devices) -> NamedSharding:
    """Arrays split along their first (sample) axis over ``devices``."""
    return NamedSharding(Mesh(np.asarray(devices), ("sample",)), PartitionSpec("sample"))


def chunk_inputs(wind: WindDistribution, key, start: int, size: int, sharding):
    """One chunk's parameters and keys, drawn on the host and laid out over the devices.

    Drawing them outside the sharded computation keeps every number independent of the
    device layout (XLA may fuse the transforms differently inside a sharded program).
    """
    params = jax.tree.map(np.asarray, wind.sample_parameters(key, size, start))
    keys = np.asarray(wind.sample_keys(key, size, start))

    def place(x):
        return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])

    return jax.tree.map(place, params), place(keys)


def to_host(x) -> np.ndarray:
    """A sharded output as one NumPy array, gathered from every process."""
    if jax.process_count() > 1:
        return np.asarray(multihost_utils.process_allgather(x, tiled=True))
    return np.asarray(x)


def broadcast(x: np.ndarray) -> np.ndarray:
    """Process 0's ``x`` on every process."""
    if jax.process_count() > 1:
        return np.asarray(multihost_utils.broadcast_one_to_all(x))
    return x
