"""jaxaero: differentiable, batchable aircraft flight simulation through realistic wind.

The public API, re-exported flat; see the README for an example.
"""

from . import aircraft as aircraft
from . import atmosphere as atmosphere
from . import controls as controls
from . import daveml as daveml
from . import jsbsim as jsbsim
from . import plotting as plotting
from . import sampling as sampling
from . import solvers as solvers
from . import wind as wind
from ._identify import IdentificationResult as IdentificationResult
from ._identify import IdentificationWarning as IdentificationWarning
from ._identify import identify as identify
from ._simulate import Trajectory as Trajectory
from ._simulate import simulate as simulate
from ._sweep import OUTCOMES as OUTCOMES
from ._sweep import SweepInterrupted as SweepInterrupted
from ._sweep import SweepResult as SweepResult
from ._sweep import gate_miss as gate_miss
from ._sweep import sweep as sweep
from ._trim import TrimResult as TrimResult
from ._trim import trim as trim
from .atmosphere import US76 as US76
from .atmosphere import AbstractAtmosphere as AbstractAtmosphere
from .atmosphere import AtmosphereState as AtmosphereState
from .atmosphere import ConstantAtmosphere as ConstantAtmosphere
from .atmosphere import StevensLewisAtmosphere as StevensLewisAtmosphere
from .earth import WGS84 as WGS84
from .earth import FlatEarth as FlatEarth
from .earth import spherical_earth as spherical_earth
from .io import FlightLog as FlightLog
from .models import AbstractModel as AbstractModel
from .models import Outputs as Outputs
from .models import PointMassAngles as PointMassAngles
from .models import PointMassAnglesState as PointMassAnglesState
from .models import PointMassInputs as PointMassInputs
from .models import PointMassQuaternion as PointMassQuaternion
from .models import PointMassState as PointMassState
from .models import PointMassSubstitute as PointMassSubstitute
from .models import SixDofInputs as SixDofInputs
from .models import SixDofReference as SixDofReference
from .models import SixDofReferenceState as SixDofReferenceState
from .models import SixDofSequential as SixDofSequential
from .models import SixDofState as SixDofState
from .solvers import UnrolledTsit5 as UnrolledTsit5

__version__ = "0.1.0"
