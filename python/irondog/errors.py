"""The exceptions irondog raises. ``IronDogError`` is the base of them all."""

from __future__ import annotations


class IronDogError(Exception):
    """Base class of every irondog error."""


class ConfigError(IronDogError, ValueError):
    """A config key that does not exist, or a value that is not allowed."""


class UnreachableError(IronDogError, ValueError):
    """A foot target (or knee angle) outside the leg's (or six-bar's) working range."""


class ArgumentError(IronDogError, ValueError):
    """A function argument of the wrong shape, type or value."""


__all__ = ["ArgumentError", "ConfigError", "IronDogError", "UnreachableError"]
