"""Flight-log input: `FlightLog` and its readers (CSV, Parquet, JSBSim CSV, PX4 ULog)."""

from ._flight_log import INPUTS as INPUTS
from ._flight_log import MEASUREMENTS as MEASUREMENTS
from ._flight_log import SIGNALS as SIGNALS
from ._flight_log import EulerAngles as EulerAngles
from ._flight_log import FlightLog as FlightLog
from ._ulog import read_ulog as read_ulog
from ._units import si_factor as si_factor
