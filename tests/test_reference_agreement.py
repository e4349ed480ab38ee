"""The Rust controller (``indiquad.Controller``) against the independent numpy reference.

Both are driven with the same seeded sequence of random-but-plausible inputs and every output
of every step is compared.  Tolerance: 1e-11 relative / absolute (integers and flags exactly).

Measured (issue 16, every comparison of this file): the worst |rust − ref| / (atol + rtol |ref|)
at the former 1e-9 was 0.00178 (the sideways-thrust test, cond(C) up to 1e6), 0.00154 elsewhere
(2 kHz latency compensation; 2.8e-10 absolute on a large output), i.e. ≤ 1.8e-12 of scale. 1e-11
keeps ≥ 5.6× on that worst case: a rounding margin for the two implementations' different
operation order (libm, BLAS, FMA), not a measurement.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from reference.indi_reference import (
    ReferenceController,
    eq36_flat_output,
    flatness_feedforward,
    hover_speed,
    rotation_from_euler,
)

indiquad = pytest.importorskip("indiquad")

RTOL = 1e-11  # was 1e-9; see the module docstring
ATOL = 1e-11

TIMING = ("mocap_latency_s", "mocap_velocity_lag_s", "imu_delay_s", "encoder_delay_s")

FLOAT_OUTPUTS = [
    "pwm",
    "motor_speed_cmd",
    "thrust_cmd",
    "moment_cmd",
    "accel_cmd",
    "thrust_vector_cmd",
    "attitude_cmd",
    "attitude_error",
    "xi_ref_dot",
    "xi_ref_ddot",
    "omega_ref",
    "omega_ref_dot",
    "angular_accel_cmd",
    "f_ext_est",
    "mu_ext_est",
    "position_est",
    "velocity_est",
]
EXACT_OUTPUTS = [
    "saturated_motors",
    "pwm_saturated",
    "newton_iterations",
    "newton_converged",
    "allocation_priority",
    "invalid_inputs",
    "invalid_count",
    "failsafe",
    "latency_uncompensated",
]
#: Compared with its own tolerance (a converged residual is rounding noise).
RESIDUAL_OUTPUTS = ["newton_residual"]
#: ControlOutput fields the flights below do not compare, with the reason; with the lists
#: above they cover ControlOutput.FIELDS (test_every_output_field_is_classified).
NOT_COMPARED = {
    "effectiveness_est": "adaptive INDI's estimate, off in these flights (1 throughout)",
    "torque_effectiveness_est": "adaptive INDI's estimate, off in these flights",
    "j_rz_scale_est": "adaptive INDI's estimate, off in these flights",
    "motor_time_constant_est_s": "adaptive INDI's motor time constants, off in these flights (the model's tau_m)",
    "flatness_degenerate": "not compared by these flights",
    "dt_rejected": "these flights step at the nominal period only",
}
# In failsafe the doc fixes the Newton diagnostics too (eq. (34) is not solved: iterations 0,
# residual 0, converged false, saturation bits 0, priority 0), so every output is compared in
# every step, failsafe or not.

FEATURES = ["linear_indi", "angular_indi", "jerk_feedforward", "snap_feedforward", "newton_inversion",
            "flatness_with_f_ext", "saturation_priority", "measured_thrust_direction",
            "unfiltered_rate_feedback"]

MEASUREMENT_CHANNELS = ["position", "velocity", "rotation", "gyro", "accel", "motor_speeds"]

def _flat_output_accepts_nan():
    # indiquad.FlatOutput refuses non-finite values at construction (ParameterError), so a NaN
    # reference cannot reach the controller from Python; corrupt the reference only if it can.
    try:
        indiquad.FlatOutput(position=np.array([np.nan, 0.0, 0.0]))
    except indiquad.IndiquadError:
        return False
    return True


FLAT_OUTPUT_ACCEPTS_NAN = _flat_output_accepts_nan()
REFERENCE_FIELDS = ["position", "velocity", "acceleration", "jerk", "snap", "yaw", "yaw_rate", "yaw_acc"]


# --------------------------------------------------------------------------------------------
# Input generation
# --------------------------------------------------------------------------------------------
def random_rotation(rng, max_tilt_rad):
    """Random yaw and a tilt of at most max_tilt_rad about a random horizontal axis."""
    tilt = rng.uniform(0.0, max_tilt_rad)
    az = rng.uniform(-math.pi, math.pi)
    axis = np.array([math.cos(az), math.sin(az), 0.0])
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    R_tilt = np.eye(3) + math.sin(tilt) * K + (1.0 - math.cos(tilt)) * K @ K  # Rodrigues
    return rotation_from_euler(0.0, 0.0, rng.uniform(-math.pi, math.pi)) @ R_tilt


def make_sequence(rng, quad, n_steps, dt, *, k=0.9, yaw_rate=math.pi, g=9.80665,
                  nan_steps=(), invalid_runs=(), p_near=0.6):
    """List of (measurement dict, reference dict) for n_steps steps.

    The steps come in blocks of ~40.  With probability p_near a block is "near the reference":
    attitude within a few degrees of the flatness attitude of the reference (which itself tilts
    up to ~55 deg along eq. (36)), rates near Omega_ref, motors near the speed for tau_ref, so
    that the Newton inversion is mostly unsaturated.  Otherwise the block is "wild": random
    attitude up to 60 deg tilt and any yaw, rates up to 3 rad/s, accelerometer noise 3 m/s^2.
    Motor speeds follow a random walk within the bounds with occasional jumps.
    nan_steps: step indices where one random channel gets a NaN/inf.
    invalid_runs: (start, length) ranges where a channel is invalid on every step (failsafe).
    """
    w_min, w_max = float(quad.omega_min_rad_s), float(quad.omega_max_rad_s)
    w_hover = hover_speed(quad, g)
    seq = []
    w = np.full(4, w_hover)
    nan_steps = set(nan_steps)
    invalid_steps = {s for start, length in invalid_runs for s in range(start, start + length)}
    for i in range(n_steps):
        t = i * dt
        ref = eq36_flat_output(t, k, yaw_rate)
        ref = {
            "position": ref["position"] + rng.normal(0.0, 0.01, 3),
            "velocity": ref["velocity"] + rng.normal(0.0, 0.02, 3),
            "acceleration": ref["acceleration"] + rng.normal(0.0, 0.1, 3),
            "jerk": ref["jerk"] + rng.normal(0.0, 0.2, 3),
            "snap": ref["snap"] + rng.normal(0.0, 0.5, 3),
            "yaw": ref["yaw"] + rng.normal(0.0, 0.01),
            "yaw_rate": ref["yaw_rate"] + rng.normal(0.0, 0.05),
            "yaw_acc": rng.normal(0.0, 0.5),
        }
        if i == 0 or rng.uniform() < 1.0 / 40.0:  # modes come in blocks of ~40 steps
            near = rng.uniform() < p_near
        if near:
            ff = flatness_feedforward(ref["acceleration"], ref["jerk"], ref["snap"], ref["yaw"],
                                      ref["yaw_rate"], ref["yaw_acc"], g)
            xi = ff["xi_ref"] + rng.normal(0.0, [0.03, 0.03, 0.005])
            R = rotation_from_euler(*xi)
            gyro = ff["omega_ref"] + rng.normal(0.0, 0.02, 3)
            accel = R.T @ (ref["acceleration"] - g * np.array([0.0, 0.0, 1.0])) + rng.normal(0.0, 0.2, 3)
            w_trim = w_hover * math.sqrt(-ff["tau_ref"] / g)
            w = np.clip(0.8 * w + 0.2 * w_trim + rng.normal(0.0, 5.0, 4), w_min, w_max)
        else:
            R = random_rotation(rng, math.radians(60.0))
            gyro = rng.uniform(-3.0, 3.0, 3)
            accel = np.array([0.0, 0.0, -g]) + rng.normal(0.0, 3.0, 3)
            if rng.uniform() < 0.1:
                w = rng.uniform(w_min, w_max, 4)
            else:
                w = np.clip(w + rng.normal(0.0, 0.02 * (w_max - w_min), 4), w_min, w_max)
        pos_sd, vel_sd = (0.02, 0.05) if near else (0.2, 0.5)
        meas = {
            "position": ref["position"] + rng.normal(0.0, pos_sd, 3),
            "velocity": ref["velocity"] + rng.normal(0.0, vel_sd, 3),
            "rotation": R,
            "gyro": gyro,
            "accel": accel,
            "motor_speeds": w.copy(),
        }
        if i in nan_steps or i in invalid_steps:
            ch = rng.integers(len(MEASUREMENT_CHANNELS) + int(FLAT_OUTPUT_ACCEPTS_NAN))
            if ch == len(MEASUREMENT_CHANNELS):
                f = REFERENCE_FIELDS[rng.integers(len(REFERENCE_FIELDS))]
                if np.ndim(ref[f]) == 0:
                    ref[f] = float("nan")
                else:
                    ref[f] = ref[f].copy()
                    ref[f][rng.integers(3)] = float("nan")
            else:
                name = MEASUREMENT_CHANNELS[ch]
                a = np.array(meas[name], dtype=float)
                a.flat[rng.integers(a.size)] = rng.choice([np.nan, np.inf, -np.inf])
                meas[name] = a
        seq.append((meas, ref))
    return seq


def to_indiquad(meas, ref):
    return indiquad.Measurement(**meas), indiquad.FlatOutput(**ref)


# --------------------------------------------------------------------------------------------
# Comparison
# --------------------------------------------------------------------------------------------
def compare_runs(ctrl, refc, seq, label=""):
    """Step both controllers through seq; return list of mismatch descriptions."""
    problems = []
    n_failsafe = 0
    for i, (meas, ref) in enumerate(seq):
        m, r = to_indiquad(meas, ref)
        out = ctrl.step(m, r)
        exp = refc.step(m, r)
        fs = bool(exp["failsafe"])
        n_failsafe += fs
        for name in FLOAT_OUTPUTS + RESIDUAL_OUTPUTS:
            got = np.asarray(getattr(out, name), dtype=float)
            want = np.asarray(exp[name], dtype=float)
            if name == "newton_residual":
                # a converged residual (< 1e-10) is rounding noise: absolute 1e-12 there (measured
                # 2.6e-13 at most; 0.0067 of the former rtol 1e-9 bound; rtol 1e-10 now)
                ok = np.allclose(got, want, rtol=10 * RTOL, atol=1e-12)
            else:
                ok = got.shape == want.shape and np.allclose(got, want, rtol=RTOL, atol=ATOL)
            if not ok:
                problems.append(f"{label} step {i} {name}: rust={got!r} ref={want!r}")
        for name in EXACT_OUTPUTS:
            got, want = getattr(out, name), exp[name]
            if int(got) != int(want):
                problems.append(f"{label} step {i} {name}: rust={got!r} ref={want!r}")
    return problems, n_failsafe


def assert_no_problems(problems):
    if problems:
        head = "\n".join(problems[:25])
        pytest.fail(f"{len(problems)} mismatches between Rust and reference:\n{head}")


def make_pair(quad, gains, features=None, **kw):
    if features is None:
        features = indiquad.Features()
    # Random input sequences, not flights: the convention checks would (rightly) warn.
    ctrl = indiquad.Controller(quad, gains, kw.get("rate_hz", 500.0), convention_checks=False,
                               filter_cutoff_rad_s=kw.get("filter_cutoff_rad_s", 188.5),
                               features=features,
                               gravity_m_s2=kw.get("gravity_m_s2", 9.80665),
                               max_invalid_steps=kw.get("max_invalid_steps", 25),
                               newton_max_iter=kw.get("newton_max_iter", 8),
                               newton_tol=kw.get("newton_tol", None),
                               tau_min_m_s2=kw.get("tau_min_m_s2", 1.0),
                               inversion_dt_s=kw.get("inversion_dt_s", None),
                               max_feedback_accel_m_s2=kw.get("max_feedback_accel_m_s2", 8.0),
                               attitude=kw.get("attitude", "quaternion"),
                               adapt_effectiveness=kw.get("adapt_effectiveness", False),
                               **{k: kw.get(k, 0.0) for k in TIMING})
    refc = ReferenceController(quad, gains, features=features, **kw)
    return ctrl, refc


# --------------------------------------------------------------------------------------------
# Tests
# --------------------------------------------------------------------------------------------
def test_every_feature_switch_is_covered():
    assert sorted(FEATURES) == sorted(f.name for f in dataclasses.fields(indiquad.Features))


@pytest.mark.parametrize("attitude", ["quaternion", "euler"])
@pytest.mark.parametrize("disabled", [None] + FEATURES)
def test_agreement_random_sequence(disabled, attitude):
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    features = indiquad.Features()
    if disabled is not None:
        features = dataclasses.replace(features, **{disabled: False})
    ctrl, refc = make_pair(quad, gains, features, attitude=attitude)
    rng = np.random.default_rng(20180 + FEATURES.index(disabled) + 1 if disabled else 20180)
    seq = make_sequence(rng, quad, 300, 1.0 / 500.0, nan_steps=(40, 41, 97, 150, 151, 152, 260),
                        invalid_runs=((180, 32),))
    problems, n_failsafe = compare_runs(ctrl, refc, seq, label=f"[{disabled} off]")
    assert n_failsafe == 32 - 25 + 1, n_failsafe  # failsafe from the 25th invalid step on
    assert_no_problems(problems)


@pytest.mark.parametrize(
    "timing",
    [
        # TCST-like: 18 ms mocap latency, 9 ms velocity lag, IMU 7.5 ms behind, encoders 4.6 ms.
        {"mocap_latency_s": 0.018, "mocap_velocity_lag_s": 0.009, "imu_delay_s": 0.0075, "encoder_delay_s": 0.0046},
        # Encoders later than the IMU: the IMU channels are delayed instead.
        {"mocap_latency_s": 0.004, "mocap_velocity_lag_s": 0.0, "imu_delay_s": 0.001, "encoder_delay_s": 0.0063},
    ],
)
def test_agreement_with_latency_compensation_and_alignment(timing):
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    ctrl, refc = make_pair(quad, gains, **timing)
    rng = np.random.default_rng(33)
    seq = make_sequence(rng, quad, 240, 1.0 / 500.0, nan_steps=(50, 51, 130))
    ages = rng.uniform(0.0, 0.003, len(seq))
    ages[[20, 90]] = [np.nan, -0.001]  # an unusable age: no propagation, flagged
    ages[150] = 1.0  # older than the history: no propagation, flagged
    seq = [({**m, "mocap_age_s": float(a)}, r) for (m, r), a in zip(seq, ages)]
    problems, _ = compare_runs(ctrl, refc, seq, label=f"[{timing}]")
    assert_no_problems(problems)
    # The compensation is active (not a pass-through) on most steps and flagged on the bad ones.
    flags = []
    moved = 0
    c2 = indiquad.Controller(quad, gains, convention_checks=False, **timing)
    for m, r in seq:
        mm, rr = to_indiquad(m, r)
        o = c2.step(mm, rr)
        flags.append(o.latency_uncompensated)
        if np.all(np.isfinite(mm.position)):
            moved += int(np.linalg.norm(o.position_est - mm.position) > 1e-6)
    assert flags[20] and flags[90] and flags[150]
    assert not any(flags[30:80])
    assert moved > 150  # measured 223 and 234 of 240 steps


def test_agreement_with_latency_compensation_at_2_khz():
    """At 2 kHz eight control intervals share a history entry (MERGE_SPAN_S): ages up to 8 ms on
    top of the TCST's 18 ms latency and 9 ms lag (35 ms, more than 64 periods of 0.5 ms) are
    propagated, and the Rust step agrees with the reference."""
    timing = {"mocap_latency_s": 0.018, "mocap_velocity_lag_s": 0.009, "imu_delay_s": 0.0068, "encoder_delay_s": 0.0079}
    quad = indiquad.Quadrotor.racer()
    gains = indiquad.Gains.default(quad, rate_hz=2000.0)
    ctrl, refc = make_pair(quad, gains, rate_hz=2000.0, **timing)
    rng = np.random.default_rng(34)
    seq = make_sequence(rng, quad, 400, 1.0 / 2000.0, nan_steps=(150, 151))
    ages = rng.uniform(0.0, 0.008, len(seq))
    ages[300] = 1.0  # older than the history: flagged
    seq = [({**m, "mocap_age_s": float(a)}, r) for (m, r), a in zip(seq, ages)]
    problems, _ = compare_runs(ctrl, refc, seq, label="[2 kHz]")
    assert_no_problems(problems)
    c2 = indiquad.Controller(quad, gains, 2000.0, convention_checks=False, **timing)
    flags = [c2.step(*to_indiquad(m, r)).latency_uncompensated for m, r in seq]
    assert flags[300] and not any(flags[100:300]) and not any(flags[301:])
    assert sum(a + 0.027 > 64 * 0.0005 for a in ages[100:300]) > 50  # beyond an unmerged history (measured 65)


def test_agreement_after_reset():
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    ctrl, refc = make_pair(quad, gains)
    rng = np.random.default_rng(7)
    seq = make_sequence(rng, quad, 80, 1.0 / 500.0, nan_steps=(10,))
    problems, _ = compare_runs(ctrl, refc, seq, label="[before reset]")
    ctrl.reset()
    refc.reset()
    seq = make_sequence(rng, quad, 80, 1.0 / 500.0, nan_steps=(0, 1))
    more, _ = compare_runs(ctrl, refc, seq, label="[after reset]")
    assert_no_problems(problems + more)


@pytest.mark.parametrize("priority", [True, False])
def test_agreement_nondefault_vehicle_and_gains(priority):
    q0 = indiquad.Quadrotor.default()
    quad = dataclasses.replace(
        q0,
        mass_kg=1.37 * q0.mass_kg,
        inertia_kg_m2=np.array(q0.inertia_kg_m2) * 1.3
        + np.array([[0.0, 1e-4, -5e-5], [1e-4, 0.0, 2e-5], [-5e-5, 2e-5, 0.0]]),
        l_x_m=0.9 * q0.l_x_m,
        l_y_m=1.2 * q0.l_y_m,
        k_tau=1.1 * q0.k_tau,
        k_mu_z=0.8 * q0.k_mu_z,
        j_rz_kg_m2=2.0 * q0.j_rz_kg_m2,
        pwm_poly=np.array(q0.pwm_poly) * np.array([0.5, 1.1, 0.9]),
        pwm_min=0.05,
        pwm_max=0.95,
        motor_time_constant_s=0.021,
    )
    gains = indiquad.Gains(
        k_x=np.array([9.0, 11.0, 15.0]),
        k_v=np.array([5.0, 6.0, 9.0]),
        k_a=np.array([0.3, 0.4, 0.8]),
        k_xi=np.array([150.0, 170.0, 60.0]),
        k_xi_dot=np.array([25.0, 28.0, 12.0]),
        k_i_omega=3.0 * float(indiquad.Gains.default().k_i_omega) + 1e-4,
    )
    kw = dict(rate_hz=400.0, filter_cutoff_rad_s=120.0, gravity_m_s2=9.81, max_invalid_steps=10,
              newton_max_iter=5, newton_tol=1e-8, tau_min_m_s2=2.0)
    ctrl, refc = make_pair(quad, gains, indiquad.Features(saturation_priority=priority), **kw)
    rng = np.random.default_rng(12345)
    seq = make_sequence(rng, quad, 300, 1.0 / 400.0, k=1.125, yaw_rate=math.pi / 2, g=9.81,
                        nan_steps=(5, 77, 78), invalid_runs=((200, 14),))
    problems, n_failsafe = compare_runs(ctrl, refc, seq, label="[non-default]")
    assert n_failsafe == 14 - 10 + 1
    assert_no_problems(problems)


@pytest.mark.parametrize("limit", [math.inf, 1.0, 30.0])
def test_agreement_feedback_limit(limit):
    """The norm limit of eq. (17)'s feedback (docs step 3), off, tight and loose."""
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    ctrl, refc = make_pair(quad, gains, max_feedback_accel_m_s2=limit)
    seq = make_sequence(np.random.default_rng(11), quad, 120, 1.0 / 500.0, p_near=0.3)
    problems, _ = compare_runs(ctrl, refc, seq, label=f"[feedback limit {limit}]")
    assert_no_problems(problems)


