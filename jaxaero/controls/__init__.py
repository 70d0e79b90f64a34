"""Inputs as functions of time and state: schedules, manoeuvres and closed loops.

Controls are ``controls(t, state) -> inputs`` (``PointMassInputs`` for the point-mass
models, ``SixDofInputs`` for the 6-DoF ones). ``AbstractControls`` is the interface: a
callable module that also says at which times its inputs' slope may jump
(``breakpoints``), so that ``jaxaero.simulate`` ends its adaptive steps on them.
``Schedule`` interpolates inputs linearly between breakpoints; ``ConstantInputs`` holds
them fixed; ``Autopilot`` and ``StabilityAugmentation`` are closed loops around a
schedule; ``from_daveml`` evaluates a DAVE-ML (S-119) control law such as NASA's
``F16_control.dml`` on the flight state. Any plain callable ``(t, state) -> inputs`` is
accepted by ``simulate`` too (without breakpoints).
"""

from .._deprecation import deprecated as _deprecated
from ._base import AbstractControls as AbstractControls
from ._base import ConstantInputs as ConstantInputs
from ._base import Schedule as Schedule
from ._closed_loop import Autopilot as Autopilot
from ._closed_loop import StabilityAugmentation as StabilityAugmentation
from ._daveml import from_daveml as from_daveml
from ._manoeuvres import half_cuban_eight as half_cuban_eight
from ._manoeuvres import loop as loop
from ._manoeuvres import vertical_climb_with_roll as vertical_climb_with_roll


def __getattr__(name: str):
    if name == "Constant":
        _deprecated(
            "jaxaero.controls.Constant is now jaxaero.controls.ConstantInputs (wind.Constant is "
            "the steady wind); the old name goes in the next release."
        )
        return ConstantInputs
    raise AttributeError(f"module 'jaxaero.controls' has no attribute {name!r}")
