"""Discrete 1−cos gusts: in time, and travelling along a direction in space."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._checks import concrete, require_positive, require_shape
from .._custom_types import Scalar, Vec3, VecLike
from .._frames import dot3, norm3
from ._base import AbstractWindField


def _one_minus_cos(phase: Scalar) -> Scalar:
    r"""$\tfrac12(1 - \cos 2\pi\,\tau)$ with $\tau$ = ``phase`` clipped to [0, 1].

    Zero with zero slope at both ends, so the clipped profile is C¹.
    """
    tau = jnp.clip(phase, 0.0, 1.0)
    return 0.5 * (1.0 - jnp.cos(2.0 * jnp.pi * tau))


class DiscreteGust(AbstractWindField):
    r"""A uniform 1−cos gust in time (MIL-F-8785C discrete gust shape).

    $$V_{W,N}(t) = \frac{A}{2}\left(1 - \cos\frac{2\pi\,(t - t_0)}{T}\right)
    \quad\text{for } t_0 \le t \le t_0 + T,\qquad 0 \text{ otherwise},$$

    the same everywhere in space. It peaks at $A$ at $t_0 + T/2$; value and
    slope are zero at both ends, so it is C¹ in time.

    **Arguments:**

    - ``amplitude``: peak gust $A$, NED components, m/s, shape (3,).
    - ``start_time``: $t_0$, s.
    - ``duration``: $T$ > 0, s.
    """

    amplitude: VecLike = eqx.field(converter=jnp.asarray)
    start_time: Scalar = eqx.field(converter=jnp.asarray)
    duration: Scalar = eqx.field(converter=jnp.asarray)

    def __check_init__(self):
        require_shape(self.amplitude, (3,), "DiscreteGust(amplitude=...)")
        require_shape(self.start_time, (), "DiscreteGust(start_time=...)")
        require_shape(self.duration, (), "DiscreteGust(duration=...)")
        require_positive(self.duration, "DiscreteGust(duration=...) (s)")

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        shape = _one_minus_cos((t - self.start_time) / self.duration)
        return self.amplitude * shape + jnp.zeros_like(position_n)


class TravellingGust(AbstractWindField):
    r"""A 1−cos gust profile in space, optionally travelling along its direction.

    $$s = \hat d\cdot r_N - s_0 - c\,t,\qquad
    V_{W,N} = \frac{A}{2}\left(1 - \cos\frac{2\pi s}{\ell}\right)
    \quad\text{for } 0 \le s \le \ell,\qquad 0 \text{ otherwise},$$

    with $\hat d$ the unit ``direction`` (normalised here). The gust is a slab
    of thickness $\ell$ normal to $\hat d$, occupying
    $s_0 + c\,t \le \hat d\cdot r_N \le s_0 + c\,t + \ell$; it moves along
    $+\hat d$ at speed $c$. With $c = 0$ it is a stationary ("frozen") gust
    that a flyer meets in time as it crosses it. C¹ in position and time.

    **Arguments:**

    - ``amplitude``: peak gust $A$, NED components, m/s, shape (3,).
    - ``direction``: $\hat d$, NED, shape (3,), any non-zero length (normalised).
    - ``length``: gust length $\ell$ > 0 (the whole 1−cos), m.
    - ``speed``: $c$, m/s along $+\hat d$ (default 0: stationary).
    - ``start``: $s_0$, m: where the gust's leading edge ($s = 0$) is along
      $\hat d$ at $t = 0$ (default 0).
    """

    amplitude: VecLike = eqx.field(converter=jnp.asarray)
    direction: VecLike = eqx.field(converter=jnp.asarray)
    length: Scalar = eqx.field(converter=jnp.asarray)
    speed: Scalar = eqx.field(converter=jnp.asarray, default=0.0)
    start: Scalar = eqx.field(converter=jnp.asarray, default=0.0)

    def __check_init__(self):
        require_shape(self.amplitude, (3,), "TravellingGust(amplitude=...)")
        require_shape(self.direction, (3,), "TravellingGust(direction=...)")
        for name in ("length", "speed", "start"):
            require_shape(getattr(self, name), (), f"TravellingGust({name}=...)")
        require_positive(self.length, "TravellingGust(length=...) (m)")
        direction = concrete(self.direction)
        if direction is not None and not np.all(np.linalg.norm(direction, axis=-1) > 0):
            raise ValueError("TravellingGust(direction=...) must be a non-zero 3-vector.")

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        unit = self.direction / norm3(self.direction)
        s = dot3(unit, position_n) - self.start - self.speed * t
        return self.amplitude * _one_minus_cos(s / self.length)