@pytest.mark.parametrize("inversion_dt_s", [None, 1.0 / 500.0, 0.055])
@pytest.mark.parametrize("motor_time_constant_s", [0.030, 0.012])
def test_agreement_inversion_dt(inversion_dt_s, motor_time_constant_s):
    """The Delta t of eq. (34): the vehicle's motor time constant unless inversion_dt_s
    overrides it (doc, "Delta t of eq. 34")."""
    quad = dataclasses.replace(indiquad.Quadrotor.default(), motor_time_constant_s=motor_time_constant_s)
    gains = indiquad.Gains.default(quad)
    ctrl, refc = make_pair(quad, gains, inversion_dt_s=inversion_dt_s)
    assert refc.dt_inv == (motor_time_constant_s if inversion_dt_s is None else inversion_dt_s)
    rng = np.random.default_rng(34)
    seq = make_sequence(rng, quad, 150, 1.0 / 500.0, nan_steps=(30,))
    problems, _ = compare_runs(ctrl, refc, seq, label=f"[dt34 {inversion_dt_s} tau_m {motor_time_constant_s}]")
    assert_no_problems(problems)


@pytest.mark.parametrize("disabled", [None, "newton_inversion", "saturation_priority"])
def test_agreement_exact_hover_zero_iterations(disabled):
    """At exact hover the start point solves eq. (34): zero Newton iterations (the residual is
    checked before the first iteration), except with the linearised inversion (exactly one)."""
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    features = indiquad.Features()
    if disabled is not None:
        features = dataclasses.replace(features, **{disabled: False})
    ctrl, refc = make_pair(quad, gains, features)
    w_h = hover_speed(quad)
    meas = {"position": np.zeros(3), "velocity": np.zeros(3), "rotation": np.eye(3),
            "gyro": np.zeros(3), "accel": np.array([0.0, 0.0, -9.80665]),
            "motor_speeds": np.full(4, w_h)}
    ref = {"position": np.zeros(3), "velocity": np.zeros(3), "acceleration": np.zeros(3),
           "jerk": np.zeros(3), "snap": np.zeros(3), "yaw": 0.0, "yaw_rate": 0.0, "yaw_acc": 0.0}
    seq = [(meas, ref)] * 5
    problems, _ = compare_runs(ctrl, refc, seq, label=f"[exact hover, {disabled} off]")
    assert_no_problems(problems)
    out = ctrl.step(*to_indiquad(meas, ref))
    assert out.newton_iterations == (1 if disabled == "newton_inversion" else 0)
    assert out.allocation_priority == 0 and out.saturated_motors == 0


