"""Input validation shared by the package: trace-time checks on concrete values."""

import jax
import jax.numpy as jnp
import numpy as np


def concrete(x):
    """``x`` as a NumPy array if its value is known now (not under a trace), else ``None``."""
    try:
        return np.asarray(x)
    except (jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError, TypeError):
        return None


def check_positive(name: str, value, owner: str, unit: str = "") -> None:
    """Raise ``ValueError`` if a concrete ``value`` is not finite and > 0."""
    v = concrete(value)
    if v is None:
        return
    if v.dtype == object or not np.all(np.isfinite(v)) or not np.all(v > 0):
        unit = f" ({unit})" if unit else ""
        raise ValueError(f"{owner}: {name}{unit} must be finite and positive; got {value!r}.")


def require_positive(value, what: str) -> None:
    """Trace-time check: raise ``ValueError`` if a concrete ``value`` is not > 0.

    Skipped (silently) when ``value`` is traced, so construction stays traceable
    under ``jit`` / ``vmap``.
    """
    arr = concrete(value)
    if arr is not None and not np.all(arr > 0):
        raise ValueError(f"{what} must be > 0; got {arr}.")


def require_shape(value, shape: tuple[int, ...], what: str) -> None:
    """Raise ``ValueError`` unless ``value`` has exactly ``shape`` (one field, not a batch).

    Batches are built with ``jaxaero.wind.stack`` or ``eqx.filter_vmap``, which
    see (or skip) the per-field shapes.
    """
    if jnp.shape(value) != shape:
        raise ValueError(f"{what} must have shape {shape}; got shape {jnp.shape(value)}.")


def require_type(value, types, what: str, hint: str = "") -> None:
    """Raise ``ValueError`` ("``what``; got <type>``hint``.") unless ``value`` is a ``types``."""
    if not isinstance(value, types):
        raise ValueError(f"{what}; got {type(value).__name__}{hint}.")
