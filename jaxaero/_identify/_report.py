"""The text report of an identification and its optional plots (PNG, matplotlib)."""

from pathlib import Path

import numpy as np


def _table(result) -> list[str]:
    """One line per fitted element (``param_names``), read from the dicts by ``param_index``."""
    corrected = result.stderr_corrected
    width = max([16] + [len(n) + 2 for n in result.param_names])
    head = f"{'parameter':<{width}}{'estimate':>14}{'stderr':>12}{'rel. %':>9}{'start':>14}"
    if corrected is not None:
        head += f"{'stderr (col.)':>15}"
    lines = [head, "-" * len(head)]
    for name, (key, i) in zip(result.param_names, result.param_index, strict=True):

        def at(d, key=key, i=i):
            return float(np.ravel(d[key])[i])

        value, err = at(result.values), at(result.stderr)
        rel = 100.0 * err / abs(value) if value != 0 else float("inf")
        line = f"{name:<{width}}{value:>14.6g}{err:>12.3g}{rel:>9.2f}{at(result.start):>14.6g}"
        if corrected is not None:
            line += f"{at(corrected):>15.3g}"
        lines.append(line)
    return lines


def report(result, out_dir=None) -> str:
    """See ``IdentificationResult.report``."""
    lines = [
        f"jaxaero identification ({result.method}): "
        + ("converged" if result.success else "NOT converged"),
        f"{len(result.fits)} log(s), {len(result.param_names)} parameters, "
        f"{result.iterations} solver steps in {result.rounds} noise round(s), "
        f"cost ½Σr² = {result.cost:.6g}",
        *(
            []
            if result.noise_settled
            else ["(the noise estimates had not settled after the last round)"]
        ),
        "",
        *_table(result),
        "",
        "noise standard deviation ("
        + ("per equation" if result.method == "equation_error" else "per signal, SI")
        + "):",
    ]
    lines += [f"  {name:<10}{sigma:.4g}" for name, sigma in result.noise_std.items()]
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
    if result.stderr_corrected is not None:
        lines += [
            "",
            "stderr: Cramér–Rao bound (white noise); stderr (col.): corrected for the "
            "residuals' autocorrelation (Morelli & Klein 1997).",
        ]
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
