"""TCST Section IV response analysis against small-signal responses of the simulated loop.

A check that does not come from ``docs/controller-step.md``: the transfer functions below are
built from the linearised equations of Tal & Karaman, IEEE TCST 29(3) 2021, Sec. IV, and
nothing else:

* (37) ``a_x = −g θ + f_x/m``, (38) ``J_yy q̇ = μ_y + μ_y,ext``;
* (39) the linearised eq. (20): ``−g θ_e = −g θ_f + a_c − (a_x)_f + g θ`` — the filter cancels,
  ``θ_e = −a_c/g + H f_x/(m g) − θ``;
* (40) ``α_c = k_θ θ_e + k_q (q_ref − q_f) + α_ref``, ``q_ref = −j_x/g``, ``α_ref = −s_x/g``;
* (44), (45) the angular-acceleration loop: ``α = M α_c + J_yy⁻¹ (1 − H M) μ_y,ext``; with the
  modelling error ε of (46), ``α/α_c = ε M / (1 + (ε − 1) H M)`` (47);
* (17) closed around it, ``a_c = K_x (x_ref − x) + K_v (v_ref − v) + a_ref`` (K_a = 0);
* with ``K_x = K_v = 0`` this is eq. (50) as printed:
  ``a_x/a_x,ref = M (s² + k_q s + k_θ) / (s² + k_q H M s + k_θ M)``.

H is the Butterworth-2 of the paper, ``ω_c² / (s² + √2 ω_c s + ω_c²)`` at the controller's
cutoff. M = ω/ω_c is the motor (control) dynamics: eq. (32)'s first-order motor (τ_m) inside the
eq. (36) speed loop, whose integrator ``K_Iω ∫(ω_c − ω)`` acts through the ESC polynomial's slope
p'(ω₀) at hover: ``k_I = K_Iω / p'(ω₀)``, ``ω̇ τ_m = ω_c + k_I ∫(ω_c − ω) − ω``, so
``M = (s + k_I) / (τ_m s² + s + k_I)`` (k_I = 5 rad/s with the default gains). The controller
is sampled: its command is held for one period, modelled as the half-period delay
``e^{−s Δt/2}`` on M; every sensor of the plant is sampled at the control rate with no delay.
With ``unfiltered_rate_feedback`` (on by default, not in the paper) the damping term of (40)
uses the unfiltered gyro: ``q_f`` → ``q``.

The measurement: the Rust simulator (``indiquad.simulate``, the ideal plant, RK4) flying
small multi-sine excitations — a reference ``x_ref(t)`` with its analytic derivatives, or an
external moment ``μ_y(t)`` and force ``f_y(t)`` as a staircase of scheduled ``Disturbance``
steps — and the complex
gain at each excitation frequency fitted by least squares over a whole number of periods after
the transients have decayed. The amplitudes are small (≤ 0.02 m/s² and ≤ 0.2 rad/s² per
reference component, 0.004 N·m and 0.02 N per disturbance component); a fifth of them changes
the fitted gains by < 0.03 % (``fly_reference(..., scale=0.2)``), so the responses are linear.

Tolerances (measured gain/phase errors in each test's comment) are about 2× the largest
measured error; each test also checks that the model with one parameter wrong — the filter
cutoff at 24 Hz instead of 30, τ_m ± 20 %, the motor integrator left out, the hold delay left
out, H on the wrong damping path — misses the measurement by more than the tolerance wherever
that parameter enters the response, so that the tolerance discriminates. (The stored text of
the paper has lost its ε glyphs and some parentheses; where that matters, (47) and (50), the
test says which reading the measurement supports.)
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

iq = pytest.importorskip("indiquad")
Hover = iq.trajectories.Hover

G = iq.STANDARD_GRAVITY_M_S2
RATE_HZ = 500.0
PLANT_HZ = 4000.0
WINDOW_S = 4.0  # fit window: the excitation frequencies are multiples of 1/WINDOW_S
ALL_BUT_DAMPING = ("cutoff 24 Hz instead of 30", "tau_m -20 %", "tau_m +20 %", "no motor lag",
                   "no eq. (36) integrator", "no hold delay")
FREQS_HZ = np.array([0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0])


# --------------------------------------------------------------------------------------------
# The paper's linearised loop
# --------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Loop:
    """Parameters of the linearised forward/pitch loop of TCST Sec. IV."""

    k_theta: float
    k_q: float
    k_x: float
    k_v: float
    mass_kg: float
    j_yy: float
    cutoff_rad_s: float
    tau_m_s: float
    k_i: float  # eq. (36) integrator as seen by the motor speed [rad/s]
    hold_s: float  # half a control period
    filtered_damping: bool  # the paper's q_f in (40); False: unfiltered_rate_feedback

    @classmethod
    def of(cls, quad, gains, rate_hz: float, features, cutoff_rad_s: float = 188.5) -> Loop:
        w0 = np.sqrt(quad.mass_kg * G / (4.0 * quad.k_tau))  # hover speed
        p = quad.pwm_poly
        assert np.all(gains.k_a == 0.0)
        return cls(
            k_theta=float(gains.k_xi[1]), k_q=float(gains.k_xi_dot[1]),
            k_x=float(gains.k_x[0]), k_v=float(gains.k_v[0]),
            mass_kg=float(quad.mass_kg), j_yy=float(quad.inertia_kg_m2[1, 1]),
            cutoff_rad_s=cutoff_rad_s, tau_m_s=float(quad.motor_time_constant_s),
            k_i=float(gains.k_i_omega / (p[1] + 2.0 * p[2] * w0)),
            hold_s=0.5 / rate_hz, filtered_damping=not features.unfiltered_rate_feedback,
        )

    def h(self, s: np.ndarray) -> np.ndarray:
        wc = self.cutoff_rad_s
        return wc**2 / (s**2 + np.sqrt(2.0) * wc * s + wc**2)

    def m(self, s: np.ndarray) -> np.ndarray:
        return (s + self.k_i) / (self.tau_m_s * s**2 + s + self.k_i) * np.exp(-s * self.hold_s)

    def response(self, s: np.ndarray, x_ref=0.0, f_x=0.0, mu_y=0.0) -> tuple[np.ndarray, np.ndarray]:
        """(X, Θ) at s for inputs X_ref, F_x [N], M_y [N·m]: (37)–(40), (44)–(45), (17)."""
        H, M = self.h(s), self.m(s)
        hq = H if self.filtered_damping else 1.0
        P = self.k_x + self.k_v * s  # position feedback of (17)
        # (37): s² X + g Θ = F/m
        a11, a12, b1 = s**2, G, f_x / self.mass_kg
        # (38)+(44)+(45): s² Θ = M α_c + (1 − H M) M_y / J, α_c from (40) with θ_e from (39)
        a21 = -M * self.k_theta * P / G
        a22 = s**2 + M * self.k_theta + M * self.k_q * hq * s
        b2 = M * (-(self.k_theta * (P + s**2) + self.k_q * s**3 + s**4) * x_ref / G
                  + self.k_theta * H * f_x / (self.mass_kg * G)) + (1.0 - H * M) * mu_y / self.j_yy
        det = a11 * a22 - a12 * a21
        return (b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det

    def eq50(self, s: np.ndarray) -> np.ndarray:
        """Eq. (50) as printed (K_x = K_v = 0, q_f = H q)."""
        H, M = self.h(s), self.m(s)
        return M * (s**2 + self.k_q * s + self.k_theta) / (s**2 + self.k_q * H * M * s + self.k_theta * M)


def perturbed(loop: Loop) -> dict[str, Loop]:
    """The model with one thing wrong."""
    return {
        "cutoff 24 Hz instead of 30": dataclasses.replace(loop, cutoff_rad_s=loop.cutoff_rad_s * 0.8),
        "tau_m -20 %": dataclasses.replace(loop, tau_m_s=loop.tau_m_s * 0.8),
        "tau_m +20 %": dataclasses.replace(loop, tau_m_s=loop.tau_m_s * 1.2),
        "no motor lag": dataclasses.replace(loop, tau_m_s=1e-9),
        "no eq. (36) integrator": dataclasses.replace(loop, k_i=0.0),
        "no hold delay": dataclasses.replace(loop, hold_s=0.0),
        "H on the other damping path": dataclasses.replace(loop, filtered_damping=not loop.filtered_damping),
    }


# --------------------------------------------------------------------------------------------
# Measurement
# --------------------------------------------------------------------------------------------
def phases(n: int) -> np.ndarray:
    """Schroeder phases: a multi-sine with a low crest factor."""
    k = np.arange(1, n + 1)
    return -np.pi * k * (k - 1) / n


class MultiSine:
    """x_ref(t) = Σ A_k sin(ω_k t + φ_k) along i_x, with its derivatives to snap."""

    def __init__(self, amps: np.ndarray, omegas: np.ndarray) -> None:
        self.amps, self.omegas, self.phi = amps, omegas, phases(len(omegas))

    def flat_output(self, t: float):
        arg = self.omegas * t + self.phi
        s, c, w, a = np.sin(arg), np.cos(arg), self.omegas, self.amps
        e = np.array([1.0, 0.0, 0.0])
        return iq.FlatOutput(
            position=e * np.sum(a * s), velocity=e * np.sum(a * w * c),
            acceleration=-e * np.sum(a * w**2 * s), jerk=-e * np.sum(a * w**3 * c),
            snap=e * np.sum(a * w**4 * s),
        )


def fitted_gains(t: np.ndarray, y: np.ndarray, omegas: np.ndarray, t_from: float) -> np.ndarray:
    """Complex amplitudes Z_k of y ≈ Σ Im(Z_k e^{j(ω_k t + φ_k)}) + const over t ≥ t_from."""
    sel = t >= t_from - 1e-9
    arg = omegas[None, :] * t[sel, None] + phases(len(omegas))[None, :]
    a = np.column_stack([np.sin(arg), np.cos(arg), np.ones(sel.sum())])
    c, *_ = np.linalg.lstsq(a, y[sel], rcond=None)
    n = len(omegas)
    return c[:n] + 1j * c[n:2 * n]


def plant() -> iq.Plant:
    return iq.Plant.ideal().replace(imu_rate_hz=RATE_HZ, mocap_rate_hz=RATE_HZ, encoder_rate_hz=RATE_HZ, plant_rate_hz=PLANT_HZ)


def errors(measured: np.ndarray, model: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relative gain error and phase error [deg] of measured against model."""
    r = measured / model
    return np.abs(r) - 1.0, np.degrees(np.angle(r))


