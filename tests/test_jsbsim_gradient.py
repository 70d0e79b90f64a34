"""Derivatives with respect to JSBSim table values (issue 15): a table lookup is linear in
its data, with the interpolation weights as derivatives (against ``np.interp`` of unit
vectors, an independent interpolator), and the gradient of the c172x's aerodynamic force
and moment with respect to all its table values agrees with a central difference along a
random direction. (A whole flight's gradient, against a directional finite difference, is
``benchmarks/bench_jsbsim_c172x.py``'s; it takes minutes to compile.)"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero.jsbsim._functions import Table


@pytest.fixture(scope="module")
def aero():
    return ja.jsbsim.aerodynamics("c172x")


def _tables(tree):
    is_table = lambda x: isinstance(x, Table)
    return [x for x in jax.tree.leaves(tree, is_leaf=is_table) if is_table(x)]


def _keys(grid, rng, n=40):
    """Keys inside, at and beyond the breakpoints (the ends clamp)."""
    g = np.asarray(grid)
    span = max(g[-1] - g[0], 1.0)
    k = rng.uniform(g[0] - 0.2 * span, g[-1] + 0.2 * span, n)
    k[: min(n // 4, g.size)] = g[: min(n // 4, g.size)]
    return k


def _weights(grid, key):
    """Interpolation weights of ``key`` on ``grid``: ``np.interp`` of each unit vector."""
    g = np.asarray(grid)
    return np.array([np.interp(key, g, e) for e in np.eye(g.size)])


def test_table_derivatives_are_interpolation_weights(aero):
    """d lookup / d data: the 1-D weights of the row key (1-D tables), their outer product
    with the column key's (2-D), for the c172x's 1-D and 2-D tables at keys inside, at and
    beyond the breakpoints; and the value is data · weights. Tolerance 1e-14: the same
    products in float64."""
    rng = np.random.default_rng(0)
    tables = [t for t in _tables(aero) if t.layers is None]
    assert len(tables) > 10
    for t in tables:
        rows = _keys(t.rows, rng)
        cols = _keys(t.columns, rng) if t.columns is not None else None

        def lookup(data, r, c, t=t):
            table = eqx.tree_at(lambda x: x.data, t, data)
            return table.lookup([r] if c is None else [r, c])

        jac = jax.jit(
            jax.vmap(jax.grad(lookup), in_axes=(None, 0, 0 if cols is not None else None))
        )
        val = jax.jit(jax.vmap(lookup, in_axes=(None, 0, 0 if cols is not None else None)))
        got = np.asarray(
            jac(t.data, jnp.asarray(rows), None if cols is None else jnp.asarray(cols))
        )
        value = np.asarray(
            val(t.data, jnp.asarray(rows), None if cols is None else jnp.asarray(cols))
        )
        for k in range(rows.size):
            w = _weights(t.rows, rows[k])
            if cols is not None:
                w = np.outer(w, _weights(t.columns, cols[k]))
            np.testing.assert_allclose(got[k], w, rtol=0, atol=1e-14)
            np.testing.assert_allclose(
                value[k], np.sum(w * np.asarray(t.data)), rtol=1e-14, atol=1e-14
            )


@pytest.mark.parametrize("shape", [(1, 5), (6, 1), (1, 1), (6, 5)])
@pytest.mark.parametrize("layers", [None, (0.0,), (-1.0, 0.5, 2.0)])
def test_lookup_of_any_shape_is_the_separable_interpolation(shape, layers):
    """Synthetic 2-D and 3-D tables, with one row, one column, one layer (the branches of
    ``Table.lookup``): the value at keys inside, at and beyond the breakpoints, elementwise
    over arrays of keys and under ``vmap``, is ``Σ w_l w_r w_c data`` with ``np.interp``'s
    weights of each key (an independent interpolator). Tolerance 1e-14: sums of a few
    float64 products."""
    rng = np.random.default_rng(1)
    rows = np.sort(rng.uniform(-1.0, 1.0, shape[0]))
    cols = np.sort(rng.uniform(0.0, 5.0, shape[1]))
    planes = 1 if layers is None else len(layers)
    data = rng.normal(size=(planes, *shape))
    table = lambda d: Table((None, None), jnp.asarray(rows), jnp.asarray(cols), jnp.asarray(d))
    if layers is None:
        t = table(data[0])
    else:
        t = Table((None,) * 3, None, None, tuple(table(d) for d in data), jnp.asarray(layers))
    keys = [_keys(rows, rng), _keys(cols, rng), _keys(layers or (0.0,), rng)]
    want = np.array(
        [
            np.einsum(
                "l,r,c,lrc->",
                _weights(layers or (0.0,), lk),
                _weights(rows, rk),
                _weights(cols, ck),
                data,
            )
            for rk, ck, lk in zip(*keys, strict=True)
        ]
    )
    used = keys[:2] if layers is None else keys
    np.testing.assert_allclose(t.lookup([jnp.asarray(k) for k in used]), want, atol=1e-14)
    per_key = jax.vmap(lambda *k: t.lookup(list(k)))(*(jnp.asarray(k) for k in used))
    np.testing.assert_allclose(per_key, want, atol=1e-14)


def test_aero_gradient_over_every_table_value(aero):
    """The gradient of a scalar of the c172x's force and moment (lbf, lbf ft) at a flight
    condition with respect to all its table values (every ``data`` array), along a random
    direction, against a central difference. The aerodynamics are polynomials of low
    degree in the data (products of tables), so the difference is exact to its O(ε²) term
    and rounding: tolerance 1e-7 relative at ε = 1e-4 of each value."""
    alpha, beta, vt = 0.07, 0.02, 170.0
    props = {name: jnp.zeros(()) for name in aero.reads}
    props.update(aero.metrics)
    props.update(
        {
            "aero/alpha-rad": alpha,
            "aero/alpha-deg": np.degrees(alpha),
            "aero/alphadot-rad_sec": 0.01,
            "aero/beta-rad": beta,
            "aero/beta-deg": np.degrees(beta),
            "aero/mag-beta-rad": beta,
            "aero/qbar-area": 30.0 * 174.0,
            "aero/bi2vel": 0.1,
            "aero/ci2vel": 0.015,
            "aero/h_b-mac-ft": 5.0,
            "fcs/elevator-pos-rad": -0.05,
            "fcs/mag-elevator-pos-rad": 0.05,
            "fcs/effective-aileron-pos": 0.02,
            "fcs/rudder-pos-rad": 0.01,
            "fcs/flap-pos-deg": 10.0,
            "velocities/p-aero-rad_sec": 0.05,
            "velocities/q-aero-rad_sec": 0.03,
            "velocities/r-aero-rad_sec": -0.02,
            "velocities/u-aero-fps": vt * np.cos(alpha) * np.cos(beta),
            "velocities/w-aero-fps": vt * np.sin(alpha) * np.cos(beta),
        }
    )
    props = {k: jnp.asarray(v, float) for k, v in props.items() if k in aero.reads}
    assert set(props) == set(aero.reads)
    is_data = lambda path, x: bool(
        getattr(path[-1], "name", None) == "data" and eqx.is_inexact_array(x) and x.ndim >= 1
    )
    params, static = eqx.partition(aero, jax.tree_util.tree_map_with_path(is_data, aero))
    flat, unravel = jax.flatten_util.ravel_pytree(params)
    assert flat.size > 1000
    weights = np.random.default_rng(1).normal(size=6)

    def loss(x):
        force, moment = eqx.combine(unravel(x), static)(props)
        return jnp.concatenate([force, moment / 5.0]) @ weights

    g = jax.jit(jax.grad(loss))(flat)
    assert np.count_nonzero(np.asarray(g)) > 10  # a few values of each table read
    d = jax.random.normal(jax.random.key(2), flat.shape) * jnp.maximum(jnp.abs(flat), 1e-3)
    eps = 1e-4
    f = jax.jit(lambda e: loss(flat + e * d))
    fd = (float(f(eps)) - float(f(-eps))) / (2 * eps)
    ad = float(g @ d)
    assert abs(fd) > 1.0
    assert abs(ad - fd) <= 1e-7 * abs(fd), (ad, fd)