def test_agreement_failsafe_diagnostics():
    """In failsafe eq. (34) is not solved: iterations 0, residual 0, not converged, no
    saturation and no priority bits, in both implementations, also after saturated steps."""
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    ctrl, refc = make_pair(quad, gains, max_invalid_steps=3)
    rng = np.random.default_rng(8)
    seq = make_sequence(rng, quad, 60, 1.0 / 500.0, p_near=0.0, invalid_runs=((20, 30),))
    problems, n_failsafe = compare_runs(ctrl, refc, seq, label="[failsafe]")
    assert n_failsafe == 30 - 3 + 1
    assert_no_problems(problems)
    ctrl.reset()
    for i, (meas, ref) in enumerate(seq):
        out = ctrl.step(*to_indiquad(meas, ref))
        if out.failsafe:
            assert (out.newton_iterations, out.newton_residual, out.newton_converged,
                    out.saturated_motors, out.allocation_priority) == (0, 0.0, False, 0, 0), i


def test_agreement_free_fall_reference_and_degenerate_thrust():
    """Reference with a_ref = g i_z (free fall: tau_min guard, n = i_z) and a zero thrust vector."""
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    ctrl, refc = make_pair(quad, gains)
    g = 9.80665
    rng = np.random.default_rng(99)
    seq = make_sequence(rng, quad, 40, 1.0 / 500.0)
    for meas, ref in seq[10:25]:
        ref["acceleration"] = np.array([0.0, 0.0, g]) + rng.normal(0.0, 1e-3, 3) * (rng.uniform() < 0.5)
    problems, _ = compare_runs(ctrl, refc, seq, label="[free fall]")
    assert_no_problems(problems)


