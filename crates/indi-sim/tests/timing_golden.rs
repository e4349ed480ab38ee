//! With every hardware-timing effect neutral, the plant and sensors are bit-identical to the
//! code before those effects existed (golden hashes recorded on that code), and `ideal()` is a
//! plant with every new effect neutral.
use indi_core::Quadrotor;
use indi_sim::dynamics::PlantState;
use indi_sim::{Perturbation, Plant, PlantOptions, PlantParams, SensorSuite};
use nalgebra::{Vector3, Vector4};

struct Fnv(u64);
impl Fnv {
    fn eat(&mut self, xs: &[f64]) {
        for x in xs {
            for b in x.to_bits().to_le_bytes() {
                self.0 ^= b as u64;
                self.0 = self.0.wrapping_mul(0x100000001b3);
            }
        }
    }
}

fn open_loop_hash(o: &PlantOptions, perturb: &Perturbation, seed: u64) -> u64 {
    let quad = Quadrotor::paper_default();
    let params = PlantParams::new(quad.params(), perturb).unwrap();
    let mut x0 = PlantState::at_rest();
    x0.position_m = Vector3::new(0.0, 0.0, -1.0);
    x0.motor_speed_rad_s = params.speeds_for_wrench(&Vector3::zeros(), params.mass_kg * 9.80665);
    x0.rotor_angle_rad = SensorSuite::initial_rotor_angles(seed);
    let mut plant = Plant::new(params, o, quad.params(), x0, seed).unwrap();
    let mut s = SensorSuite::new(o, seed, &plant).unwrap();
    let mut h = Fnv(0xcbf29ce484222325);
    for k in 0..1500 {
        let t = k as f64 * 1e-3;
        let pwm = Vector4::from_fn(|i, _| 0.55 + 0.1 * (7.0 * t + i as f64).sin());
        plant.step(&pwm);
        s.update(&plant);
        let m = s.measurement();
        let x = plant.state();
        h.eat(x.position_m.as_slice());
        h.eat(x.velocity_m_s.as_slice());
        h.eat(x.attitude.coords.as_slice());
        h.eat(x.body_rate_rad_s.as_slice());
        h.eat(x.motor_speed_rad_s.as_slice());
        h.eat(x.rotor_angle_rad.as_slice());
        h.eat(m.position_m.as_slice());
        h.eat(m.velocity_m_s.as_slice());
        h.eat(m.rotation.as_slice());
        h.eat(m.gyro_rad_s.as_slice());
        h.eat(m.accel_m_s2.as_slice());
        h.eat(m.motor_speeds_rad_s.as_slice());
    }
    h.0
}

/// The realistic plant as it was before the hardware-timing model: 3 ms latency, white-noise velocity, no
/// other timing effect.
fn realistic_before_issue_10() -> PlantOptions {
    let mut o = PlantOptions::default();
    o.mocap.latency_s = 0.003;
    o.mocap.velocity_noise_m_s = 0.01;
    neutral_timing(&mut o);
    o
}

fn neutral_timing(o: &mut PlantOptions) {
    o.mocap.latency_jitter_s = 0.0;
    o.mocap_velocity_from_positions = false;
    o.imu.delay_s = 0.0;
    o.imu.vibration_accel_m_s2 = 0.0;
    o.imu.vibration_gyro_rad_s = 0.0;
    o.encoder.delay_s = 0.0;
    o.actuator_delay_s = 0.0;
    o.motor_spin_down_ratio = 1.0;
    o.motor_tau_speed_exponent = 0.0;
}

#[test]
fn neutral_timing_is_bit_identical_to_the_plant_before_issue_10() {
    // Recorded with the code of commit dbccb72 (before the timing effects).
    let ideal = open_loop_hash(&PlantOptions::ideal(), &Perturbation::none(), 5);
    let real = open_loop_hash(&realistic_before_issue_10(), &Perturbation::typical(), 5);
    assert_eq!(ideal, 0xceff6ca5fdd43af2, "ideal {ideal:#x}");
    assert_eq!(real, 0xfd6e725b72d38064, "realistic {real:#x}");
    // and the new effects do change it
    let now = open_loop_hash(&PlantOptions::default(), &Perturbation::typical(), 5);
    assert_ne!(now, real);
}

#[test]
fn ideal_is_the_old_ideal_with_every_new_effect_neutral_in_closed_loop() {
    use indi_sim::{Lissajous, Scenario};
    let traj = Lissajous::paper(1.125, 0.0).unwrap();
    let a = Scenario::ideal().simulate(&traj, Some(1.0), 3).unwrap();
    // every old effect off, as `ideal()` does, field by field
    let mut o = PlantOptions {
        rotor_drag: false,
        body_drag: false,
        aero_moment: false,
        rotor_gyroscopic: false,
        constant_wind: false,
        gusts: false,
        battery_sag: false,
        esc_mismatch: false,
        sensor_noise: false,
        sensor_biases: false,
        mocap_latency: false,
        encoder_quantisation: false,
        ..PlantOptions::default()
    };
    o.aero.drag_plate_cd_a_m2 = 0.0;
    neutral_timing(&mut o);
    assert_eq!(o, PlantOptions::ideal());
    let b = Scenario {
        plant: o,
        ..Scenario::ideal()
    }
    .simulate(&traj, Some(1.0), 3)
    .unwrap();
    assert_eq!(a.position_m, b.position_m);
    assert_eq!(a.cmd_pwm, b.cmd_pwm);
    assert_eq!(a.meas_velocity_m_s, b.meas_velocity_m_s);
}
