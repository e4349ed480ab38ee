"""Reference trajectories.

Any object with a method ``flat_output(t: float) -> FlatOutput`` (and optionally a
``lap_time_s`` attribute) can be flown by :func:`indiquad.simulate`. :class:`Lissajous` (the
paper's eq. (36)), :class:`Polynomial`, :class:`Maneuver` and :class:`Hover` (a constant
reference) are evaluated natively, and their flights then run without the GIL. :func:`min_snap` and :func:`from_samples` build
:class:`Polynomial` trajectories; :func:`vertical_loop`, :func:`barrel_roll`, :func:`split_s`
and :func:`flip` build the aerobatic :class:`Maneuver` s that fly through inverted flight
(they need the quaternion attitude law, the default; under the Euler law the pre-flight check
refuses them for their tilt). :func:`race` is a minimum-snap race for ``Quadrotor.racer()``.
"""

from __future__ import annotations

import pathlib
from typing import Any

import numpy as np

from . import _minsnap
from ._arrays import as_array, as_float, as_int, error, require_type
from ._core import Hover, Lissajous, Maneuver, Polynomial
from ._model import STANDARD_GRAVITY_M_S2, Quadrotor
from .errors import InfeasibleTrajectoryError, ParameterError, ShapeError

__all__ = [
    "Lissajous",
    "Polynomial",
    "Maneuver",
    "Hover",
    "min_snap",
    "race",
    "race_gates",
    "from_samples",
    "load_samples",
    "peak_specific_thrust",
    "vertical_loop",
    "barrel_roll",
    "split_s",
    "flip",
    "MANEUVERS",
]


def _solve(w: np.ndarray, t: np.ndarray, psi: np.ndarray) -> Polynomial:
    coef = np.stack([_minsnap.solve_axis(w[:, a], t) for a in range(3)], axis=1)  # (M, 3, 10)
    coef_yaw = _minsnap.solve_axis(psi, t)
    breaks = np.concatenate([[0.0], np.cumsum(t)])
    return Polynomial(breaks.tolist(), coef.tolist(), coef_yaw.tolist())


def _peak_speed(traj: Polynomial, rate_hz: float = 200.0) -> float:
    ts = np.linspace(0.0, traj.lap_time_s, max(2, int(traj.lap_time_s * rate_hz) + 1))
    return float(max(np.linalg.norm(traj.flat_output(float(t)).velocity) for t in ts))


def min_snap(
    waypoints: Any,
    durations: Any = None,
    yaw: Any = None,
    *,
    speed_m_s: float = 2.0,
    min_segment_s: float = 0.5,
) -> Polynomial:
    """Minimum-snap trajectory through ``waypoints`` (Mellinger & Kumar 2011).

    Args:
        waypoints: (N, 3) positions [m], N ≥ 2, inertial frame (z down).
        durations: (N−1,) segment durations [s]; ``None`` allocates them from ``speed_m_s``:
            first proportional to the segment lengths (at least ``min_segment_s``), then all
            scaled together so that the peak speed equals ``speed_m_s`` (the minimum-snap
            solution scales exactly with time).
        yaw: (N,) yaw at the waypoints [rad] (default all 0), interpolated by minimum snap too.
        speed_m_s: speed limit for the time allocation [m/s] (the peak speed).
        min_segment_s: shortest segment of the allocation [s].

    The trajectory is at rest at both ends (velocity to snap zero) and C⁴ at the waypoints
    (degree 9 per segment; the QP is solved through its KKT system).
    """
    w = np.asarray(waypoints)
    if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2:
        raise error(ShapeError, "waypoints", f"expected shape (N, 3) with N >= 2, got {w.shape}")
    w = as_array("waypoints", w, w.shape, finite=True)
    n = w.shape[0]
    if durations is None:
        v = as_float("speed_m_s", speed_m_s, finite=True)
        if v <= 0:
            raise error(ParameterError, "speed_m_s", f"must be > 0, got {v}", v)
        d = np.linalg.norm(np.diff(w, axis=0), axis=1)
        t = np.maximum(d / v, as_float("min_segment_s", min_segment_s, finite=True))
    else:
        t = as_array("durations", durations, (n - 1,), finite=True)
        if np.any(t <= 0):
            raise error(ParameterError, "durations", f"must all be > 0, got {t.tolist()}", t.tolist())
    psi = np.zeros(n) if yaw is None else as_array("yaw", yaw, (n,), finite=True)
    traj = _solve(w, t, psi)
    if durations is None:
        peak = _peak_speed(traj)
        if peak > 0.0:
            traj = _solve(w, t * (peak / v), psi)
    return traj


