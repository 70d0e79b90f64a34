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
parameter's distribution, 0 for fixed ones).
"""

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._simulate import Trajectory
from .._sweep import dispersion_ellipse, rank_sensitivities, success_mask, sweep_dataset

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
       not mirrored), failed ones (up to ``max_paths``, up to the failure) in
       red. Skipped if the dataset has no ``path_*`` variables.
    2. ``{prefix}_footprint.png``: the two ``footprint`` outcomes of the
       successful samples, the first on the vertical axis and the second on
       the horizontal one (north up, east right for the default), their mean
       and their dispersion ellipse at ``confidence`` (see
       ``dispersion_ellipse``); the number of failed samples left out is in
       the legend. Skipped if either outcome is absent or ``footprint`` is
       ``None``.
    3. ``{prefix}_histograms.png``: one histogram per outcome over the
       successful samples, with the mean and the 1st and 99th percentiles
       marked. Skipped if the dataset has no outcome variables.
    4. ``{prefix}_sensitivity.png``: per outcome, the parameters ranked by
       ``rank_sensitivities`` as horizontal bars, largest on top. Skipped if
       the dataset has no ``sensitivity``.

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
    ds = sweep_dataset(ds, "plot_sweep")
    if int(max_paths) < 1:
        raise ValueError(f"plot_sweep: max_paths must be at least 1; got {max_paths}.")
    if not 0.0 < float(confidence) < 1.0:
        raise ValueError(
            f"plot_sweep: confidence must be strictly between 0 and 1; got {confidence}."
        )
    if footprint is not None and (isinstance(footprint, str) or len(footprint) != 2):
        raise ValueError(
            "plot_sweep: footprint must be two outcome names such as "
            f"('final_north', 'final_east'), or None; got {footprint!r}."
        )
    success = success_mask(ds, "plot_sweep")
    outcomes = _names(ds, "outcomes", "outcome")
    out_dir = Path(out_dir)

    plots = []
    if all(name in ds for name in _PATHS):
        plots.append(("trajectories", lambda: _trajectories(ds, success, int(max_paths))))
    if any(success):
        if footprint is not None and all(name in outcomes for name in footprint):
            plots.append(("footprint", lambda: _footprint(ds, success, footprint, confidence)))
        if outcomes:
            plots.append(("histograms", lambda: _histograms(ds, success, outcomes)))
        if "sensitivity" in ds:
            plots.append(("sensitivity", lambda: _sensitivity(rank_sensitivities(ds))))
    paths = [out_dir / f"{prefix}_{kind}.png" for kind, _ in plots]
    _check_writable(paths, overwrite)
    out_dir.mkdir(parents=True, exist_ok=True)
    for path, (_, make) in zip(paths, plots, strict=True):
        _save(make(), path)
    return paths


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
    _spread_3d_limits(ax, east, north, -down)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_zlabel("altitude (m)")
    ax.set_title(f"Flight paths ({len(success)} samples)")
    ax.legend(loc="upper left")
    return fig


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
        ax.add_patch(
            Ellipse(
                center,
                2 * semi_axes[0],
                2 * semi_axes[1],
                angle=math.degrees(angle),
                fill=False,
                color="tab:orange",
                linewidth=2,
                label=f"{100 * confidence:g}% ellipse (semi-axes {semi_axes[0]:.3g}, "
                f"{semi_axes[1]:.3g})",
            )
        )
        ax.plot(
            *center, marker="+", color="k", markersize=14, mew=2, linestyle="none", label="mean"
        )
    # A failed sample has no meaningful footprint: counted, never drawn.
    ax.plot([], [], linestyle="none", label=f"{n_failed} failed (not shown)")
    ax.set_xlabel(horizontal)
    ax.set_ylabel(vertical)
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
        ax.set_title(name)
        if values.size == 0:
            ax.text(0.5, 0.5, "no finite values", ha="center", va="center", transform=ax.transAxes)
            continue
        edges = np.histogram_bin_edges(values, bins="auto")
        ax.hist(values, bins=edges if len(edges) <= 101 else 100, color="tab:blue", alpha=0.7)
        p1, p99 = np.percentile(values, [1.0, 99.0])
        mean = values.mean()
        ax.axvline(mean, color="k", linewidth=1.5, label=f"mean {mean:.4g}")
        ax.axvline(p1, color="tab:red", linestyle="--", label=f"1% {p1:.4g}")
        ax.axvline(p99, color="tab:red", linestyle=":", label=f"99% {p99:.4g}")
        ax.legend(fontsize="small")
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle(f"Outcomes ({int(success.sum())} successful samples)")
    return fig


def _sensitivity(ranking) -> "Figure":
    from matplotlib.figure import Figure

    n = len(ranking)
    n_bars = max((len(v) for v in ranking.values()), default=1)
    ncols = min(n, 3)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(5 * ncols, max(2.5, 0.35 * n_bars + 1.2) * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, (outcome, pairs) in zip(axes, ranking.items(), strict=False):
        names = [p for p, _ in pairs][::-1]  # barh draws bottom-up: largest on top
        values = [v for _, v in pairs][::-1]
        ax.barh(names, values, color="tab:blue")
        ax.set_title(outcome)
        ax.set_xlabel("mean |d outcome / d parameter| x std")
        ax.grid(True, axis="x", alpha=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle("Sensitivity: change of each outcome per standard deviation of each parameter")
    return fig


# ---------------------------------------------------------------------------------------------
# Single flights


def plot_trajectory(trajectory, path, *, title: str | None = None, overwrite: bool = False):
    """Plot one flight: its 3-D path and the time histories of its air data.

    Panels: the path (east, north, altitude), airspeed, angle of attack,
    sideslip, altitude, load factor and bank angle, plus the body rates and
    Euler angles when the trajectory has them (6-DoF models). Angles are
    shown in degrees. Samples after a solver failure (``inf``) are left out
    and the title says that the flight failed.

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
        "body_rates",
        "euler",
    )
    flight = {name: take(getattr(trajectory, name)) for name in names}
    success = np.asarray(trajectory.success)
    flight["success"] = bool(success if index is None else success[index])
    return flight