def assert_matches(measured, model, loop: Loop, model_of, gain_tol: float, phase_tol_deg: float, catches: tuple[str, ...]) -> None:
    """Measured within the tolerances of the model, and each wrong model named in ``catches``
    (keys of :func:`perturbed`) outside them somewhere."""
    gain_err, phase_err = errors(measured, model)
    table = "\n".join(
        f"  {f:5.2f} Hz: gain {abs(m):.4f} vs {abs(p):.4f} ({100 * g:+.2f} %), phase "
        f"{np.degrees(np.angle(m)):8.2f} vs {np.degrees(np.angle(p)):8.2f} ({e:+.2f}°)"
        for f, m, p, g, e in zip(FREQS_HZ, measured, model, gain_err, phase_err)
    )
    assert np.all(np.abs(gain_err) < gain_tol) and np.all(np.abs(phase_err) < phase_tol_deg), table
    # The tolerance discriminates: each wrong model misses somewhere.
    for name in catches:
        g, p = errors(measured, model_of(perturbed(loop)[name]))
        assert np.max(np.abs(g)) > gain_tol or np.max(np.abs(p)) > phase_tol_deg, f"{name} passes too:\n{table}"


# --------------------------------------------------------------------------------------------
# Reference tracking: eq. (50), and the full loop with (17)
# --------------------------------------------------------------------------------------------
def fly_reference(quad, gains, features, settle_s: float, scale: float = 1.0) -> np.ndarray:
    """The measured a_x/a_x,ref (= x/x_ref) at FREQS_HZ (``scale``: of the amplitudes, for
    the linearity check of the module docstring)."""
    omegas = 2.0 * np.pi * FREQS_HZ
    # ≤ 0.02 m/s² and ≤ 0.2 rad/s² of α_ref = s_x/g per component (five times more moves the
    # 16 Hz gain by 0.5 %: products of the large low-frequency components).
    amps = scale * np.minimum(0.02 / omegas**2, 0.2 * G / omegas**4)
    flight = iq.simulate(MultiSine(amps, omegas), quad=quad, gains=gains, plant=plant(),
                         duration_s=settle_s + WINDOW_S, rate_hz=RATE_HZ, features=features)
    z = fitted_gains(flight.time_s, flight.acceleration_m_s2[:, 0], omegas, settle_s)
    return z / (-amps * omegas**2)