#: Duration of the launch (rest to the first gate) and of the braking (last gate to rest) in
#: :func:`race`, relative to one gate-to-gate segment.
_RACE_END_RATIO = 1.5


def race_gates(laps: int = 2, *, length_m: float = 17.0, width_m: float = 6.0, altitude_m: float = 1.5, climb_m: float = 0.0) -> np.ndarray:
    """The waypoints of :func:`race`: four gates per lap on an oval of ``length_m`` × ``width_m``
    centred on the origin at ``altitude_m`` (z = −altitude_m, z down), the ends of its long axis
    (±length/2, 0) and the middles of its sides (0, ±width/2), the (0, +width/2) gate ``climb_m``
    higher. The vehicle starts at rest at (−length/4, −width/2), flies ``laps`` laps
    counter-clockwise seen from below (+x along the y = −width/2 side), passes the first gate
    once more and stops at rest at (+length/4, −width/2): (4·laps + 3, 3) positions [m]."""
    n = int(laps)
    if isinstance(laps, bool) or n != laps or n < 1:
        raise error(ParameterError, "laps", f"must be an integer >= 1, got {laps!r}", laps)
    vals = {k: as_float(k, v, finite=True) for k, v in (("length_m", length_m), ("width_m", width_m), ("altitude_m", altitude_m), ("climb_m", climb_m))}
    for name in ("length_m", "width_m", "altitude_m"):
        if vals[name] <= 0:
            raise error(ParameterError, name, f"must be > 0, got {vals[name]}", vals[name])
    a, b, z, up = 0.5 * vals["length_m"], 0.5 * vals["width_m"], -vals["altitude_m"], vals["climb_m"]
    lap = [(0.0, -b, z), (a, 0.0, z), (0.0, b, z - up), (-a, 0.0, z)]
    return np.array([(-0.5 * a, -b, z)] + lap * n + [(0.0, -b, z), (0.5 * a, -b, z)])


def race(
    speed_m_s: float = 15.5,
    laps: int = 2,
    *,
    length_m: float = 17.0,
    width_m: float = 6.0,
    altitude_m: float = 1.5,
    climb_m: float = 0.0,
    yaw: float | str = 0.0,
    quad: Quadrotor | None = None,
    thrust_fraction: float = 0.85,
) -> Polynomial:
    """A minimum-snap race through the gates of :func:`race_gates` (an oval inside a flight
    volume like the TCST's, 18 m × 7 m × 3 m), from rest to rest, with peak speed ``speed_m_s``.

    Every gate-to-gate segment gets one time unit, the launch and the braking 1.5; all are then
    scaled together so that the peak speed is ``speed_m_s`` (the minimum-snap solution scales
    exactly with time, as in :func:`min_snap`). With the defaults: peak speed 15.5 m/s, peak
    specific thrust ≈ 30.4 m/s² (3.1 g) through the gates at the ends of the oval, tilt ≈ 71°,
    10.1 s for two laps; it needs a vehicle like :meth:`Quadrotor.racer`.

    Args:
        speed_m_s: peak speed [m/s].
        laps: laps of the oval (integer ≥ 1).
        length_m, width_m, altitude_m, climb_m: the oval (see :func:`race_gates`).
        yaw: a constant heading ψ [rad], or ``"forward"`` (ψ at each gate along the direction of
            flight there, unwrapped, interpolated by minimum snap).
        quad: vehicle whose thrust the race must respect (default :meth:`Quadrotor.racer`).
        thrust_fraction: fraction of its maximum specific thrust the race may use.

    Raises:
        ParameterError: bad arguments.
        InfeasibleTrajectoryError: the race needs more specific thrust than ``thrust_fraction``
            of the vehicle's maximum (slow it down); tilt, body rate and moment are checked by
            :func:`indiquad.simulate` before flight.
    """
    v = as_float("speed_m_s", speed_m_s, finite=True)
    if v <= 0:
        raise error(ParameterError, "speed_m_s", f"must be > 0, got {v}", v)
    if isinstance(yaw, str) and yaw != "forward":
        raise error(ParameterError, "yaw", f"expected a heading in rad or 'forward', got {yaw!r}", yaw)
    w = race_gates(laps, length_m=length_m, width_m=width_m, altitude_m=altitude_m, climb_m=climb_m)
    t = np.array([_RACE_END_RATIO] + [1.0] * (len(w) - 3) + [_RACE_END_RATIO])
    if not isinstance(yaw, str):
        psi = np.full(len(w), as_float("yaw", yaw, finite=True))
    else:
        # Direction of flight at each gate (central difference of the gate positions).
        psi = np.unwrap(np.arctan2(np.gradient(w[:, 1]), np.gradient(w[:, 0])))
    traj = _solve(w, t, psi)
    traj = _solve(w, t * (_peak_speed(traj) / v), psi)
    q = quad if quad is not None else Quadrotor.racer()
    require_type("quad", q, Quadrotor)
    frac = as_float("thrust_fraction", thrust_fraction, finite=True)
    if not 0.0 < frac <= 1.0:
        raise error(ParameterError, "thrust_fraction", f"must be in (0, 1], got {frac}", frac)
    limit = frac * 4.0 * q.k_tau * q.omega_max_rad_s**2 / q.mass_kg
    peak = peak_specific_thrust(traj, traj.lap_time_s)
    if peak > limit:
        err = error(
            InfeasibleTrajectoryError,
            "speed_m_s",
            f"the race at {v} m/s needs {peak:.1f} m/s² of specific thrust, the vehicle gives {limit:.1f} m/s² "
            f"({frac:.0%} of its maximum); lower speed_m_s",
            v,
        )
        assert isinstance(err, InfeasibleTrajectoryError)
        err.quantity, err.peak, err.limit = "specific thrust (m/s^2)", peak, limit
        raise err
    return traj


