"""Plots of Monte Carlo sweeps and single flights, written as PNG files.

Figures are built with ``matplotlib.figure.Figure`` and rendered by the Agg
backend, so nothing global changes: no pyplot state, no backend switch, no
window. Every plotting function returns the list of ``pathlib.Path`` it
wrote and refuses to replace an existing file unless ``overwrite=True``.

The sweep dataset is the ``xarray.Dataset`` written by ``jaxaero.sweep``:
one variable per sampled wind parameter and per scalar outcome (dims
``sample``; their names in ``ds.attrs["parameters"]`` and
``ds.attrs["outcomes"]``, JSON lists), ``success`` (0/1) or ``result``
(0 = success, else the diffrax failure code), and optionally ``path_north``,
``path_east``, ``path_down`` (dims ``sample``, ``time``; m, NED),
``sensitivity`` (dims ``sample``, ``outcome``, ``parameter``) and
``parameter_scale`` (dims ``parameter``; the standard deviation of each
parameter's distribution, 0 for fixed ones). Axes are labelled with each
variable's ``long_name`` and ``units`` attributes (the name, and "units
unknown", where a dataset has none).
"""

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._simulate import Trajectory
from .._sweep import dispersion_ellipse, rank_sensitivities, success_mask, sweep_dataset
from .._sweep._result import cartesian_sensitivities, units_of

if TYPE_CHECKING:
    from matplotlib.figure import Figure

# matplotlib is imported where a figure is drawn, so that importing jaxaero (and using the
# statistics, from jaxaero._sweep) does not load it.

_DPI = 100
_PATHS = ("path_north", "path_east", "path_down")


# ---------------------------------------------------------------------------------------------
# Sweeps


def plot_sweep(
    ds,
    out_dir,
    *,
    prefix: str = "sweep",
    footprint: Sequence[str] | None = ("final_north", "final_east"),
    max_paths: int = 200,
    confidence: float = 0.95,
    overwrite: bool = False,
) -> list[Path]:
    """Plot a Monte Carlo sweep: trajectories, footprint, outcome histograms, sensitivities.

    Writes, in ``out_dir`` (created if needed):

    1. ``{prefix}_trajectories.png``: up to ``max_paths`` successful flight
       paths in 3-D (east, north, altitude = −down, so that the picture is
       not mirrored; equal scales on the three axes), failed ones (up to
       ``max_paths``, up to the failure) in red, the nominal path (the
       successful flight closest to the median path) in black and the start
       marked. Skipped if the dataset has no ``path_*`` variables.
    2. ``{prefix}_footprint.png``: the two ``footprint`` outcomes of the
       successful samples, the first on the vertical axis and the second on
       the horizontal one (north up, east right for the default), their mean
       and their dispersion ellipse at ``confidence`` (see
       ``dispersion_ellipse``; its semi-axes, with units, in the legend); the
       number of failed samples left out is in the legend. Skipped if either
       outcome is absent or ``footprint`` is ``None``.
    3. ``{prefix}_histograms.png``: one histogram per outcome over the
       successful samples, with the mean and the 1st and 99th percentiles
       marked. Skipped if the dataset has no outcome variables.
    4. ``{prefix}_sensitivity.png``: per outcome, the parameters ranked by
       ``rank_sensitivities`` as horizontal bars, largest on top, in the
       outcome's units per standard deviation of each parameter (the steady
       wind as its north and east components). Skipped if the dataset has no
       ``sensitivity``.

    Plots 2–4 need successful samples and are skipped when none succeeded.

    **Arguments:**

    - ``ds``: the sweep ``xarray.Dataset`` (see the module docstring), or the
      ``SweepResult`` holding it.
    - ``out_dir``: the folder to write to.
    - ``prefix``: start of every file name.
    - ``footprint``: names of two scalar outcomes, (vertical, horizontal).
    - ``max_paths``: most successful (and most failed) paths drawn.
    - ``confidence``: probability held by the dispersion ellipse, 0 < p < 1.
    - ``overwrite``: replace existing files; if ``False`` an existing file
      raises ``FileExistsError`` before anything is written.

    **Returns:** the paths written, in the order above.
    """
    plots = _sweep_plots(ds, "plot_sweep", footprint, max_paths, confidence)
    out_dir = Path(out_dir)
    paths = [out_dir / f"{prefix}_{kind}.png" for kind, _ in plots]
    _check_writable(paths, overwrite)
    out_dir.mkdir(parents=True, exist_ok=True)
    for path, (_, make) in zip(paths, plots, strict=True):
        _save(make(), path)
    return paths


