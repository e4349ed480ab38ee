//! The rows of Table I, top to bottom, each a method of [`Controller`] returning a small struct
//! ([`Controller::step_dt`] calls them in this order).
use nalgebra::{SVector, Vector3, Vector4};

use super::{AttitudeCommand, AttitudeLaw, Controller, Measurement};
#[cfg(feature = "adaptive")]
use crate::adaptive::FilteredSignals;
use crate::allocation::{self, Inversion, NewtonSettings};
use crate::flatness::FlatOutput;
use crate::kinematics::euler_from_rotation;
use crate::motor::PwmCommand;
use crate::Real;
use crate::{angular_accel, attitude, flatness, hopf, linear_accel, position, quaternion};

/// LPF row: the Butterworth-2 outputs (identical filters on IMU and encoders).
pub(super) struct Filtered<T> {
    /// Filtered accelerometer (a_b)_f, body frame [m/s²].
    pub a_f_body: Vector3<T>,
    /// Ω_f [rad/s].
    pub gyro_f: Vector3<T>,
    /// Ω̇_f [rad/s²] (the filter's derivative output).
    pub gyro_dot_f: Vector3<T>,
    /// ω_f [rad/s].
    pub omega_f: Vector4<T>,
    /// ω̇_f [rad/s²].
    pub omega_dot_f: Vector4<T>,
}

/// Position row, eqs. (16), (17).
pub(super) struct PositionRow<T> {
    /// a_f, inertial [m/s²] (eq. 16).
    pub a_f: Vector3<T>,
    /// a_c [m/s²] (eq. 17).
    pub a_c: Vector3<T>,
}

/// Linear-acceleration row, eqs. (5), (18)–(21).
pub(super) struct LinearRow<T> {
    /// b_z of the (propagated) attitude.
    pub b_z: Vector3<T>,
    /// μ_f [N·m] from the filtered motor speeds (eq. 5).
    pub mu_f: Vector3<T>,
    /// f_ext estimate \[N\] (eq. 18).
    pub f_ext: Vector3<T>,
    /// (τ b_z)_c [m/s²] (eq. 20).
    pub t_c: Vector3<T>,
    /// T_c \[N\] (eq. 21).
    pub thrust_c: T,
    /// The thrust vector whose direction the attitude row aligns −b_z with (eq. 20, or its
    /// measured-anchor variant, [`crate::Features::measured_thrust_direction`]).
    pub t_dir: Vector3<T>,
}

/// Attitude row: flatness feed-forward and the attitude law (either one).
pub(super) struct AttitudeRow<T> {
    /// Ω̇_c [rad/s²], body frame.
    pub omega_dot_c: Vector3<T>,
    pub attitude_cmd: AttitudeCommand<T>,
    pub attitude_error_rad: Vector3<T>,
    pub xi_ref_dot: Vector3<T>,
    pub xi_ref_ddot: Vector3<T>,
    pub omega_ref: Vector3<T>,
    pub omega_ref_dot: Vector3<T>,
    pub degenerate: bool,
}

/// Angular-acceleration row, eqs. (31)–(33).
pub(super) struct AngularRow<T> {
    /// μ_c [N·m].
    pub mu_c: Vector3<T>,
    /// μ_ext estimate [N·m].
    pub mu_ext: Vector3<T>,
}

impl<T: Real> Controller<T> {
    /// Latency compensation (TCST Sec. V-A): the held mocap sample moved to the present with the
    /// IMU history. An age that is not finite or negative makes h negative: no propagation,
    /// flagged (second value).
    pub(super) fn latency_row(&mut self, age: T, dt_step: T) -> (Measurement<T>, bool) {
        let mut m = self.held.meas;
        // NaN and −∞ fail the comparison; +∞ reaches the history, which refuses it (h > span).
        let h = if age >= T::zero() {
            self.config.mocap_latency_s + age
        } else {
            -T::one()
        };
        let est = self.history.step(
            dt_step,
            &m.gyro_rad_s,
            &m.accel_m_s2,
            self.config.gravity_m_s2,
            &m.position_m,
            &m.velocity_m_s,
            &m.rotation,
            h,
            self.config.mocap_velocity_lag_s,
        );
        m.position_m = est.position_m;
        m.velocity_m_s = est.velocity_m_s;
        m.rotation = est.rotation;
        (m, est.uncompensated)
    }

