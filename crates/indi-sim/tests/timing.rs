//! The hardware timing of the realistic plant: delay lines, mocap latency / jitter / tracker velocity,
//! IMU delay and vibration, motor asymmetry, actuation delay, nominal timing, random vehicles.
use std::f64::consts::PI;

use indi_core::Quadrotor;
use indi_sim::dynamics::{MotorShape, PlantState};
use indi_sim::sensors::mocap::{butterworth2_coefficients, velocity_lag_s};
use indi_sim::sensors::{
    EncoderOptions, Encoders, Imu, ImuOptions, Mocap, MocapOptions, Vibration,
};
use indi_sim::{
    nominal_timing, nominal_timing_at, Hover, Lissajous, Perturbation, PerturbationSpread, Plant,
    PlantOptions, PlantParams, Scenario, SimError,
};
use nalgebra::{Vector3, Vector4};

const G: f64 = 9.80665;

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|e| e * e).sum::<f64>() / x.len() as f64).sqrt()
}

#[test]
fn imu_delay_line_delivers_at_the_first_plant_instant_after_the_delay() {
    let o = ImuOptions {
        delay_s: 0.0025,
        ..ImuOptions::default()
    };
    let mut imu = Imu::new(&o, 100.0, false, false, 1).unwrap();
    let z = Vector3::zeros();
    imu.sample_at(0.0, &z, &z, None); // primes the held sample
    imu.deliver(0.0);
    assert_eq!(imu.last().gyro_rad_s, z);
    imu.sample_at(0.010, &Vector3::new(1.0, 0.0, 0.0), &z, None);
    for (t, expect) in [
        (0.010, 0.0),
        (0.011, 0.0),
        (0.012, 0.0),
        (0.013, 1.0),
        (0.014, 1.0),
    ] {
        imu.deliver(t);
        assert_eq!(imu.last().gyro_rad_s.x, expect, "t = {t}");
    }
}

#[test]
fn encoder_delay_line_delays_the_reading() {
    let o = EncoderOptions {
        delay_s: 0.0005,
        ..EncoderOptions::default()
    };
    // Quantisation off: the reading is the instantaneous speed at the read-out (400 Hz).
    let w0 = Vector4::repeat(1000.0);
    let mut e = Encoders::new(&o, 400.0, false, false, 1, &w0, &Vector4::zeros()).unwrap();
    let mut seen = Vec::new();
    for k in 1..=20 {
        let t = k as f64 * 1e-3;
        let w = Vector4::repeat(1000.0 + k as f64);
        e.update(t, &(w * t), &w);
        seen.push(e.reading()[0]);
    }
    // Read-out due at 0 → taken at the first update, 1 ms (ω = 1001), delivered at 2 ms
    // (≥ 1.5 ms); due at 2.5 ms → taken at 3 ms (ω = 1003), delivered at 4 ms (≥ 3.5 ms).
    assert_eq!(seen[..4], [1000.0, 1001.0, 1001.0, 1003.0], "{seen:?}");
}

fn moving(t: f64, v: f64, a: f64) -> PlantState {
    let mut x = PlantState::at_rest();
    x.position_m.x = v * t + 0.5 * a * t * t;
    x.velocity_m_s.x = v + a * t;
    x
}

