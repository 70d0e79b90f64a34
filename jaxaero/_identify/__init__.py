from ._cli import add_fit_parser as add_fit_parser
from ._cli import fit_command as fit_command
from ._data import IdentificationWarning as IdentificationWarning
from ._identify import identify as identify
from ._result import IdentificationResult as IdentificationResult
