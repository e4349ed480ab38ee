"""Exceptions raised by indiquad.

Every error is a subclass of :class:`IndiquadError`; argument errors are also
:class:`ValueError`. Each validation failure of the Rust core (``indi_core::ConfigError``)
has its own class below, carrying ``param`` (the argument or parameter name, e.g.
``"quad.mass_kg"``) and ``value`` (the bad number, or ``None``).
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "IndiquadError",
    "ParameterError",
    "ShapeError",
    "NonFiniteParameterError",
    "NonPositiveParameterError",
    "NegativeParameterError",
    "BoundsOrderError",
    "NotSymmetricError",
    "NotPositiveDefiniteError",
    "AboveNyquistError",
    "NotMonotonicError",
    "OutOfRangeError",
    "NotOrthonormalError",
    "ArgumentTypeError",
    "RateMismatchError",
    "MissingDurationError",
    "TrajectoryError",
    "InfeasibleTrajectoryError",
    "NonFiniteTrajectoryError",
    "DiscontinuousTrajectoryError",
    "FlightDivergedError",
    "UnsupportedVehicleError",
    "RotorPyStateError",
]


class IndiquadError(Exception):
    """Base class of every indiquad error."""

    param: str | None = None
    value: object = None


class ParameterError(IndiquadError, ValueError):
    """A parameter or argument has an invalid value."""


class ShapeError(IndiquadError, ValueError):
    """An array argument has the wrong shape or cannot be converted to float64."""


class NonFiniteParameterError(ParameterError):
    """A parameter is NaN or infinite."""


class NonPositiveParameterError(ParameterError):
    """A parameter that must be > 0 is not."""


class NegativeParameterError(ParameterError):
    """A parameter that must be >= 0 is negative."""


class BoundsOrderError(ParameterError):
    """A lower bound is not below its upper bound."""


class NotSymmetricError(ParameterError):
    """A matrix that must be symmetric (the inertia) is not."""


class NotPositiveDefiniteError(ParameterError):
    """A matrix that must be positive definite (the inertia) is not."""


class AboveNyquistError(ParameterError):
    """A filter cutoff is at or above the Nyquist frequency of its sample rate."""


class NotMonotonicError(ParameterError):
    """The PWM polynomial p(omega) of eq. (35) does not increase over the speed range."""


class OutOfRangeError(ParameterError):
    """A value is outside its allowed range."""


class NotOrthonormalError(ParameterError):
    """A rotation matrix is not orthonormal with determinant +1."""


class UnsupportedVehicleError(ParameterError):
    """The RotorPy vehicle is not a quadrotor that eq. (6) can represent (attribute ``param``
    names the offending entry of the parameter dict; :mod:`indiquad.integrations.rotorpy`)."""


class RotorPyStateError(IndiquadError, ValueError):
    """The state RotorPy handed the controller lacks something the controller needs (e.g.
    ``rotor_speeds``, which RotorPy's mocap measurement does not carry)."""


class ArgumentTypeError(IndiquadError, TypeError):
    """An argument has the wrong type (e.g. a dict where a ``Quadrotor`` is expected)."""


class RateMismatchError(ParameterError):
    """A rate is not an integer multiple of another, or a sensor is faster than the plant."""


class MissingDurationError(ParameterError):
    """``duration_s`` is required for a trajectory without a lap time."""


class TrajectoryError(IndiquadError, ValueError):
    """The trajectory cannot be flown (attributes ``field``/``quantity``, ``t_s``)."""

    field: str | None = None
    quantity: str | None = None
    t_s: float | None = None


class InfeasibleTrajectoryError(TrajectoryError):
    """The trajectory asks more of the vehicle than it can give (``quantity``, ``peak``, ``limit``)."""

    peak: float | None = None
    limit: float | None = None


class NonFiniteTrajectoryError(TrajectoryError):
    """The trajectory returned a non-finite value."""


class DiscontinuousTrajectoryError(TrajectoryError):
    """The trajectory's derivatives do not match its values: it is not C⁴."""


class FlightDivergedError(IndiquadError, RuntimeError):
    """The simulated flight diverged at ``t_s`` with ``position_error_m``; :attr:`flight` is the
    flight up to that point as a :class:`~indiquad.Flight` (``log``: the same as the raw dict)."""

    log: object = None
    position_error_m: float | None = None
    t_s: float | None = None
    #: The class :attr:`flight` builds from ``log``: :class:`~indiquad.Flight`, registered by
    #: :mod:`indiquad.simulation` when it loads (this module imports nothing of the package).
    flight_type: Any = None

    @property
    def flight(self) -> Any:
        """The flight up to the divergence, a :class:`~indiquad.Flight` (``None`` without a log)."""
        if not isinstance(self.log, dict) or self.flight_type is None:
            return None
        return self.flight_type(self.log)
