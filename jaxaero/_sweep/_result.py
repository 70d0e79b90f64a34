"""A sweep's result, read from its dataset: ``SweepResult`` and the sweep statistics."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..sampling._units import UNKNOWN, check_units, ratio
from ._result_codes import result_name


class SweepResult:
    """The outcome of a ``sweep``: an ``xarray.Dataset`` plus statistics.

    ``dataset`` has dimension ``sample`` (N) with one variable per wind parameter
    and per outcome, ``result`` (0 = success; diffrax's result code, or a named termination
    such as ``ground_contact`` (101), ``left_atmosphere`` (102), ``singularity`` (103),
    ``model_limit`` (104): its ``codes`` attribute names them all; every nonzero code is
    a failure) and ``success``; optionally ``path_north/east/down`` (``sample``, ``time``) and
    ``sensitivity`` (``sample``, ``outcome``, ``parameter``) with
    ``parameter_scale``. Every variable has ``long_name`` and (a numeric one)
    ``units``; those of ``sensitivity`` and ``parameter_scale`` differ per entry and
    are in ``sensitivity_units`` and ``parameter_units``. Statistics use the
    successful samples only.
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
        """The wind parameters' names."""
        return json.loads(self.dataset.attrs["parameters"])

    @property
    def outcomes(self) -> list[str]:
        """The (scalar) outcomes' names."""
        return json.loads(self.dataset.attrs["outcomes"])

    @property
    def success(self) -> np.ndarray:
        """Per sample, whether its flight succeeded."""
        return np.asarray(self.dataset["result"].values) == 0

    def outcome_matrix(self, names: Sequence[str] | None = None, *, successful=True) -> np.ndarray:
        """Outcomes as an array (samples, outcomes)."""
        names = self.outcomes if names is None else list(names)
        m = np.stack([np.asarray(self.dataset[n].values) for n in names], axis=-1)
        return m[self.success] if successful else m

    def failures(self) -> dict[str, int]:
        """Number of failed samples per result name (diffrax's, or a named termination such
        as ``"ground_contact"``)."""
        codes, counts = np.unique(np.asarray(self.dataset["result"].values), return_counts=True)
        return {result_name(c): int(k) for c, k in zip(codes, counts, strict=True) if c != 0}

    def failed_samples(self) -> np.ndarray:
        """Indices of the samples whose flight failed."""
        return np.asarray(self.dataset["sample"].values)[~self.success]

    def mean(self) -> dict[str, float]:
        """Mean of each outcome."""
        m = self.outcome_matrix()
        return dict(zip(self.outcomes, np.mean(m, axis=0), strict=True))

    def covariance(self, names: Sequence[str] | None = None) -> np.ndarray:
        """Sample covariance of the outcomes ``names`` (default all)."""
        return np.atleast_2d(np.cov(self.outcome_matrix(names), rowvar=False))

    def percentiles(self, q=(1, 5, 50, 95, 99)) -> dict[str, np.ndarray]:
        """The percentiles ``q`` of each outcome."""
        m = self.outcome_matrix()
        p = np.percentile(m, q, axis=0)
        return {name: p[:, i] for i, name in enumerate(self.outcomes)}

    def dispersion_ellipse(self, x="final_north", y="final_east", confidence=0.95):
        """``(center, semi_axes (major, minor), angle of the major axis from x, rad)``.

        The ellipse of the fitted 2-D Gaussian holding ``confidence`` of the mass
        (``jaxaero.plotting.dispersion_ellipse``).
        """
        return dispersion_ellipse(self.outcome_matrix([x, y]), confidence)

    def units(self, name: str) -> str:
        """The units of variable ``name`` (``"m"``, ``"m s-1"``, ``"1"``; ``""`` unknown)."""
        return units_of(self.dataset, name)

    def sensitivity_ranking(self) -> dict[str, list[tuple[str, float]]]:
        """Per outcome, the parameters ranked by mean |d outcome / d parameter| × its std.

        In outcome units per standard deviation of the parameter
        (``jaxaero.plotting.rank_sensitivities``; fixed parameters are left out, a
        circular pair such as wind speed and direction is ranked as its north and east
        components). Empty if the sweep did not compute sensitivities.
        """
        if "sensitivity" not in self.dataset:
            return {}
        return rank_sensitivities(self.dataset)

    def cartesian_sensitivities(self):
        """The sensitivities with each polar pair replaced by its components (see the function)."""
        return cartesian_sensitivities(self.dataset)

    def summary(self, top: int = 3) -> str:
        """A text table: per outcome its units, mean, std, percentiles; failures; top sensitivities.

        Unknown units show as ``?``; a sensitivity is the change of the outcome, in its
        units, per standard deviation of the parameter.
        """
        n = self.dataset.sizes["sample"]
        ok = self.success
        lines = [f"{n} flights, {int(ok.sum())} succeeded, {int((~ok).sum())} failed"]
        for name, count in self.failures().items():
            lines.append(f"  failed with {name}: {count}")
        shown = {name: self.units(name) or "?" for name in self.outcomes}
        width = max([5, *(len(u) for u in shown.values())])
        if ok.any():
            m = self.outcome_matrix()
            p = np.percentile(m, [1, 50, 99], axis=0)
            header = (
                f"{'outcome':>18s}  {'units':<{width}s} {'mean':>11s} {'std':>10s} {'p1':>11s} "
                f"{'median':>11s} {'p99':>11s}"
            )
            lines.append(header)
            for i, name in enumerate(self.outcomes):
                std = m[:, i].std(ddof=1) if len(m) > 1 else 0.0
                lines.append(
                    f"{name:>18s}  {shown[name]:<{width}s} {m[:, i].mean():11.3f} {std:10.3f}"
                    f" {p[0, i]:11.3f} {p[1, i]:11.3f} {p[2, i]:11.3f}"
                )
        ranking = self.sensitivity_ranking()
        if ranking:
            lines.append(
                "most sensitive wind parameters (outcome change per standard deviation of the "
                "parameter):"
            )
            for magnitude, direction, components, *_ in _polar_pairs(self.dataset, self.parameters):
                lines.append(
                    f"  ({magnitude}, {direction}) ranked as the components "
                    f"{', '.join(components)}: a direction is circular"
                )
            for name, ranked in ranking.items():
                unit = "" if shown[name] in ("1", "?") else f" {shown[name]}"
                best = ", ".join(f"{p} {v:.3g}{unit}" for p, v in ranked[:top])
                lines.append(f"{name:>18s}: {best}")
        return "\n".join(lines)

    def __repr__(self):
        return f"SweepResult({self.dataset.sizes['sample']} samples, path={self.path})"


