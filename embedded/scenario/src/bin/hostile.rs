//! Seeded hostile-input loop (fuzzing on the stable toolchain): feeds random
//! finite, non-finite and huge measurements, references and step periods into
//! `Controller<f32>` and `Controller<f64>` and checks that every output is finite and every
//! PWM duty inside [pwm_min, pwm_max].
//!
//! `hostile [steps per precision] [seed]` (defaults 1 000 000 and 0x1d1_c0de). Built in release
//! mode with `panic = "abort"` (embedded/Cargo.toml), so a panic anywhere ends the process with
//! a non-zero status: finishing is the "zero panics" verdict. Exits 1 on any non-finite or
//! out-of-range command.
use std::time::Instant;

use indi_core::kinematics::rotation_from_euler;
use indi_core::{c, ControlOutput, FlatOutput, Measurement, Real};
use indi_scenario::controller;
use nalgebra::{Matrix3, Vector3, Vector4};

/// xorshift64*.
struct Rng(u64);
impl Rng {
    fn u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn sym(&mut self, scale: f64) -> f64 {
        (2.0 * self.unit() - 1.0) * scale
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    /// A hostile scalar: NaN, ±∞, huge, tiny, subnormal, zero or a wild finite value.
    fn hostile(&mut self) -> f64 {
        match self.u64() % 10 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => self.sym(1.0) * 1e30,
            4 => f64::from(f32::MAX) * if self.chance(0.5) { 1.0 } else { -1.0 },
            5 => self.sym(1.0) * 1e-40,
            6 => 0.0,
            7 => self.sym(1e4),
            8 => f64::from_bits(self.u64()), // any f64 bit pattern
            _ => self.sym(100.0),
        }
    }
    /// `nominal` most of the time, a hostile value with probability `p`.
    fn maybe(&mut self, nominal: f64, p: f64) -> f64 {
        if self.chance(p) {
            self.hostile()
        } else {
            nominal
        }
    }
    fn v3(&mut self, nominal: Vector3<f64>, p: f64) -> Vector3<f64> {
        nominal.map(|x| self.maybe(x, p))
    }
    /// Uniform in the box ±s around `mid`, each component hostile with probability `p`.
    fn box3(&mut self, mid: Vector3<f64>, s: f64, p: f64) -> Vector3<f64> {
        let n = mid + Vector3::new(self.sym(s), self.sym(s), self.sym(s));
        self.v3(n, p)
    }
}

/// Inputs of one step in f64 (converted to T by `c`, which maps out-of-range values to ±∞).
fn inputs(rng: &mut Rng, t: f64, p: f64) -> (Measurement<f64>, FlatOutput<f64>, Option<f64>) {
    let xi = Vector3::new(rng.sym(0.4), rng.sym(0.4), rng.sym(3.2));
    let mut rot = rotation_from_euler(&xi);
    if rng.chance(p) {
        rot = Matrix3::from_fn(|_, _| rng.hostile());
    } else if rng.chance(p) {
        rot[(rng.u64() % 3) as usize] = rng.hostile();
    }
    let w = 1386.0 + rng.sym(600.0);
    let m = Measurement {
        position_m: rng.box3(Vector3::zeros(), 3.0, p),
        velocity_m_s: rng.box3(Vector3::zeros(), 3.0, p),
        rotation: rot,
        gyro_rad_s: rng.box3(Vector3::zeros(), 5.0, p),
        accel_m_s2: rng.box3(Vector3::new(0.0, 0.0, -9.8), 5.0, p),
        motor_speeds_rad_s: {
            let n = Vector4::from_fn(|_, _| w + rng.sym(50.0));
            n.map(|x| rng.maybe(x, p))
        },
        mocap_age_s: {
            let age = 0.004 * (1.0 + rng.sym(1.0));
            rng.maybe(age, p)
        },
    };
    let r = FlatOutput {
        position_m: rng.v3(Vector3::new((t * 0.7).sin(), (t * 0.5).cos(), -1.0), p),
        velocity_m_s: rng.v3(Vector3::zeros(), p),
        acceleration_m_s2: rng.box3(Vector3::zeros(), 10.0, p),
        jerk_m_s3: rng.box3(Vector3::zeros(), 50.0, p),
        snap_m_s4: rng.box3(Vector3::zeros(), 500.0, p),
        yaw_rad: rng.maybe(t * 0.5, p),
        yaw_rate_rad_s: rng.maybe(0.5, p),
        yaw_acc_rad_s2: rng.maybe(0.0, p),
    };
    let dt = if rng.chance(0.3) {
        let nominal = 0.002 * (1.0 + rng.sym(0.5));
        Some(rng.maybe(nominal, 3.0 * p))
    } else {
        None
    };
    (m, r, dt)
}

