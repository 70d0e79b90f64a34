"""ODE solvers tuned for many small flights in one ``vmap``.

``UnrolledTsit5`` is ``diffrax.Tsit5`` (same tableau, error estimate, order and
dense interpolation, so diffrax's step-size controllers, ``SaveAt``, events and
adjoints work unchanged) with its stages written out one after another instead
of diffrax's generic stage loop.

Why: diffrax runs the stages of every Runge–Kutta method in one ``while`` loop
over a buffer of all stage derivatives (so that one tableau-driven
implementation serves explicit, implicit, FSAL and SSAL methods, and the vector
field is traced once). For a flight model (8 to 15 states) batched over
thousands of wind fields, that loop's per-stage work (the contraction of the
whole stage buffer with a row of the tableau, its update and the layout copies
XLA inserts around it) costs about as much as a vector-field evaluation. Written
out, each stage is a few fused multiply-adds that XLA fuses into the vector
field's first operations. The price is compile time: the vector field is
compiled once per stage (seven copies instead of one), roughly doubling the
compile time of a point-mass ``simulate``.
"""

import diffrax
import equinox.internal as eqxi
import jax
import jax.numpy as jnp
from jax import lax


def _combine(y0, coefficients, ks):
    """``y0 + sum_j coefficients[j] * ks[j]`` over pytrees (``y0=None``: the sum alone),
    skipping zero coefficients."""
    terms = [(float(c), k) for c, k in zip(coefficients, ks, strict=True) if c != 0]

    def leaf(y, *k):
        out = None if y is None else y
        for (c, _), kj in zip(terms, k, strict=True):
            out = c * kj if out is None else out + c * kj
        return out

    if y0 is None:
        return jax.tree.map(lambda *k: leaf(None, *k), *(k for _, k in terms))
    return jax.tree.map(leaf, y0, *(k for _, k in terms))


class UnrolledTsit5(diffrax.Tsit5):
    """Tsitouras' 5(4) method (``diffrax.Tsit5``) with its stages unrolled.

    The same method as ``diffrax.Tsit5``, and a drop-in replacement for it
    (``jaxaero.simulate(..., solver=UnrolledTsit5())``): 7 stages, first same as
    last, 4th-order embedded error estimate, 5th-order dense output. Only the
    way the step is written differs: stage by stage instead of diffrax's
    general stage loop, which under ``jax.vmap`` over large batches of small
    flights runs markedly faster (about 1.3× for a 60 s point-mass flight over
    4 000 wind fields on a 2-core CPU; ``benchmarks/bench_point_mass.py``),
    while compiling the vector field once per stage (compile time roughly
    doubles). Steps and results agree with ``diffrax.Tsit5`` to rounding (the
    sums are evaluated in a different order).

    Use it for batched sweeps; for a single flight, or where compile time
    dominates, ``diffrax.Tsit5()`` (``simulate``'s default) is as good.

    Only a single ODE-type term (``diffrax.ODETerm``, as ``simulate`` builds) is
    supported; the term's vector field must not depend on the control.
    """

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        tableau = self.tableau
        first_step, f0 = solver_state
        dt = terms.contr(t0, t1)
        # The first stage is the last stage of the previous step (FSAL), except on the
        # first step and after a jump. ``unvmap_any`` keeps the test unbatched under vmap,
        # so that the re-evaluation is a real branch, as in diffrax's own loop.
        refresh = eqxi.unvmap_any(first_step | made_jump)
        f0 = lax.cond(refresh, lambda: terms.vf(t0, y0, args), lambda: f0)
        ks = [terms.prod(f0, dt)]
        fi = yi = None
        for a_row, c in zip(tableau.a_lower, tableau.c, strict=True):
            yi = _combine(y0, a_row, ks)
            ti = t1 if c == 1 else t0 + float(c) * dt
            fi = terms.vf(ti, yi, args)
            ks.append(terms.prod(fi, dt))
        # Tsit5's last stage is evaluated at y1 itself (its last tableau row is b_sol).
        y1 = yi
        y_error = _combine(None, tableau.b_error, ks)
        k = jax.tree.map(lambda *x: jnp.stack(x), *ks)
        dense_info = dict(y0=y0, y1=y1, k=k)
        return y1, y_error, dense_info, (False, fi), diffrax.RESULTS.successful


def _check_tableau():
    """Import-time guard: the unrolled step relies on Tsit5's SSAL structure."""
    tableau = diffrax.Tsit5.tableau
    last = tableau.a_lower[-1]
    ok = (
        len(tableau.a_lower) == 6
        and float(tableau.c[-1]) == 1.0
        and all(float(a) == float(b) for a, b in zip(last, tableau.b_sol[:-1], strict=True))
        and float(tableau.b_sol[-1]) == 0.0
    )
    if not ok:  # pragma: no cover - only if diffrax changes Tsit5's tableau
        raise ImportError(
            "jaxaero.solvers.UnrolledTsit5 expects diffrax.Tsit5's tableau (7 stages, last "
            "row equal to the solution weights); this diffrax version differs."
        )


_check_tableau()
