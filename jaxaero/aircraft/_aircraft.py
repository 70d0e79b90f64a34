"""The aircraft description shared by the point-mass and 6-DoF models."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._checks import check_positive, concrete
from .._custom_types import Array
from ._aero import AbstractAero, DragOnly
from ._propulsion import AbstractPropulsion


def _optional_array(x):
    return None if x is None else jnp.asarray(x)


class Aircraft(eqx.Module):
    """Mass, geometry, aerodynamics and propulsion of an aircraft (SI units).

    Every physical number is a pytree leaf, so an aircraft can be vmapped
    over (a batch of aircraft) and differentiated (``jax.grad`` with respect
    to its coefficients). The numbers are checked here and again at the start of each
    flight (``check``, called by ``jaxaero.simulate``), so that a value set with
    ``eqx.tree_at`` or mapped with ``vmap`` is checked too.

    **Arguments:**

    - ``mass``: kg, > 0.
    - ``reference_area``: wing reference area ``S``, m², > 0.
    - ``aero``: an aerodynamic model (``LinearAero``, ``DragOnly``, …).
    - ``propulsion``: a propulsion model, or ``None`` for a glider.
    - ``inertia``: 3×3 inertia tensor about the centre of gravity in body
      axes, kg m², shape (3, 3) (6-DoF models only; finite, symmetric positive definite;
      principal moments alone: ``jnp.diag(moments)``).
    - ``span``, ``chord``: reference span ``b`` and mean aerodynamic chord
      ``c̄``, m (used to non-dimensionalise rates in 6-DoF models).
    - ``cg``: position of the centre of gravity relative to the aerodynamic
      moment reference point, body axes (x forward), m, default 0; moments are
      transferred to the c.g. as ``M_cg = M_ref − cg × F_aero`` (thrust is
      taken to act through the c.g.).
    - ``deflection_limits``: ``(elevator, aileron, rudder)`` maximum
      deflections, rad; 6-DoF models **saturate** commands to ``±limit`` (and
      throttle to [0, 1]); ``None``: no deflection limit.
    """

    mass: Array = eqx.field(converter=jnp.asarray)
    reference_area: Array = eqx.field(converter=jnp.asarray)
    aero: AbstractAero
    propulsion: AbstractPropulsion | None = None
    inertia: Array | None = eqx.field(converter=_optional_array, default=None)
    span: Array | None = eqx.field(converter=_optional_array, default=None)
    chord: Array | None = eqx.field(converter=_optional_array, default=None)
    deflection_limits: Array | None = eqx.field(converter=_optional_array, default=None)
    cg: Array = eqx.field(converter=jnp.asarray, default=(0.0, 0.0, 0.0))

    def __check_init__(self):
        if not isinstance(self.aero, AbstractAero):
            raise ValueError(
                "Aircraft(aero=...) must be an aerodynamic model such as "
                f"jaxaero.aircraft.LinearAero(...); got {type(self.aero).__name__}."
            )
        if self.propulsion is not None and not isinstance(self.propulsion, AbstractPropulsion):
            raise ValueError(
                "Aircraft(propulsion=...) must be a propulsion model such as "
                "jaxaero.aircraft.ScaledThrust(max_thrust=...) or None for a glider; got "
                f"{type(self.propulsion).__name__}."
            )
        if jnp.shape(self.cg) != (3,):
            raise ValueError(
                f"Aircraft: cg must be a body-axis 3-vector (m); got {jnp.shape(self.cg)}."
            )
        if self.inertia is not None and jnp.shape(self.inertia)[-2:] != (3, 3):
            raise ValueError(
                "Aircraft: inertia must be a 3×3 tensor (kg m², shape (3, 3)); got shape "
                f"{jnp.shape(self.inertia)}: for principal moments pass jnp.diag(moments)."
            )
        self._check_values()

    def _check_values(self) -> None:
        """Trace-time checks of the physical numbers that are concrete (one-line ValueError)."""
        check_positive("mass", self.mass, "Aircraft", "kg")
        check_positive("reference_area", self.reference_area, "Aircraft", "m²")
        for name in ("span", "chord"):
            if getattr(self, name) is not None:
                check_positive(name, getattr(self, name), "Aircraft", "m")
        inertia = None if self.inertia is None else concrete(self.inertia)
        if inertia is not None and inertia.ndim == 2:
            if not np.all(np.isfinite(inertia)):
                raise ValueError(
                    "Aircraft: inertia (kg m²) holds NaN or inf; give a finite symmetric 3×3 "
                    "tensor."
                )
            if not np.allclose(inertia, inertia.T, rtol=1e-10, atol=0.0):
                raise ValueError("Aircraft: inertia must be symmetric (I_xz = I_zx, …).")
            if np.any(np.linalg.eigvalsh(inertia) <= 0):
                raise ValueError(
                    "Aircraft: inertia must be positive definite (all principal moments > 0)."
                )

    def check(self) -> "Aircraft":
        """The aircraft, its physical numbers checked at the start of a flight.

        Concrete values are checked now (a one-line ``ValueError``, as in ``__init__``:
        this catches a value set with ``eqx.tree_at``, which skips ``__init__``); traced
        ones (under ``jit`` or ``vmap``) are returned through ``eqx.error_if``, which
        raises at run time, for the whole batch under ``vmap``: mass, reference area,
        span and chord finite and positive, the inertia finite, symmetric and positive
        definite. ``jaxaero.simulate`` calls this.
        """
        self._check_values()

        def traced(x):
            return x is not None and concrete(x) is None

        def positive(x, name, unit):
            return eqx.error_if(
                x,
                ~jnp.all(jnp.isfinite(x) & (x > 0)),
                f"Aircraft: {name} ({unit}) must be finite and positive (a value set with "
                "eqx.tree_at or mapped with vmap is not checked by Aircraft(...)).",
            )

        names = [
            (n, u)
            for n, u in (("mass", "kg"), ("reference_area", "m²"), ("span", "m"), ("chord", "m"))
            if traced(getattr(self, n))
        ]
        values = [positive(getattr(self, n), n, u) for n, u in names]
        if traced(self.inertia) and jnp.ndim(self.inertia) == 2:
            i = self.inertia
            scale = jnp.max(jnp.abs(i))
            minors = (i[0, 0], i[0, 0] * i[1, 1] - i[0, 1] * i[1, 0], jnp.linalg.det(i))
            bad = (
                ~jnp.all(jnp.isfinite(i))
                | jnp.any(jnp.abs(i - i.T) > 1e-10 * scale)
                | ~jnp.all(jnp.stack(minors) > 0)
            )
            names.append(("inertia", ""))
            values.append(
                eqx.error_if(
                    i,
                    bad,
                    "Aircraft: inertia (kg m²) must be finite, symmetric and positive definite "
                    "(a value set with eqx.tree_at or mapped with vmap is not checked by "
                    "Aircraft(...)).",
                )
            )
        if not names:
            return self
        return eqx.tree_at(lambda a: tuple(getattr(a, n) for n, _ in names), self, tuple(values))

    def thrust(self, throttle, airspeed, density, **kwargs) -> Array:
        """Thrust along body x, N (zero for a glider); keywords as ``AbstractPropulsion.thrust``."""
        if self.propulsion is None:
            return jnp.zeros_like(jnp.asarray(airspeed))
        return self.propulsion.thrust(throttle, airspeed, density, **kwargs)


def Sphere(mass, reference_area, drag_coefficient, inertia=None) -> Aircraft:
    """A drag-only sphere (NESC check cases): ``C_D`` constant, no lift, side force or thrust.

    **Arguments:** ``mass`` (kg), ``reference_area`` (m²), ``drag_coefficient``
    (–), optionally ``inertia`` (3×3, kg m², for 6-DoF models).
    """
    return Aircraft(
        mass=mass,
        reference_area=reference_area,
        aero=DragOnly(drag_coefficient=drag_coefficient),
        propulsion=None,
        inertia=inertia,
    )