def test_eq50_acceleration_tracking_as_printed() -> None:
    """Eq. (50) itself: the paper's damping on the filtered gyro, no position feedback
    (K_x = K_v = 0, so a_c = a_ref). Measured from 0.5 to 16 Hz: gain within 0.74 % (6 Hz),
    phase within 0.44° (4 Hz) — the sampled loop is not exactly the continuous one with a
    half-period delay; tolerance 1.5 % and 0.88° (2×). The nearest wrong model,
    the hold delay left out, misses by 5.3 % and 6°; the cutoff at 24 Hz by 9.7 % and 5°. The
    slowest pole is at −5.3 rad/s: 2 s of settling (4 s gives the same gains to 0.01 %).
    The stored text of (50) has lost its parentheses; read as M s² + k_q s + k_θ, its numerator
    misses the measurement by up to 45 % and 24°, so the numerator is M (s² + k_q s + k_θ), as
    the composed loop gives."""
    quad = iq.Quadrotor.default()
    gains = dataclasses.replace(iq.Gains.default(quad, rate_hz=RATE_HZ), k_x=np.zeros(3), k_v=np.zeros(3))
    features = iq.Features(unfiltered_rate_feedback=False)
    measured = fly_reference(quad, gains, features, settle_s=2.0)
    loop = Loop.of(quad, gains, RATE_HZ, features)
    s = 2j * np.pi * FREQS_HZ
    # The composed loop reduces to eq. (50) when K_x = K_v = 0 (a_x = −g Θ, X = −g Θ / s²).
    x, _ = loop.response(s, x_ref=1.0)
    np.testing.assert_allclose(x, loop.eq50(s), rtol=1e-12)
    assert_matches(measured, loop.eq50(s), loop, lambda lp: lp.eq50(s), gain_tol=0.015, phase_tol_deg=0.88,
                   catches=ALL_BUT_DAMPING)


