//! Sensor statistics, biases, latency and the accelerometer's source.
use indi_core::Quadrotor;
use indi_sim::dynamics::PlantState;
use indi_sim::sensors::{
    discrete_sigma, EncoderOptions, Encoders, Imu, ImuOptions, Mocap, MocapOptions,
};
use indi_sim::{Perturbation, Plant, PlantOptions, PlantParams, SensorSuite};
use nalgebra::{Vector3, Vector4};

fn std_dev(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|e| (e - m) * (e - m)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

#[test]
fn imu_noise_matches_the_configured_densities() {
    let o = ImuOptions::default();
    let rate = 100.0;
    let mut imu = Imu::new(&o, rate, true, false, 42).unwrap();
    let n = 50_000;
    let (mut gx, mut az) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for _ in 0..n {
        imu.sample(&Vector3::zeros(), &Vector3::new(0.0, 0.0, -9.8));
        gx.push(imu.last().gyro_rad_s.x);
        az.push(imu.last().accel_m_s2.z + 9.8);
    }
    let sg = discrete_sigma(o.gyro_noise_density_rad_s_sqrt_hz, rate);
    let sa = discrete_sigma(o.accel_noise_density_m_s2_sqrt_hz, rate);
    // BMI088 numbers: 0.014 °/s/√Hz → 1.73 mrad/s at 100 Hz; 175 µg/√Hz → 0.0121 m/s².
    assert!((sg - 0.014_f64.to_radians() * 50f64.sqrt()).abs() < 1e-12);
    // Measured 2.1e-7 and 4.9e-6: the bounds are the rounding of the printed figures (half a
    // unit of their last digit, 5e-7; 1e-5 for 0.01214, whose rounding error is 4.9e-6).
    assert!(
        (sg - 1.728e-3).abs() < 5e-7 && (sa - 0.01214).abs() < 1e-5,
        "{sg} {sa}"
    );
    let (mg, s_g) = std_dev(&gx);
    let (ma, s_a) = std_dev(&az);
    // Measured 0.38 % and 0.40 %; the standard error of a standard deviation from 50 000
    // samples is 1/√(2n) = 0.32 %, so the bound is 4 of those (a statistical bound that holds
    // for any seed, not 2× one draw). It was 2 %.
    assert!((s_g / sg - 1.0).abs() < 0.013, "{s_g} vs {sg}");
    assert!((s_a / sa - 1.0).abs() < 0.013, "{s_a} vs {sa}");
    // Statistical bounds (any seed): measured 0.62 and 2.1 standard errors of the mean.
    assert!(mg.abs() < 4.0 * sg / (n as f64).sqrt() && ma.abs() < 4.0 * sa / (n as f64).sqrt());
}

#[test]
fn imu_biases_are_constant_and_seeded() {
    let o = ImuOptions::default();
    let mut imu = Imu::new(&o, 100.0, false, true, 7).unwrap();
    let (bg, ba) = imu.biases();
    // The biases are drawn per seed (measured 1.15 and 0.41 of σ√3): 5σ√3 is a statistical
    // bound for any seed, not a measurement.
    assert!(bg.norm() > 0.0 && bg.norm() < 5.0 * 3e-3 * 3f64.sqrt());
    assert!(ba.norm() > 0.0 && ba.norm() < 5.0 * 0.05 * 3f64.sqrt());
    for _ in 0..10 {
        imu.sample(&Vector3::new(0.1, 0.2, 0.3), &Vector3::zeros());
        assert_eq!(imu.last().gyro_rad_s, Vector3::new(0.1, 0.2, 0.3) + bg);
        assert_eq!(imu.last().accel_m_s2, ba);
    }
    let other = Imu::new(&o, 100.0, false, true, 8).unwrap();
    assert_ne!(other.biases().0, bg);
    let same = Imu::new(&o, 100.0, false, true, 7).unwrap();
    assert_eq!(same.biases(), (bg, ba));
}

#[test]
fn mocap_noise_statistics() {
    // The idealised tracker velocity (truth + white noise), with the earlier 1 cm/s noise.
    let o = MocapOptions {
        velocity_noise_m_s: 0.01,
        ..MocapOptions::default()
    };
    let x0 = PlantState::at_rest();
    let mut m = Mocap::new(&o, 360.0, true, false, false, 3, &x0).unwrap();
    let n = 40_000;
    let (mut px, mut vy, mut rz) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..n {
        m.update(k as f64 / 360.0, &x0);
        let s = m.current();
        px.push(s.position_m.x);
        vy.push(s.velocity_m_s.y);
        // small-angle rotation about z: R ≈ I + [δ]×, δ_z = R₂₁
        rz.push(s.rotation[(1, 0)]);
    }
    // Measured 0.31 % (px, vy, rz); 4 standard errors of a standard deviation from 40 000
    // samples (1/√(2n) = 0.35 %) is 1.4 %: a statistical bound, not 2× one draw. It was 3 %.
    assert!((std_dev(&px).1 / o.position_noise_m - 1.0).abs() < 0.014);
    assert!((std_dev(&vy).1 / o.velocity_noise_m_s - 1.0).abs() < 0.014);
    assert!((std_dev(&rz).1 / o.attitude_noise_rad - 1.0).abs() < 0.014);
}

#[test]
fn mocap_latency_delays_the_samples() {
    let o = MocapOptions {
        latency_s: 0.003,
        latency_jitter_s: 0.0,
        ..MocapOptions::default()
    };
    let v = 2.0;
    let at = |t: f64| {
        let mut x = PlantState::at_rest();
        x.position_m.x = v * t;
        x
    };
    let mut m = Mocap::new(&o, 360.0, false, true, false, 3, &at(0.0)).unwrap();
    let dt = 1e-3;
    for k in 0..2000 {
        let t = k as f64 * dt;
        m.update(t, &at(t));
        if t > 0.01 {
            // The sample seen at t was taken at a plant instant t_s with t − t_s ∈ [3 ms, 3 ms + 1/360 s + 1 ms].
            let lag = t - m.current().position_m.x / v;
            assert!(
                lag >= 0.003 - 1e-9 && lag <= 0.003 + 1.0 / 360.0 + dt + 1e-9,
                "t {t}: lag {lag}"
            );
        }
    }
}

#[test]
fn encoder_period_measurement_noise_and_quantisation() {
    let o = EncoderOptions::default();
    let w = 1386.0;
    let dt = 1e-3;
    let mut e = Encoders::new(
        &o,
        400.0,
        true,
        true,
        5,
        &Vector4::repeat(w),
        &Vector4::zeros(),
    )
    .unwrap();
    let mut r = Vec::new();
    for k in 1..=40_000 {
        let t = k as f64 * dt;
        e.update(t, &Vector4::repeat(w * t), &Vector4::repeat(w));
        r.push(e.reading()[2]);
    }
    let (m, s) = std_dev(&r[100..]);
    // Period 2π/ω ≈ 4.5 ms, two edges each with 2 µs jitter and 1 µs ticks:
    // σ_ω ≈ ω²/(2π) · √(2σ_t² + 2 tick²/12) ≈ 0.87 rad/s.
    let expect =
        w * w / (2.0 * std::f64::consts::PI) * (2.0 * 4e-12 + 2.0 * 1e-12 / 12.0f64).sqrt();
    // Measured: mean off by 0.0014 rad/s (standard error 0.87/√40 000 = 0.0044; the bound is
    // 4 of those, it was 0.05); σ 0.45 % off the formula, whose 10 % allows for its
    // approximation (tick quantisation taken as uniform and independent), not a measurement.
    assert!((m - w).abs() < 0.018, "mean {m}");
    assert!((s / expect - 1.0).abs() < 0.1, "{s} vs {expect}");

    // Noise off: only the tick quantisation remains, below ω² tick / 2π ≈ 0.31 rad/s.
    let mut e = Encoders::new(
        &o,
        400.0,
        true,
        false,
        5,
        &Vector4::repeat(w),
        &Vector4::zeros(),
    )
    .unwrap();
    for k in 1..=1000 {
        let t = k as f64 * dt;
        e.update(t, &Vector4::repeat(w * t), &Vector4::repeat(w));
        assert!(
            (e.reading()[0] - w).abs() < 0.31 + 1e-9,
            "{}",
            e.reading()[0]
        );
    }
}

#[test]
fn encoder_sees_a_stopping_rotor() {
    let o = EncoderOptions::default();
    let mut e = Encoders::new(
        &o,
        400.0,
        true,
        false,
        5,
        &Vector4::repeat(1000.0),
        &Vector4::zeros(),
    )
    .unwrap();
    // The rotor stops dead at t = 0: the reading must decay as 2π / (time since the last edge).
    for k in 1..=200 {
        e.update(k as f64 * 1e-3, &Vector4::zeros(), &Vector4::zeros());
    }
    assert!(
        e.reading()[0] < 2.0 * std::f64::consts::PI / 0.19,
        "{}",
        e.reading()[0]
    );
}

#[test]
fn suite_accelerometer_reads_the_true_specific_force() {
    // Realistic aerodynamics, noise and biases off: moving through still air, the accelerometer
    // must see the drag (which a nominal model would not predict).
    let q = Quadrotor::paper_default();
    let mut o = PlantOptions {
        sensor_noise: false,
        sensor_biases: false,
        constant_wind: false,
        gusts: false,
        ..PlantOptions::default()
    };
    o.imu.vibration_accel_m_s2 = 0.0;
    o.imu.vibration_gyro_rad_s = 0.0;
    let p = PlantParams::new(q.params(), &Perturbation::none()).unwrap();
    let w_h = q.hover_speed_rad_s(9.80665);
    let mut x0 = PlantState::at_rest();
    x0.motor_speed_rad_s = Vector4::repeat(w_h);
    x0.velocity_m_s = Vector3::new(5.0, 0.0, 0.0);
    let plant = Plant::new(p, &o, q.params(), x0, 0).unwrap();
    let s = SensorSuite::new(&o, 0, &plant).unwrap();
    let a = s.measurement().accel_m_s2;
    let drag = 0.40 * 5.0 + 0.5 * 1.225 * 0.02 * 25.0 / p.mass_kg;
    assert!((a.x + drag).abs() < 1e-9, "{a}");
}

/// The suite reports the rotor-harmonic vibration it uses: present with the default IMU
/// (2 m/s² RMS), absent when both amplitudes are 0.
#[test]
fn the_suite_reports_its_vibration() {
    let q = Quadrotor::paper_default();
    let p = PlantParams::new(q.params(), &Perturbation::none()).unwrap();
    let mut o = PlantOptions::default();
    let plant = Plant::new(p, &o, q.params(), PlantState::at_rest(), 0).unwrap();
    assert!(SensorSuite::new(&o, 0, &plant)
        .unwrap()
        .vibration()
        .is_some());
    o.imu.vibration_accel_m_s2 = 0.0;
    o.imu.vibration_gyro_rad_s = 0.0;
    assert!(SensorSuite::new(&o, 0, &plant)
        .unwrap()
        .vibration()
        .is_none());
}

/// The rotor-harmonic vibration has the RMS it is given on every axis: four rotors at hover
/// speed whose angles advance at slightly different rates (so that the four sinusoids are
/// incoherent), averaged over 200 s: 2 m/s² and 0.05 rad/s per axis within 1 %.
#[test]
fn vibration_has_its_rms_on_every_axis() {
    use indi_sim::sensors::Vibration;
    let w_h = 800.0;
    let v = Vibration::new(2.0, 0.05, w_h, f64::INFINITY, 3).unwrap();
    let (mut sa, mut sg, n) = (Vector3::<f64>::zeros(), Vector3::<f64>::zeros(), 400_000);
    for k in 0..n {
        let t = k as f64 * 5e-4;
        let angle = Vector4::from_fn(|i, _| (1.0 + 0.013 * i as f64) * 37.0 * t);
        let (g, a) = v.at(&angle, &Vector4::repeat(w_h));
        sa += a.component_mul(&a);
        sg += g.component_mul(&g);
    }
    let (ra, rg) = (
        (sa / n as f64).map(f64::sqrt),
        (sg / n as f64).map(f64::sqrt),
    );
    assert!((ra / 2.0).add_scalar(-1.0).abs().max() < 0.01, "{ra}");
    assert!((rg / 0.05).add_scalar(-1.0).abs().max() < 0.01, "{rg}");
}

/// A delay is quantised up to whole plant steps with a 10⁻⁹ s tolerance: 2 ms + 10⁻¹⁰ s is 2 steps
/// of 1 ms, 2 ms + 10⁻⁸ s is 3.
#[test]
fn delays_quantise_up_with_a_nanosecond_tolerance() {
    use indi_sim::sensors::delay::quantised_delay_s;
    assert_eq!(quantised_delay_s(0.002 + 1e-10, 0.001), 0.002);
    assert_eq!(quantised_delay_s(0.002 + 1e-8, 0.001), 0.003);
}

/// A delay line holds what is in flight and releases the newest due value.
#[test]
fn a_delay_line_counts_what_is_in_flight() {
    use indi_sim::sensors::DelayLine;
    let mut line = DelayLine::new(1000.0, 0.01);
    assert!(line.is_empty());
    line.push(0.005, 1.0);
    line.push(0.006, 2.0);
    assert!(!line.is_empty());
    assert_eq!(line.len(), 2);
    assert_eq!(line.pop_due(0.0055), Some(1.0));
    assert_eq!(line.len(), 1);
    assert_eq!(line.pop_due(0.01), Some(2.0));
    assert!(line.is_empty());
    assert_eq!(line.len(), 0);
}

/// The discrete noise σ of the IMU is its density × √(rate/2) (white noise band-limited at
/// Nyquist), and 0 with the noise off.
#[test]
fn imu_noise_sigma_is_the_density_over_the_nyquist_band() {
    use indi_sim::sensors::{Imu, ImuOptions};
    let o = ImuOptions::default();
    let imu = Imu::new(&o, 400.0, true, false, 0).unwrap();
    let want = (
        o.gyro_noise_density_rad_s_sqrt_hz * 200f64.sqrt(),
        o.accel_noise_density_m_s2_sqrt_hz * 200f64.sqrt(),
    );
    assert!(
        (imu.sigmas().0 - want.0).abs() < 1e-15 && (imu.sigmas().1 - want.1).abs() < 1e-15,
        "{:?} vs {want:?}",
        imu.sigmas()
    );
    assert_eq!(
        Imu::new(&o, 400.0, false, false, 0).unwrap().sigmas(),
        (0.0, 0.0)
    );
}

/// The mocap reports the latency it uses: the configured latency and jitter with mocap latency
/// on (the realistic default: 18 ms), and no latency with it off.
#[test]
fn the_mocap_reports_its_latency() {
    let q = Quadrotor::paper_default();
    let p = PlantParams::new(q.params(), &Perturbation::none()).unwrap();
    let mut o = PlantOptions::default();
    let plant = Plant::new(p, &o, q.params(), PlantState::at_rest(), 0).unwrap();
    let on = SensorSuite::new(&o, 0, &plant).unwrap();
    assert_eq!(
        on.mocap().latency_s(),
        (o.mocap.latency_s, o.mocap.latency_jitter_s)
    );
    assert!(o.mocap.latency_s > 0.01);
    o.mocap_latency = false;
    assert_eq!(
        SensorSuite::new(&o, 0, &plant)
            .unwrap()
            .mocap()
            .latency_s()
            .0,
        0.0
    );
}

/// When the rotor's edges come faster than the capture timer's tick (1 kHz timer, 64 edges per
/// revolution at 1000 rad/s: an edge every 0.1 ms), several edges share one captured tick; the
/// zero periods between them are not measurements, so the reading stays finite, positive and
/// within what the timer can resolve, pitch / tick, and the edges go on being counted.
#[test]
fn edges_faster_than_the_timer_tick_give_a_bounded_reading() {
    let o = EncoderOptions {
        pulses_per_rev: 64,
        timer_clock_hz: 1000.0,
        edge_jitter_s: 0.0,
        ..EncoderOptions::default()
    };
    let w = 1000.0;
    let pitch = 2.0 * std::f64::consts::PI / 64.0;
    let mut e = Encoders::new(
        &o,
        1000.0,
        true,
        false,
        5,
        &Vector4::repeat(w),
        &Vector4::zeros(),
    )
    .unwrap();
    let dt = 1e-4;
    for k in 1..=2000 {
        let t = k as f64 * dt;
        e.update(t, &Vector4::repeat(w * t), &Vector4::repeat(w));
        for r in e.reading().iter() {
            assert!(
                r.is_finite() && *r > 0.0 && *r <= pitch * 1000.0 * (1.0 + 1e-9),
                "t = {t}: {r}"
            );
        }
    }
}

/// The IMU and the encoders report the delivery delay they were built with.
#[test]
fn the_imu_and_the_encoders_report_their_delays() {
    let o = ImuOptions {
        delay_s: 0.0036,
        ..ImuOptions::default()
    };
    assert_eq!(
        Imu::new(&o, 500.0, false, false, 1).unwrap().delay_s(),
        0.0036
    );
    let o = EncoderOptions {
        delay_s: 0.0007,
        ..EncoderOptions::default()
    };
    let e = Encoders::new(
        &o,
        500.0,
        true,
        false,
        1,
        &Vector4::repeat(1000.0),
        &Vector4::zeros(),
    );
    assert_eq!(e.unwrap().delay_s(), 0.0007);
}

/// The IMU dropout window is [start, start + duration).
#[test]
fn the_imu_dropout_lasts_from_its_start_for_its_duration() {
    let o = ImuOptions {
        dropout_start_s: 1.0,
        dropout_duration_s: 0.05,
        ..ImuOptions::default()
    };
    let inside = |t: f64| o.in_dropout(t);
    assert_eq!(
        [
            inside(0.99),
            inside(1.0),
            inside(1.04),
            inside(1.05),
            inside(2.0)
        ],
        [false, true, true, false, false]
    );
}

/// The vibration is periodic in each rotor's angle: turning any rotor by a whole revolution
/// gives the same gyro and accelerometer vibration (sinusoids of the rotor angle plus a phase).
#[test]
fn vibration_is_periodic_in_each_rotor_angle() {
    use indi_sim::sensors::Vibration;
    let v = Vibration::new(2.0, 0.3, 1386.0, f64::INFINITY, 7).unwrap();
    let w = Vector4::new(1300.0, 1400.0, 1350.0, 1420.0);
    let a = Vector4::new(0.3, 1.1, 2.0, -0.7);
    let (g0, a0) = v.at(&a, &w);
    assert!(a0.norm() > 0.1 && g0.norm() > 0.01, "{a0} {g0}");
    for i in 0..4 {
        let mut turned = a;
        turned[i] += 2.0 * std::f64::consts::PI;
        let (g1, a1) = v.at(&turned, &w);
        assert!(
            (a1 - a0).norm() < 1e-9 && (g1 - g0).norm() < 1e-9,
            "rotor {i}: {a1} vs {a0}, {g1} vs {g0}"
        );
    }
}

/// The vibration phases are uniform over the revolution: over 400 seeds, rotor 1's vibration
/// at rotor angle 0 (amplitude × sin φ) and at π/2 (amplitude × cos φ) have the same mean
/// square, as E[sin² φ] = E[cos² φ] = ½ for a uniform φ (phases drawn from part of the circle
/// would make them differ: 2/π · u instead of 2π · u gives about 0.1; measured 0.90, bounds
/// 0.75–1.33, about ±3 standard errors of the 800 phases).
#[test]
fn vibration_phases_are_uniform_over_the_revolution() {
    use indi_sim::sensors::Vibration;
    let w = Vector4::new(1386.0, 0.0, 0.0, 0.0);
    let (mut sin2, mut cos2) = (0.0, 0.0);
    for seed in 0..400 {
        let v = Vibration::new(2.0, 0.3, 1386.0, f64::INFINITY, seed).unwrap();
        let at = |a: f64| v.at(&Vector4::new(a, 0.0, 0.0, 0.0), &w);
        let ((g0, a0), (g1, a1)) = (at(0.0), at(std::f64::consts::FRAC_PI_2));
        sin2 += a0.norm_squared() + g0.norm_squared() / 0.3f64.powi(2) * 4.0;
        cos2 += a1.norm_squared() + g1.norm_squared() / 0.3f64.powi(2) * 4.0;
    }
    let ratio = sin2 / cos2;
    assert!((0.75..=1.33).contains(&ratio), "{ratio}");
}

/// The mocap latency and the encoder and IMU delays are at most 1 s, the mocap jitter at most
/// 0.1 s (and the IMU's low-pass positive):
/// those limits are accepted, anything above refused by name.
#[test]
fn sensor_delays_above_their_limits_are_refused() {
    fn refused(r: Result<(), indi_sim::SimError>, name: &str) {
        match r {
            Err(indi_sim::SimError::InvalidArgument { name: got, .. }) => assert_eq!(got, name),
            other => panic!("{name}: {other:?}"),
        }
    }
    let enc = EncoderOptions {
        delay_s: 1.0,
        ..EncoderOptions::default()
    };
    enc.validate().unwrap();
    refused(
        EncoderOptions {
            delay_s: 2.0,
            ..enc
        }
        .validate(),
        "encoder.delay_s",
    );
    let imu = ImuOptions {
        delay_s: 1.0,
        ..ImuOptions::default()
    };
    imu.validate().unwrap();
    // The IMU's internal low-pass must be positive (∞: none); NaN or ≤ 0 is refused.
    for lowpass_hz in [f64::NAN, 0.0, -100.0] {
        refused(
            ImuOptions { lowpass_hz, ..imu }.validate(),
            "imu.lowpass_hz",
        );
    }
    refused(
        ImuOptions {
            delay_s: 2.0,
            ..imu
        }
        .validate(),
        "imu.delay_s",
    );
    let ok = MocapOptions {
        latency_s: 1.0,
        latency_jitter_s: 0.1,
        ..MocapOptions::default()
    };
    ok.validate().unwrap();
    refused(
        MocapOptions {
            latency_s: 2.0,
            ..ok
        }
        .validate(),
        "mocap.latency_s",
    );
    refused(
        MocapOptions {
            latency_jitter_s: 0.2,
            ..ok
        }
        .validate(),
        "mocap.latency_jitter_s",
    );
}