#[test]
fn mocap_latency_jitter_keeps_order_and_has_the_nominal_mean() {
    let o = MocapOptions::default(); // 18 ms, 1 ms jitter
    let v = 1.0;
    let mut m = Mocap::new(&o, 360.0, false, true, false, 9, &moving(0.0, v, 0.0)).unwrap();
    let dt = 1e-3;
    let (mut lat, mut prev_sample_t) = (Vec::new(), f64::NEG_INFINITY);
    for k in 0..200_000 {
        let t = k as f64 * dt;
        m.update(t, &moving(t, v, 0.0));
        if t > 0.05 && m.age_s(t) == 0.0 {
            let ts = m.current().position_m.x / v;
            assert!(ts > prev_sample_t, "order: {ts} after {prev_sample_t}");
            prev_sample_t = ts;
            let l = t - ts;
            assert!(
                l >= 0.018 - 0.003 - 1e-9 && l <= 0.018 + 0.003 + dt + 1e-9,
                "{l}"
            );
            lat.push(l);
        }
    }
    let nominal = nominal_timing(&PlantOptions::default(), &Quadrotor::paper_default());
    let ml = mean(&lat);
    eprintln!(
        "mean mocap latency {ml} s, nominal {}",
        nominal.mocap_latency_s
    );
    assert!(
        (ml - nominal.mocap_latency_s).abs() < 2e-4,
        "{ml} vs {nominal:?}"
    );
}

#[test]
fn mocap_age_counts_from_arrival() {
    let o = MocapOptions {
        latency_jitter_s: 0.0,
        ..MocapOptions::default()
    };
    let mut m = Mocap::new(&o, 360.0, false, true, false, 9, &moving(0.0, 1.0, 0.0)).unwrap();
    let mut last_age = 0.0;
    for k in 0..1000 {
        let t = k as f64 * 1e-3;
        m.update(t, &moving(t, 1.0, 0.0));
        let age = m.age_s(t);
        // resets to 0 at each arrival, else grows by one plant step; once the delayed samples
        // flow (after 18 ms), never more than the 2 / 3 ms sample spacing
        assert!(
            age == 0.0 || (age - last_age - 1e-3).abs() < 1e-9,
            "{t}: {age}"
        );
        assert!(t < 0.02 || age <= 0.002 + 1e-9, "{t}: {age}");
        last_age = age;
    }
}

#[test]
fn tracker_velocity_lags_by_the_documented_lag() {
    let o = MocapOptions::default();
    let a = 2.0;
    let x0 = moving(0.0, 0.0, a);
    // latency off: the lag of the velocity behind the position is the filter's alone
    let mut m = Mocap::new(&o, 360.0, false, false, true, 1, &x0).unwrap();
    let lag = m.velocity_lag_s();
    assert!((lag - velocity_lag_s(30.0, 360.0)).abs() < 1e-15);
    // 1/(2·360) + digital DC group delay (close to the analog √2/(2π·30) = 7.50 ms)
    assert!(lag > 0.0085 && lag < 0.0095, "{lag}");
    let mut err = Vec::new();
    for k in 0..2000 {
        let t = k as f64 * 1e-3;
        m.update(t, &moving(t, 0.0, a));
        if t > 0.5 {
            let s = m.current();
            let ts = (2.0 * s.position_m.x / a).sqrt(); // the sample's own instant
            err.push((a * ts - s.velocity_m_s.x) / a);
        }
    }
    let me = mean(&err);
    eprintln!("velocity lag measured {me} s, documented {lag} s");
    assert!((me / lag - 1.0).abs() < 0.007, "{me} vs {lag}"); // measured 0.37 % (was 3 %)
}

