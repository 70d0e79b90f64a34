"""Multiple shooting: the start of an output-error fit from start values far off.

Single shooting (``_residuals``) simulates each log from its first sample. From start
values far from the truth a long simulation drifts so far from the measured trajectory
(a phugoid of the wrong period, a spiral that diverges) that the misfit is no longer a
bowl around the answer, and Gauss–Newton lands in a wrong basin. Multiple shooting
(Bock 1983; Bock, Kostina & Schlöder, GAMM-Mitt. 30(2), 2007, for parameter estimation)
cuts each log into segments of about ``segment_duration`` seconds; each segment is
simulated from its own initial state, seeded with the measured signals at its first
sample (as single shooting seeds the log's), whose offsets ``s_k`` (airspeed, α, β,
p, q, r, roll, pitch, yaw: those the model's initial state is built from) are extra
unknowns. All segments are simulated together under one ``jax.vmap`` (segments of equal
length are rows of one batch, the log's inputs shared). Every sample's residual is
counted in exactly one segment (the one it lies in; a segment's last sample is the next
one's first), and the continuity defects

    d_k = x_k(t_{k+1}) − x_{k+1}(t_{k+1})    (the state signals, angles wrapped)

divided by the noise σ of their signal (or by ``DEFECT_SCALE`` for a signal that is
not fitted) join the residual vector. A segment never runs long enough to drift far,
so the misfit stays close to quadratic in the parameters; the defects vanish as the
fit converges. The segment offsets are nuisance unknowns, 9 per segment after the first;
each affects only its own segment's residuals and two defects, so the Jacobian is
block-sparse and is formed segment by segment (``segment_value_and_jacobian``: per
segment one tangent per parameter and per own offset, not one per unknown of the fit).

Where the defects vanish exactly the segments join into one trajectory, and the
multiple-shooting estimate is the single-shooting one; as a least-squares penalty they
only become small. ``identify`` therefore ends with a single-shooting polish from the
multiple-shooting estimate (positions, which are reset to the log's at each segment
start, and model states that are no signal, such as a JSBSim FCS's filters, join there
too): the result, its cost and its Cramér–Rao bounds are those of the classical
output-error fit. The bounds of the single-shooting Jacobian equal those of the
multiple-shooting problem with continuity as a constraint (eliminating the segment
states through the constraints, ``x_{k+1} = x_k(t_{k+1}; θ)``, leaves the sensitivities
of single shooting; the same Schur complement of the full Jacobian's information matrix
over the segment states).
"""

import dataclasses
import warnings
from typing import NamedTuple

import diffrax
import jax
import jax.numpy as jnp
import numpy as np

from . import _residuals as rs
from ._data import INITIAL, IdentificationWarning, initial_signals, initial_values
from ._output import _noise_std
from ._params import INITIAL_STATE_SCALES

#: A continuity defect of a state signal that is not fitted is divided by this fraction
#: of its ``INITIAL_STATE_SCALES`` (0.001 rad, rad/s; 0.1 m/s).
DEFECT_SCALE = 0.1
#: The fewest samples per segment (a shorter one carries little besides its own state).
MIN_SEGMENT_SAMPLES = 5


class Segments(NamedTuple):
    """Where the segments of each log lie: ``starts[k]`` the sample indices (from the
    log's first complete initial state) at which log ``k``'s segments begin,
    ``lengths[k]`` the samples per segment row (the last one padded by repeating the
    log's last sample, at weight 0)."""

    starts: dict
    lengths: dict


def plan_segments(setup: rs.Setup, segment_duration: float, labels) -> Segments:
    """The segments of every log of ``setup`` (a single-shooting ``Setup``)."""
    starts, lengths = {}, {}
    for data, logs in zip(setup.groups, setup.group_logs, strict=True):
        for i, k in enumerate(logs):
            t = np.asarray(data.time[i], float)
            n = t.size
            rate = (n - 1) / (t[-1] - t[0])
            per = max(int(round(segment_duration * rate)), 1)
            count = max(int(round((n - 1) / per)), 1)
            step = int(np.ceil((n - 1) / count))
            if step + 1 < MIN_SEGMENT_SAMPLES:
                raise ValueError(
                    f"identify(segment_duration={segment_duration:g}): {labels[k]} would be cut "
                    f"into segments of {step + 1} samples; a segment needs at least "
                    f"{MIN_SEGMENT_SAMPLES} (the log is sampled at {rate:.4g} Hz): pass a "
                    "longer segment_duration."
                )
            starts[k] = list(range(0, n - 1, step))
            lengths[k] = step + 1
    return Segments(starts, lengths)