def sweep_figures(
    ds,
    *,
    footprint: Sequence[str] | None = ("final_north", "final_east"),
    max_paths: int = 200,
    confidence: float = 0.95,
) -> dict[str, "Figure"]:
    """The figures ``plot_sweep`` writes, as ``matplotlib.figure.Figure`` (nothing is saved).

    **Returns:** ``{"trajectories": Figure, "footprint": ..., "histograms": ...,
    "sensitivity": ...}``, the plots that the dataset has data for (see ``plot_sweep``,
    whose arguments these are).
    """
    plots = _sweep_plots(ds, "sweep_figures", footprint, max_paths, confidence)
    return {kind: make() for kind, make in plots}


def _sweep_plots(ds, caller, footprint, max_paths, confidence) -> list:
    """``[(kind, function making its Figure), ...]`` after checking the arguments."""
    ds = sweep_dataset(ds, caller)
    if int(max_paths) < 1:
        raise ValueError(f"{caller}: max_paths must be at least 1; got {max_paths}.")
    if not 0.0 < float(confidence) < 1.0:
        raise ValueError(
            f"{caller}: confidence must be strictly between 0 and 1; got {confidence}."
        )
    if footprint is not None and (isinstance(footprint, str) or len(footprint) != 2):
        raise ValueError(
            f"{caller}: footprint must be two outcome names such as "
            f"('final_north', 'final_east'), or None; got {footprint!r}."
        )
    success = success_mask(ds, caller)
    outcomes = _names(ds, "outcomes", "outcome")

    plots = []
    if all(name in ds for name in _PATHS):
        plots.append(("trajectories", lambda: _trajectories(ds, success, int(max_paths))))
    if any(success):
        if footprint is not None and all(name in outcomes for name in footprint):
            plots.append(("footprint", lambda: _footprint(ds, success, footprint, confidence)))
        if outcomes:
            plots.append(("histograms", lambda: _histograms(ds, success, outcomes)))
        if "sensitivity" in ds:
            plots.append(("sensitivity", lambda: _sensitivity(ds)))
    return plots