@pytest.mark.parametrize(
    "channel,value",
    [
        # the doc's "|a| > 1000", "|Omega| > 100" are read element-wise (norms are written ||.||)
        ("accel", np.array([700.0, 750.0, 0.0])),  # norm > 1000, every element < 1000: valid
        ("accel", np.array([0.0, -1000.5, 0.0])),  # one element > 1000: invalid
        ("gyro", np.array([70.0, 75.0, 0.0])),  # norm > 100, every element < 100: valid
        ("gyro", np.array([0.0, 0.0, 100.5])),  # one element > 100: invalid
        ("rotation", rotation_from_euler(0.1, -0.2, 0.3) * (1.0 + 2e-6)),  # valid, not exact
        ("motor_speeds", None),  # > 10 omega_max
        ("motor_speeds", "negative"),  # finite, within 10 omega_max: valid
    ],
)
def test_agreement_validation_thresholds(channel, value):
    """Edges of the validation rules of the doc (norm vs. element-wise, 10 omega_max, ...)."""
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    ctrl, refc = make_pair(quad, gains)
    rng = np.random.default_rng(3)
    seq = make_sequence(rng, quad, 12, 1.0 / 500.0)
    w_max = float(quad.omega_max_rad_s)
    if value is None:
        value = np.array([100.0, 100.0, 10.5 * w_max, 100.0])
    elif isinstance(value, str):
        value = np.array([-50.0, 300.0, 300.0, 300.0])
    for meas, _ in seq[4:8]:
        meas[channel] = value
    problems, _ = compare_runs(ctrl, refc, seq, label=f"[{channel} threshold]")
    assert_no_problems(problems)