def segment_setup(setup: rs.Setup, logs, model, segments: Segments):
    """The multiple-shooting ``Setup`` (θ extended by the segment offsets, after the
    single-shooting unknowns, starting at 0; each log's rows its segments) and per row
    ``(log, segment)``."""
    used = [j for j, s in enumerate(INITIAL) if s in initial_signals(setup.model)]
    n_theta = setup.theta_start.shape[0]
    dtype = setup.theta_start.dtype
    offset_index = np.asarray(setup.offset_index)
    rows, row_offsets, row_logs, row_columns = [], [], [], []
    position = n_theta
    by_log = {k: (g, i) for g, ks in enumerate(setup.group_logs) for i, k in enumerate(ks)}
    for k in sorted(by_log):
        g, i = by_log[k]
        data = jax.tree.map(lambda a, i=i: a[i], setup.groups[g])
        init = initial_values(logs[k], k, model)
        n, length = init.shape[0], segments.lengths[k]
        starts = segments.starts[k]
        for j, s in enumerate(starts):
            index = np.minimum(s + np.arange(length), n - 1)
            end = starts[j + 1] if j + 1 < len(starts) else n
            own = (s + np.arange(length) < end)[:, None]
            rows.append(
                rs.LogData(
                    time=data.time[index],
                    measured=data.measured[index],
                    weight=data.weight[index] * jnp.asarray(own, dtype),
                    schedule=data.schedule,
                    initial=jnp.asarray(init[s], dtype),
                )
            )
            if j == 0:
                row_offsets.append(offset_index[k])
                row_columns.append(-1)
            else:
                o = -np.ones(offset_index.shape[1], int)
                o[used] = position + np.arange(len(used))
                row_columns.append(position)
                position += len(used)
                row_offsets.append(o)
            row_logs.append((k, j))
    # Group the rows by length (a log's segments are all of one length).
    by_length: dict[int, list[int]] = {}
    for r, row in enumerate(rows):
        by_length.setdefault(row.time.shape[0], []).append(r)
    groups, group_rows, defects = [], [], []
    for rs_ in by_length.values():
        groups.append(jax.tree.map(lambda *xs: jnp.stack(xs), *[rows[r] for r in rs_]))
        group_rows.append(tuple(rs_))
        local = {row_logs[r]: a for a, r in enumerate(rs_)}
        defects.append(
            tuple((a, local[(k, j + 1)]) for (k, j), a in local.items() if (k, j + 1) in local)
        )
    plan = tuple(
        (
            j,
            setup.signals.index(INITIAL[j]) if INITIAL[j] in setup.signals else -1,
            DEFECT_SCALE * INITIAL_STATE_SCALES[INITIAL[j]],
        )
        for j in used
    )
    scale = np.full(position - n_theta, 1.0)
    for a in range(n_theta, position):
        scale[a - n_theta] = INITIAL_STATE_SCALES[INITIAL[used[(a - n_theta) % len(used)]]]
    return dataclasses.replace(
        setup,
        theta_start=jnp.concatenate([setup.theta_start, jnp.zeros(position - n_theta, dtype)]),
        scale=jnp.concatenate([setup.scale, jnp.asarray(scale, dtype)]),
        groups=tuple(groups),
        offset_index=jnp.asarray(np.stack(row_offsets)),
        group_logs=tuple(group_rows),
        offsets_fitted=True,
        defects=tuple(defects),
        defect_plan=plan,
        segment_columns=tuple(tuple(row_columns[r] for r in rows_) for rows_ in group_rows),
    ), row_logs


def check_segment_starts(ms: rs.Setup, row_logs, labels) -> None:
    """A one-line ``ValueError`` naming the log, the segment and its time span if the
    logged sample a segment starts from is no state the model can start from (a segment
    whose trial state is invalid falls back to it, as ``_residuals.predict`` says).
    Evaluated eagerly, before anything is compiled; the first segment's start is the
    log's, checked by ``_residuals.check_initial_states``."""
    model, wind, _ = rs.parameters(ms, ms.theta_start)
    for data, rows in zip(ms.groups, ms.group_logs, strict=True):
        for a, r in enumerate(rows):
            k, j = row_logs[r]
            if j == 0:
                continue
            d = jax.tree.map(lambda v, a=a: v[a], data)
            o = jnp.zeros(len(INITIAL), d.initial.dtype)
            airspeed = float(d.initial[0])
            why = rs._why_invalid(model, rs.initial_state(model, wind, d, o), d.time[0], airspeed)
            if why is None:
                continue
            t = np.asarray(d.time, float)
            raise ValueError(
                f"identify: {labels[k]}, shooting segment {j} (t = {t[0]:.4g} to {t[-1]:.4g} s): "
                f"its first sample is no state {type(model).__name__} can start from "
                f"({why.rstrip('.')}; airspeed {airspeed:.4g} m/s, alpha "
                f"{float(d.initial[1]):.4g} rad, beta {float(d.initial[2]):.4g} rad); mask that "
                "sample (log.mask) or fix it, cut the log there (log.slice(t0, t1)), or pass "
                "another segment_duration."
            )


