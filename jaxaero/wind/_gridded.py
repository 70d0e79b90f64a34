r"""Wind given on a regular grid, interpolated with tensor-product cubic splines (``interpax``).

Axes follow the navigation frame: ``x`` north, ``y`` east, ``z`` down (m), ``t``
time (s). Values are stored slowest axis first, as most NetCDF/LES output is:
``(z, y, x, 3)`` for a steady field, ``(t, z, y, x, 3)`` for an unsteady one.
"""

import equinox as eqx
import interpax
import jax.numpy as jnp
import numpy as np

from .._checks import concrete
from .._custom_types import Array, Scalar, Vec3
from ._base import AbstractWindField

METHODS = ("cubic2", "cubic", "catmull-rom", "akima", "monotonic")
OUTSIDE = ("clamp", "extrapolate", "nan")
_DERIVATIVE_NAMES = ("fx", "fy", "fz", "fxy", "fxz", "fyz", "fxyz")


def _even(coord) -> bool:
    """Whether concrete knots are evenly spaced (False when traced: binary search then)."""
    c = concrete(coord)
    if c is None or c.size < 3:
        return c is not None
    d = np.diff(c)
    return bool(np.allclose(d, d.mean(), rtol=1e-9, atol=0.0))


def _check_increasing(coord, name: str) -> None:
    c = concrete(coord)
    if c is not None and c.size > 1 and not np.all(np.diff(c) > 0):
        raise ValueError(
            f"Gridded({name}=...) must be strictly increasing; got {c}. (Flip the axis of the "
            "values with it, or use z_positive='up' for altitude levels.)"
        )