def peak_specific_thrust(traj: Any, duration_s: float, gravity_m_s2: float = STANDARD_GRAVITY_M_S2, rate_hz: float = 200.0) -> float:
    """max ‖a_ref − g i_z‖ over [0, duration_s] [m/s²], sampled at ``rate_hz``."""
    ts = np.linspace(0.0, duration_s, max(2, int(duration_s * rate_hz) + 1))
    g = np.array([0.0, 0.0, gravity_m_s2])
    return float(max(np.linalg.norm(traj.flat_output(float(t)).acceleration - g) for t in ts))


def from_samples(
    t: Any,
    position: Any,
    yaw: Any = None,
    *,
    knot_spacing_s: float = 0.5,
    quad: Quadrotor | None = None,
    thrust_fraction: float = 0.85,
) -> Polynomial:
    """A C⁴ trajectory through sampled references (e.g. recorded or hand-drawn paths).

    The samples are resampled (linear interpolation) at knots ``knot_spacing_s`` apart —
    which smooths sample noise and jitter — and joined by :func:`min_snap` with the sample
    timing kept; the trajectory starts and ends at rest.

    Args:
        t: (N,) strictly increasing sample times [s].
        position: (N, 3) positions [m] (z down).
        yaw: (N,) yaw [rad] (unwrapped before fitting); default 0.
        knot_spacing_s: spacing of the knots [s]; larger is smoother.
        quad: vehicle whose thrust limit the result must respect (default vehicle).
        thrust_fraction: fraction of the maximum specific thrust the result may use.

    Raises:
        ShapeError, ParameterError: malformed samples.
        InfeasibleTrajectoryError: the smoothed trajectory still needs more specific thrust
            than the vehicle has (reduce the speed of the data or increase the knot spacing).
    """
    ts = np.asarray(t)
    if ts.ndim != 1 or ts.size < 2:
        raise error(ShapeError, "t", f"expected shape (N,) with N >= 2, got {ts.shape}")
    ts = as_array("t", ts, ts.shape, finite=True)
    if np.any(np.diff(ts) <= 0):
        raise error(ParameterError, "t", "sample times must increase strictly")
    pos = as_array("position", position, (ts.size, 3), finite=True)
    psi = np.zeros(ts.size) if yaw is None else np.unwrap(as_array("yaw", yaw, (ts.size,), finite=True))
    h = as_float("knot_spacing_s", knot_spacing_s, finite=True)
    if h <= 0:
        raise error(ParameterError, "knot_spacing_s", f"must be > 0, got {h}", h)
    span = ts[-1] - ts[0]
    m = max(1, int(round(span / h)))
    knots = np.linspace(ts[0], ts[-1], m + 1)
    w = np.stack([np.interp(knots, ts, pos[:, a]) for a in range(3)], axis=1)
    yk = np.interp(knots, ts, psi)
    traj = min_snap(w, np.diff(knots), yk)
    q = quad if quad is not None else Quadrotor.default()
    limit = thrust_fraction * 4.0 * q.k_tau * q.omega_max_rad_s**2 / q.mass_kg
    peak = peak_specific_thrust(traj, float(span))
    if peak > limit:
        err = error(
            InfeasibleTrajectoryError,
            "position",
            f"the smoothed samples need {peak:.1f} m/s² of specific thrust, the vehicle gives {limit:.1f} m/s² "
            f"({thrust_fraction:.0%} of its maximum); slow the data down or increase knot_spacing_s",
            peak,
        )
        assert isinstance(err, InfeasibleTrajectoryError)
        err.quantity, err.peak, err.limit = "specific thrust (m/s^2)", peak, limit
        raise err
    return traj


