"""Wind fields: steady, spatially varying and time-varying, with AD derivatives."""

from ._base import AbstractWindField as AbstractWindField
from ._base import Calm as Calm
from ._base import Constant as Constant
from ._base import Function as Function
from ._base import Sum as Sum
from ._base import half_curl as half_curl
from ._base import stack as stack
from ._downburst import Downburst as Downburst
from ._gridded import Gridded as Gridded
from ._gust import DiscreteGust as DiscreteGust
from ._gust import TravellingGust as TravellingGust
from ._kinematics import WindKinematics as WindKinematics
from ._kinematics import kinematics as kinematics
from ._shear import LinearShear as LinearShear
from ._shear import LogShear as LogShear
from ._turbulence import FourierModes as FourierModes
from ._turbulence import FrozenTurbulence as FrozenTurbulence
from ._turbulence import energy_spectrum as energy_spectrum
from ._turbulence import mil_spec_turbulence as mil_spec_turbulence
