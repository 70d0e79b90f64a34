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
        shown = v.tolist() if v.dtype != object else value
        raise ValueError(f"{owner}: {name}{unit} must be finite and positive; got {shown!r}.")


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


def check_latitude_longitude(latitude, longitude, owner: str, prefix: str = "") -> None:
    """A one-line ``ValueError`` for a concrete latitude outside ±π/2 or longitude outside
    ±2π (rad; the usual slip is degrees); ``None`` and traced values pass."""
    for name, value, limit, text in (
        ("latitude", latitude, np.pi / 2, "±π/2 (±90°)"),
        ("longitude", longitude, 2 * np.pi, "±2π"),
    ):
        v = None if value is None else concrete(value)
        if v is None or v.dtype == object or v.size == 0:
            continue
        if np.all(np.isfinite(v)) and not np.any(np.abs(v) > limit):
            continue
        flat = np.ravel(v)
        first = float(flat[np.argmax(~np.isfinite(flat) | (np.abs(flat) > limit))])
        if not np.isfinite(first):
            fix = "give a finite angle"
        elif abs(first) > 2 * np.pi:
            fix = f"is it in degrees? pass jnp.deg2rad({first:g})"
        else:
            fix = f"that is {np.rad2deg(first):.6g}°"
        raise ValueError(
            f"{owner}: {prefix}{name} (rad) must be within {text}; got {first:g}: {fix}."
        )
