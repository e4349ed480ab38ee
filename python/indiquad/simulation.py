"""Closed-loop simulation in the realistic plant of ``indi-sim``."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from . import _core
from ._arrays import as_array, as_float, as_int, error, require_type
from ._model import Features, FlatOutput, Gains, Quadrotor
from .controller import TIMING_OPTIONS, ControllerOptions
from .errors import ArgumentTypeError, FlightDivergedError, NonPositiveParameterError, OutOfRangeError


@dataclass(frozen=True, eq=False)
class Disturbance:
    """A scheduled external disturbance (e.g. a rope pull): constant force (inertial frame, N)
    and moment (body frame, N·m) applied for ``t_start_s <= t < t_end_s``."""

    t_start_s: float
    t_end_s: float
    force_n: np.ndarray
    moment_nm: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_start_s", as_float("disturbance.t_start_s", self.t_start_s, finite=True))
        object.__setattr__(self, "t_end_s", as_float("disturbance.t_end_s", self.t_end_s, finite=True))
        object.__setattr__(self, "force_n", as_array("disturbance.force_n", self.force_n, (3,), finite=True))
        object.__setattr__(self, "moment_nm", as_array("disturbance.moment_nm", self.moment_nm, (3,), finite=True))


@dataclass(frozen=True, eq=False)
class RotorFault:
    """Propeller damage: from ``t_start_s`` [s] on, rotor ``motor`` (1–4, the motor order of
    eq. (6)) produces ``effectiveness`` times its thrust k_τ,i ω_i² and drag torque
    k_μz,i ω_i² (column i of the true G1 scaled; rotor inertia and motor dynamics kept).
    ``0 < effectiveness <= 1``; bad fields raise typed errors naming the argument."""

    motor: int
    t_start_s: float
    effectiveness: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "motor", as_int("rotor_fault.motor", self.motor, 1, 4))
        object.__setattr__(self, "t_start_s", as_float("rotor_fault.t_start_s", self.t_start_s, finite=True))
        eta = as_float("rotor_fault.effectiveness", self.effectiveness, finite=True)
        if not 0.0 < eta <= 1.0:
            raise error(OutOfRangeError, "rotor_fault.effectiveness", f"must be in (0, 1], got {eta}", eta)
        object.__setattr__(self, "effectiveness", eta)


_VECTOR_FIELDS = {
    "rotor_drag_per_s": (3,),
    "wind_mean_m_s": (3,),
    "gust_sigma_m_s": (3,),
    "inertia_factors": (3,),
    "k_tau_factors": (4,),
    "k_mu_z_factors": (4,),
    "com_offset_m": (3,),
    "initial_position_offset_m": (3,),
}


@dataclass(frozen=True, eq=False)
class Plant:
    """Options of the simulated plant and how the true vehicle differs from the model.

    Build it with :meth:`default` (the realistic plant: drag, wind, gusts, battery sag, ESC
    mismatch, sensor noise/bias/latency, encoder quantisation, a perturbed vehicle) or
    :meth:`ideal` (every effect off), and change fields with :meth:`replace`. Field meanings
    and units follow their names (see the README's plant table). In :func:`simulate` the
    controller uses the plant's ``gravity_m_s2``.

    Hardware timing (defaults and sources in the Rust ``indi_sim::options`` docs):
    ``mocap_latency_s`` (18 ms, TCST 2021) with ``mocap_latency_jitter_s`` (1 ms σ);
    ``mocap_velocity_from_positions`` (the tracker differentiates its own positions through a
    ``mocap_velocity_cutoff_hz`` = 30 Hz Butterworth); ``imu_delay_s`` (2 ms);
    ``vibration_accel_m_s2`` / ``vibration_gyro_rad_s`` (rotor-harmonic vibration, RMS per
    axis at hover at the sensing element, 2.0 m/s² / 0.05 rad/s, attenuated by the IMU's
    internal low-pass at ``imu_lowpass_hz`` = 100 Hz before the sampling aliases it: ≈ 0.44
    m/s² / 0.011 rad/s in the delivered samples); ``encoder_delay_s``
    (0.5 ms); ``actuator_delay_s`` (1 ms); ``motor_spin_down_ratio`` (τ_down/τ_up, 1.3) and
    ``motor_tau_speed_exponent`` (0.5). :meth:`ideal` has none of them. :meth:`random_vehicle`
    draws a per-seed true vehicle.

    Pre-flight check: ``feasibility_limit_tilt`` (default ``True``) refuses references above
    80° of tilt and computes body rates through ZYX Euler flatness, which is singular at 90°
    of pitch — right for the Euler attitude law. ``False`` (for a singularity-free attitude law
    and the inverted maneuvers of :mod:`indiquad.trajectories`) drops the tilt limit and
    bounds body rate and moment from the thrust axis and its derivatives (Rust
    ``indi_sim::feasibility`` docs); thrust limits are unchanged.
    """

    gravity_m_s2: float
    plant_rate_hz: float
    imu_rate_hz: float
    mocap_rate_hz: float
    encoder_rate_hz: float
    rotor_drag: bool
    body_drag: bool
    aero_moment: bool
    rotor_gyroscopic: bool
    constant_wind: bool
    gusts: bool
    battery_sag: bool
    esc_mismatch: bool
    sensor_noise: bool
    sensor_biases: bool
    mocap_latency: bool
    encoder_quantisation: bool
    mocap_velocity_from_positions: bool
    rotor_drag_per_s: np.ndarray
    body_cd_a_m2: float
    drag_plate_cd_a_m2: float
    air_density_kg_m3: float
    wind_mean_m_s: np.ndarray
    gust_sigma_m_s: np.ndarray
    gust_correlation_time_s: float
    gyro_noise_density_rad_s_sqrt_hz: float
    accel_noise_density_m_s2_sqrt_hz: float
    gyro_bias_sigma_rad_s: float
    accel_bias_sigma_m_s2: float
    imu_dropout_start_s: float
    imu_dropout_duration_s: float
    imu_delay_s: float
    vibration_accel_m_s2: float
    vibration_gyro_rad_s: float
    imu_lowpass_hz: float
    encoder_edge_jitter_s: float
    encoder_delay_s: float
    mocap_position_noise_m: float
    mocap_attitude_noise_rad: float
    mocap_velocity_noise_m_s: float
    mocap_latency_s: float
    mocap_latency_jitter_s: float
    mocap_velocity_cutoff_hz: float
    actuator_delay_s: float
    motor_spin_down_ratio: float
    motor_tau_speed_exponent: float
    initial_position_offset_m: np.ndarray
    initial_yaw_offset_rad: float
    mass_factor: float
    inertia_factors: np.ndarray
    k_tau_factors: np.ndarray
    k_mu_z_factors: np.ndarray
    j_rz_factor: float
    arm_factor: float
    motor_time_constant_factor: float
    omega_max_factor: float
    com_offset_m: np.ndarray
    feasibility_limit_tilt: bool = True
    disturbances: tuple[Disturbance, ...] = ()
    rotor_faults: tuple[RotorFault, ...] = ()

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            name = f"plant.{f.name}"
            if f.name in _VECTOR_FIELDS:
                v = as_array(name, v, _VECTOR_FIELDS[f.name], finite=True)
            elif f.name == "disturbances":
                v = tuple(d if isinstance(d, Disturbance) else Disturbance(*d) for d in v)
            elif f.name == "rotor_faults":
                v = tuple(r if isinstance(r, RotorFault) else RotorFault(*r) for r in v)
            elif f.type == "bool":
                if not isinstance(v, (bool, np.bool_)):
                    raise error(ArgumentTypeError, name, f"expected a bool, got {v!r}", v)
                v = bool(v)
            else:
                v = as_float(name, v, finite=True)
            object.__setattr__(self, f.name, v)

    @classmethod
    def default(cls) -> Plant:
        """The realistic plant (the Rust crate's ``PlantOptions::default`` and ``Perturbation::typical``)."""
        return cls(**_core.default_plant())

    @classmethod
    def ideal(cls) -> Plant:
        """Every effect off and the true vehicle equal to the model. The sensors keep their
        hardware rates (IMU 100 Hz, mocap 360 Hz, encoders 400 Hz; ``.replace(imu_rate_hz=…,
        mocap_rate_hz=…, encoder_rate_hz=…)`` changes them): on eq. (36) at k = 0.9 that costs
        0.4 % of the RMS error against sensors at the 500 Hz control rate (0.1118 vs 0.1114 cm)."""
        return cls(**_core.ideal_plant())

    def replace(self, **changes: Any) -> Plant:
        """A copy with ``changes`` applied (validated); an unknown name raises
        :class:`~indiquad.errors.ArgumentTypeError` listing the known ones."""
        names = {f.name for f in dataclasses.fields(self)}
        for k in changes:
            if k not in names:
                raise error(ArgumentTypeError, k, f"unknown Plant field (known: {', '.join(sorted(names))})", k)
        return dataclasses.replace(self, **changes)

    def random_vehicle(self, seed: int) -> Plant:
        """A copy whose true vehicle is drawn for ``seed`` (Rust ``Perturbation::random`` with
        the default spread: ±10 % mass, ±15 % inertia per axis, ±5 % k_τ and ±15 % k_μz per
        rotor, ±30 % J_rz, ±30 % τ_m, ±5 mm CoM per axis); every other field is kept."""
        return self.replace(**_core.random_perturbation(as_int("seed", seed, 0, 2**64 - 1)))


@dataclass(frozen=True)
class Metrics:
    """The rows of Table II over the whole flight, sampled at the controller rate.

    Position error ‖x − x_ref‖ [m]; yaw error |heading − reference heading| wrapped to
    (−180°, 180°] [deg], each as the attitude law defines yaw (:attr:`Flight.heading_rad`: ZYX
    ψ under the Euler law; the Hopf heading on the reference's chart under the quaternion law,
    defined while pitching through 90°); speed ‖v‖ [m/s]; thrust
    acceleration ‖a − g i_z‖ of the true acceleration [m/s²].
    """

    rms_pos_err_m: float
    max_pos_err_m: float
    rms_yaw_err_deg: float
    max_yaw_err_deg: float
    rms_speed_m_s: float
    max_speed_m_s: float
    rms_thrust_acc_m_s2: float
    max_thrust_acc_m_s2: float


class Flight:
    """A simulated flight: time-aligned numpy arrays, one row per controller step.

    Attributes (SI units, inertial z-down / body FRD): ``time_s``; reference
    ``ref_position_m``, ``ref_velocity_m_s``, ``ref_acceleration_m_s2``, ``ref_yaw_rad``; the
    reference and true headings as the attitude law defines yaw, ``ref_heading_rad`` and
    ``heading_rad`` (Euler law: ψ_ref and the ZYX ψ; quaternion law: ψ_ref plus the heading
    offset and the Hopf heading on the reference's chart, defined at any pitch); true
    state ``position_m``, ``velocity_m_s``, ``quaternion_wxyz``, ``euler_rad``,
    ``body_rate_rad_s``, ``acceleration_m_s2``, ``motor_speed_rad_s``, ``battery_voltage_v``,
    ``wind_m_s``; sensor readings as the controller got them ``meas_*``; commands ``cmd_*``;
    status ``status_*``; and :attr:`metrics` (Table II).
    """

    metrics: Metrics
    controller_rate_hz: float
    plant_rate_hz: float
    duration_s: float
    seed: int
    time_s: np.ndarray
    ref_position_m: np.ndarray
    ref_velocity_m_s: np.ndarray
    ref_acceleration_m_s2: np.ndarray
    ref_yaw_rad: np.ndarray
    ref_heading_rad: np.ndarray
    heading_rad: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    quaternion_wxyz: np.ndarray
    euler_rad: np.ndarray
    body_rate_rad_s: np.ndarray
    acceleration_m_s2: np.ndarray
    motor_speed_rad_s: np.ndarray
    battery_voltage_v: np.ndarray
    wind_m_s: np.ndarray
    meas_position_m: np.ndarray
    meas_velocity_m_s: np.ndarray
    meas_euler_rad: np.ndarray
    meas_gyro_rad_s: np.ndarray
    meas_accel_m_s2: np.ndarray
    meas_motor_speed_rad_s: np.ndarray
    cmd_pwm: np.ndarray
    cmd_motor_speed_rad_s: np.ndarray
    cmd_thrust_n: np.ndarray
    cmd_moment_nm: np.ndarray
    cmd_accel_m_s2: np.ndarray
    cmd_attitude_rad: np.ndarray
    cmd_angular_accel_rad_s2: np.ndarray
    f_ext_est_n: np.ndarray
    effectiveness_est: np.ndarray
    torque_effectiveness_est: np.ndarray
    j_rz_scale_est: np.ndarray
    motor_time_constant_est_s: np.ndarray
    status_saturated_motors: np.ndarray
    status_pwm_saturated: np.ndarray
    status_newton_iterations: np.ndarray
    status_newton_converged: np.ndarray
    status_invalid_inputs: np.ndarray
    status_failsafe: np.ndarray
    status_flatness_degenerate: np.ndarray
    status_latency_uncompensated: np.ndarray

    def __init__(self, log: dict[str, Any]) -> None:
        self._fields = [k for k in log if k != "metrics"]
        for k, v in log.items():
            if k != "metrics":
                setattr(self, k, v)
        self.metrics = Metrics(**log["metrics"])

    @property
    def position_error_m(self) -> np.ndarray:
        """(N, 3) x − x_ref [m]."""
        err: np.ndarray = self.position_m - self.ref_position_m
        return err

    @property
    def yaw_error_rad(self) -> np.ndarray:
        """(N,) heading − reference heading wrapped to (−π, π] [rad] (``heading_rad`` −
        ``ref_heading_rad``: the yaw error of the Table II metrics)."""
        e: np.ndarray = self.heading_rad - self.ref_heading_rad
        return -((-e + np.pi) % (2 * np.pi) - np.pi)

    def plot(self, title: str = "") -> dict[str, Any]:
        """Figs. 3–6 of the paper for this flight as matplotlib figures, by name
        (:func:`indiquad.plots.figures`: ``path3d``, ``position_error``, ``speed``,
        ``yaw_error``)."""
        from .plots import figures

        return dict(figures(self, title))

    def arrays(self) -> dict[str, np.ndarray]:
        """Every logged array by name."""
        return {k: np.asarray(getattr(self, k)) for k in self._fields if isinstance(getattr(self, k), np.ndarray)}

    def save_npz(self, path: str) -> None:
        """Writes every array and the metrics to a compressed ``.npz``."""
        data: dict[str, Any] = dict(self.arrays())
        data.update({f"metrics_{k}": np.asarray(v) for k, v in dataclasses.asdict(self.metrics).items()})
        np.savez_compressed(path, **data)

    def __repr__(self) -> str:
        return f"Flight(duration_s={getattr(self, 'duration_s', None)}, steps={len(self.time_s)}, metrics={self.metrics})"


FlightDivergedError.flight_type = Flight


def nominal_timing(plant: Plant | None = None, quad: Quadrotor | None = None, rate_hz: float = 500.0) -> dict[str, float]:
    """The mean delay of each signal path of ``plant`` (default: the realistic plant) flying
    ``quad`` (default: :meth:`Quadrotor.default`) with a controller stepping at ``rate_hz``, as
    a calibration on the bench would measure it: the :class:`~indiquad.ControllerOptions` fields ``mocap_latency_s``,
    ``mocap_velocity_lag_s``, ``imu_delay_s`` and ``encoder_delay_s`` [s]. :func:`simulate` uses
    it for every timing option left at ``None`` (and ignores ``actuator_delay_s``, which the
    controller cannot compensate). The terms of each are documented in the Rust
    ``indi_sim::timing`` module."""
    plant = plant if plant is not None else Plant.default()
    require_type("plant", plant, Plant)
    quad = quad if quad is not None else Quadrotor.default()
    require_type("quad", quad, Quadrotor)
    r = as_float("rate_hz", rate_hz, finite=True)
    return {k: float(v) for k, v in _core.nominal_timing(plant, quad, r).items()}


class TrajectoryLike(Protocol):
    """Anything with ``flat_output(t)``."""

    def flat_output(self, t: float) -> FlatOutput: ...


def simulate(
    trajectory: TrajectoryLike,
    *,
    quad: Quadrotor | None = None,
    gains: Gains | None = None,
    plant: Plant | None = None,
    duration_s: float | None = None,
    seed: int = 0,
    features: Features | None = None,
    rate_hz: float = 500.0,
    controller_options: ControllerOptions | None = None,
) -> Flight:
    """Flies ``trajectory`` in the simulated plant and returns the :class:`Flight`.

    The flight starts on the reference state at t = 0 (position, velocity, attitude and body
    rates from flatness, motors at the speeds that give the required thrust and moment),
    controller freshly reset — moved by ``plant.initial_position_offset_m`` and turned by
    ``plant.initial_yaw_offset_rad`` if those are set. ``duration_s=None`` means one lap for periodic trajectories
    (``lap_time_s``; 6π/k for :class:`~indiquad.trajectories.Lissajous`) and is required for
    others. The trajectory is checked for feasibility first (peak specific thrust, tilt, body
    rate against the vehicle); an infeasible one raises
    :class:`~indiquad.errors.InfeasibleTrajectoryError` without flying. Same seed, same flight.
    ``controller_options`` is a :class:`~indiquad.ControllerOptions`; ``features`` replaces its
    feature switches.

    A trajectory of your own whose ``flat_output(t)`` returns anything but a
    :class:`~indiquad.FlatOutput` raises :class:`~indiquad.errors.ArgumentTypeError` naming
    ``flat_output``, ``t`` and the type returned; one whose ``flat_output`` raises gives a
    :class:`~indiquad.errors.TrajectoryError` naming ``t`` (attribute ``t_s``), with the
    original exception as its ``__cause__``.
    """
    return Flight(_core.simulate(*native_args(trajectory, quad, gains, plant, duration_s, seed, features, rate_hz, controller_options)))


def native_args(
    trajectory: TrajectoryLike,
    quad: Quadrotor | None,
    gains: Gains | None,
    plant: Plant | None,
    duration_s: float | None,
    seed: int,
    features: Features | None,
    rate_hz: float,
    controller_options: ControllerOptions | None,
) -> tuple[Any, ...]:
    """:func:`simulate`'s arguments checked, defaults filled in, in the order ``_core.simulate``
    takes them (shared with :func:`indiquad.simulate_many`)."""
    if not hasattr(trajectory, "flat_output"):
        raise error(ArgumentTypeError, "trajectory", f"needs a flat_output(t) method, got {type(trajectory).__name__}", trajectory)
    quad = quad if quad is not None else Quadrotor.default()
    require_type("quad", quad, Quadrotor)
    gains = gains if gains is not None else Gains.default(quad, rate_hz=rate_hz)
    require_type("gains", gains, Gains)
    plant = plant if plant is not None else Plant.default()
    require_type("plant", plant, Plant)
    opts = controller_options if controller_options is not None else ControllerOptions()
    require_type("controller_options", opts, ControllerOptions)
    if features is not None:
        opts = opts.with_changes(features=features)
    unset = [k for k in TIMING_OPTIONS if getattr(opts, k) is None]
    if unset:
        nominal = nominal_timing(plant, quad, rate_hz)
        opts = opts.with_changes(**{k: nominal[k] for k in unset})
    d = None if duration_s is None else as_float("duration_s", duration_s, finite=True)
    if d is not None and d <= 0.0:
        raise error(NonPositiveParameterError, "duration_s", f"must be > 0, got {d}", d)
    s = as_int("seed", seed, 0, 2**64 - 1)
    return (trajectory, quad, gains, plant, d, s, as_float("rate_hz", rate_hz), opts.to_native())