#[test]
fn tracker_velocity_noise_level() {
    let o = MocapOptions::default();
    let x0 = PlantState::at_rest();
    let mut m = Mocap::new(&o, 360.0, true, false, true, 4, &x0).unwrap();
    let mut vx = Vec::new();
    for k in 0..200_000 {
        let t = k as f64 * 1e-3;
        m.update(t, &x0);
        if k % 3 == 0 && t > 0.1 {
            vx.push(m.current().velocity_m_s.x);
        }
    }
    // Theory for uniform sampling at 360 Hz: σ_v = σ_x f_s · ‖h ∗ (1 − z⁻¹)‖₂.
    let [b0, b1, b2, a1, a2] = butterworth2_coefficients(30.0, 360.0);
    let (mut u, mut y) = ([0.0; 3], [0.0; 3]);
    let mut ss = 0.0;
    for n in 0..2000 {
        let x = match n {
            0 => 1.0,
            1 => -1.0,
            _ => 0.0,
        };
        u = [x, u[0], u[1]];
        let yn = b0 * u[0] + b1 * u[1] + b2 * u[2] - a1 * y[0] - a2 * y[1];
        y = [yn, y[0], y[1]];
        ss += yn * yn;
    }
    let theory = o.position_noise_m * 360.0 * ss.sqrt();
    let s = rms(&vx);
    eprintln!("tracker velocity noise {s} m/s, uniform-sampling theory {theory} m/s");
    // The real sample spacing alternates 2 / 3 ms (plant-instant quantisation), which adds
    // ≈ 25 % to the uniform-sampling value (measured ≈ 2.4 cm/s vs 1.9 cm/s).
    assert!(s > theory && s < 1.4 * theory, "{s} vs {theory}");
    assert!(s > 0.015 && s < 0.045, "{s}"); // measured 0.0239 m/s (was 0.005..0.05)
}

fn hover_speed() -> f64 {
    Quadrotor::paper_default().hover_speed_rad_s(G)
}

#[test]
fn vibration_rms_at_hover_is_the_configured_value_in_the_samples() {
    let wh = hover_speed();
    for seed in [1, 2, 3] {
        let v = Vibration::new(2.0, 0.05, wh, f64::INFINITY, seed).unwrap();
        // four rotors at slightly different speeds (they never are equal on a real vehicle)
        let w = Vector4::new(0.997, 1.002, 0.999, 1.001) * wh;
        let th0 = Vector4::new(0.1, 1.7, 3.2, 5.0);
        let (mut g, mut a) = (vec![Vec::new(); 3], vec![Vec::new(); 3]);
        for k in 0..60_000 {
            let t = k as f64 / 100.0; // 100 Hz IMU samples, 10 min
            let (gv, av) = v.at(&(th0 + w * t), &w);
            for j in 0..3 {
                g[j].push(gv[j]);
                a[j].push(av[j]);
            }
        }
        for j in 0..3 {
            let (rg, ra) = (rms(&g[j]), rms(&a[j]));
            assert!(
                (ra / 2.0 - 1.0).abs() < 0.03,
                "seed {seed} axis {j}: accel {ra}"
            );
            assert!(
                (rg / 0.05 - 1.0).abs() < 0.03,
                "seed {seed} axis {j}: gyro {rg}"
            );
        }
    }
    assert!(Vibration::new(0.0, 0.0, wh, f64::INFINITY, 1).is_none());
}

#[test]
fn vibration_is_attenuated_by_the_imus_internal_low_pass() {
    // One rotor at exactly ω_hover: the delivered RMS is the raw one times 1/√(1 + (f/f_lp)⁴).
    let wh = hover_speed();
    let raw = Vibration::new(2.0, 0.05, wh, f64::INFINITY, 9).unwrap();
    let lp = Vibration::new(2.0, 0.05, wh, 100.0, 9).unwrap();
    let w = Vector4::repeat(wh);
    let r = wh / (2.0 * PI) / 100.0;
    let h = 1.0 / (1.0 + r.powi(4)).sqrt();
    for k in 0..50 {
        let th = Vector4::new(0.3, 1.1, 2.9, 4.4) + Vector4::repeat(0.37 * k as f64);
        let (g0, a0) = raw.at(&th, &w);
        let (g1, a1) = lp.at(&th, &w);
        assert!((a1 - a0 * h).norm() < 1e-12 && (g1 - g0 * h).norm() < 1e-12);
    }
    assert!(h > 0.2 && h < 0.25, "{h}");
}

