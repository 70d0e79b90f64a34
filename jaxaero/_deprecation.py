"""Warnings attributed to the caller's line: deprecated names, suspicious input."""

import os
import sys
import warnings

import equinox

_INTERNAL = tuple(os.path.dirname(m.__file__) + os.sep for m in (sys.modules[__package__], equinox))


def deprecated(message: str) -> None:
    """A ``DeprecationWarning`` with ``message``, attributed to the first frame outside
    jaxaero and equinox (so that Python's default filter shows it in a user's script)."""
    warn(message, DeprecationWarning)


def warn(message: str, category: type[Warning] = UserWarning) -> None:
    """``warnings.warn`` attributed to the first frame outside jaxaero and equinox."""
    level, frame = 1, sys._getframe(1)
    while frame is not None and frame.f_code.co_filename.startswith(_INTERNAL):
        level, frame = level + 1, frame.f_back
    warnings.warn(message, category, stacklevel=level + 1)
