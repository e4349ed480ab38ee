//! Fuzzes sequences of controller steps: every input byte string is decoded into a controller
//! type (f32/f64) and a sequence of (measurement, reference) pairs near hover, each field either
//! nominal, perturbed, raw IEEE bits or a special value (NaN, ±inf, 0, huge, tiny). After every
//! step the contract of `docs/controller-step.md` is checked: no panic, every output finite,
//! ζ within [ζ_min, ζ_max], ω_c within [ω_min, ω_max], T_c ≤ 0.
#![no_main]

use indi_core::kinematics::rotation_from_euler;
use indi_core::{
    c, ControlOutput, Controller, ControllerConfig, FlatOutput, Gains, Measurement, Quadrotor,
    QuadrotorParams, Real,
};
use libfuzzer_sys::fuzz_target;
use nalgebra::{Matrix3, Vector3, Vector4};

/// Reads the fuzzer's bytes as a stream of values; runs out into zeros.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }
    fn u64(&mut self) -> u64 {
        (0..8).fold(0u64, |acc, _| (acc << 8) | u64::from(self.u8()))
    }
    fn i16(&mut self) -> i16 {
        i16::from_be_bytes([self.u8(), self.u8()])
    }
    /// `nominal`, `nominal + range·u` (u ∈ [−1, 1)), raw f64 bits, or a special value.
    fn value<T: Real>(&mut self, nominal: f64, range: f64) -> T {
        const SPECIAL: [f64; 8] = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            1e300,
            1e-300,
            f64::MAX,
        ];
        let v = match self.u8() % 8 {
            0..=3 => nominal,
            4 | 5 => nominal + range * f64::from(self.i16()) / 32768.0,
            6 => f64::from_bits(self.u64()),
            _ => SPECIAL[usize::from(self.u8() % 8)],
        };
        c::<T>(v)
    }
    fn vec3<T: Real>(&mut self, nominal: [f64; 3], range: f64) -> Vector3<T> {
        Vector3::new(
            self.value(nominal[0], range),
            self.value(nominal[1], range),
            self.value(nominal[2], range),
        )
    }
    fn done(&self) -> bool {
        self.0.is_empty()
    }
}

fn check<T: Real>(q: &Quadrotor<T>, o: &ControlOutput<T>) {
    let fin = |v: &[T]| v.iter().all(|x| x.is_finite());
    let p = q.params();
    let (w_min, w_max) = q.omega_bounds();
    assert!(
        fin(o.pwm.as_slice()) && o.pwm.iter().all(|&z| z >= p.pwm_min && z <= p.pwm_max),
        "{o:?}"
    );
    assert!(
        fin(o.motor_speed_cmd_rad_s.as_slice())
            && o.motor_speed_cmd_rad_s
                .iter()
                .all(|&w| w >= w_min && w <= w_max),
        "{o:?}"
    );
    assert!(
        o.thrust_cmd_n.is_finite() && o.thrust_cmd_n <= T::zero(),
        "{o:?}"
    );
    for v in [
        &o.moment_cmd_nm,
        &o.accel_cmd_m_s2,
        &o.thrust_vector_cmd_m_s2,
        &o.attitude_cmd_rad(),
        &o.xi_ref_dot_rad_s,
        &o.xi_ref_ddot_rad_s2,
        &o.angular_accel_cmd_rad_s2,
        &o.f_ext_est_n,
        &o.mu_ext_est_nm,
        &o.position_est_m,
        &o.velocity_est_m_s,
    ] {
        assert!(fin(v.as_slice()), "{o:?}");
    }
    assert!(!o.status.newton_residual.is_nan_value(), "{o:?}");
}

fn run<T: Real>(data: &mut Bytes<'_>) {
    let Ok(quad) = Quadrotor::<T>::new(QuadrotorParams::paper_default().cast()) else {
        return;
    };
    let Ok(mut ctrl) = Controller::new(
        quad,
        Gains::paper_default().cast(),
        ControllerConfig::default_for_rate(c(500.0)),
    ) else {
        return;
    };
    let g = 9.80665;
    let w_h = 1565.0;
    for _ in 0..64 {
        if data.done() {
            break;
        }
        let rotation = if data.u8() % 4 == 0 {
            Matrix3::from_fn(|_, _| data.value::<T>(0.0, 2.0))
        } else {
            rotation_from_euler(&data.vec3::<T>([0.0; 3], 3.2))
        };
        let m = Measurement {
            position_m: data.vec3([0.0; 3], 10.0),
            velocity_m_s: data.vec3([0.0; 3], 20.0),
            rotation,
            gyro_rad_s: data.vec3([0.0; 3], 50.0),
            accel_m_s2: data.vec3([0.0, 0.0, -g], 100.0),
            motor_speeds_rad_s: Vector4::new(
                data.value(w_h, 2500.0),
                data.value(w_h, 2500.0),
                data.value(w_h, 2500.0),
                data.value(w_h, 2500.0),
            ),
            mocap_age_s: data.value(0.0, 0.1),
        };
        let r = FlatOutput {
            position_m: data.vec3([0.0; 3], 10.0),
            velocity_m_s: data.vec3([0.0; 3], 20.0),
            acceleration_m_s2: data.vec3([0.0; 3], 40.0),
            jerk_m_s3: data.vec3([0.0; 3], 500.0),
            snap_m_s4: data.vec3([0.0; 3], 5000.0),
            yaw_rad: data.value(0.0, 10.0),
            yaw_rate_rad_s: data.value(0.0, 10.0),
            yaw_acc_rad_s2: data.value(0.0, 100.0),
        };
        let o = ctrl.step(&m, &r);
        check(&quad, &o);
        if data.u8() == 0xff {
            ctrl.reset();
        }
    }
}

fuzz_target!(|bytes: &[u8]| {
    let mut data = Bytes(bytes);
    if data.u8() % 2 == 0 {
        run::<f64>(&mut data);
    } else {
        run::<f32>(&mut data);
    }
});