def failed_segments(errors, setup: rs.Setup, row_logs, labels) -> list[str]:
    """One message per segment whose simulation failed (predictions not finite)."""
    messages = []
    for e, data, rows in zip(errors, setup.groups, setup.group_logs, strict=True):
        for a, r in enumerate(rows):
            if np.all(np.isfinite(np.asarray(e[a]))):
                continue
            k, j = row_logs[r]
            t = np.asarray(data.time[a], float)
            messages.append(
                f"{labels[k]}, shooting segment {j} (t = {t[0]:.4g} to {t[-1]:.4g} s): its "
                "simulation failed (the model left its valid range from this segment's "
                "start state, or ran out of steps); try start values nearer (initial=..., "
                "initial='equation_error'), a shorter segment_duration, or cut the log "
                "there (log.slice(t0, t1))"
            )
    return messages


def segment_value_and_jacobian(x, setup: rs.Setup, sigma):
    """The multiple-shooting residuals, their Jacobian ``∂r/∂x`` and the errors, as
    ``_residuals._value_and_jacobian`` forms them by forward mode, segment by segment.

    A segment's residuals, and its state signals at its end and at its start, depend only
    on the single-shooting unknowns θ and the segment's own offsets ``s_k``. So each
    segment's Jacobian is one ``jax.jacfwd`` over (θ, ``s_k``), ``n_θ + 9`` tangent
    integrations vmapped over the segments, where a ``jacfwd`` over all of x carries a
    tangent per unknown (``n_θ`` plus 9 per segment after each log's first) through every
    segment. The whole Jacobian is assembled block-sparse: a segment's residual rows hold
    its θ block and its ``s_k`` block (in ``s_k``'s columns, ``Setup.segment_columns``), a
    defect ``d_k = x_k(t_{k+1}) − x_{k+1}(t_{k+1})`` segment k's end Jacobian less
    segment k + 1's start Jacobian (in ``s_{k+1}``'s columns ``−diag(scale)``: the start
    is the logged value plus the offset), over the defect's scale. Forward mode
    (``diffrax.ForwardMode``) only.
    """
    n_used = len(setup.defect_plan)
    columns = [np.asarray(c, int) for c in setup.segment_columns]
    n_own = n_used * sum(int(np.sum(c >= 0)) for c in columns)
    n_theta = x.shape[0] - n_own
    theta_start, theta_scale = setup.theta_start[:n_theta], setup.scale[:n_theta]
    defect_scale = rs.defect_scale(setup, sigma)

    def segment(x_theta, x_own, data, index, column, own_start, own_scale):
        theta = theta_start + theta_scale * x_theta
        model, wind = rs.model_and_wind(setup, theta)
        # The row's offsets: θ's where its index is a single-shooting one, else its own.
        z = jnp.concatenate([theta, own_start + own_scale * x_own])
        local = jnp.where(index >= n_theta, n_theta + index - column, index)
        offsets = jnp.where(index >= 0, z[jnp.clip(local, 0, None)], 0.0)
        e, success, end, start = rs.row_errors(setup, model, wind, theta, data, offsets)
        r = data.weight * e / sigma
        r = jnp.where(jnp.isfinite(r), r, rs.FAILED).reshape(-1)
        return (r, end, start), ((r, end, start), e, success)

    jacobian = jax.jacfwd(segment, argnums=(0, 1), has_aux=True)
    x_theta = x[:n_theta]
    pairs = setup.defects or ((),) * len(setup.groups)
    values, blocks, defect_values, defect_blocks, errs, ok = [], [], [], [], [], []
    for data, rows, cols, pair in zip(setup.groups, setup.group_logs, columns, pairs, strict=True):
        own = np.where(cols >= 0, cols, 0)[:, None] + np.arange(n_used)
        # Where each row's own offsets go among the segment columns (none: a log's first).
        place = np.zeros((cols.size, n_used, n_own))
        for a in np.flatnonzero(cols >= 0):
            place[a, np.arange(n_used), cols[a] - n_theta + np.arange(n_used)] = 1.0
        place = jnp.asarray(place, x.dtype)
        args = (
            x[own],
            data,
            setup.offset_index[jnp.asarray(rows)],
            jnp.asarray(cols),
            setup.theta_start[own],
            setup.scale[own],
        )
        if len(rows) == 1:  # no vmap: a batched while loop selects on every carry
            jac, aux = jacobian(x_theta, *jax.tree.map(lambda a: a[0], args))
            jac, aux = jax.tree.map(lambda a: a[None], (jac, aux))
        else:
            jac, aux = jax.vmap(jacobian, in_axes=(None, 0, 0, 0, 0, 0, 0))(x_theta, *args)
        ((jr_theta, jr_own), (jend_theta, jend_own), (jstart_theta, jstart_own)) = jac
        (r, end, start), e, success = aux
        own_cols = jnp.einsum("rnu,ruc->rnc", jr_own, place)
        blocks.append(jnp.concatenate([jr_theta, own_cols], axis=-1).reshape(r.size, -1))
        values.append(r.reshape(-1))
        errs.append(e)
        ok.append(success)
        if pair:
            a, b = (np.asarray(i) for i in zip(*pair, strict=True))
            d = rs.wrapped_defects(setup, end[a] - start[b]) / defect_scale
            finite = jnp.isfinite(d)
            j_own = jnp.einsum("pdu,puc->pdc", jend_own[a], place[a]) - jnp.einsum(
                "pdu,puc->pdc", jstart_own[b], place[b]
            )
            j = jnp.concatenate([jend_theta[a] - jstart_theta[b], j_own], axis=-1)
            j = jnp.where(finite[..., None], j / defect_scale[:, None], 0.0)
            defect_values.append(jnp.where(finite, d, rs.FAILED).reshape(-1))
            defect_blocks.append(j.reshape(d.size, -1))
    r = jnp.concatenate(values + defect_values)
    j = jnp.concatenate(blocks + defect_blocks, axis=0)
    return r, j, (errs, jnp.all(jnp.concatenate(ok)))