    /// LPF row: accelerometer, gyro and motor speeds through identical filters, after the time
    /// alignment that delays the earlier of the IMU and encoder signals by the difference.
    pub(super) fn lpf_row(&mut self, m: &Measurement<T>) -> Filtered<T> {
        let imu_in = SVector::<T, 6>::from_fn(|i, _| {
            if i < 3 {
                m.accel_m_s2[i]
            } else {
                m.gyro_rad_s[i - 3]
            }
        });
        let imu_in = self.imu_align.step(&imu_in);
        let motor_in = self.motor_align.step(&m.motor_speeds_rad_s);
        let (imu_y, imu_yd) = self.imu_filter.step(&imu_in);
        let (omega_f, omega_dot_f) = self.motor_filter.step(&motor_in);
        Filtered {
            a_f_body: imu_y.fixed_rows::<3>(0).into_owned(),
            gyro_f: imu_y.fixed_rows::<3>(3).into_owned(),
            gyro_dot_f: imu_yd.fixed_rows::<3>(3).into_owned(),
            omega_f,
            omega_dot_f,
        }
    }

    /// Adaptation row (adaptive INDI, [`crate::adaptive`], feature `adaptive`): one estimator update
    /// on the filtered signals of the LPF row, frozen on invalid input, failsafe or the previous
    /// step's motor/PWM saturation; then the model of eqs. (6), (7) with the estimated scales
    /// for the rows below.
    #[cfg(feature = "adaptive")]
    pub(super) fn adaptation_row(&mut self, lpf: &Filtered<T>, freeze: bool) {
        let s = FilteredSignals {
            omega_f: lpf.omega_f,
            omega_dot_f: lpf.omega_dot_f,
            gyro_f: lpf.gyro_f,
            gyro_dot_f: lpf.gyro_dot_f,
            accel_f: lpf.a_f_body,
        };
        self.adaptive
            .step(&self.quad, &s, freeze || self.last_saturated);
        self.quad = self
            .quad
            .with_rotor_scales(&self.adaptive.estimate().thrust_scale);
    }

    /// Motor time constants ([`crate::motor_lag`], feature `adaptive`): one update on the
    /// motor row's filtered speeds and the previous step's PWM, frozen like the adaptation row
    /// (invalid input, failsafe, the previous step's saturation, settling); `pwm` is this
    /// step's, kept for the next update.
    #[cfg(feature = "adaptive")]
    pub(super) fn motor_lag_row(&mut self, lpf: &Filtered<T>, pwm: &Vector4<T>, freeze: bool) {
        let frozen = freeze || self.last_saturated || self.adaptive.settling();
        let cfg = self.adaptive.config();
        self.motor_lag
            .step(&self.quad, &lpf.omega_f, &lpf.omega_dot_f, pwm, frozen, cfg);
    }

    /// Position row, eqs. (16), (17).
    pub(super) fn position_row(
        &self,
        m: &Measurement<T>,
        r: &FlatOutput<T>,
        lpf: &Filtered<T>,
    ) -> PositionRow<T> {
        let a_f = position::accel_inertial(&m.rotation, &lpf.a_f_body, self.config.gravity_m_s2);
        let gn = &self.gains;
        let a_c = position::accel_command(
            &gn.k_x,
            &gn.k_v,
            &gn.k_a,
            &r.position_m,
            &r.velocity_m_s,
            &r.acceleration_m_s2,
            &m.position_m,
            &m.velocity_m_s,
            &a_f,
            self.config.max_feedback_accel_m_s2,
        );
        PositionRow { a_f, a_c }
    }

    /// Linear-acceleration row, eqs. (5), (18)–(21).
    pub(super) fn linear_accel_row(
        &self,
        m: &Measurement<T>,
        lpf: &Filtered<T>,
        pos: &PositionRow<T>,
    ) -> LinearRow<T> {
        let q = &self.quad;
        let feat = self.config.features;
        let b_z = linear_accel::body_z(&m.rotation);
        let (mu_f, thrust_f) = q.wrench(&lpf.omega_f, &lpf.omega_dot_f);
        let tau_f = thrust_f / q.mass_kg();
        let f_ext = linear_accel::external_force(
            q.mass_kg(),
            &pos.a_f,
            tau_f,
            &b_z,
            self.config.gravity_m_s2,
        );
        let t_c = if feat.linear_indi {
            linear_accel::thrust_vector_incremental(tau_f, &b_z, &pos.a_c, &pos.a_f)
        } else {
            linear_accel::thrust_vector_model(&pos.a_c, self.config.gravity_m_s2)
        };
        let thrust_c = linear_accel::thrust_command(q.mass_kg(), &t_c);
        let t_dir = if feat.linear_indi && feat.measured_thrust_direction {
            linear_accel::thrust_vector_incremental(lpf.a_f_body[2], &b_z, &pos.a_c, &pos.a_f)
        } else {
            t_c
        };
        LinearRow {
            b_z,
            mu_f,
            f_ext,
            t_c,
            thrust_c,
            t_dir,
        }
    }

