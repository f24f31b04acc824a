"""The fuzzy controller's exports, as ``scentswarm export --format fis|fll|c``
writes them (the default vehicle parameters; ``and_method`` "prod" or "min")."""

from __future__ import annotations

from . import _native


def fis(and_method: str = "prod") -> str:
    """A MATLAB/Octave Fuzzy Logic Toolbox ``.fis`` file."""
    return _native.export_fis(and_method)


def fll(and_method: str = "prod") -> str:
    """A fuzzylite ``.fll`` file."""
    return _native.export_fll(and_method)


def c(and_method: str = "prod") -> dict[str, str]:
    """The fixed-point C99 controller for 8-bit microcontrollers: {file name: text}."""
    return _native.export_c(and_method)


__all__ = ["c", "fis", "fll"]