def test_full_loop_reference_tracking_in_the_default_configuration() -> None:
    """x/x_ref of the whole forward channel with the default gains and features (damping on the
    unfiltered gyro): (17) closed around (39)–(45). The loop has a lightly damped pole pair,
    −0.87 ± 10.1j rad/s (ζ = 0.087, the position/tilt cascade with 30 ms motors; −0.50 ± 9.6j
    even with ideal motors), nearly cancelled by zeros in x/x_ref (the dip to 0.6 at 1.5 Hz):
    the start's transient needs 6 s to fall below 0.1 % of the fitted gains. Measured: gain
    within 0.66 % (6 Hz), phase within 0.48° (4 Hz); tolerance 1.3 % and 0.96° (2×). H does not enter
    this response (the filter cancels in (39) and the damping is unfiltered), so the cutoff is
    checked by the disturbance test; here the nearest wrong model, the hold delay left out,
    misses by 4.6 % and 6.1°, the filter on the damping path by 34 % and 18°."""
    quad = iq.Quadrotor.default()
    gains = iq.Gains.default(quad, rate_hz=RATE_HZ)
    features = iq.Features()
    measured = fly_reference(quad, gains, features, settle_s=6.0)
    loop = Loop.of(quad, gains, RATE_HZ, features)
    s = 2j * np.pi * FREQS_HZ
    x, _ = loop.response(s, x_ref=1.0)
    assert_matches(measured, x, loop, lambda lp: lp.response(s, x_ref=1.0)[0], gain_tol=0.013, phase_tol_deg=0.96,
                   catches=(*ALL_BUT_DAMPING[1:], "H on the other damping path"))


# --------------------------------------------------------------------------------------------
# Disturbance rejection: eq. (45), and the full loop
# --------------------------------------------------------------------------------------------
PIECE_S = 0.004  # the moment is a staircase of Disturbance steps this long


def staircase(moment_amps: np.ndarray, force_amps: np.ndarray, omegas: np.ndarray, duration_s: float) -> tuple:
    """μ_y(t) = Σ B_k sin(ω_k t + φ_k) [N·m] and f_y(t) = Σ C_k sin(ω_k t + φ_k) [N] as steps of
    PIECE_S, each at the value of its midpoint (fundamental: sinc(ω PIECE_S / 2) times the
    sine, no phase shift). The steps start a quarter plant step late so that no RK4 stage falls
    on an edge."""
    phi = phases(len(omegas))
    edges = np.arange(0.0, duration_s + PIECE_S, PIECE_S) + 0.25 / PLANT_HZ
    sines = np.sin(omegas[None, :] * (edges[:-1, None] + 0.5 * PIECE_S) + phi[None, :])
    mu, f = sines @ moment_amps, sines @ force_amps
    return tuple(iq.Disturbance(a, b, np.array([0.0, fy, 0.0]), np.array([0.0, m, 0.0]))
                 for a, b, fy, m in zip(edges[:-1], edges[1:], f, mu))