#[test]
fn vibration_is_at_the_rotor_frequency_and_aliased_by_the_sampling() {
    let wh = hover_speed();
    let v = Vibration::new(2.0, 0.05, wh, f64::INFINITY, 5).unwrap();
    let w = Vector4::new(wh, 0.0, 0.0, 0.0); // one rotor
    let f_rot = wh / (2.0 * PI);
    let dft_peak = |rate: f64, n: usize| {
        let x: Vec<f64> = (0..n)
            .map(|k| {
                let t = k as f64 / rate;
                v.at(&(w * t), &w).1.norm_squared().sqrt() * v.at(&(w * t), &w).1.x.signum()
            })
            .collect();
        let x: Vec<f64> = (0..n)
            .map(|k| {
                let t = k as f64 / rate;
                let _ = &x;
                v.at(&(w * t), &w).1.x
            })
            .collect();
        let mut best = (0.0, 0.0);
        for bin in 1..n / 2 {
            let f = bin as f64 * rate / n as f64;
            let (mut re, mut im) = (0.0, 0.0);
            for (k, xk) in x.iter().enumerate() {
                let ph = 2.0 * PI * bin as f64 * k as f64 / n as f64;
                re += xk * ph.cos();
                im -= xk * ph.sin();
            }
            let p = re * re + im * im;
            if p > best.1 {
                best = (f, p);
            }
        }
        best.0
    };
    // before sampling (at the 10 kHz reference rate): the rotor frequency
    let f = dft_peak(10_000.0, 4000);
    // Measured 0.65 Hz; 2.5 Hz is the DFT's frequency resolution, the physical limit here.
    assert!((f - f_rot).abs() < 2.5 + 1e-9, "{f} vs {f_rot}");
    // in the 100 Hz samples: the alias |f_rot − k·100| folded into [0, 50]
    let alias = {
        let r = f_rot.rem_euclid(100.0);
        if r > 50.0 {
            100.0 - r
        } else {
            r
        }
    };
    let fa = dft_peak(100.0, 400);
    assert!(
        (fa - alias).abs() < 0.25 + 1e-9,
        "{fa} vs alias {alias} of {f_rot}"
    );
}

#[test]
fn suite_adds_vibration_only_when_configured() {
    let q = Quadrotor::paper_default();
    let p = PlantParams::new(q.params(), &Perturbation::none()).unwrap();
    let mut x0 = PlantState::at_rest();
    x0.motor_speed_rad_s = Vector4::repeat(hover_speed());
    x0.rotor_angle_rad = Vector4::new(0.3, 1.0, 2.0, 4.0);
    let measure = |vib: f64| {
        let mut o = PlantOptions::ideal();
        o.imu.vibration_accel_m_s2 = vib;
        let plant = Plant::new(p, &o, q.params(), x0, 0).unwrap();
        let s = indi_sim::SensorSuite::new(&o, 0, &plant).unwrap();
        s.measurement().accel_m_s2
    };
    let a0 = measure(0.0);
    let a1 = measure(2.0);
    assert!((a0 - Vector3::new(0.0, 0.0, -G)).norm() < 1e-9, "{a0}");
    // The suite applies the IMU's internal low-pass of the options (ideal(): the default 100 Hz).
    let v = Vibration::new(
        2.0,
        0.0,
        hover_speed(),
        PlantOptions::ideal().imu.lowpass_hz,
        0,
    )
    .unwrap();
    let expect = v.at(&x0.rotor_angle_rad, &x0.motor_speed_rad_s).1;
    assert!(
        (a1 - a0 - expect).norm() < 1e-9 && expect.norm() > 0.1,
        "{a1} {expect}"
    );
}

