"""The one base class of every error tescharge raises on purpose.

``TeschargeError`` marks an error the package means: a bad input, file, setting or argument, named
with what is wrong. A caller catches them all with ``except tescharge.TeschargeError``; the command
line prints one line and exits with status 2. Anything else that escapes is a bug, and the command
line says so. The module imports nothing, so every layer (the emulator included) can use it.
"""
from __future__ import annotations


class TeschargeError(Exception):
    """An error tescharge raises on purpose (bad input, file, setting, argument or state)."""


class InputError(TeschargeError, ValueError):
    """A bad value, frame, date, option or argument; the message names it and what was expected."""


class InputTypeError(TeschargeError, TypeError):
    """An argument of the wrong kind; the message names it and the kind expected."""


class MissingFileError(TeschargeError, FileNotFoundError):
    """A file or data folder that is not there; the message names where it was looked for."""