def _trajectories(ds, success, max_paths) -> "Figure":
    from matplotlib.figure import Figure

    north, east, down = (np.asarray(ds[name].transpose("sample", ...).values) for name in _PATHS)
    fig = Figure(figsize=(9, 7), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    n_ok, n_failed = int(success.sum()), int((~success).sum())
    for mask, colour, alpha, label in (
        (success, "tab:blue", 0.4, f"successful ({min(n_ok, max_paths)} of {n_ok} shown)"),
        (~success, "tab:red", 0.8, f"failed ({min(n_failed, max_paths)} of {n_failed} shown)"),
    ):
        for i, sample in enumerate(np.flatnonzero(mask)[:max_paths]):
            finite = np.isfinite(north[sample]) & np.isfinite(east[sample])
            finite &= np.isfinite(down[sample])
            ax.plot(
                east[sample, finite],
                north[sample, finite],
                -down[sample, finite],
                color=colour,
                alpha=alpha,
                linewidth=0.8,
                label=label if i == 0 else None,
            )
    nominal = nominal_sample(north, east, down, success)
    if nominal is not None:
        index = ds["sample"].values[nominal] if "sample" in ds.coords else nominal
        label = f"nominal: sample {index} (closest to the median path)"
        ax.plot(east[nominal], north[nominal], -down[nominal], color="k", lw=2.0, label=label)
    starts = np.stack([east[:, 0], north[:, 0], -down[:, 0]], axis=1)
    starts = starts[np.all(np.isfinite(starts), axis=1)]
    if len(starts):
        start = np.median(starts, axis=0)
        ax.scatter(*start, color="tab:green", s=60, marker="o", depthshade=False, label="start")
    _equal_3d_limits(ax, east, north, -down)
    units = units_of(ds, "path_north") or "m"
    ax.set_xlabel(f"east ({units})")
    ax.set_ylabel(f"north ({units})")
    ax.set_zlabel(f"altitude ({units})")
    ax.set_title(f"Flight paths ({len(success)} samples)")
    ax.legend(loc="upper left")
    return fig


def nominal_sample(north, east, down, success) -> int | None:
    """The successful sample whose path is closest (least squares over time) to the median path.

    The median is taken per time over the successful samples with a complete (finite)
    path; ``None`` if there is none.
    """
    paths = np.stack([north, east, down], axis=-1)  # sample, time, 3
    complete = np.asarray(success, bool) & np.all(np.isfinite(paths), axis=(1, 2))
    if not complete.any():
        return None
    candidates = np.flatnonzero(complete)
    median = np.median(paths[candidates], axis=0)
    distance = np.sum((paths[candidates] - median) ** 2, axis=(1, 2))
    return int(candidates[np.argmin(distance)])


def _footprint(ds, success, footprint, confidence) -> "Figure":
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse

    vertical, horizontal = footprint
    xy = np.stack([ds[horizontal].values[success], ds[vertical].values[success]], axis=1)
    finite = np.all(np.isfinite(xy), axis=1)
    xy = xy[finite]
    n_failed = int((~success).sum())
    fig = Figure(figsize=(7, 7), layout="constrained")
    ax = fig.add_subplot()
    ax.scatter(xy[:, 0], xy[:, 1], s=8, alpha=0.5, color="tab:blue", label=f"{len(xy)} successful")
    if len(xy) >= 3:
        center, semi_axes, angle = dispersion_ellipse(xy, confidence)
        unit = units_of(ds, horizontal)
        same = unit == units_of(ds, vertical) and unit not in ("", "1")
        major, minor = (f"{a:.3g} {unit}" if same else f"{a:.3g}" for a in semi_axes)
        ax.add_patch(
            Ellipse(
                center,
                2 * semi_axes[0],
                2 * semi_axes[1],
                angle=math.degrees(angle),
                fill=False,
                color="tab:orange",
                linewidth=2,
                label=f"{100 * confidence:g} % confidence ellipse (semi-axes {major}, {minor})",
            )
        )
        ax.plot(
            *center, marker="+", color="k", markersize=14, mew=2, linestyle="none", label="mean"
        )
    # A failed sample has no meaningful footprint: counted, never drawn.
    ax.plot([], [], linestyle="none", label=f"{n_failed} failed (not shown)")
    ax.set_xlabel(axis_label(ds, horizontal))
    ax.set_ylabel(axis_label(ds, vertical))
    if units_of(ds, horizontal) == units_of(ds, vertical):
        ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    ax.set_title("Footprint")
    return fig


def _histograms(ds, success, outcomes) -> "Figure":
    from matplotlib.figure import Figure

    n = len(outcomes)
    ncols = math.ceil(math.sqrt(n))
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(4 * ncols, 3.2 * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, name in zip(axes, outcomes, strict=False):
        values = np.asarray(ds[name].values[success], dtype=float)
        values = values[np.isfinite(values)]
        unit = units_of(ds, name)
        suffix = "" if unit in ("", "1") else f" {unit}"
        ax.set_title(name)
        ax.set_xlabel(axis_label(ds, name))
        ax.set_ylabel("flights")
        if values.size == 0:
            ax.text(0.5, 0.5, "no finite values", ha="center", va="center", transform=ax.transAxes)
            continue
        edges = np.histogram_bin_edges(values, bins="auto")
        ax.hist(values, bins=edges if len(edges) <= 101 else 100, color="tab:blue", alpha=0.7)
        p1, p99 = np.percentile(values, [1.0, 99.0])
        mean = values.mean()
        ax.axvline(mean, color="k", linewidth=1.5, label=f"mean {mean:.4g}{suffix}")
        ax.axvline(p1, color="tab:red", linestyle="--", label=f"1 % {p1:.4g}{suffix}")
        ax.axvline(p99, color="tab:red", linestyle=":", label=f"99 % {p99:.4g}{suffix}")
        ax.legend(fontsize="small")
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle(f"Outcomes ({int(success.sum())} successful samples)")
    return fig


def _sensitivity(ds) -> "Figure":
    from matplotlib.figure import Figure

    ranking = rank_sensitivities(ds)
    cart = cartesian_sensitivities(ds)
    scale = dict(zip(cart["parameter"].values, cart["parameter_scale"].values, strict=True))
    units = dict(zip(cart["parameter"].values, cart["parameter_units"].values, strict=True))
    n = len(ranking)
    n_bars = max((len(v) for v in ranking.values()), default=1)
    ncols = min(n, 3)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(5.5 * ncols, max(2.5, 0.35 * n_bars + 1.2) * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, (outcome, pairs) in zip(axes, ranking.items(), strict=False):
        pairs = pairs[::-1]  # barh draws bottom-up: largest on top
        names = [f"{p} (σ {scale[p]:.3g} {units[p] or '?'})" for p, _ in pairs]
        ax.barh(names, [v for _, v in pairs], color="tab:blue")
        ax.set_title(outcome)
        unit = units_of(ds, outcome) or "units unknown"
        ax.set_xlabel(f"change of {outcome} per std of parameter ({unit})")
        ax.grid(True, axis="x", alpha=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    components = [str(q) for q in cart["parameter"].values if q not in ds["parameter"].values]
    note = f" (circular pairs as their components: {', '.join(components)})" if components else ""
    fig.suptitle(f"Sensitivity: mean |d outcome / d parameter| x std of the parameter{note}")
    return fig


# ---------------------------------------------------------------------------------------------
# Single flights


def plot_trajectory(trajectory, path, *, title: str | None = None, overwrite: bool = False):
    """Plot one flight: its 3-D path and the time histories of its air data.

    Panels: the path (east, north, altitude; equal scales on the three axes,
    the start marked), airspeed, angle of attack, sideslip, altitude, load
    factor, bank angle (unwrapped: a roll through ±180° stays continuous)
    and the wind (north, east, down), plus the body rates and Euler angles
    when the trajectory has them (6-DoF models). A panel whose values are all
    exactly zero (the sideslip of a point-mass model, an input it holds at 0)
    is left out. Angles are shown in degrees. Samples after a solver failure
    (``inf``) are left out and the title says that the flight failed.

    **Arguments:**

    - ``trajectory``: a ``jaxaero.Trajectory``, or a batch of them (one
      leading batch axis, e.g. from ``jax.vmap(simulate)``): each element is
      then written to its own file, ``{stem}_{i}.png``.
    - ``path``: the PNG file to write (ending in ``.png``).
    - ``title``: figure title (default: "Flight"); batch elements add their
      index.
    - ``overwrite``: replace existing files; if ``False`` an existing file
      raises ``FileExistsError`` before anything is written.

    **Returns:** the list of paths written.
    """
    if not isinstance(trajectory, Trajectory):
        raise ValueError(
            "plot_trajectory: trajectory must be a jaxaero.Trajectory (from jaxaero.simulate); "
            f"got {type(trajectory).__name__}."
        )
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(
            f"plot_trajectory writes PNG files; give a path ending in .png, not {path}."
        )
    ts = np.asarray(trajectory.ts)
    if ts.ndim == 1:
        flights, paths, titles = [_numpy_flight(trajectory, None)], [path], [title or "Flight"]
    elif ts.ndim == 2:
        n = ts.shape[0]
        width = len(str(n - 1))
        flights = [_numpy_flight(trajectory, i) for i in range(n)]
        paths = [path.with_name(f"{path.stem}_{i:0{width}d}{path.suffix}") for i in range(n)]
        titles = [f"{title or 'Flight'} [{i}]" for i in range(n)]
    else:
        raise ValueError(
            "plot_trajectory: expected a trajectory with at most one leading batch axis; got "
            f"ts of shape {ts.shape}. Reshape the batch to one axis first."
        )
    _check_writable(paths, overwrite)
    path.parent.mkdir(parents=True, exist_ok=True)
    for flight, out, name in zip(flights, paths, titles, strict=True):
        _save(_flight_figure(flight, name), out)
    return paths


def _numpy_flight(trajectory, index) -> dict:
    """The fields to plot as NumPy arrays (non-finite samples as NaN), one batch element."""

    def take(x):
        if x is None:
            return None
        x = np.asarray(x, dtype=float)
        x = x if index is None else x[index]
        return np.where(np.isfinite(x), x, np.nan)

    names = (
        "ts",
        "position_n",
        "altitude",
        "airspeed",
        "alpha",
        "beta",
        "load_factor",
        "bank",
        "wind_o",
        "body_rates",
        "euler",
    )
    flight = {name: take(getattr(trajectory, name)) for name in names}
    success = np.asarray(trajectory.success)
    flight["success"] = bool(success if index is None else success[index])
    return flight


def trajectory_figure(trajectory, *, title: str | None = None) -> "Figure":
    """The figure ``plot_trajectory`` writes for one (unbatched) flight; nothing is saved.

    **Arguments:** ``trajectory``: a ``jaxaero.Trajectory`` without a batch axis;
    ``title``: the figure's title (default "Flight").

    **Returns:** a ``matplotlib.figure.Figure``.
    """
    if not isinstance(trajectory, Trajectory) or np.ndim(trajectory.ts) != 1:
        raise ValueError(
            "trajectory_figure: expected one jaxaero.Trajectory (ts of one dimension); for a "
            "batch, index it first or use plot_trajectory."
        )
    return _flight_figure(_numpy_flight(trajectory, None), title or "Flight")


def unwrap_angle(angle):
    """``np.unwrap`` over the finite samples of ``angle`` (rad); non-finite ones stay NaN."""
    angle = np.asarray(angle, dtype=float)
    out = np.full_like(angle, np.nan)
    finite = np.isfinite(angle)
    out[finite] = np.unwrap(angle[finite])
    return out


def _flight_figure(flight, title) -> "Figure":
    from matplotlib.figure import Figure

    deg = np.degrees
    panels = [
        ("airspeed (m/s)", [(flight["airspeed"], None)]),
        ("angle of attack (deg)", [(deg(flight["alpha"]), None)]),
        ("sideslip (deg)", [(deg(flight["beta"]), None)]),
        ("altitude (m)", [(flight["altitude"], None)]),
        ("load factor (g)", [(flight["load_factor"], None)]),
        ("bank, unwrapped (deg)", [(deg(unwrap_angle(flight["bank"])), None)]),
    ]
    if flight["wind_o"] is not None:
        wind = flight["wind_o"]
        names = ("north", "east", "down")
        panels.append(("wind (m/s)", [(wind[:, i], n) for i, n in enumerate(names)]))
    if flight["body_rates"] is not None:
        rates = deg(flight["body_rates"])
        panels.append(("body rates (deg/s)", [(rates[:, i], n) for i, n in enumerate("pqr")]))
    if flight["euler"] is not None:
        euler = deg(flight["euler"])
        names = ("yaw", "pitch", "roll")
        panels.append(("Euler angles (deg)", [(euler[:, i], n) for i, n in enumerate(names)]))
    # A quantity that is exactly zero throughout (a point mass's sideslip: an input it
    # holds at 0) tells nothing; leave its panel out.
    panels = [(label, lines) for label, lines in panels if not _all_zero(lines)]
    nrows = math.ceil(len(panels) / 2)
    fig = Figure(figsize=(17, 2.4 * max(nrows, 3)), layout="constrained")
    grid = fig.add_gridspec(nrows, 3, width_ratios=(1.4, 1.0, 1.0), wspace=0.08)
    ax3d = fig.add_subplot(grid[:, 0], projection="3d")
    ned = flight["position_n"]
    ax3d.plot(ned[:, 1], ned[:, 0], flight["altitude"], color="tab:blue")
    ax3d.scatter(ned[:1, 1], ned[:1, 0], flight["altitude"][:1], color="tab:green", label="start")
    _equal_3d_limits(ax3d, ned[:, 1], ned[:, 0], flight["altitude"])
    ax3d.set_xlabel("east (m)")
    ax3d.set_ylabel("north (m)")
    ax3d.set_zlabel("altitude (m)")
    ax3d.legend(loc="upper left")
    ts = flight["ts"]
    for k, (label, lines) in enumerate(panels):
        ax = fig.add_subplot(grid[k // 2, 1 + k % 2])
        for values, name in lines:
            ax.plot(ts, values, label=name)
        if lines[0][1] is not None:
            ax.legend(fontsize="small")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if k // 2 == nrows - 1 or k + 2 >= len(panels):
            ax.set_xlabel("time (s)")
    fig.suptitle(
        title if flight["success"] else f"{title} (solver failed; shown up to the failure)"
    )
    return fig


def _all_zero(lines) -> bool:
    values = np.concatenate([np.ravel(v) for v, _ in lines])
    values = values[np.isfinite(values)]
    return values.size > 0 and not np.any(values)


# ---------------------------------------------------------------------------------------------
# Shared


def _names(ds, attr, coord) -> list[str]:
    """Per-sample scalar variables named in ``ds.attrs[attr]`` (JSON), else by ``coord``."""
    if attr in ds.attrs:
        names = ds.attrs[attr]
        names = json.loads(names) if isinstance(names, str) else list(names)
    elif coord in ds.coords:
        names = [str(n) for n in ds.coords[coord].values]
    else:
        names = []
    return [n for n in names if n in ds and ds[n].dims == ("sample",)]


def axis_label(ds, name: str) -> str:
    """``"final north position (m)"``: a variable's ``long_name`` (else its name) and units."""
    attrs = ds[name].attrs if name in ds.variables else {}
    units = units_of(ds, name) or attrs.get("units") or "units unknown"
    return f"{attrs.get('long_name') or name} ({units})"


def _equal_3d_limits(ax, x, y, z):
    """One scale on the three axes of a 3-D plot: a cube around the data, in metres.

    The cube's side is the largest span of the three (at least 1 m), so that a straight
    flight looks straight and a planar one flat. Non-finite samples (after a failure) are
    ignored.
    """
    finite = [np.asarray(v, dtype=float).ravel() for v in (x, y, z)]
    finite = [v[np.isfinite(v)] for v in finite]
    if any(v.size == 0 for v in finite):
        return
    side = max(max(v.max() - v.min() for v in finite), 1.0)
    for v, set_lim in zip(finite, (ax.set_xlim, ax.set_ylim, ax.set_zlim), strict=True):
        middle = 0.5 * (v.max() + v.min())
        set_lim(middle - side / 2, middle + side / 2)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def _check_writable(paths, overwrite):
    if overwrite:
        return
    for path in paths:
        if path.exists():
            raise FileExistsError(
                f"{path} already exists; pass overwrite=True to replace it (nothing was written)."
            )


def _save(fig: "Figure", path: Path):
    fig.savefig(path, format="png", dpi=_DPI)