#[test]
fn motor_spin_up_is_faster_than_spin_down_by_the_ratio() {
    let wr = 1400.0;
    let m = MotorShape::new(0.03, 1.3, 0.0, wr);
    let up = m.rate(wr + 10.0, wr);
    let down = -m.rate(wr - 10.0, wr);
    assert!((up / down - 1.3).abs() < 1e-12, "{up} {down}");
    // mean of the two time constants is τ_m
    let (tu, td) = (m.tau_s(wr, true), m.tau_s(wr, false));
    assert!((0.5 * (tu + td) - 0.03).abs() < 1e-15 && (td / tu - 1.3).abs() < 1e-12);
    // speed dependence: τ ∝ (ω_ref/ω)^e, clamped to [0.5, 2]·τ
    let m = MotorShape::new(0.03, 1.0, 0.5, wr);
    assert!((m.tau_s(wr / 2.0, true) / 0.03 - 2f64.sqrt()).abs() < 1e-12);
    assert!((m.tau_s(wr / 100.0, true) / 0.03 - 2.0).abs() < 1e-12);
    assert!((m.tau_s(wr * 100.0, true) / 0.03 - 0.5).abs() < 1e-12);
    assert!((m.tau_s(0.0, true) / 0.03 - 2.0).abs() < 1e-12);
    // The motor's rate uses that same τ(ω) on either side of ω_ref, for the square-root
    // exponent (the default) and a general one: ω̇ = (ω_ss − ω)/τ(ω).
    for e in [0.5, 0.7] {
        let m = MotorShape::new(0.03, 1.0, e, wr);
        for w in [0.3 * wr, 0.8 * wr, 1.5 * wr, 3.0 * wr] {
            let want = 10.0 / m.tau_s(w, true);
            assert!(
                (m.rate(w + 10.0, w) / want - 1.0).abs() < 1e-12,
                "e {e}, ω {w}: {} vs {want}",
                m.rate(w + 10.0, w)
            );
        }
    }

    // In the plant: the time to 63 % of a small step, up and down.
    let q = Quadrotor::paper_default();
    let p = PlantParams::new(q.params(), &Perturbation::none()).unwrap();
    let o = PlantOptions {
        motor_spin_down_ratio: 1.3,
        ..PlantOptions::ideal()
    };
    let step_time_in = |o: &PlantOptions, from_pwm: f64, to_pwm: f64| {
        let mut x0 = PlantState::at_rest();
        let mut plant = Plant::new(p, o, q.params(), x0, 0).unwrap();
        let w_from = plant.esc().speed_at_nominal_rad_s(from_pwm);
        x0.motor_speed_rad_s = Vector4::repeat(w_from);
        plant = Plant::new(p, o, q.params(), x0, 0).unwrap();
        let mut t = 0.0;
        let pwm = Vector4::repeat(to_pwm);
        plant.step(&pwm);
        let w_to = plant.esc_target_rad_s()[0];
        let target = w_from + 0.632 * (w_to - w_from);
        let mut prev = w_from;
        loop {
            let w = plant.state().motor_speed_rad_s[0];
            if (w - target) * (prev - target) <= 0.0 {
                // interpolate within the step
                return t - 1e-3 * (w - target) / (w - prev);
            }
            prev = w;
            plant.step(&pwm);
            t += 1e-3;
            assert!(t < 1.0); // a loop guard (crossings measured at ≤ 0.033 s), not a bound
        }
    };
    let step_time = |from_pwm: f64, to_pwm: f64| step_time_in(&o, from_pwm, to_pwm);
    let v = q.params().pwm_max;
    let (lo, hi) = (0.5 * v, 0.52 * v);
    let t_up = step_time(lo, hi);
    let t_down = step_time(hi, lo);
    eprintln!("63 % step times: up {t_up} s, down {t_down} s");
    assert!((t_down / t_up - 1.3).abs() < 0.02, "{t_up} {t_down}"); // measured 0.0119

    // The speed dependence alone (r = 1, e = 0.5) is in the plant too: a small step at a speed
    // below the hover speed ω_ref is slower than with e = 0 by (ω_ref/ω)^e.
    let shaped = |e: f64| PlantOptions {
        motor_tau_speed_exponent: e,
        ..PlantOptions::ideal()
    };
    let (lo, hi) = (0.25 * v, 0.26 * v);
    let slow = step_time_in(&shaped(0.5), lo, hi) / step_time_in(&shaped(0.0), lo, hi);
    let plant = Plant::new(p, &shaped(0.0), q.params(), PlantState::at_rest(), 0).unwrap();
    let w = plant.esc().speed_at_nominal_rad_s(lo);
    let want = (p.hover_speed_rad_s(9.80665) / w).sqrt();
    assert!(
        want > 1.1 && (slow / want - 1.0).abs() < 0.03,
        "{slow} vs {want}"
    );
}