def load_samples(path: str | pathlib.Path, **kwargs: Any) -> Polynomial:
    """:func:`from_samples` on a file: ``.npz`` with arrays ``t``, ``position`` (N, 3) and
    optionally ``yaw``; or ``.csv`` with a header and columns ``t,x,y,z`` and optionally ``yaw``."""
    p = pathlib.Path(path)
    if p.suffix == ".npz":
        with np.load(p) as d:
            if "t" not in d or "position" not in d:
                raise error(ShapeError, "path", f"{p.name}: needs arrays 't' and 'position'")
            return from_samples(d["t"], d["position"], d["yaw"] if "yaw" in d else None, **kwargs)
    if p.suffix == ".csv":
        data = np.genfromtxt(p, delimiter=",", names=True)
        names = data.dtype.names or ()
        missing = [c for c in ("t", "x", "y", "z") if c not in names]
        if missing:
            raise error(ShapeError, "path", f"{p.name}: missing columns {missing} (have {list(names)})")
        pos = np.stack([data["x"], data["y"], data["z"]], axis=1)
        return from_samples(data["t"], pos, data["yaw"] if "yaw" in names else None, **kwargs)
    raise error(ParameterError, "path", f"unsupported file type {p.suffix!r} (use .npz or .csv)")




_COMMON_ARGS = """
        laps: laps (an integer ≥ 1; default 1).
        entry_s, exit_s: durations of the C⁴ ramps of the phase rate from hover to Ω and back
            [s], each in (0, π/Ω] (they end before the vehicle tilts past 90°); default the
            maneuver's (0.9 s; flip 0.6 s), shortened to π/Ω for a faster rate.
        heading_rad: the yaw held throughout and the direction of travel at entry [rad]
            (default 0).
        start_m: start position, inertial z down [m] (default the origin).
        top_speedup: ε in [0, 1): the curve is traversed at φ = θ − ε sin θ, faster at the top
            (more thrust when inverted) and slower at the bottom (default 0.3).

    Every argument left ``None`` takes its default. Raises
    :class:`~indiquad.errors.OutOfRangeError` naming the argument, with ``value`` and
    ``allowed`` = (min, max]; ``rate_rad_s`` must exceed √(g/r)/(1 + ε) (thrust at the top)."""


def _maneuver(kind: str, laps: Any, start_m: Any, **kw: Any) -> Maneuver:
    if laps is not None:
        laps = as_int("laps", laps, 1, 100)
    if start_m is not None:
        start_m = as_array("start_m", start_m, (3,), finite=True).tolist()
    for k, v in kw.items():
        if v is not None:
            kw[k] = as_float(k, v)
    return Maneuver(kind, laps=laps, start_m=start_m, **kw)


def vertical_loop(
    radius_m: float | None = None,
    rate_rad_s: float | None = None,
    *,
    laps: int | None = None,
    entry_s: float | None = None,
    exit_s: float | None = None,
    heading_rad: float | None = None,
    start_m: Any = None,
    top_speedup: float | None = None,
) -> Maneuver:
    """A vertical loop: a circle in the vertical plane of the heading, entered at its bottom
    from hover; the tilt passes through 180° at the top.

    Args:
        radius_m: radius r [m] (default 1.5: 3 m tall).
        rate_rad_s: phase rate Ω [rad/s] (default 3; with ε = 0.3 the peak speed is 5.85 m/s).
    """
    return _maneuver("loop", laps, start_m, radius_m=radius_m, rate_rad_s=rate_rad_s, entry_s=entry_s, exit_s=exit_s,
                     heading_rad=heading_rad, top_speedup=top_speedup)


