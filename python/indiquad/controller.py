"""The controller of Table I (Tal & Karaman), stepping the Rust core."""

from __future__ import annotations

from typing import Any

from . import _core
from ._arrays import as_float, as_int, require_type
from ._model import STANDARD_GRAVITY_M_S2, Features, FlatOutput, Gains, Measurement, Quadrotor

ControlOutput = _core.ControlOutput


def controller_options(
    *,
    filter_cutoff_rad_s: float = 188.5,
    features: Features | None = None,
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
    max_invalid_steps: int = 25,
    newton_max_iter: int = 8,
    newton_tol: float | None = None,
    tau_min_m_s2: float = 1.0,
    inversion_dt_s: float | None = None,
) -> dict[str, Any]:
    """Checks the controller options' types and returns them as the mapping the core reads
    (values are range-checked by the Rust core, which names the parameter)."""
    if features is None:
        features = Features()
    require_type("features", features, Features)
    return {
        "filter_cutoff_rad_s": as_float("filter_cutoff_rad_s", filter_cutoff_rad_s),
        "features": features,
        "gravity_m_s2": as_float("gravity_m_s2", gravity_m_s2),
        "max_invalid_steps": as_int("max_invalid_steps", max_invalid_steps, 1, 2**31),
        "newton_max_iter": as_int("newton_max_iter", newton_max_iter, 1, 255),
        "newton_tol": None if newton_tol is None else as_float("newton_tol", newton_tol),
        "tau_min_m_s2": as_float("tau_min_m_s2", tau_min_m_s2),
        "inversion_dt_s": None if inversion_dt_s is None else as_float("inversion_dt_s", inversion_dt_s),
    }


class Controller:
    """INDI + differential-flatness trajectory-tracking controller.

    Args:
        quad: vehicle parameters.
        gains: gains (default: :meth:`Gains.default` for ``quad``).
        rate_hz: control rate [Hz]; Δt = 1/rate_hz is also the Δt of eq. (34).
        filter_cutoff_rad_s: Butterworth-2 cutoff on IMU and motor speeds [rad/s]; below π·rate_hz.
        features: switches for ablation (default: everything on).
        gravity_m_s2: g [m/s²].
        max_invalid_steps: consecutive steps with an invalid input channel before the failsafe.
        newton_max_iter: at most this many Newton iterations for eq. (34).
        newton_tol: tolerance on the scaled Newton residual (default 1e-10).
        tau_min_m_s2: lower bound on |τ_ref| in the flatness feed-forward (free-fall guard).
        inversion_dt_s: the Δt of eq. (34) [s] (default: ``quad.motor_time_constant_s``;
            ``1/rate_hz`` is the literal reading of the paper, unstable in yaw with slow motors).

    Bad input: a sensor channel with NaN/inf (or far out of range) is replaced by its last
    valid value and reported in ``ControlOutput.invalid_inputs``; after ``max_invalid_steps``
    consecutive such steps the output is the failsafe command (every motor at hover speed,
    ``failsafe=True``). The output is always finite and within the PWM limits.
    """

    def __init__(
        self,
        quad: Quadrotor,
        gains: Gains | None = None,
        rate_hz: float = 500.0,
        *,
        filter_cutoff_rad_s: float = 188.5,
        features: Features | None = None,
        gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
        max_invalid_steps: int = 25,
        newton_max_iter: int = 8,
        newton_tol: float | None = None,
        tau_min_m_s2: float = 1.0,
        inversion_dt_s: float | None = None,
    ) -> None:
        require_type("quad", quad, Quadrotor)
        if gains is None:
            gains = Gains.default(quad)
        require_type("gains", gains, Gains)
        self.quad = quad
        self.gains = gains
        self.rate_hz = as_float("rate_hz", rate_hz)
        self.options = controller_options(
            filter_cutoff_rad_s=filter_cutoff_rad_s,
            features=features,
            gravity_m_s2=gravity_m_s2,
            max_invalid_steps=max_invalid_steps,
            newton_max_iter=newton_max_iter,
            newton_tol=newton_tol,
            tau_min_m_s2=tau_min_m_s2,
            inversion_dt_s=inversion_dt_s,
        )
        self._native = _core.Controller(quad, gains, self.rate_hz, self.options)

    def step(self, measurement: Measurement, reference: FlatOutput) -> ControlOutput:
        """Runs Table I once: eqs. (16)–(35). Returns the commands and status."""
        require_type("measurement", measurement, Measurement)
        require_type("reference", reference, FlatOutput)
        return self._native.step(measurement, reference)

    def reset(self) -> None:
        """Back to the freshly constructed state (filters, integrators, held inputs)."""
        self._native.reset()

    @property
    def dt_s(self) -> float:
        """Controller period [s]."""
        return 1.0 / self.rate_hz

    @property
    def motor_integrals(self):  # type: ignore[no-untyped-def]
        """Integrator values of eq. (35) (PWM duty per motor)."""
        return self._native.motor_integrals
