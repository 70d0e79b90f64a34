"""The text report of an identification and its optional plots (PNG, matplotlib)."""

from pathlib import Path

import numpy as np

COLOURED_RATIO = 1.5  # corrected / Cramér–Rao standard error from which residuals are coloured
SEPARATOR = " | "  # between the columns of the report's tables


def _at(d, key, i) -> float:
    return float(np.ravel(d[key])[i])


def stderr_ratios(result) -> np.ndarray:
    """``stderr_corrected / stderr`` of each fitted element with finite, positive errors."""
    out = []
    for key, i in result.param_index:
        corrected, bound = _at(result.stderr_corrected, key, i), _at(result.stderr, key, i)
        if np.isfinite(corrected) and np.isfinite(bound) and bound > 0:
            out.append(corrected / bound)
    return np.asarray(out, float)


def columns(header: list[str], rows: list[list[str]], left: int = 1) -> list[str]:
    """A table whose column widths come from its content, columns separated by
    ``SEPARATOR``: the first ``left`` columns left-aligned, the others right-aligned;
    a header, a rule, a line per row."""
    widths = [max(len(r[c]) for r in [header, *rows]) for c in range(len(header))]

    def line(cells):
        return SEPARATOR.join(
            c.ljust(w) if j < left else c.rjust(w)
            for j, (c, w) in enumerate(zip(cells, widths, strict=True))
        ).rstrip()

    rule = SEPARATOR.replace(" ", "-").join("-" * w for w in widths)
    return [line(header), rule, *(line(r) for r in rows)]


def _table(result) -> list[str]:
    """One line per fitted element (``param_names``), read from the dicts by ``param_index``:
    estimate, the standard error to quote, its relative size, the other one, the start."""
    corrected = result.stderr_corrected
    if corrected is None:
        errors = [("stderr", result.stderr)]
    elif result.residuals_coloured:
        errors = [("stderr (corrected)", corrected), ("stderr (CR)", result.stderr)]
    else:
        errors = [("stderr (CR)", result.stderr), ("stderr (corrected)", corrected)]
    header = ["parameter", "estimate", errors[0][0], "rel. %"]
    header += [name for name, _ in errors[1:]] + ["start"]
    rows = []
    for name, (key, i) in zip(result.param_names, result.param_index, strict=True):
        value, err = _at(result.values, key, i), _at(errors[0][1], key, i)
        rel = 100.0 * err / abs(value) if value != 0 else float("inf")
        row = [name, f"{value:.6g}", f"{err:.3g}", f"{rel:.3g}"]
        row += [f"{_at(d, key, i):.3g}" for _, d in errors[1:]] + [
            f"{_at(result.start, key, i):.6g}"
        ]
        rows.append(row)
    return columns(header, rows)


def _stderr_note(result) -> list[str]:
    """Which standard error is which, and why the corrected one comes first if it does."""
    if result.stderr_corrected is None or result.diagnostics:
        return []
    ratios = stderr_ratios(result)
    if ratios.size == 0:
        return []
    if result.residuals_coloured:
        return [
            "stderr (corrected) comes first: the residuals are coloured (autocorrelated: "
            "model error, turbulence or filtered sensors), and corrected for that (Morelli "
            f"& Klein 1997) the standard errors are up to {ratios.max():.3g} times the "
            "Cramér–Rao bounds, stderr (CR), which assume white noise and are optimistic "
            "here; rel. % is of stderr (corrected)."
        ]
    return [
        "stderr (CR): Cramér–Rao bound (white noise); stderr (corrected): corrected for the "
        f"residuals' autocorrelation (Morelli & Klein 1997), {ratios.min():.2g} to "
        f"{ratios.max():.2g} times the bound: the residuals look white."
    ]


def _sensor_note(result) -> list[str]:
    """What the ``<signal>.<kind>`` rows are, where sensor errors were fitted."""
    errors = getattr(result, "sensor_errors", None)
    if not errors:
        return []
    return [
        "sensor errors (" + ", ".join(f"{s}.{k}" for s, k in errors) + "; one set for all "
        "logs): y_meas(t) = (1 + scale) · y_model(t − delay) + bias, bias in the signal's "
        "SI unit, scale a fraction, delay in s."
    ]


def _noise(result) -> list[str]:
    """The noise table: an estimate per signal, or why there is none (``noise_capped``)."""
    rows = []
    for name, sigma in result.noise_std.items():
        if name in result.noise_capped:
            rows.append([name, "no estimate (its residuals are not finite; weighed out)"])
        else:
            rows.append([name, f"{sigma:.4g}"])
    equations = result.method == "equation_error"
    head = ["equation" if equations else "signal", "σ"]
    return [
        f"noise standard deviation ({'per equation' if equations else 'per signal, SI'}):",
        *("  " + line for line in columns(head, rows)),
    ]