#[test]
fn actuator_delay_holds_the_initial_speeds_until_the_first_command_arrives() {
    let hover = Hover::new(Vector3::new(0.0, 0.0, -1.0), 0.3);
    let fly = |d: f64| {
        let s = Scenario {
            plant: PlantOptions {
                actuator_delay_s: d,
                ..PlantOptions::ideal()
            },
            ..Scenario::ideal()
        };
        s.simulate(&Lissajous::paper(1.125, 0.0).unwrap(), Some(0.02), 1)
            .unwrap()
    };
    let _ = hover;
    let (a, b) = (fly(0.0), fly(0.002));
    assert_eq!(a.motor_speed_rad_s[0], b.motor_speed_rad_s[0]);
    // with a one-period delay nothing has reached the ESC before t = 2 ms (ω_ss = ω0)
    assert_eq!(b.motor_speed_rad_s[1], b.motor_speed_rad_s[0]);
    assert_ne!(a.motor_speed_rad_s[1], a.motor_speed_rad_s[0]);
    // and the delayed flight's speeds at row k + 1 follow the commands of row k
    assert_ne!(a.motor_speed_rad_s[5], b.motor_speed_rad_s[5]);
}

#[test]
fn nominal_timing_terms() {
    let q = Quadrotor::paper_default();
    let o = PlantOptions::default();
    let t = nominal_timing_at(&o, &q, 500.0).unwrap();
    let wh = q.hover_speed_rad_s(G);
    // mocap: 18 ms + ≈ half a plant step of arrival quantisation (1 ms jitter)
    // Measured to 1e-17 here and in the terms below; the bounds are rounding margins.
    assert!((t.mocap_latency_s - 0.0185).abs() < 1e-12, "{t:?}");
    assert!((t.mocap_velocity_lag_s - velocity_lag_s(30.0, 360.0)).abs() < 1e-15);
    // IMU: 2 ms + mean hold age of a 100 Hz sample read at 500 Hz (0, 2, 4, 6, 8 ms → 4 ms)
    assert!((t.imu_delay_s - 0.006).abs() < 1e-12, "{t:?}");
    // encoders: 0.5 ms → 1 ms (plant step) + hold of 400 Hz read at 500 Hz + one strip period
    let hold = indi_sim::timing::mean_hold_age_s(400.0, 1000.0, 500.0);
    assert!(
        (t.encoder_delay_s - (0.001 + hold + 2.0 * PI / wh)).abs() < 1e-9,
        "{t:?}"
    );
    assert!((t.actuator_delay_s - 0.001).abs() < 1e-12);
    // observed at every plant instant (the default of `nominal_timing` without a controller rate)
    let tp = nominal_timing(&o, &q);
    assert!((tp.imu_delay_s - 0.0065).abs() < 1e-12, "{tp:?}");
    // ideal: no delays, only the hold ages
    let ti = nominal_timing_at(&PlantOptions::ideal(), &q, 500.0).unwrap();
    assert_eq!(ti.mocap_latency_s, 0.0);
    assert_eq!(ti.mocap_velocity_lag_s, 0.0);
    assert!((ti.imu_delay_s - 0.004).abs() < 1e-12);
    assert_eq!(ti.actuator_delay_s, 0.0);
    assert!((ti.encoder_delay_s - hold).abs() < 1e-12);
}

