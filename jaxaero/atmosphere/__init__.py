"""Atmosphere models: the interface, U.S. Standard Atmosphere 1976 and others (DESIGN.md §6)."""

from ._atmosphere import G0 as G0
from ._atmosphere import GAMMA as GAMMA
from ._atmosphere import M0 as M0
from ._atmosphere import P_SEA_LEVEL as P_SEA_LEVEL
from ._atmosphere import R0_GEOPOTENTIAL as R0_GEOPOTENTIAL
from ._atmosphere import R_AIR as R_AIR
from ._atmosphere import R_STAR as R_STAR
from ._atmosphere import RHO_SEA_LEVEL as RHO_SEA_LEVEL
from ._atmosphere import T_SEA_LEVEL as T_SEA_LEVEL
from ._atmosphere import US76 as US76
from ._atmosphere import AbstractAtmosphere as AbstractAtmosphere
from ._atmosphere import AtmosphereState as AtmosphereState
from ._atmosphere import ConstantAtmosphere as ConstantAtmosphere
from ._atmosphere import StevensLewisAtmosphere as StevensLewisAtmosphere
from ._atmosphere import geopotential_altitude as geopotential_altitude