def test_eq45_disturbance_rejection() -> None:
    """A multi-sine external pitch moment and lateral force at hover, default configuration.
    Three responses:

    * eq. (44)–(45) on their own, from the logged signals: α − M α_c = J⁻¹ (1 − H M) μ_y,ext,
      with α from the true body rate and α_c the commanded angular acceleration (whatever the
      outer loops made of it);
    * x/μ_y of the whole loop, (17) and (39)–(45), from the true acceleration (a position fit
      is spoiled by a drift of the 16 Hz response's few nanometres);
    * y/f_y of the whole loop, the force entering (37) and, through the filtered accelerometer,
      (39): measured within 0.92 % and 0.58°; tolerance 1.83 % and 1.16°. The force path is
      barely sensitive to H and the hold (the cutoff at 24 Hz misses by 1.2 %, the hold by
      1.8 %: caught by the moment responses, not here); τ_m ± 20 % misses by 9–11 %.

    Measured: (44)–(45) within 1.73 % and 2.23°, x/μ within 1.2 % and 2.07° (largest at
    0.5 Hz, where 1 − H M is 0.07 and a 0.1 % error of H M shows; from 1 Hz up within 1.2 % and
    1.2°); tolerances 3.4 % / 4.45° and 2.4 % / 4.1° (2×). The
    cutoff at 24 Hz misses by 8 % and 5.2°, the hold delay left out by 6.6 %; the filter on the
    damping path leaves (44)–(45) alone and misses x/μ by 35 %. The moment starts at t = 0 and
    excites the ζ = 0.087 pole pair: 6 s of settling (9 s moves the gains by < 0.3 %)."""
    quad = iq.Quadrotor.default()
    gains = iq.Gains.default(quad, rate_hz=RATE_HZ)
    features = iq.Features()
    omegas = 2.0 * np.pi * FREQS_HZ
    amps = np.full(len(omegas), 0.004)  # N·m: ≤ 0.6 rad/s² of J⁻¹ μ per component
    settle_s = 6.0
    duration_s = settle_s + WINDOW_S
    force_amps = np.full(len(omegas), 0.02)  # N: 0.02 m/s² per component
    p = plant().replace(disturbances=staircase(amps, force_amps, omegas, duration_s))
    flight = iq.simulate(Hover(), quad=quad, gains=gains, plant=p, duration_s=duration_s, rate_hz=RATE_HZ, features=features)
    mu = amps * np.sinc(omegas * PIECE_S / (2.0 * np.pi))  # the staircase's fundamental
    t, s = flight.time_s, 1j * omegas
    loop = Loop.of(quad, gains, RATE_HZ, features)
    alpha = s * fitted_gains(t, flight.body_rate_rad_s[:, 1], omegas, settle_s)
    alpha_c = fitted_gains(t, flight.cmd_angular_accel_rad_s2[:, 1], omegas, settle_s)
    x = fitted_gains(t, flight.acceleration_m_s2[:, 0], omegas, settle_s) / s**2 / mu
    # f_y drives the roll/y channel, whose gains equal the pitch/x ones; J does not enter Y/F.
    assert gains.k_x[0] == gains.k_x[1] and gains.k_xi[0] == gains.k_xi[1] and gains.k_xi_dot[0] == gains.k_xi_dot[1]
    f = force_amps * np.sinc(omegas * PIECE_S / (2.0 * np.pi))
    # From the velocity: the logged acceleration carries the staircase's direct feedthrough
    # f/m as sampled, 1 ms after each piece's midpoint (−5.4° at 16 Hz).
    y = fitted_gains(t, flight.velocity_m_s[:, 1], omegas, settle_s) / s / f

    def eq45(lp: Loop) -> np.ndarray:
        return (1.0 - lp.h(s) * lp.m(s)) / lp.j_yy

    def residual(lp: Loop) -> np.ndarray:
        """(α − M α_c)/μ: the response eq. (45) predicts, with that model's M."""
        return (alpha - lp.m(s) * alpha_c) / mu

    assert_matches(residual(loop), eq45(loop), loop,
                   # a wrong M changes the measured residual too: compare residual(lp) with eq45(lp)
                   lambda lp: residual(loop) * eq45(lp) / residual(lp),
                   gain_tol=0.034, phase_tol_deg=4.45, catches=ALL_BUT_DAMPING)
    assert_matches(x, loop.response(s, mu_y=1.0)[0], loop, lambda lp: lp.response(s, mu_y=1.0)[0],
                   gain_tol=0.024, phase_tol_deg=4.1, catches=(*ALL_BUT_DAMPING, "H on the other damping path"))
    assert_matches(y, loop.response(s, f_x=1.0)[0], loop, lambda lp: lp.response(s, f_x=1.0)[0],
                   gain_tol=0.0183, phase_tol_deg=1.16,
                   catches=("tau_m -20 %", "tau_m +20 %", "no motor lag", "no eq. (36) integrator", "H on the other damping path"))