/// Measures the mean lag of a sensor reading against a ramp as the controller sees it at 500 Hz.
#[test]
fn nominal_imu_and_encoder_delays_match_a_ramp_measurement() {
    let q = Quadrotor::paper_default();
    let o = PlantOptions::default();
    let t_nom = nominal_timing_at(&o, &q, 500.0).unwrap();
    let wh = q.hover_speed_rad_s(G);
    // IMU gyro on a ramp Ω_x = α t
    let alpha = 1.0;
    let mut imu = Imu::new(&o.imu, 100.0, false, false, 1).unwrap();
    let mut clock = indi_sim::sensors::clock::SampleClock::new(100.0);
    let mut lag_imu = Vec::new();
    // encoders on a speed ramp ω = ω_h + β t (rotor angle integrated exactly)
    let beta = 5.0;
    let angle = |t: f64| wh * t + 0.5 * beta * t * t;
    let mut enc = Encoders::new(
        &o.encoder,
        400.0,
        true,
        false,
        1,
        &Vector4::repeat(wh),
        &Vector4::zeros(),
    )
    .unwrap();
    let (mut lag_enc, mut strip_period) = (Vec::new(), Vec::new());
    for k in 0..20_000 {
        let t = k as f64 * 1e-3;
        if clock.due(t) {
            imu.sample_at(
                t,
                &Vector3::new(alpha * t, 0.0, 0.0),
                &Vector3::zeros(),
                None,
            );
        }
        imu.deliver(t);
        enc.update(
            t,
            &Vector4::repeat(angle(t)),
            &Vector4::repeat(wh + beta * t),
        );
        if k % 2 == 0 && t > 0.5 {
            lag_imu.push(t - imu.last().gyro_rad_s.x / alpha);
            lag_enc.push(t - (enc.reading()[0] - wh) / beta);
            strip_period.push(2.0 * PI / (wh + beta * t));
        }
    }
    let (li, le) = (mean(&lag_imu), mean(&lag_enc));

    eprintln!(
        "measured lags: IMU {li} s (nominal {}), encoder {le} s (nominal {})",
        t_nom.imu_delay_s, t_nom.encoder_delay_s
    );
    assert!((li - t_nom.imu_delay_s).abs() < 8e-7, "{li} vs {t_nom:?}"); // measured 4.1e-7 (was 1e-4)
                                                                         // the nominal value is for hover; the ramp speeds the rotor up, so use its mean strip period
    let expect = t_nom.encoder_delay_s - 2.0 * PI / wh + mean(&strip_period);
    assert!((le - expect).abs() < 1e-4, "{le} vs {expect}"); // measured 8.5e-5
}

#[test]
fn random_perturbation_is_deterministic_and_within_the_spread() {
    let s = PerturbationSpread::default();
    let a = Perturbation::random(7, &s);
    assert_eq!(a, Perturbation::random(7, &s));
    assert_ne!(a, Perturbation::random(8, &s));
    let within = |x: f64, w: f64| (x - 1.0).abs() <= w;
    let mut masses = Vec::new();
    for seed in 0..500 {
        let p = Perturbation::random(seed, &s);
        p.validate().unwrap();
        assert!(within(p.mass_factor, 0.10));
        assert!(p.inertia_factors.iter().all(|&f| within(f, 0.15)));
        assert!(p.k_tau_factors.iter().all(|&f| within(f, 0.05)));
        assert!(p.k_mu_z_factors.iter().all(|&f| within(f, 0.15)));
        assert!(within(p.j_rz_factor, 0.30));
        assert!(within(p.motor_time_constant_factor, 0.30));
        assert!(p.com_offset_m.iter().all(|c| c.abs() <= 0.005));
        assert_eq!((p.arm_factor, p.omega_max_factor), (1.0, 1.0));
        masses.push(p.mass_factor);
    }
    // uniform on [0.9, 1.1]: mean 1, sd 0.2/√12 = 0.0577
    let m = mean(&masses);
    let sd = (masses.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / 499.0).sqrt();
    assert!(
        (m - 1.0).abs() < 0.01 && (sd / 0.0577 - 1.0).abs() < 0.1,
        "{m} {sd}"
    );
    let bad = PerturbationSpread { mass: 1.0, ..s };
    assert!(matches!(
        Perturbation::try_random(1, &bad),
        Err(SimError::InvalidArgument {
            name: "spread.mass",
            ..
        } | SimError::OutOfRange {
            name: "spread.mass",
            ..
        })
    ));
}

