"""One way to warn about a deprecated name, attributed to the caller's line."""

import os
import sys
import warnings

import equinox

_INTERNAL = tuple(os.path.dirname(m.__file__) + os.sep for m in (sys.modules[__package__], equinox))


def deprecated(message: str) -> None:
    """A ``DeprecationWarning`` with ``message``, attributed to the first frame outside
    jaxaero and equinox (so that Python's default filter shows it in a user's script)."""
    level, frame = 1, sys._getframe(1)
    while frame is not None and frame.f_code.co_filename.startswith(_INTERNAL):
        level, frame = level + 1, frame.f_back
    warnings.warn(message, DeprecationWarning, stacklevel=level + 1)