# --------------------------------------------------------------------------------------------
# Closed-form facts: hover, constant disturbances
# --------------------------------------------------------------------------------------------
def test_hover_is_an_equilibrium() -> None:
    """At the hover reference in the ideal plant nothing moves: every motor at
    sqrt(m g / 4 k_τ), zero external-force estimate, zero error. Measured: motor speeds and
    position exactly, f̂_ext 1.7e-15 N; the bounds are rounding-level (1e-12), not 2×."""
    quad = iq.Quadrotor.default()
    flight = iq.simulate(Hover(), quad=quad, plant=plant(), duration_s=2.0, rate_hz=RATE_HZ)
    w0 = np.sqrt(quad.mass_kg * G / (4.0 * quad.k_tau))
    np.testing.assert_allclose(flight.motor_speed_rad_s, w0, rtol=1e-12)
    np.testing.assert_allclose(flight.cmd_motor_speed_rad_s, w0, rtol=1e-12)
    assert np.abs(flight.position_m).max() < 1e-12
    assert np.abs(flight.f_ext_est_n).max() < 1e-12


@pytest.mark.parametrize("incremental", [True, False])
def test_constant_disturbances_are_rejected_exactly(incremental: bool) -> None:
    """TCST Sec. IV-A, Fig. 7: a constant force f_y and a constant pitch moment μ_y from t = 0.5 s.
    INDI (both loops incremental) returns to zero error without integral action, and its eq. (18)
    estimate equals the force; the non-incremental controller (linear and angular INDI off, the
    paper's eq. (43)) keeps the closed-form steady errors of (17) and (40):
    y = f_y / (m K_y) (the force is never compensated) and x = −g μ_y / (J_yy k_θ K_x) (the moment
    is held by an attitude error, and the position loop holds the tilt at zero).
    After 12 s the ζ = 0.087 transient has decayed to 2e-4 of its peak."""
    quad = iq.Quadrotor.default()
    gains = iq.Gains.default(quad, rate_hz=RATE_HZ)
    f_y, mu_y = 0.3, 0.004
    p = plant().replace(disturbances=(iq.Disturbance(0.5, 1e3, np.array([0.0, f_y, 0.0]), np.array([0.0, mu_y, 0.0])),))
    features = iq.Features() if incremental else iq.Features(linear_indi=False, angular_indi=False)
    flight = iq.simulate(Hover(), quad=quad, gains=gains, plant=p, duration_s=12.0, rate_hz=RATE_HZ, features=features)
    end = flight.position_m[-1]
    peak = np.abs(flight.position_m).max()
    y_ni = f_y / (quad.mass_kg * gains.k_x[1])
    x_ni = -G * mu_y / (quad.inertia_kg_m2[1, 1] * gains.k_xi[1] * gains.k_x[0])
    # Eq. (18) estimates the force in both (a diagnostic in the non-incremental one): measured
    # exact in y to 1e-15, 5.6e-9 N (INDI) and 1.9e-8 N in z.
    np.testing.assert_allclose(flight.f_ext_est_n[-1], [0.0, f_y, 0.0], rtol=1e-12, atol=4e-8)
    if incremental:
        # Measured 1.4e-7 m: what is left of the 4.8 mm transient (e^(−0.87 · 11.5) ≈ 5e-5).
        assert np.linalg.norm(end) < 3e-7, (end, peak)
    else:
        # Measured: y 1.0e-5 and x 4.8e-4 relative to the closed forms (the transient again),
        # z 1.3 µm (second order: the tilt held by the moment error).
        np.testing.assert_allclose(end[:2], [x_ni, y_ni], rtol=1e-3)
        assert abs(end[2]) < 3e-6


