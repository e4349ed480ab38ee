//! The reference state that the flat outputs define (differential flatness, Sec. II-B):
//! attitude from the thrust direction and yaw (eqs. (21)–(23)), body rates from the jerk
//! (eq. (9)). Used by the simulator to start a flight on the reference and by the
//! feasibility check. This is an independent implementation (the controller has its own).
//!
//! With `t = a − g i_z` (specific thrust vector, τ b_z = t with τ = −‖t‖ < 0):
//! * body z axis `b_z = −t / ‖t‖`; tilt = ∠(b_z, i_z)
//! * ZYX angles: `φ = asin(b_z · (i_x sψ − i_y cψ))`, `θ = atan2(b_z · (i_x cψ + i_y sψ), b_z · i_z)`,
//!   `R = Rz(ψ) Ry(θ) Rx(φ)`
//! * eq. (9): `j = τ̇ b_z + τ (q b_x − p b_y)` ⇒ `p = −b_yᵀ j / τ`, `q = b_xᵀ j / τ`, `τ̇ = b_zᵀ j`
//! * ψ̇ = (sφ q + cφ r)/cθ (row 3 of S, eq. (3)) ⇒ `r = (ψ̇ cθ − sφ q) / cφ`.
use indi_core::FlatOutput;
use nalgebra::{Matrix3, Vector3};

use crate::math::rotation_zyx;

/// Reference attitude, rates and thrust of one flat-output sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceState {
    /// R_ref (body → inertial).
    pub rotation: Matrix3<f64>,
    /// ξ_ref = \[φ θ ψ\] \[rad\] (ψ as given by the trajectory, not wrapped).
    pub euler_rad: Vector3<f64>,
    /// ‖a − g i_z‖ \[m/s²\] (= −τ_ref).
    pub specific_thrust_m_s2: f64,
    /// τ̇_ref \[m/s³\].
    pub specific_thrust_rate_m_s3: f64,
    /// Ω_ref, body \[rad/s\].
    pub body_rate_rad_s: Vector3<f64>,
    /// Angle between b_z and i_z \[rad\].
    pub tilt_rad: f64,
}

/// Guard for divisions by a cosine: keeps the sign, magnitude ≥ 1e-6.
fn guard(c: f64) -> f64 {
    if c.abs() < 1e-6 {
        1e-6_f64.copysign(c)
    } else {
        c
    }
}

/// The reference state of `f` under gravity `g_m_s2`. Near free fall (‖t‖ < 1e-9) the body
/// axis is taken level and the rates from yaw alone.
pub fn reference_state(f: &FlatOutput<f64>, g_m_s2: f64) -> ReferenceState {
    let t = f.acceleration_m_s2 - Vector3::new(0.0, 0.0, g_m_s2);
    let tn = t.norm();
    let bz = if tn > 1e-9 { -t / tn } else { Vector3::z() };
    let psi = f.yaw_rad;
    let (sp, cp) = psi.sin_cos();
    let phi = (bz.x * sp - bz.y * cp).clamp(-1.0, 1.0).asin();
    let theta = (bz.x * cp + bz.y * sp).atan2(bz.z);
    let r = rotation_zyx(phi, theta, psi);
    let (bx, by) = (r.column(0).into_owned(), r.column(1).into_owned());
    let tau = -tn;
    let j = f.jerk_m_s3;
    let (p, q) = if tn > 1e-9 {
        (-by.dot(&j) / tau, bx.dot(&j) / tau)
    } else {
        (0.0, 0.0)
    };
    let (sf, cf) = phi.sin_cos();
    let rr = (f.yaw_rate_rad_s * theta.cos() - sf * q) / guard(cf);
    ReferenceState {
        rotation: r,
        euler_rad: Vector3::new(phi, theta, psi),
        specific_thrust_m_s2: tn,
        specific_thrust_rate_m_s3: bz.dot(&j),
        body_rate_rad_s: Vector3::new(p, q, rr),
        tilt_rad: bz.z.clamp(-1.0, 1.0).acos(),
    }
}

/// The thrust axis and its first two time derivatives, without any attitude chart.
///
/// With `f = a − g i_z` (ḟ = jerk, f̈ = snap), `n = f/‖f‖` and `b_z = −n`:
/// * `ṅ = (I − nnᵀ) ḟ / ‖f‖`;
/// * `n̈ = ((I − nnᵀ) f̈ − 2 ṅ (nᵀḟ) − n (ṅᵀḟ)) / ‖f‖`
///
/// (differentiate `ṅ = (ḟ − n ρ̇)/ρ` with ρ = ‖f‖, ρ̇ = nᵀḟ, ρ̈ = ṅᵀḟ + nᵀf̈). Since
/// `ḃ_z = ω × b_z`, ‖ḃ_z‖ is the roll/pitch part of the body rate at any attitude, and the
/// roll/pitch part of ω̇ is `b_z × b̈_z + r ḃ_z` (r the body yaw rate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustAxis {
    /// b_z (unit).
    pub b_z: Vector3<f64>,
    /// ḃ_z \[1/s\].
    pub b_z_rate: Vector3<f64>,
    /// b̈_z \[1/s²\].
    pub b_z_acc: Vector3<f64>,
    /// ‖a − g i_z‖ \[m/s²\].
    pub specific_thrust_m_s2: f64,
}

/// [`ThrustAxis`] of `f` under gravity `g_m_s2`; near free fall (‖f‖ < 1e-9) b_z is taken
/// level and its derivatives zero.
pub fn thrust_axis(f: &FlatOutput<f64>, g_m_s2: f64) -> ThrustAxis {
    let t = f.acceleration_m_s2 - Vector3::new(0.0, 0.0, g_m_s2);
    let rho = t.norm();
    if rho < 1e-9 {
        return ThrustAxis {
            b_z: Vector3::z(),
            b_z_rate: Vector3::zeros(),
            b_z_acc: Vector3::zeros(),
            specific_thrust_m_s2: rho,
        };
    }
    // The controller's own derivation (the quaternion law's feed-forward uses the same).
    let ax = indi_core::hopf::thrust_axis(&t, &f.jerk_m_s3, &f.snap_m_s4, 0.0);
    ThrustAxis {
        b_z: ax.b,
        b_z_rate: ax.b_dot,
        b_z_acc: ax.b_ddot,
        specific_thrust_m_s2: rho,
    }
}