def _turbulence(result) -> list[str]:
    """The estimated turbulence intensity (filter error), or nothing."""
    sigma = getattr(result, "turbulence_sigma", None)
    if sigma is None:
        return []
    return [
        f"turbulence intensity σ_t = {sigma:.4g} ± {result.turbulence_stderr:.2g} m/s (rms "
        f"per gust component, isotropic Dryden, L = {result.turbulence_length_scale:.4g} m; "
        "the filter's process noise)",
        *(
            [
                f"across-path gust gradient ½ ∂u/∂z: rms {g:.3g} ± "
                f"{result.turbulence_gradient_stderr:.2g} rad/s (the filter's augmented state)"
            ]
            if (g := getattr(result, "turbulence_gradient_sigma", None)) is not None
            else []
        ),
    ]


def report(result, out_dir=None) -> str:
    """See ``IdentificationResult.report``."""
    steps = (
        f"{len(result.fits)} log(s), {len(result.param_names)} parameters, "
        f"{result.iterations} solver steps in {result.rounds} noise round(s)"
    )
    if result.diagnostics:
        lines = [f"jaxaero identification ({result.method}): FAILED, no result:"]
        lines += [f"  - {d}." for d in result.diagnostics]
        lines += [
            steps + "; no cost reported: these residuals are not a fit's.",
            "",
            "The numbers below are where the solver stopped, not estimates:",
        ]
    else:
        lines = [
            f"jaxaero identification ({result.method}): "
            + ("converged" if result.success else "NOT converged"),
            steps
            + (
                f", cost ½Σ(νᵀS⁻¹ν + ln det S) = {result.cost:.6g}"
                if result.method == "filter_error"
                else f", cost ½Σr² = {result.cost:.6g}"
            ),
        ]
    if not result.noise_settled:
        lines.append("(the noise estimates had not settled after the last round)")
    lines += ["", *_table(result), *_stderr_note(result), *_sensor_note(result)]
    lines += ["", *_noise(result), *_turbulence(result)]
    big = [
        (a, b, result.correlation[i, j])
        for i, a in enumerate(result.param_names)
        for j, b in enumerate(result.param_names)
        if i < j and abs(result.correlation[i, j]) > 0.9
    ]
    if big:
        lines += ["", "strongly correlated pairs (|r| > 0.9):"]
        lines += [f"  {a} / {b}: {r:+.3f}" for a, b, r in big]
    blind = [
        n
        for n, s in zip(result.param_names, np.diag(result.covariance), strict=True)
        if s == np.inf
    ]
    if blind:
        lines += ["", "not identifiable from these logs (no sensitivity): " + ", ".join(blind)]
    if out_dir is not None:
        paths = write_plots(result, Path(out_dir))
        lines += ["", "plots: " + ", ".join(str(p) for p in paths)]
    return "\n".join(lines)


def write_plots(result, out_dir: Path) -> list[Path]:
    """``fit_log<k>.png`` and ``residuals_log<k>.png`` per log; returns the paths."""
    from matplotlib.figure import Figure  # no pyplot: no global backend state

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    names = result.signals
    for k, fit in enumerate(result.fits):
        t, y, yhat, w = fit["time"], fit["measured"], fit["predicted"], fit["weight"] > 0
        for kind in ("fit", "residuals"):
            fig = Figure(figsize=(9, 1.8 * len(names)), layout="constrained")
            axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
            for j, (ax, name) in enumerate(zip(axes, names, strict=True)):
                if kind == "fit":
                    ax.plot(t[w[:, j]], y[w[:, j], j], ".", ms=2, label="measured")
                    ax.plot(t, yhat[:, j], "-", lw=1, label="model")
                else:
                    ax.plot(t[w[:, j]], (y - yhat)[w[:, j], j], ".", ms=2)
                    ax.axhline(0.0, color="k", lw=0.5)
                ax.set_ylabel(name)
            axes[0].set_title(f"log {k}: {'measured and model' if kind == 'fit' else 'residuals'}")
            if kind == "fit":
                axes[0].legend(loc="upper right", fontsize="small")
            axes[-1].set_xlabel("time, s")
            path = out_dir / f"{kind}_log{k}.png"
            fig.savefig(path, dpi=80)
            paths.append(path)
    return paths