fn cast<T: Real>(m: &Measurement<f64>, r: &FlatOutput<f64>) -> (Measurement<T>, FlatOutput<T>) {
    let v = |x: &Vector3<f64>| x.map(c::<T>);
    (
        Measurement {
            position_m: v(&m.position_m),
            velocity_m_s: v(&m.velocity_m_s),
            rotation: m.rotation.map(c::<T>),
            gyro_rad_s: v(&m.gyro_rad_s),
            accel_m_s2: v(&m.accel_m_s2),
            motor_speeds_rad_s: m.motor_speeds_rad_s.map(c::<T>),
            mocap_age_s: c::<T>(m.mocap_age_s),
        },
        FlatOutput {
            position_m: v(&r.position_m),
            velocity_m_s: v(&r.velocity_m_s),
            acceleration_m_s2: v(&r.acceleration_m_s2),
            jerk_m_s3: v(&r.jerk_m_s3),
            snap_m_s4: v(&r.snap_m_s4),
            yaw_rad: c::<T>(r.yaw_rad),
            yaw_rate_rad_s: c::<T>(r.yaw_rate_rad_s),
            yaw_acc_rad_s2: c::<T>(r.yaw_acc_rad_s2),
        },
    )
}

/// `true` if every output is finite and the duties are within the PWM range.
fn sane<T: Real>(o: &ControlOutput<T>, pwm_lo: T, pwm_hi: T) -> bool {
    let vecs = [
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
    ];
    o.pwm
        .iter()
        .all(|&d| d.is_finite() && d >= pwm_lo && d <= pwm_hi)
        && o.motor_speed_cmd_rad_s.iter().all(|x| x.is_finite())
        && o.thrust_cmd_n.is_finite()
        && o.status.newton_residual.is_finite()
        && vecs.iter().all(|v| v.iter().all(|x| x.is_finite()))
}

/// Runs `steps` hostile steps; returns the number of bad outputs.
fn run<T: Real + indi_scenario::Scalar>(steps: u64, seed: u64) -> u64 {
    let Ok(mut ctrl) = controller::<T>() else {
        eprintln!("controller configuration rejected");
        return u64::MAX;
    };
    let (lo, hi) = (ctrl.quad().params().pwm_min, ctrl.quad().params().pwm_max);
    let mut rng = Rng(seed | 1);
    let mut bad = 0u64;
    // Hostility varies by phase: mostly sane flight with rare garbage, then dense garbage,
    // then everything random.
    for i in 0..steps {
        let p = match (i / 5_000) % 4 {
            0 => 0.002,
            1 => 0.05,
            2 => 0.3,
            _ => 0.9,
        };
        let (m, r, dt) = inputs(&mut rng, i as f64 * 0.002, p);
        let (m, r) = cast::<T>(&m, &r);
        let out = match dt {
            None => ctrl.step(&m, &r),
            Some(dt) => ctrl.step_dt(&m, &r, c::<T>(dt)),
        };
        if !sane(&out, lo, hi) {
            if bad < 5 {
                eprintln!("step {i}: bad output {out:?}");
            }
            bad += 1;
        }
        if rng.chance(1e-4) {
            ctrl.reset();
        }
    }
    bad
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: u64 = args
        .first()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let seed: u64 = args
        .get(1)
        .and_then(|s| u64::from_str_radix(s.trim_start_matches("0x"), 16).ok())
        .unwrap_or(0x1d1_c0de);
    let t0 = Instant::now();
    let bad32 = run::<f32>(steps, seed);
    let t32 = t0.elapsed();
    let bad64 = run::<f64>(steps, seed ^ 0x5eed);
    let t = t0.elapsed();
    println!(
        "hostile: {} steps ({steps} f32 in {:.2} s + {steps} f64 in {:.2} s, seed {seed:#x}): \
         0 panics, {bad32} bad f32 outputs, {bad64} bad f64 outputs, total {:.2} s",
        2 * steps,
        t32.as_secs_f64(),
        (t - t32).as_secs_f64(),
        t.as_secs_f64()
    );
    if bad32 != 0 || bad64 != 0 {
        std::process::exit(1);
    }
}