class Gridded(AbstractWindField):
    r"""Wind on a regular (rectilinear) grid in space, optionally in time.

    The field is the tensor-product cubic spline through the grid values,
    built with ``interpax``: in space, the knot derivatives $f_x, f_y, f_z,
    f_{xy}, f_{xz}, f_{yz}, f_{xyz}$ are computed once at construction with
    ``method`` and the field is evaluated with ``interpax.interp3d`` (cost per
    call independent of the grid size); in time, the spatially interpolated
    values at every snapshot are interpolated with ``interpax.interp1d`` with the
    same ``method`` (cost per call ∝ the number of snapshots). With the default
    ``"cubic2"`` (C², not-a-knot, like ``scipy.interpolate.CubicSpline`` along
    each axis) the interpolant reproduces grid values exactly and is
    fourth-order accurate; every listed method is at least C¹, as the wind
    derivatives need.

    An axis with a single knot means "uniform along that axis" (e.g. a
    vertical sounding: ``x`` and ``y`` of length 1); a time axis with one
    snapshot means a steady field.

    **Outside the grid** (``outside``, static):

    - ``"clamp"`` (default): the value at the nearest point of the grid box
      (and the first/last snapshot outside the time span). Bounded and
      continuous, but the derivative normal to a face drops to zero outside,
      so the field is C¹ only inside the box: keep trajectories inside it.
    - ``"extrapolate"``: the boundary cells' cubics continued; C¹ everywhere,
      but it grows without bound away from the grid.
    - ``"nan"``: NaN outside (to detect leaving the grid).

    **Arguments:**

    - ``values``: wind in NED components (north, east, down), m/s, shape
      ``(nz, ny, nx, 3)`` or ``(nt, nz, ny, nx, 3)``; or a sequence
      ``(u_north, u_east, u_down)`` of three arrays of shape ``(nz, ny, nx)``
      or ``(nt, nz, ny, nx)``.
    - ``x``, ``y``, ``z``: strictly increasing knots, m: north, east, and down
      (``z_positive="down"``, default) or altitude (``z_positive="up"``: then
      ``z`` is altitude, increasing, and the vertical axis of ``values`` goes
      up with it; the velocity components stay NED).
    - ``t``: strictly increasing snapshot times, s, for 5-D ``values`` (omit
      for a steady field).
    - ``method``: interpax cubic method, static (default ``"cubic2"``).
    - ``outside``: ``"clamp"``, ``"extrapolate"`` or ``"nan"``, static.

    See :meth:`Gridded.from_xarray` to read an ``xarray.Dataset``.
    """

    x: Array
    y: Array
    z: Array
    t: Array | None
    knot_values: Array  # (nx, ny, nz[, nt], 3): interpax's axis order
    knot_derivatives: tuple[Array, ...]  # f_x, f_y, f_z, f_xy, f_xz, f_yz, f_xyz, same shape
    method: str = eqx.field(static=True)
    outside: str = eqx.field(static=True)
    even_spacing: tuple[bool, bool, bool] = eqx.field(static=True)
    varying: tuple[bool, bool, bool] = eqx.field(static=True)

    def __init__(
        self,
        values,
        *,
        x,
        y,
        z,
        t=None,
        method: str = "cubic2",
        outside: str = "clamp",
        z_positive: str = "down",
    ):
        if method not in METHODS:
            raise ValueError(f"Gridded(method=...) must be one of {METHODS}; got {method!r}.")
        if outside not in OUTSIDE:
            raise ValueError(f"Gridded(outside=...) must be one of {OUTSIDE}; got {outside!r}.")
        if z_positive not in ("down", "up"):
            raise ValueError(f"Gridded(z_positive=...) must be 'down' or 'up'; got {z_positive!r}.")
        if isinstance(values, (tuple, list)) and len(values) == 3:
            components = [jnp.asarray(c) for c in values]
            if len({c.shape for c in components}) != 1:
                raise ValueError(
                    "Gridded(values=(u_north, u_east, u_down)): the three arrays must have the "
                    f"same shape; got {[c.shape for c in components]}."
                )
            values = jnp.stack(components, axis=-1)
        values = jnp.asarray(values)
        coords = {name: jnp.asarray(c) for name, c in (("x", x), ("y", y), ("z", z))}
        if t is not None:
            coords["t"] = jnp.asarray(t)
        for name, c in coords.items():
            if c.ndim != 1 or c.shape[0] < 1:
                raise ValueError(
                    f"Gridded({name}=...) must be a non-empty 1-D array; got shape {c.shape}."
                )
        expected = tuple(coords[n].shape[0] for n in ("t", "z", "y", "x") if n in coords) + (3,)
        if values.shape != expected:
            layout = "(nt, nz, ny, nx, 3)" if t is not None else "(nz, ny, nx, 3)"
            raise ValueError(
                f"Gridded(values=...) must have shape {layout} = {expected} for the given "
                f"coordinates (NED components last); got {values.shape}."
            )
        for name, c in coords.items():
            _check_increasing(c, name)

        # Values to interpax's order: (x, y, z[, t], 3).
        if t is None:
            knots = jnp.transpose(values, (2, 1, 0, 3))
        else:
            knots = jnp.transpose(values, (3, 2, 1, 0, 4))
        zc = coords["z"]
        if z_positive == "up":
            zc = -zc[::-1]
            knots = jnp.flip(knots, axis=2)
        if t is not None and coords["t"].shape[0] == 1:  # a single snapshot: steady
            knots = knots[:, :, :, 0]
            coords.pop("t")
        # Single-knot axes: uniform along them (two equal knots, queried at the first).
        axes = []
        varying = []
        for i, c in enumerate((coords["x"], coords["y"], zc)):
            single = c.shape[0] == 1
            if single:
                c = jnp.concatenate([c, c + 1.0])
                knots = jnp.concatenate([knots, knots], axis=i)
            varying.append(not single)
            axes.append(c)
        self.x, self.y, self.z = axes
        self.t = coords.get("t")
        self.method = method
        self.outside = outside
        self.varying = tuple(varying)
        self.even_spacing = tuple(_even(c) for c in axes)
        self.knot_values = knots
        spline = interpax.Interpolator3D(self.x, self.y, self.z, knots, method=method)
        derivs = spline.derivs
        self.knot_derivatives = tuple(derivs[name] for name in _DERIVATIVE_NAMES)

    @property
    def values(self) -> Array:
        """The knot values in the layout ``(nz, ny, nx, 3)`` or ``(nt, nz, ny, nx, 3)``.

        (With ``z`` ascending *down*; single-knot axes appear with two equal knots.)
        """
        if self.t is None:
            return jnp.transpose(self.knot_values, (2, 1, 0, 3))
        return jnp.transpose(self.knot_values, (3, 2, 1, 0, 4))

    @classmethod
    def from_xarray(
        cls,
        dataset,
        u: str = "u",
        v: str = "v",
        w: "str | None" = "w",
        *,
        x: str = "x",
        y: str = "y",
        z: str = "z",
        t: "str | None" = None,
        components: str = "ned",
        z_positive: str = "down",
        method: str = "cubic2",
        outside: str = "clamp",
    ) -> "Gridded":
        r"""Build a ``Gridded`` field from an ``xarray.Dataset`` (xarray is imported here only).

        The variables are transposed to ``(t, z, y, x)``, every coordinate is
        sorted ascending (with the data), and the time coordinate, if
        ``datetime64``/``timedelta64``, becomes seconds since its first value.
        Values and coordinates must be SI (m/s, m, s).

        **Arguments:**

        - ``dataset``: an ``xarray.Dataset``.
        - ``u``, ``v``, ``w``: names of the velocity variables. With
          ``components="ned"`` (default) they are the north, east and down
          components; with ``components="enu"`` (the meteorological
          convention) east, north and *up*, converted here to NED
          $(v, u, -w)$. ``w=None``: no vertical wind.
        - ``x``, ``y``, ``z``, ``t``: names of the north, east, vertical and
          (optional) time dimensions.
        - ``z_positive``: ``"down"`` if the vertical coordinate is the NED
          down coordinate, ``"up"`` if it is altitude.
        - ``method``, ``outside``: as for ``Gridded``.
        """
        import xarray as xr  # optional dependency

        if not isinstance(dataset, xr.Dataset):
            raise ValueError(
                f"Gridded.from_xarray needs an xarray.Dataset; got {type(dataset).__name__}."
            )
        if components not in ("ned", "enu"):
            raise ValueError(
                f"Gridded.from_xarray(components=...) must be 'ned' or 'enu'; got {components!r}."
            )
        dims = [d for d in (t, z, y, x) if d is not None]
        for d in dims:
            if d not in dataset.coords and d not in dataset.dims:
                raise ValueError(
                    f"Gridded.from_xarray: dimension {d!r} not in the dataset "
                    f"(dims: {tuple(dataset.dims)})."
                )
        ds = dataset.sortby(dims)

        def read(name):
            if name not in ds:
                raise ValueError(
                    f"Gridded.from_xarray: variable {name!r} not in the dataset "
                    f"(variables: {tuple(ds.data_vars)})."
                )
            return np.asarray(ds[name].transpose(*dims).values)

        a, b = read(u), read(v)
        c = read(w) if w is not None else np.zeros_like(a)
        north, east, down = (a, b, c) if components == "ned" else (b, a, -c)
        coords = {name: np.asarray(ds[d].values) for name, d in (("x", x), ("y", y), ("z", z))}
        times = None
        if t is not None:
            times = np.asarray(ds[t].values)
            if np.issubdtype(times.dtype, np.datetime64) or np.issubdtype(
                times.dtype, np.timedelta64
            ):
                times = (times - times[0]) / np.timedelta64(1, "s")
            times = times.astype(float)
        return cls(
            (north, east, down),
            **coords,
            t=times,
            method=method,
            outside=outside,
            z_positive=z_positive,
        )

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        queries = []
        for coord, p, varies in zip(
            (self.x, self.y, self.z), position_n, self.varying, strict=True
        ):
            if not varies:
                p = coord[0]
            elif self.outside == "clamp":
                # `where`, not `clip`: the derivative is 1 (not 1/2) on the boundary itself.
                p = jnp.where(p < coord[0], coord[0], jnp.where(p > coord[-1], coord[-1], p))
            queries.append(p)
        extrap = self.outside != "nan"
        out = interpax.interp3d(
            *queries,
            self.x,
            self.y,
            self.z,
            self.knot_values,
            method=self.method,
            extrap=extrap,
            even_spacing=self.even_spacing,
            **dict(zip(_DERIVATIVE_NAMES, self.knot_derivatives, strict=True)),
        )
        if self.t is not None:
            tq = jnp.asarray(t)
            if self.outside == "clamp":
                t0, t1 = self.t[0], self.t[-1]
                tq = jnp.where(tq < t0, t0, jnp.where(tq > t1, t1, tq))
            out = interpax.interp1d(tq, self.t, out, method=self.method, extrap=extrap)
        return out