def dispersion_ellipse(points, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray, float]:
    """The ellipse expected to contain a fraction ``confidence`` of 2-D Gaussian points.

    With sample mean ``m`` and sample covariance ``C = Σ λᵢ vᵢ vᵢᵀ`` (``λ₁ ≥ λ₂``),
    the ellipse ``(x − m)ᵀ C⁻¹ (x − m) = r²`` holds probability ``p`` of the fitted
    Gaussian when ``r²`` is the ``p`` quantile of the chi-square distribution with
    2 degrees of freedom, ``r² = −2 ln(1 − p)``. Its semi-axes are ``r √λᵢ``
    along ``vᵢ``.

    **Arguments:**

    - ``points``: shape (n, 2), n ≥ 3, finite.
    - ``confidence``: the probability ``p``, 0 < p < 1.

    **Returns:** ``(center, semi_axes, angle)``: the mean (2,), the semi-axes
    (major, minor) (2,), and the angle of the major axis in rad, measured from
    the first coordinate axis towards the second, in (−π/2, π/2].
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"dispersion_ellipse: points must have shape (n, 2); got {points.shape}.")
    if points.shape[0] < 3:
        raise ValueError(
            f"dispersion_ellipse: need at least 3 points to fit an ellipse; got {points.shape[0]}."
        )
    if not np.all(np.isfinite(points)):
        raise ValueError(
            "dispersion_ellipse: points contain NaN or inf; drop failed samples first."
        )
    confidence = float(confidence)
    if not 0.0 < confidence < 1.0:
        raise ValueError(
            f"dispersion_ellipse: confidence must be strictly between 0 and 1; got {confidence}."
        )
    center = points.mean(axis=0)
    eigenvalues, eigenvectors = np.linalg.eigh(np.cov(points, rowvar=False))
    eigenvalues = np.clip(eigenvalues[::-1], 0.0, None)  # major first
    major = eigenvectors[:, -1]
    radius_squared = -2.0 * math.log1p(-confidence)
    semi_axes = np.sqrt(radius_squared * eigenvalues)
    angle = math.atan2(major[1], major[0])
    if angle <= -math.pi / 2:
        angle += math.pi
    elif angle > math.pi / 2:
        angle -= math.pi
    return center, semi_axes, angle


def units_of(ds, name: str) -> str:
    """The ``units`` attribute of ``ds[name]`` if it is one this library reads, else ``""``.

    ``""`` means unknown: the variable has no units, or units not written as a product of
    powers (``"m s-1"``), whose ratios could not be formed exactly.
    """
    if name not in ds.variables:
        return UNKNOWN
    try:
        return check_units(ds[name].attrs.get("units", UNKNOWN), name)
    except ValueError:
        return UNKNOWN


def _parameter_units(ds, parameters) -> list[str]:
    """Each parameter's units: from ``parameter_units`` or from the parameter's variable."""
    if "parameter_units" in ds:
        given = dict(zip(parameters, np.asarray(ds["parameter_units"].values), strict=True))
        out = []
        for p in parameters:
            try:
                out.append(check_units(str(given[p]), p))
            except ValueError:
                out.append(UNKNOWN)
        return out
    return [units_of(ds, p) for p in parameters]


def _polar_pairs(ds, parameters) -> list[tuple[str, str, tuple[str, str], float, list[str]]]:
    """``(magnitude, direction, components, sign, component long names)`` per marked pair.

    A sweep marks the direction of a ``jaxaero.sampling.Polar`` pair with the attributes
    ``polar_magnitude``, ``polar_components`` and ``polar_sign``.
    """
    pairs = []
    for direction in parameters:
        attrs = ds[direction].attrs if direction in ds.variables else {}
        magnitude = attrs.get("polar_magnitude")
        if magnitude is None or magnitude not in parameters or magnitude not in ds.variables:
            continue
        components = tuple(str(attrs["polar_components"]).split())
        try:
            long_names = json.loads(attrs.get("polar_long_names", "[]"))
        except ValueError:
            long_names = []
        if len(long_names) != 2:
            long_names = list(components)
        pairs.append((magnitude, direction, components, float(attrs["polar_sign"]), long_names))
    return pairs


def cartesian_sensitivities(ds):
    r"""The sensitivities of a sweep with each circular pair replaced by its components.

    A ``jaxaero.sampling.Polar`` pair (the steady wind's ``wind_speed`` $r$ and
    ``wind_direction`` $\theta$, marked so in the file) describes the vector
    $c = s\,r\,(\cos\theta, \sin\theta)$ ($s = -1$: where the wind comes from). A
    derivative with respect to the circular $\theta$, times its standard deviation, ranks
    nothing; the chain rule gives the derivative with respect to the components instead:

    $$\frac{\partial o}{\partial c_1} = s\Big(\frac{\partial o}{\partial r}\cos\theta
      - \frac{\partial o}{\partial \theta}\frac{\sin\theta}{r}\Big),\qquad
      \frac{\partial o}{\partial c_2} = s\Big(\frac{\partial o}{\partial r}\sin\theta
      + \frac{\partial o}{\partial \theta}\frac{\cos\theta}{r}\Big)$$

    ($\partial o/\partial(r, \theta)\,J^{-1}$ of the polar map), undefined (NaN) where
    $r = 0$. Each component's scale is its standard deviation over the samples (the
    components' distribution has no closed form in general).

    **Arguments:**

    - ``ds``: a sweep dataset (or ``SweepResult``) with ``sensitivity``,
      ``parameter_scale`` and the parameters' samples.

    **Returns:** an ``xarray.Dataset`` with the sweep's layout: ``sensitivity``
    (``sample``, ``outcome``, ``parameter``), ``parameter_scale``, ``parameter_units``,
    ``sensitivity_units`` and ``parameter_long_name`` (``parameter``), the components in
    the place of their pair (``wind_north``, ``wind_east``), other parameters as they were.
    A dataset without marked pairs comes back with the same numbers.
    """
    import xarray as xr

    ds = sweep_dataset(ds, "cartesian_sensitivities", needs=("sensitivity", "parameter_scale"))
    sens_da = ds["sensitivity"].transpose("sample", "outcome", "parameter")
    sens = np.asarray(sens_da.values, dtype=float)
    parameters = [str(p) for p in sens_da["parameter"].values]
    outcomes = [str(o) for o in sens_da["outcome"].values]
    scale = dict(zip(parameters, np.asarray(ds["parameter_scale"].values, float), strict=True))
    units = dict(zip(parameters, _parameter_units(ds, parameters), strict=True))
    long_names = {
        p: ds[p].attrs.get("long_name", p) if p in ds.variables else p for p in parameters
    }
    columns = {p: sens[:, :, i] for i, p in enumerate(parameters)}
    replaced: dict[str, list[str]] = {}
    for magnitude, direction, components, sign, comp_names in _polar_pairs(ds, parameters):
        r = np.asarray(ds[magnitude].values, dtype=float)
        theta = np.asarray(ds[direction].values, dtype=float)
        g_r, g_theta = columns[magnitude], columns[direction]
        if units[direction] == "degree":  # a file of degrees: per degree -> per radian
            theta, g_theta = np.radians(theta), g_theta * (180.0 / np.pi)
        cos, sin = np.cos(theta)[:, None], np.sin(theta)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            per_r = np.where(r[:, None] != 0, g_theta / r[:, None], np.nan)
        samples = (sign * r * np.cos(theta), sign * r * np.sin(theta))
        for name, column, values, long_name in zip(
            components,
            (sign * (g_r * cos - per_r * sin), sign * (g_r * sin + per_r * cos)),
            samples,
            comp_names,
            strict=True,
        ):
            columns[name] = column
            finite = values[np.isfinite(values)]
            scale[name] = float(np.std(finite, ddof=1)) if finite.size > 1 else np.nan
            units[name] = units[magnitude]
            long_names[name] = long_name
        first = min(parameters.index(magnitude), parameters.index(direction))
        replaced[parameters[first]] = list(components)
        replaced.setdefault(magnitude, [])
        replaced.setdefault(direction, [])
    order = [q for p in parameters for q in replaced.get(p, [p])]
    outcome_units = [units_of(ds, o) for o in outcomes]
    return xr.Dataset(
        {
            "sensitivity": (
                ("sample", "outcome", "parameter"),
                np.stack([columns[p] for p in order], axis=-1).reshape(
                    len(sens), len(outcomes), len(order)
                ),
            ),
            "parameter_scale": ("parameter", np.asarray([scale[p] for p in order], float)),
            "parameter_units": ("parameter", np.asarray([units[p] for p in order], dtype=str)),
            "parameter_long_name": (
                "parameter",
                np.asarray([long_names[p] for p in order], dtype=str),
            ),
            "sensitivity_units": (
                ("outcome", "parameter"),
                np.asarray(
                    [[ratio(u, units[p]) for p in order] for u in outcome_units], dtype=str
                ).reshape(len(outcomes), len(order)),
            ),
            "outcome_units": ("outcome", np.asarray(outcome_units, dtype=str)),
        },
        coords={
            "sample": sens_da["sample"].values,
            "outcome": outcomes,
            "parameter": order,
        },
    )


def rank_sensitivities(ds) -> dict[str, list[tuple[str, float]]]:
    """Rank the sampled parameters by their effect on each outcome.

    The effect of parameter ``j`` on outcome ``k`` is the mean over the
    successful samples of ``|∂ outcome_k / ∂ parameter_j| · σ_j``, where ``σ_j``
    is ``ds["parameter_scale"]``: the change of the outcome per standard
    deviation of the parameter, in the outcome's units. Fixed parameters
    (``σ_j = 0``) are left out: they cause no dispersion. A circular pair marked
    in the file (the steady wind's speed and direction, ``jaxaero.sampling.Polar``)
    is ranked as its components (``wind_north``, ``wind_east``: the chain rule of
    ``cartesian_sensitivities``, σ from the samples), since a derivative per radian
    of a direction times the direction's σ ranks nothing.

    **Arguments:**

    - ``ds``: a sweep dataset (or ``SweepResult``) with ``sensitivity`` (dims ``sample``,
      ``outcome``, ``parameter``) and ``parameter_scale`` (dims ``parameter``).

    **Returns:** ``{outcome: [(parameter, effect), ...]}``, each list sorted
    by decreasing effect (ties by name; a NaN effect, from a NaN sensitivity of
    a successful sample or a wind speed of exactly 0, ranks last rather than being
    averaged away).
    """
    ds = sweep_dataset(ds, "rank_sensitivities", needs=("sensitivity", "parameter_scale"))
    success = success_mask(ds, "rank_sensitivities")
    if not np.any(success):
        raise ValueError("rank_sensitivities: no sample succeeded, so there is nothing to rank.")
    cart = cartesian_sensitivities(ds)
    scale = cart["parameter_scale"]
    # NaN scale (a component of a single sample) is kept: it ranks last.
    sampled = ~(scale <= 0)
    effect = (
        (abs(cart["sensitivity"]) * scale)
        .isel(sample=np.flatnonzero(success), parameter=np.flatnonzero(sampled.values))
        .mean("sample", skipna=False)
        .transpose("outcome", "parameter")
    )
    parameters = [str(p) for p in effect["parameter"].values]
    ranking = {}
    for outcome, row in zip(effect["outcome"].values, effect.values, strict=True):
        pairs = [(p, float(v)) for p, v in zip(parameters, row, strict=True)]
        ranking[str(outcome)] = sorted(pairs, key=lambda pv: (-_nan_last(pv[1]), pv[0]))
    return ranking


def _nan_last(value: float) -> float:
    return -math.inf if math.isnan(value) else value


def sweep_dataset(ds, caller: str, needs: tuple[str, ...] = ()):
    """The sweep's ``xarray.Dataset``, from itself or from a ``SweepResult`` (``.dataset``),
    refused in one line if it lacks one of the variables ``needs`` (sensitivities)."""
    import xarray as xr

    if not isinstance(ds, xr.Dataset):
        ds = getattr(ds, "dataset", ds)
    if not isinstance(ds, xr.Dataset):
        raise ValueError(
            f"{caller}: expected the xarray.Dataset of a sweep (or the SweepResult of "
            f"jaxaero.sweep); got {type(ds).__name__}."
        )
    if "sample" not in ds.dims:
        raise ValueError(f"{caller}: the dataset has no 'sample' dimension; is it a sweep result?")
    for name in needs:
        if name not in ds:
            raise ValueError(
                f"{caller}: the dataset has no {name!r} variable; run the sweep with "
                "sensitivities enabled."
            )
    return ds


def success_mask(ds, caller: str) -> np.ndarray:
    """Boolean per sample, from ``success`` or else ``result == 0``."""
    if "success" in ds:
        return np.asarray(ds["success"].values).astype(bool)
    if "result" in ds:
        return np.asarray(ds["result"].values) == 0
    raise ValueError(
        f"{caller}: the dataset has neither 'success' nor 'result', so failed samples cannot be "
        "told apart; add one (success: 1 per succeeded sample, 0 otherwise)."
    )
