"""JSBSim aircraft files as jaxaero flight models (in flight; issue 15).

``load`` reads a JSBSim aircraft (``<fdm_config>``: metrics, mass balance, aerodynamics,
flight-control components) and returns a `JSBSimModel` that ``jaxaero.simulate``
integrates, ``vmap`` batches and ``grad`` differentiates with respect to any number of
the file (table values, gains, masses). Inputs are JSBSim's pilot-command properties.
FCS components: the static ones and, in continuous time with their states in the model's
state (``state.engine["fcs"]``), filters, integrators, PIDs (``kd`` on ``<pvdot>`` or on a
filtered derivative of the input), actuators and kinematic transitions
(`SUPPORTED_COMPONENTS`; see `DynamicComponent`).
Propulsion: turbine engines with direct thrusters, their spools as continuous states, and
piston engines with fixed-pitch, variable-pitch and constant-speed propellers, their
propeller RPM, manifold pressure and a governor's blade angle as continuous states
(``state.engine["engines"]``; `SUPPORTED_ENGINES`, `SUPPORTED_THRUSTERS`). Not yet: other
engines, feathering, superchargers, nozzles and rotors, sensors and the other components
of `UNSUPPORTED_COMPONENTS`, ground reactions. Everything not supported is refused with
the file, the element and its line.

Example::

    import jaxaero as ja

    model = ja.jsbsim.load("tests/jsbsim_linear/aircraft/linear/linear.xml")
    y0 = model.initial_state_from_jsbsim(
        {"ic/h-sl-ft": 3300.0, "ic/vt-fps": 160.0, "ic/alpha-deg": 2.0, "ic/theta-deg": 0.0}
    )
    traj = ja.simulate(
        model, y0, t1=5.0,
        controls=ja.controls.ConstantInputs({"fcs/elevator-pos-rad": -0.02}),
    )

``aerodynamics`` gives the aerodynamics alone as a function of JSBSim properties (to check
the function graph along a JSBSim flight).
"""

from ._aerodynamics import Aerodynamics as Aerodynamics
from ._aerodynamics import aerodynamics as aerodynamics
from ._aerodynamics import mass_properties_of as mass_properties
from ._fcs import SUPPORTED_COMPONENTS as SUPPORTED_COMPONENTS
from ._fcs import TRACKING_GAIN as TRACKING_GAIN
from ._fcs import UNSUPPORTED_COMPONENTS as UNSUPPORTED_COMPONENTS
from ._fcs import DynamicComponent as DynamicComponent
from ._functions import SUPPORTED_OPERATORS as SUPPORTED_OPERATORS
from ._functions import UNSUPPORTED_OPERATORS as UNSUPPORTED_OPERATORS
from ._initial import read_reset as read_reset
from ._load import load as load
from ._model import PILOT_COMMANDS as PILOT_COMMANDS
from ._model import STATE_PROPERTIES as STATE_PROPERTIES
from ._model import JSBSimInputs as JSBSimInputs
from ._model import JSBSimModel as JSBSimModel
from ._propulsion import SUPPORTED_ENGINES as SUPPORTED_ENGINES
from ._propulsion import SUPPORTED_THRUSTERS as SUPPORTED_THRUSTERS
from ._propulsion import UNSUPPORTED_ENGINES as UNSUPPORTED_ENGINES
from ._propulsion import UNSUPPORTED_THRUSTERS as UNSUPPORTED_THRUSTERS
from ._propulsion import Turbine as Turbine