def barrel_roll(
    radius_m: float | None = None,
    rate_rad_s: float | None = None,
    forward_speed_m_s: float | None = None,
    *,
    laps: int | None = None,
    entry_s: float | None = None,
    exit_s: float | None = None,
    heading_rad: float | None = None,
    start_m: Any = None,
    top_speedup: float | None = None,
) -> Maneuver:
    """A barrel roll: a helix around the direction of travel; the thrust turns once around the
    heading per lap (a 360° roll, inverted at the top).

    Args:
        radius_m: radius of the helix r [m] (default 1.5).
        rate_rad_s: phase rate Ω [rad/s] (default 3).
        forward_speed_m_s: speed along the heading v_f [m/s], ≥ 0 (default 2; 4.2 m per lap).
    """
    return _maneuver("roll", laps, start_m, radius_m=radius_m, rate_rad_s=rate_rad_s, forward_speed_m_s=forward_speed_m_s,
                     entry_s=entry_s, exit_s=exit_s, heading_rad=heading_rad, top_speedup=top_speedup)


def split_s(
    radius_m: float | None = None,
    rate_rad_s: float | None = None,
    forward_speed_m_s: float | None = None,
    *,
    lateral_offset_m: float | None = None,
    drop_m: float | None = None,
    entry_s: float | None = None,
    exit_s: float | None = None,
    heading_rad: float | None = None,
    start_m: Any = None,
    top_speedup: float | None = None,
) -> Maneuver:
    """A split-S: a half roll to inverted while climbing 2r, then a half loop down; it ends
    ``drop_m`` lower than it started, flying back against the heading, ``lateral_offset_m`` to
    the right.

    Args:
        radius_m: radius r of the vertical motion [m] (default 1.3).
        rate_rad_s: phase rate Ω [rad/s] (default 3.0).
        forward_speed_m_s: entry (and reversed exit) speed along the heading [m/s], > 0
            (default 1.5).
        lateral_offset_m: drift to the right during the roll [m], ≥ 0 (default 5: the lateral
            thrust keeps the thrust up while it rolls through the horizontal).
        drop_m: altitude lost [m], ≥ 0 (default 0.3).
    """
    return _maneuver("split-s", None, start_m, radius_m=radius_m, rate_rad_s=rate_rad_s, forward_speed_m_s=forward_speed_m_s,
                     lateral_offset_m=lateral_offset_m, drop_m=drop_m, entry_s=entry_s, exit_s=exit_s,
                     heading_rad=heading_rad, top_speedup=top_speedup)


def flip(
    axis: str = "pitch",
    radius_m: float | None = None,
    rate_rad_s: float | None = None,
    *,
    laps: int | None = None,
    entry_s: float | None = None,
    exit_s: float | None = None,
    heading_rad: float | None = None,
    start_m: Any = None,
    top_speedup: float | None = None,
) -> Maneuver:
    """A tight 360° flip: a small loop (``axis="pitch"``, about body y) or a small circle across
    the heading (``axis="roll"``, about body x), back to its start.

    Args:
        axis: ``"pitch"`` or ``"roll"``.
        radius_m: radius r [m] (default 0.5).
        rate_rad_s: phase rate Ω [rad/s] (default 5).
    """
    if axis not in ("pitch", "roll"):
        raise error(ParameterError, "axis", f"must be 'pitch' or 'roll', got {axis!r}", axis)
    return _maneuver(f"flip-{axis}", laps, start_m, radius_m=radius_m, rate_rad_s=rate_rad_s, entry_s=entry_s, exit_s=exit_s,
                     heading_rad=heading_rad, top_speedup=top_speedup)


for _f in (vertical_loop, barrel_roll, split_s, flip):
    _f.__doc__ = (_f.__doc__ or "") + _COMMON_ARGS

#: The maneuvers by their ``indiquad fly --trajectory`` name, each built with its defaults.
MANEUVERS: dict[str, Any] = {
    "loop": vertical_loop,
    "roll": barrel_roll,
    "split-s": split_s,
    "flip": flip,
    "flip-roll": lambda: flip("roll"),
}
