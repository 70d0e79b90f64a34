"""Flat Earth and the rotating WGS-84 ellipsoid (DESIGN.md §6)."""

from ._earth import STANDARD_GRAVITY as STANDARD_GRAVITY
from ._earth import WGS84 as WGS84
from ._earth import WGS84_FLATTENING as WGS84_FLATTENING
from ._earth import WGS84_GM as WGS84_GM
from ._earth import WGS84_J2 as WGS84_J2
from ._earth import WGS84_ROTATION_RATE as WGS84_ROTATION_RATE
from ._earth import WGS84_SEMI_MAJOR_AXIS as WGS84_SEMI_MAJOR_AXIS
from ._earth import AbstractEarth as AbstractEarth
from ._earth import FlatEarth as FlatEarth
from ._earth import dcm_e_o as dcm_e_o
from ._earth import spherical_earth as spherical_earth