def test_rotation_orthonormality_is_checked_at_construction():
    """The core flags rotations with max|R^T R - I| > 1e-2 (doc); indiquad.Measurement refuses
    exactly those (same tolerance, read from the core) and a reflection (det < 0)."""
    kw = dict(position=np.zeros(3), velocity=np.zeros(3), gyro=np.zeros(3), accel=np.zeros(3), motor_speeds=np.zeros(4))
    indiquad.Measurement(rotation=np.diag([1.0, 1.0, 1.004]), **kw)  # 8.0e-3: within the tolerance
    for R in (np.diag([1.0, 1.0, 1.006]), np.diag([1.0, 1.0, -1.0])):  # 1.2e-2; a reflection
        with pytest.raises(indiquad.NotOrthonormalError) as ei:
            indiquad.Measurement(rotation=R, **kw)
        assert "rotation" in str(ei.value)


def test_agreement_integrator_limits():
    """Large K_I_omega and a PWM map that is negative at low speed, so that the eq. (35)
    integrators hit both the conditional-integration rule and the +-(zeta_max - zeta_min) clamp."""
    q0 = indiquad.Quadrotor.default()
    quad = dataclasses.replace(q0, pwm_poly=np.array(q0.pwm_poly) + np.array([-0.6, 0.0, 0.0]))
    gains = dataclasses.replace(indiquad.Gains.default(quad), k_i_omega=0.2)
    ctrl, refc = make_pair(quad, gains)
    rng = np.random.default_rng(2718)
    seq = make_sequence(rng, quad, 300, 1.0 / 500.0, p_near=0.3)
    clamp_hits = 0
    problems = []
    for i, (meas, ref) in enumerate(seq):
        p, more = compare_runs(ctrl, refc, [(meas, ref)], label=f"[integrator] step {i}:")
        problems += p
        clamp_hits += int(np.any(np.abs(refc.integrator) >= refc.pwm_max - refc.pwm_min))
        np.testing.assert_allclose(np.asarray(ctrl.motor_integrals, float), refc.integrator,
                                   rtol=RTOL, atol=ATOL)
    assert clamp_hits > 0
    assert_no_problems(problems)