def _flight_figure(flight, title) -> "Figure":
    from matplotlib.figure import Figure

    deg = np.degrees
    panels = [
        ("airspeed (m/s)", [(flight["airspeed"], None)]),
        ("angle of attack (deg)", [(deg(flight["alpha"]), None)]),
        ("sideslip (deg)", [(deg(flight["beta"]), None)]),
        ("altitude (m)", [(flight["altitude"], None)]),
        ("load factor (g)", [(flight["load_factor"], None)]),
        ("bank (deg)", [(deg(flight["bank"]), None)]),
    ]
    if flight["body_rates"] is not None:
        rates = deg(flight["body_rates"])
        panels.append(("body rates (deg/s)", [(rates[:, i], n) for i, n in enumerate("pqr")]))
    if flight["euler"] is not None:
        euler = deg(flight["euler"])
        names = ("yaw", "pitch", "roll")
        panels.append(("Euler angles (deg)", [(euler[:, i], n) for i, n in enumerate(names)]))
    nrows = math.ceil(len(panels) / 2)
    fig = Figure(figsize=(17, 2.4 * max(nrows, 3)), layout="constrained")
    grid = fig.add_gridspec(nrows, 3, width_ratios=(1.4, 1.0, 1.0), wspace=0.08)
    ax3d = fig.add_subplot(grid[:, 0], projection="3d")
    ned = flight["position_n"]
    ax3d.plot(ned[:, 1], ned[:, 0], flight["altitude"], color="tab:blue")
    ax3d.scatter(ned[:1, 1], ned[:1, 0], flight["altitude"][:1], color="tab:green", label="start")
    _spread_3d_limits(ax3d, ned[:, 1], ned[:, 0], flight["altitude"])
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


def _spread_3d_limits(ax, x, y, z):
    """Give each axis of a 3-D plot at least a tenth of the largest span (and 1 m).

    Without this, a planar flight's round-off (1e-7 m east) fills a whole axis. Non-finite
    samples (after a failure) are ignored.
    """
    finite = [np.asarray(v, dtype=float).ravel() for v in (x, y, z)]
    finite = [v[np.isfinite(v)] for v in finite]
    if any(v.size == 0 for v in finite):
        return
    spans = [v.max() - v.min() for v in finite]
    floor = max(0.1 * max(spans), 1.0)
    for v, span, set_lim in zip(
        finite, spans, (ax.set_xlim, ax.set_ylim, ax.set_zlim), strict=True
    ):
        if span < floor:
            middle = 0.5 * (v.max() + v.min())
            set_lim(middle - floor / 2, middle + floor / 2)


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