# --------------------------------------------------------------------------------------------
# Modelling error: eq. (46)-(47)
# --------------------------------------------------------------------------------------------
# (gain, phase [deg]) tolerances, 2× the measured 0.46 % / 0.14°, 0.17 % / 0.24°, 0.92 % / 0.25°.
TOLERANCES_47 = {1.0: (0.0092, 0.28), 2.0: (0.0034, 0.48), 0.5: (0.0185, 0.50)}


@pytest.mark.parametrize("eps", [1.0, 2.0, 0.5])
def test_eq47_angular_acceleration_with_a_modelling_error(eps: float) -> None:
    """α/α_c of the angular-acceleration loop when the controller's J̄_yy/k̄_G is ε times the
    true J_yy/k_G (eq. (46); here the true J_yy is J̄_yy/ε), from the logged α (true body rate)
    and α_c (commanded), the reference multi-sine driving them. ε = 1 is eq. (44), α/α_c = M.

    Derived from (42) and (46): ω_c = ω_f + ε (J/k_G)(α_c − α_f), J α = k_G ω, ω = M ω_c give
    α/α_c = ε M / (1 + (ε − 1) H M), which is 1 at s = 0 for any ε (the incremental controller
    corrects the error, as Sec. IV-B says and Fig. 8 shows). The stored text of the paper has
    lost its ε glyphs (in (46) too) and reads M / ((ε − 1) H M + 1), so whether its numerator
    carries the ε cannot be read from it; without it the steady state would be 1/ε. The
    simulator sides with the derivation: the form without the numerator's ε misses it by the
    factor ε at every frequency (measured +100 % at ε = 2, −50 % at ε = 0.5), checked below.

    Measured against the derived form (5 s of settling; ε = 0.5 needs 4): ε = 1 within 0.46 %
    and 0.14°, ε = 2 within 0.17 % and 0.24°, ε = 0.5 within 0.92 % and 0.25°; tolerances 2×
    (TOLERANCES_47). The nearest wrong models: the hold delay left out (5.3–6.1°), the cutoff at
    24 Hz (6.9 % at ε = 2, 3.4 % at ε = 0.5; at ε = 1 H cancels)."""
    gain_tol, phase_tol = TOLERANCES_47[eps]
    quad = iq.Quadrotor.default()
    gains = dataclasses.replace(iq.Gains.default(quad, rate_hz=RATE_HZ), k_x=np.zeros(3), k_v=np.zeros(3))
    features = iq.Features()
    omegas = 2.0 * np.pi * FREQS_HZ
    amps = np.minimum(0.02 / omegas**2, 0.2 * G / omegas**4)
    settle_s = 5.0
    p = plant().replace(inertia_factors=np.array([1.0, 1.0 / eps, 1.0]))
    flight = iq.simulate(MultiSine(amps, omegas), quad=quad, gains=gains, plant=p, duration_s=settle_s + WINDOW_S,
                         rate_hz=RATE_HZ, features=features)
    s = 1j * omegas
    alpha = s * fitted_gains(flight.time_s, flight.body_rate_rad_s[:, 1], omegas, settle_s)
    alpha_c = fitted_gains(flight.time_s, flight.cmd_angular_accel_rad_s2[:, 1], omegas, settle_s)
    loop = Loop.of(quad, gains, RATE_HZ, features)

    def derived(lp: Loop) -> np.ndarray:
        hm = lp.h(s) * lp.m(s)
        return eps * lp.m(s) / (1.0 + (eps - 1.0) * hm)

    catches = ALL_BUT_DAMPING if eps != 1.0 else ALL_BUT_DAMPING[1:]  # ε = 1: H cancels
    assert_matches(alpha / alpha_c, derived(loop), loop, derived, gain_tol, phase_tol, catches)
    if eps != 1.0:
        without_eps = loop.m(s) / ((eps - 1.0) * loop.h(s) * loop.m(s) + 1.0)
        gain_err, _ = errors(alpha / alpha_c, without_eps)
        np.testing.assert_allclose(gain_err, eps - 1.0, atol=0.03)