def test_agreement_near_measured_pitch_singularity():
    """Measured pitch at / near +-90 deg: the guarded cos(theta) in S and S_dot (eqs. 28, 30)."""
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    ctrl, refc = make_pair(quad, gains)
    rng = np.random.default_rng(4242)
    seq = make_sequence(rng, quad, 60, 1.0 / 500.0, p_near=0.0)
    pitches = [math.pi / 2, math.pi / 2 - 1e-4, -math.pi / 2 + 1e-5, math.pi / 2 - 2e-3, -math.pi / 2]
    for j, (meas, _) in enumerate(seq[5:55]):
        theta = pitches[j % len(pitches)]
        meas["rotation"] = rotation_from_euler(rng.uniform(-3, 3), theta, rng.uniform(-3, 3))
    problems, _ = compare_runs(ctrl, refc, seq, label="[pitch singular]")
    assert_no_problems(problems)


@pytest.mark.parametrize("with_f_ext", [False, True])
def test_sideways_reference_thrust_is_finite_and_conditioned(with_f_ext):
    """Reference thrust nearly horizontal (phi_ref -> +-90 deg, |cos phi_ref| < 1e-3: guarded
    1/cos(phi) in (10), (13)).  C of eq. (14) then has condition number ~1/|cos phi|, and the
    feed-forward scales like 1/cos^2: the two implementations can only agree to rounding times
    cond(C)^2, which is the tolerance used for every output downstream of xi_ref_ddot.  At
    exactly 90 deg (cond ~1e16) only finiteness and the PWM limits are checked."""
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    # With flatness_with_f_ext the reference thrust also contains f_ext/m, so the sideways
    # construction below hits the singular phi_ref exactly only with that switch off.
    ctrl, refc = make_pair(quad, gains, indiquad.Features(flatness_with_f_ext=with_f_ext),
                            attitude="euler")
    rng = np.random.default_rng(77)
    g = 9.80665
    seq = make_sequence(rng, quad, 40, 1.0 / 500.0, p_near=1.0)
    for j, (meas, ref) in enumerate(seq):
        if j >= 5 and j % 2:
            side = rng.choice([-1.0, 1.0]) * rng.uniform(5.0, 20.0)
            psi = ref["yaw"]
            dz = [-1e-3, -5e-4, 0.0, 1e-9][(j // 2) % 4]
            ref["acceleration"] = np.array([side * math.cos(psi + math.pi / 2),
                                            side * math.sin(psi + math.pi / 2), g + dz])
    downstream = {"xi_ref_ddot", "angular_accel_cmd", "moment_cmd", "pwm", "motor_speed_cmd",
                  "newton_residual"}
    for meas, ref in seq:
        m, r = to_indiquad(meas, ref)
        out, exp = ctrl.step(m, r), refc.step(m, r)
        cond = float(np.linalg.cond(refc.last_feedforward["C"]))  # C of this step's t_ref
        for name in FLOAT_OUTPUTS:
            got = np.asarray(getattr(out, name), float)
            assert np.all(np.isfinite(got)), name
        pwm = np.asarray(out.pwm)
        assert np.all(pwm >= quad.pwm_min) and np.all(pwm <= quad.pwm_max)
        if cond > 1e6:
            continue
        for name in FLOAT_OUTPUTS:
            rtol = max(RTOL, 1e-15 * cond**2) if name in downstream else RTOL
            np.testing.assert_allclose(np.asarray(getattr(out, name), float), exp[name],
                                       rtol=rtol, atol=ATOL, err_msg=f"{name} (cond(C)={cond:.3g})")


def loop_flat_output(t, radius=1.5, rate=3.0, lean=0.35):
    """A vertical loop (circle in a plane leaning `lean` rad out of the x-z plane) at constant
    angular rate, with analytic derivatives: the reference thrust axis goes through inverted,
    so the quaternion law's heading changes chart twice a lap with a nonzero twist."""
    u = np.array([1.0, 0.0, 0.0])
    w = np.array([0.0, math.sin(lean), math.cos(lean)])  # "up" in the loop plane is -w
    def d(n):
        c, s = math.cos(rate * t + n * math.pi / 2), math.sin(rate * t + n * math.pi / 2)
        k = rate**n
        p = radius * (k * s * u + (k * c - (1.0 if n == 0 else 0.0)) * w)
        return p
    return {"position": d(0), "velocity": d(1), "acceleration": d(2), "jerk": d(3), "snap": d(4),
            "yaw": 0.2, "yaw_rate": 0.0, "yaw_acc": 0.0}


def test_agreement_through_inverted_flight():
    """Both laws' implementations on a loop reference (quaternion law only: the Euler law is
    singular there), with the attitude near the reference attitude, through both chart switches."""
    from reference import quaternion_reference as qref

    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    ctrl, refc = make_pair(quad, gains, indiquad.Features(flatness_with_f_ext=False))
    rng = np.random.default_rng(2021)
    g, dt = 9.80665, 1.0 / 500.0
    heading = qref.ReferenceHeading()
    seq, souths, rates, tilt_rates = [], [], [], []
    for i in range(1100):  # 2.2 s: one lap at 3 rad/s, plus a bit
        ref = loop_flat_output(i * dt)
        t = ref["acceleration"] - g * qref.E3
        psi_c, psi_d, psi_dd = heading.step(qref.body_z(t, qref.E3), qref.body_z_rate(t, ref["jerk"], 1.0),
                                            ref["yaw"], 0.0, 0.0, dt)
        souths.append(heading.south)
        R_ref, om, _, _ = qref.feedforward(t, ref["jerk"], ref["snap"], heading.south, psi_c, psi_d, psi_dd, 1.0)
        rates.append(float(np.linalg.norm(om)))
        n = t / np.linalg.norm(t)
        tilt_rates.append(float(np.linalg.norm(ref["jerk"] - n * (n @ ref["jerk"]))) / float(np.linalg.norm(t)))
        a = rng.normal(0.0, 0.02, 3)
        K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        th = float(np.linalg.norm(a))
        R = R_ref @ (np.eye(3) + math.sin(th) / th * K + (1 - math.cos(th)) / th**2 * K @ K)
        w_trim = hover_speed(quad, g) * math.sqrt(float(np.linalg.norm(t)) / g)
        meas = {"position": ref["position"] + rng.normal(0.0, 0.01, 3),
                "velocity": ref["velocity"] + rng.normal(0.0, 0.02, 3), "rotation": R,
                "gyro": om + rng.normal(0.0, 0.02, 3), "accel": R.T @ t + rng.normal(0.0, 0.2, 3),
                "motor_speeds": np.clip(np.full(4, w_trim) + rng.normal(0.0, 5.0, 4),
                                        quad.omega_min_rad_s, quad.omega_max_rad_s)}
        seq.append((meas, ref))
    switches = sum(a != b for a, b in zip(souths, souths[1:]))
    assert switches == 2, switches
    problems, _ = compare_runs(ctrl, refc, seq, label="[loop]")
    assert_no_problems(problems)
    # No singular point on the way: on the active chart 1 + b'_3 >= 0.5, so the twist rate is at
    # most 2 |b_dot| and |Omega_ref| <= sqrt(5) |b_dot| (yaw rate 0 here), whatever the attitude.
    assert all(r <= math.sqrt(5.0) * bd + 1e-9 for r, bd in zip(rates, tilt_rates)), max(rates)


@pytest.mark.parametrize("attitude", ["quaternion", "euler"])
def test_agreement_with_adaptive_indi(attitude):
    """Adaptive INDI (doc "Adaptive INDI", tests/reference/adaptive_reference.py): the estimates
    and every output agree step by step, through the settling, updates, invalid inputs (which
    freeze the estimator) and the failsafe."""
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    ctrl, refc = make_pair(quad, gains, attitude=attitude, adapt_effectiveness=True)
    rng = np.random.default_rng(1414)
    seq = make_sequence(rng, quad, 700, 1.0 / 500.0, nan_steps=(300, 301, 420),
                        invalid_runs=((520, 30),))
    problems, n_failsafe = [], 0
    moved = False
    for i, (meas, ref) in enumerate(seq):
        m, r = to_indiquad(meas, ref)
        out, exp = ctrl.step(m, r), refc.step(m, r)
        n_failsafe += bool(exp["failsafe"])
        for name in ("effectiveness_est", "torque_effectiveness_est", "motor_time_constant_est_s", "pwm",
                     "motor_speed_cmd", "mu_ext_est"):
            got, want = np.asarray(getattr(out, name), float), np.asarray(exp[name], float)
            if not np.allclose(got, want, rtol=RTOL, atol=ATOL):
                problems.append(f"step {i} {name}: rust={got!r} ref={want!r}")
        for name in EXACT_OUTPUTS:
            if int(getattr(out, name)) != int(exp[name]):
                problems.append(f"step {i} {name}: rust={getattr(out, name)!r} ref={exp[name]!r}")
        if i < 250:  # settling: nothing learnt
            assert np.all(np.asarray(out.effectiveness_est) == 1.0), i
        moved |= bool(np.any(np.asarray(out.effectiveness_est) != 1.0))
    assert_no_problems(problems)
    assert n_failsafe == 30 - 25 + 1, n_failsafe
    assert moved  # the sequence excites the estimator: the comparison is not of constants


def test_agreement_of_the_motor_time_constants() -> None:
    """The motor time-constant row (doc "Motor time constants") against the numpy reference, on
    steps near the reference (mostly unsaturated, so that samples enter) long enough that the
    estimate leaves the model's value (500 samples after the 250 settling steps), with one
    invalid step and a saturated stretch freezing it on the way."""
    quad, gains = indiquad.Quadrotor.default(), indiquad.Gains.default()
    ctrl, refc = make_pair(quad, gains, adapt_effectiveness=True)
    rng = np.random.default_rng(2718)
    seq = make_sequence(rng, quad, 1400, 1.0 / 500.0, nan_steps=(900,), p_near=1.0)
    problems, moved = [], False
    for i, (meas, ref) in enumerate(seq):
        m, r = to_indiquad(meas, ref)
        out, exp = ctrl.step(m, r), refc.step(m, r)
        got, want = np.asarray(out.motor_time_constant_est_s, float), exp["motor_time_constant_est_s"]
        if not np.allclose(got, want, rtol=RTOL, atol=1e-12):
            problems.append(f"step {i}: rust={got!r} ref={want!r}")
        moved |= bool(np.any(got != quad.motor_time_constant_s))
    assert_no_problems(problems)
    assert moved, "the estimate never left the model's tau_m: the comparison was of constants"


def test_every_output_field_is_classified():
    """A new ControlOutput field (the table in indi-py/src/controller.rs) must be compared here
    or listed in NOT_COMPARED with a reason."""
    lists = [FLOAT_OUTPUTS, EXACT_OUTPUTS, RESIDUAL_OUTPUTS, list(NOT_COMPARED)]
    every = [name for names in lists for name in names]
    assert len(every) == len(set(every)), "a field is in two lists"
    assert set(every) == set(indiquad.ControlOutput.FIELDS)
