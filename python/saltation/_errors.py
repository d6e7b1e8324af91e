"""The exceptions of saltation. Every error of the library is a :class:`SaltationError`."""

from __future__ import annotations

from typing import Optional


class SaltationError(Exception):
    """Base of every error saltation raises (its message is the command line's, one line)."""


class SceneError(SaltationError, ValueError):
    """A scene does not parse or is not valid.

    ``field`` is the TOML path of the bad field (``"grains.diameter"``; for options that
    cannot go together, the fields involved, comma separated; ``None`` when the TOML does not
    parse), ``value`` the value as echoed (a string), ``allowed`` what is allowed
    (``"must be in [1e-5, 0.5]"``).
    """

    def __init__(
        self,
        message: str,
        field: Optional[str] = None,
        value: Optional[str] = None,
        allowed: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.field = field
        self.value = value
        self.allowed = allowed


class ArgumentError(SaltationError, ValueError):
    """An argument of a function (not a scene field) is out of range.

    ``field`` is the argument's name (``"diameter"``), ``value`` its value as echoed,
    ``allowed`` what is allowed.
    """

    def __init__(
        self,
        message: str,
        field: Optional[str] = None,
        value: Optional[str] = None,
        allowed: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.field = field
        self.value = value
        self.allowed = allowed


class IntegrationError(SaltationError):
    """The integration of one grain failed (e.g. a fixed step above the method's stability
    limit, or a step size underflow). ``particle`` is the grain's index (from 0)."""

    def __init__(self, message: str, particle: Optional[int] = None) -> None:
        super().__init__(message)
        self.particle = particle


class RunawayError(SaltationError):
    """A collision sent a grain faster than max(1000 u*, 10 m/s): collisions with β > 1 kept
    adding energy. Cap β with ``collision.beta_max``. ``particle`` (index), ``t`` (s),
    ``speed`` (m/s) and ``beta`` describe the collision."""

    def __init__(
        self,
        message: str,
        particle: Optional[int] = None,
        t: Optional[float] = None,
        speed: Optional[float] = None,
        beta: Optional[float] = None,
    ) -> None:
        super().__init__(message)
        self.particle = particle
        self.t = t
        self.speed = speed
        self.beta = beta


class OutputError(SaltationError, OSError):
    """An output directory was refused (it holds foreign files, or is a file) or a file could
    not be written. Nothing was changed in the directory."""
