"""Flight-log input: `FlightLog` and its readers (CSV, Parquet, JSBSim CSV, PX4 ULog,
ArduPilot DataFlash)."""

from ._flight_log import EulerAngles as EulerAngles
from ._flight_log import FlightLog as FlightLog
from ._flight_log import read_dataflash as read_dataflash
from ._flight_log import read_ulog as read_ulog
from ._signals import INPUTS as INPUTS
from ._signals import MEASUREMENTS as MEASUREMENTS
from ._signals import SIGNALS as SIGNALS
from ._ulog import FlightLogWarning as FlightLogWarning
from ._units import si_factor as si_factor