    /// Attitude row: one interface, two laws ([`AttitudeLaw`]). Both evaluate the flatness
    /// feed-forward on the reference thrust vector `a_ref − g i_z − f̂_ext/m` (the paper treats
    /// f_ext as constant in its derivation, Sec. II-B), then the PD law (28).
    pub(super) fn attitude_row(
        &mut self,
        m: &Measurement<T>,
        r: &FlatOutput<T>,
        lpf: &Filtered<T>,
        lin: &LinearRow<T>,
        dt_step: T,
    ) -> AttitudeRow<T> {
        let feat = self.config.features;
        let g = self.config.gravity_m_s2;
        let mut t_ff = r.acceleration_m_s2;
        if feat.flatness_with_f_ext {
            t_ff -= lin.f_ext / self.quad.mass_kg();
        }
        t_ff[2] -= g;
        let omega_fb = if feat.unfiltered_rate_feedback {
            m.gyro_rad_s
        } else {
            lpf.gyro_f
        };
        match self.config.attitude {
            AttitudeLaw::Euler => self.euler_attitude(m, r, lin, &t_ff, &omega_fb),
            AttitudeLaw::Quaternion => {
                self.quaternion_attitude(m, r, lin, &t_ff, &omega_fb, dt_step)
            }
        }
    }

    /// The CDC law: eqs. (22), (23) give ξ_c; eqs. (10), (13)–(15) the feed-forward; eqs.
    /// (28)–(30) Ω̇_c.
    fn euler_attitude(
        &self,
        m: &Measurement<T>,
        r: &FlatOutput<T>,
        lin: &LinearRow<T>,
        t_ff: &Vector3<T>,
        omega_fb: &Vector3<T>,
    ) -> AttitudeRow<T> {
        let feat = self.config.features;
        let xi = euler_from_rotation(&m.rotation);
        let (phi_c, theta_c) =
            linear_accel::tilt_from_thrust_vector(&lin.t_dir, r.yaw_rad, &lin.b_z);
        let xi_c = Vector3::new(phi_c, theta_c, r.yaw_rad);
        let ff = flatness::reference_at(
            t_ff,
            r,
            self.config.tau_min_m_s2,
            feat.jerk_feedforward,
            feat.snap_feedforward,
        );
        let gn = &self.gains;
        let att = attitude::angular_accel_command(
            &gn.k_xi,
            &gn.k_xi_dot,
            &xi_c,
            &ff.xi_ref_dot,
            &ff.xi_ref_ddot,
            &xi,
            omega_fb,
        );
        AttitudeRow {
            omega_dot_c: att.omega_dot_c,
            attitude_cmd: AttitudeCommand::Euler(xi_c),
            attitude_error_rad: att.error,
            xi_ref_dot: ff.xi_ref_dot,
            xi_ref_ddot: ff.xi_ref_ddot,
            omega_ref: ff.omega_ref,
            omega_ref_dot: ff.omega_ref_dot,
            degenerate: ff.degenerate,
        }
    }