def shooting_stage(
    setup: rs.Setup,
    logs,
    model,
    segment_duration: float,
    solver,
    sigma,
    *,
    max_iterations: int,
    noise_rounds: int,
    noise_tol: float,
    labels,
    traced=None,
):
    """The multiple-shooting fit from ``setup``'s start values: its estimate of the
    single-shooting unknowns (θ, to polish from), the noise σ, the solver steps taken and
    the messages of segments that failed (each also an ``IdentificationWarning``).

    ``traced()``, if given, is called once the solve is traced (``jax.jit``'s ``lower``),
    before it is compiled and run: ``identify`` then starts compiling the polish beside
    it (``_residuals.compile_in_background``)."""
    segments = plan_segments(setup, float(segment_duration), labels)
    ms, row_logs = segment_setup(setup, logs, model, segments)
    check_segment_starts(ms, row_logs, labels)
    dtype = setup.theta_start.dtype
    forward = isinstance(setup.adjoint, diffrax.ForwardMode)
    jacobian = segment_value_and_jacobian if forward else None
    x = jnp.zeros(ms.theta_start.shape[0], dtype)
    iterations = 0
    errors = None
    if traced is not None:  # traced (and lowered) here; the call below finds it in the cache
        rs.solve_least_squares.lower(
            x, ms, jnp.asarray(sigma, dtype), solver, max_iterations, jacobian
        )
        traced()
    for _ in range(noise_rounds):
        x, _, steps, _, _, errors, _ = rs.solve_least_squares(
            x, ms, jnp.asarray(sigma, dtype), solver, max_iterations, jacobian
        )
        iterations += int(steps)
        new_sigma, estimated = _noise_std(ms, errors)
        change = np.max(np.abs(new_sigma / sigma - 1.0))
        sigma = np.where(estimated, new_sigma, sigma)
        if change < noise_tol:
            break
    messages = failed_segments(errors, ms, row_logs, labels)
    for message in messages:
        warnings.warn(f"identify: {message}.", IdentificationWarning, stacklevel=3)
    theta = np.asarray(ms.theta_start + ms.scale * x, float)[: setup.theta_start.shape[0]]
    return theta, sigma, iterations, messages
