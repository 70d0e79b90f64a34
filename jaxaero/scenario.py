"""Deprecated location: the sweep TOML now lives in ``jaxaero._config._scenario``.

Kept so that ``jaxaero.cli`` and existing callers work while they move; it
re-exports what they use.
"""

from ._config._scenario import DEFAULT_TOML as DEFAULT_TOML
from ._config._scenario import Scenario as Scenario
from ._config._scenario import build as build
from ._config._scenario import default_toml as default_toml
from ._config._scenario import load as load
from ._config._scenario import mean_parameters as mean_parameters