#[test]
fn new_timing_fields_are_validated_by_name() {
    type Edit = fn(&mut PlantOptions, f64);
    let cases: [(&str, Edit); 9] = [
        ("mocap.latency_s", |o, x| o.mocap.latency_s = x),
        ("mocap.latency_jitter_s", |o, x| {
            o.mocap.latency_jitter_s = x
        }),
        ("mocap.velocity_cutoff_hz", |o, x| {
            o.mocap.velocity_cutoff_hz = x
        }),
        ("imu.delay_s", |o, x| o.imu.delay_s = x),
        ("imu.vibration_accel_m_s2", |o, x| {
            o.imu.vibration_accel_m_s2 = x
        }),
        ("imu.vibration_gyro_rad_s", |o, x| {
            o.imu.vibration_gyro_rad_s = x
        }),
        ("encoder.delay_s", |o, x| o.encoder.delay_s = x),
        ("actuator_delay_s", |o, x| o.actuator_delay_s = x),
        ("motor_tau_speed_exponent", |o, x| {
            o.motor_tau_speed_exponent = x
        }),
    ];
    for (name, edit) in cases {
        for bad in [-1e-3, f64::NAN, f64::INFINITY] {
            let mut o = PlantOptions::default();
            edit(&mut o, bad);
            match o.validate() {
                Err(SimError::InvalidArgument { name: n, .. })
                | Err(SimError::OutOfRange { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{name} = {bad}: {other:?}"),
            }
        }
    }
    let o = PlantOptions {
        motor_spin_down_ratio: 0.0,
        ..PlantOptions::default()
    };
    assert!(matches!(
        o.validate(),
        Err(SimError::InvalidArgument {
            name: "motor_spin_down_ratio",
            ..
        } | SimError::OutOfRange {
            name: "motor_spin_down_ratio",
            ..
        })
    ));
    // a cut-off at or above the mocap Nyquist frequency is refused by the tracker
    let mut o = PlantOptions::default();
    o.mocap.velocity_cutoff_hz = 180.0;
    let r = Scenario {
        plant: o,
        ..Scenario::default()
    }
    .simulate(&Hover::new(Vector3::zeros(), 0.0), Some(0.01), 0);
    assert!(matches!(
        r,
        Err(SimError::InvalidArgument {
            name: "mocap.velocity_cutoff_hz",
            ..
        } | SimError::OutOfRange {
            name: "mocap.velocity_cutoff_hz",
            ..
        })
    ));
}

/// The mean hold age of a sensor whose rate does not divide the plant's (333 Hz at 1 kHz, a
/// cycle of 1000 plant steps), against integer arithmetic: at plant step j the newest sample is
/// k = ⌊333 j / 1000⌋, taken at step ⌈1000 k / 333⌉, so its age is j − ⌈1000 k / 333⌉ ms.
#[test]
fn mean_hold_age_of_an_incommensurate_rate_is_the_cycle_mean() {
    let (r, n) = (333u64, 1000u64);
    let total: u64 = (0..n)
        .map(|j| {
            let k = j * r / 1000;
            j - (k * 1000).div_ceil(r)
        })
        .sum();
    let want = total as f64 / n as f64 * 1e-3;
    let got = indi_sim::timing::mean_hold_age_s(333.0, 1000.0, 1000.0);
    assert!((got - want).abs() < 1e-12, "{got} vs {want}");
}