    /// The TCST quaternion law on the Hopf heading: the heading chart follows the
    /// disturbance-free reference; TCST eqs. (14), (15) give Ω_ref, Ω̇_ref; the commanded
    /// attitude aligns −b_z with the thrust vector of eq. (20) at heading ψ_c (TCST (22)–(26));
    /// the tilt-prioritised error and eq. (28) give Ω̇_c.
    fn quaternion_attitude(
        &mut self,
        m: &Measurement<T>,
        r: &FlatOutput<T>,
        lin: &LinearRow<T>,
        t_ff: &Vector3<T>,
        omega_fb: &Vector3<T>,
        dt_step: T,
    ) -> AttitudeRow<T> {
        let feat = self.config.features;
        let mut t_pure = r.acceleration_m_s2;
        t_pure[2] -= self.config.gravity_m_s2;
        let (b_ref, _) = hopf::body_z_from_thrust(&t_pure, &Vector3::z());
        let b_ref_dot = hopf::body_z_rate(&t_pure, &r.jerk_m_s3, self.config.tau_min_m_s2);
        let hd = self.heading.step(
            &b_ref,
            &b_ref_dot,
            r.yaw_rad,
            r.yaw_rate_rad_s,
            r.yaw_acc_rad_s2,
            dt_step,
        );
        let ff = hopf::reference(
            t_ff,
            &r.jerk_m_s3,
            &r.snap_m_s4,
            &hd,
            self.config.tau_min_m_s2,
        );
        let (b_c, _) = hopf::body_z_from_thrust(&lin.t_dir, &lin.b_z);
        let (sp, cp) = ff.sin_cos_psi;
        let (r_c, twist_ok) = hopf::attitude(hd.chart, &b_c, sp, cp);
        let x_c = r_c.column(0).into_owned();
        let e = quaternion::tilt_twist_error(&m.rotation, &b_c, &x_c, twist_ok);
        let yaw_only = |v: T| Vector3::new(T::zero(), T::zero(), v);
        let omega_ff = if feat.jerk_feedforward {
            ff.omega_ref
        } else {
            yaw_only(hd.psi_dot_rad_s)
        };
        let omega_dot_ff = if feat.snap_feedforward {
            ff.omega_ref_dot
        } else {
            yaw_only(hd.psi_ddot_rad_s2)
        };
        let gn = &self.gains;
        let omega_dot_c = quaternion::angular_accel_command(
            &gn.k_xi,
            &gn.k_xi_dot,
            &e,
            &omega_ff,
            &omega_dot_ff,
            omega_fb,
        );
        AttitudeRow {
            omega_dot_c,
            attitude_cmd: AttitudeCommand::Rotation(r_c),
            attitude_error_rad: e,
            xi_ref_dot: Vector3::zeros(),
            xi_ref_ddot: Vector3::zeros(),
            omega_ref: ff.omega_ref,
            omega_ref_dot: ff.omega_ref_dot,
            degenerate: ff.degenerate,
        }
    }

    /// Angular-acceleration row, eqs. (31)–(33) (or the model-based moment, INDI off).
    pub(super) fn angular_accel_row(
        &self,
        lpf: &Filtered<T>,
        lin: &LinearRow<T>,
        att: &AttitudeRow<T>,
    ) -> AngularRow<T> {
        let j = self.quad.inertia();
        let mu_ext = angular_accel::external_moment(j, &lpf.gyro_f, &lpf.gyro_dot_f, &lin.mu_f);
        let mu_c = if self.config.features.angular_indi {
            angular_accel::moment_incremental(j, &lin.mu_f, &att.omega_dot_c, &lpf.gyro_dot_f)
        } else {
            angular_accel::moment_model(j, &lpf.gyro_f, &att.omega_dot_c)
        };
        AngularRow { mu_c, mu_ext }
    }

    /// Moment and thrust row: eq. (34) with the saturation priority, or the failsafe hover
    /// speeds (also if the inversion is not finite).
    pub(super) fn allocation_row(
        &self,
        ang: &AngularRow<T>,
        lin: &LinearRow<T>,
        lpf: &Filtered<T>,
        failsafe: bool,
    ) -> Inversion<T> {
        let q = &self.quad;
        let feat = self.config.features;
        let settings = NewtonSettings {
            max_iter: self.config.newton_max_iter,
            tol: self.config.newton_tol,
            full_newton: feat.newton_inversion,
            prioritize: feat.saturation_priority,
        };
        let hover = Inversion {
            omega_c: Vector4::repeat(self.hover_speed_rad_s),
            iterations: 0,
            residual: T::zero(),
            converged: false,
            saturated: 0,
            priority: 0,
            moment_nm: Vector3::zeros(),
            thrust_n: -q.mass_kg() * self.config.gravity_m_s2,
        };
        if failsafe {
            return hover;
        }
        let inv = allocation::invert(
            q,
            &ang.mu_c,
            lin.thrust_c,
            &lpf.omega_f,
            self.inversion_dt_s,
            &settings,
        );
        if crate::all_finite(&inv.omega_c) {
            inv
        } else {
            hover
        }
    }

    /// Motor-speed row, eq. (35); the integrator holds during the failsafe.
    pub(super) fn motor_row(
        &mut self,
        inv: &Inversion<T>,
        m: &Measurement<T>,
        dt_step: T,
        integrate: bool,
    ) -> PwmCommand<T> {
        self.motor_ctrl.step(
            &self.quad,
            self.gains.k_i_omega,
            &inv.omega_c,
            &m.motor_speeds_rad_s,
            dt_step,
            integrate,
        )
    }
}
