//! `indiquad.Plant` ↔ `indi_sim::{PlantOptions, Perturbation}`: one table of fields drives
//! both directions, so the Python dataclass and the Rust defaults cannot drift apart.
use indi_sim::{Disturbance, Perturbation, PlantOptions, RotorFault};
use nalgebra::SVector;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::convert::{attr_f64, to_py1, vector};

/// The plant options and the true-vehicle perturbation, as `indiquad.Plant` holds them.
#[derive(Debug, Clone)]
pub struct PlantSpec {
    pub options: PlantOptions,
    pub perturbation: Perturbation,
}

impl PlantSpec {
    fn realistic() -> Self {
        PlantSpec {
            options: PlantOptions::default(),
            perturbation: Perturbation::default(),
        }
    }
    fn ideal() -> Self {
        PlantSpec {
            options: PlantOptions::ideal(),
            perturbation: Perturbation::none(),
        }
    }
}

/// `$m!(python_name, kind, expression)` for every `Plant` field; kind is `f64`, `bool` or a
/// vector length.
macro_rules! plant_fields {
    ($m:ident, $s:ident, $($extra:tt)*) => {
        $m!($s, $($extra)* gravity_m_s2, f64, options.gravity_m_s2);
        $m!($s, $($extra)* plant_rate_hz, f64, options.plant_rate_hz);
        $m!($s, $($extra)* imu_rate_hz, f64, options.imu_rate_hz);
        $m!($s, $($extra)* mocap_rate_hz, f64, options.mocap_rate_hz);
        $m!($s, $($extra)* encoder_rate_hz, f64, options.encoder_rate_hz);
        $m!($s, $($extra)* rotor_drag, bool, options.rotor_drag);
        $m!($s, $($extra)* body_drag, bool, options.body_drag);
        $m!($s, $($extra)* aero_moment, bool, options.aero_moment);
        $m!($s, $($extra)* rotor_gyroscopic, bool, options.rotor_gyroscopic);
        $m!($s, $($extra)* constant_wind, bool, options.constant_wind);
        $m!($s, $($extra)* gusts, bool, options.gusts);
        $m!($s, $($extra)* battery_sag, bool, options.battery_sag);
        $m!($s, $($extra)* esc_mismatch, bool, options.esc_mismatch);
        $m!($s, $($extra)* sensor_noise, bool, options.sensor_noise);
        $m!($s, $($extra)* sensor_biases, bool, options.sensor_biases);
        $m!($s, $($extra)* mocap_latency, bool, options.mocap_latency);
        $m!($s, $($extra)* encoder_quantisation, bool, options.encoder_quantisation);
        $m!($s, $($extra)* mocap_velocity_from_positions, bool, options.mocap_velocity_from_positions);
        $m!($s, $($extra)* rotor_drag_per_s, 3, options.aero.rotor_drag_per_s);
        $m!($s, $($extra)* body_cd_a_m2, f64, options.aero.body_cd_a_m2);
        $m!($s, $($extra)* drag_plate_cd_a_m2, f64, options.aero.drag_plate_cd_a_m2);
        $m!($s, $($extra)* air_density_kg_m3, f64, options.aero.air_density_kg_m3);
        $m!($s, $($extra)* wind_mean_m_s, 3, options.wind.mean_m_s);
        $m!($s, $($extra)* gust_sigma_m_s, 3, options.wind.gust_sigma_m_s);
        $m!($s, $($extra)* gust_correlation_time_s, f64, options.wind.gust_correlation_time_s);
        $m!($s, $($extra)* gyro_noise_density_rad_s_sqrt_hz, f64, options.imu.gyro_noise_density_rad_s_sqrt_hz);
        $m!($s, $($extra)* accel_noise_density_m_s2_sqrt_hz, f64, options.imu.accel_noise_density_m_s2_sqrt_hz);
        $m!($s, $($extra)* gyro_bias_sigma_rad_s, f64, options.imu.gyro_bias_sigma_rad_s);
        $m!($s, $($extra)* accel_bias_sigma_m_s2, f64, options.imu.accel_bias_sigma_m_s2);
        $m!($s, $($extra)* imu_dropout_start_s, f64, options.imu.dropout_start_s);
        $m!($s, $($extra)* imu_dropout_duration_s, f64, options.imu.dropout_duration_s);
        $m!($s, $($extra)* imu_delay_s, f64, options.imu.delay_s);
        $m!($s, $($extra)* vibration_accel_m_s2, f64, options.imu.vibration_accel_m_s2);
        $m!($s, $($extra)* vibration_gyro_rad_s, f64, options.imu.vibration_gyro_rad_s);
        $m!($s, $($extra)* imu_lowpass_hz, f64, options.imu.lowpass_hz);
        $m!($s, $($extra)* encoder_edge_jitter_s, f64, options.encoder.edge_jitter_s);
        $m!($s, $($extra)* encoder_delay_s, f64, options.encoder.delay_s);
        $m!($s, $($extra)* mocap_position_noise_m, f64, options.mocap.position_noise_m);
        $m!($s, $($extra)* mocap_attitude_noise_rad, f64, options.mocap.attitude_noise_rad);
        $m!($s, $($extra)* mocap_velocity_noise_m_s, f64, options.mocap.velocity_noise_m_s);
        $m!($s, $($extra)* mocap_latency_s, f64, options.mocap.latency_s);
        $m!($s, $($extra)* mocap_latency_jitter_s, f64, options.mocap.latency_jitter_s);
        $m!($s, $($extra)* mocap_velocity_cutoff_hz, f64, options.mocap.velocity_cutoff_hz);
        $m!($s, $($extra)* actuator_delay_s, f64, options.actuator_delay_s);
        $m!($s, $($extra)* motor_spin_down_ratio, f64, options.motor_spin_down_ratio);
        $m!($s, $($extra)* motor_tau_speed_exponent, f64, options.motor_tau_speed_exponent);
        $m!($s, $($extra)* initial_position_offset_m, 3, options.initial_position_offset_m);
        $m!($s, $($extra)* initial_yaw_offset_rad, f64, options.initial_yaw_offset_rad);
        $m!($s, $($extra)* mass_factor, f64, perturbation.mass_factor);
        $m!($s, $($extra)* inertia_factors, 3, perturbation.inertia_factors);
        $m!($s, $($extra)* k_tau_factors, 4, perturbation.k_tau_factors);
        $m!($s, $($extra)* k_mu_z_factors, 4, perturbation.k_mu_z_factors);
        $m!($s, $($extra)* j_rz_factor, f64, perturbation.j_rz_factor);
        $m!($s, $($extra)* arm_factor, f64, perturbation.arm_factor);
        $m!($s, $($extra)* motor_time_constant_factor, f64, perturbation.motor_time_constant_factor);
        $m!($s, $($extra)* omega_max_factor, f64, perturbation.omega_max_factor);
        $m!($s, $($extra)* com_offset_m, 3, perturbation.com_offset_m);
        $m!($s, $($extra)* feasibility_limit_tilt, bool, options.feasibility.limit_tilt);
    };
}

macro_rules! put {
    ($s:ident, $d:ident, $py:ident, $name:ident, f64, $($p:ident).+) => {
        $d.set_item(stringify!($name), $s.$($p).+)?;
    };
    ($s:ident, $d:ident, $py:ident, $name:ident, bool, $($p:ident).+) => {
        $d.set_item(stringify!($name), $s.$($p).+)?;
    };
    ($s:ident, $d:ident, $py:ident, $name:ident, $n:literal, $($p:ident).+) => {
        $d.set_item(stringify!($name), to_py1($py, $s.$($p).+.as_slice()))?;
    };
}

macro_rules! get {
    ($s:ident, $o:ident, $py:ident, $name:ident, f64, $($p:ident).+) => {
        $s.$($p).+ = attr_f64($py, "plant", $o, stringify!($name))?;
    };
    ($s:ident, $o:ident, $py:ident, $name:ident, bool, $($p:ident).+) => {
        $s.$($p).+ = $o.getattr(stringify!($name))?.extract::<bool>()?;
    };
    ($s:ident, $o:ident, $py:ident, $name:ident, $n:literal, $($p:ident).+) => {
        let v: SVector<f64, $n> = vector::<$n>($py, concat!("plant.", stringify!($name)), &$o.getattr(stringify!($name))?)?;
        $s.$($p).+ = v;
    };
}

fn to_dict<'py>(py: Python<'py>, s: &PlantSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    plant_fields!(put, s, d, py,);
    let dist = PyList::empty(py);
    for x in &s.options.disturbances {
        dist.append(PyTuple::new(
            py,
            [
                x.t_start_s.into_pyobject(py)?.into_any(),
                x.t_end_s.into_pyobject(py)?.into_any(),
                to_py1(py, x.force_inertial_n.as_slice()).into_any(),
                to_py1(py, x.moment_body_nm.as_slice()).into_any(),
            ],
        )?)?;
    }
    d.set_item("disturbances", dist)?;
    let faults = PyList::empty(py);
    for f in &s.options.rotor_faults {
        faults.append((f.motor, f.t_start_s, f.effectiveness))?;
    }
    d.set_item("rotor_faults", faults)?;
    Ok(d)
}

/// The realistic plant's fields (keys = `indiquad.Plant` fields).
#[pyfunction]
pub fn default_plant(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    to_dict(py, &PlantSpec::realistic())
}

/// Every effect off, unperturbed.
#[pyfunction]
pub fn ideal_plant(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    to_dict(py, &PlantSpec::ideal())
}

/// The mean delay of each signal path of `plant` flying `quad` \[s\]
/// (`indi_sim::nominal_timing`: observed at the plant rate unless the plant fixes the
/// controller rate): keys `mocap_latency_s`, `mocap_velocity_lag_s`, `imu_delay_s`,
/// `encoder_delay_s`, `actuator_delay_s`. `controller_rate_hz` (optional): the rate at which the
/// controller reads the held sensor samples (exact hold ages for that rate).
#[pyfunction]
#[pyo3(signature = (plant, quad, controller_rate_hz=None))]
pub fn nominal_timing<'py>(
    py: Python<'py>,
    plant: &Bound<'py, PyAny>,
    quad: &Bound<'py, PyAny>,
    controller_rate_hz: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = plant_from_py(py, plant)?;
    let q = crate::model::quad_from_py(py, quad)?;
    let obs = controller_rate_hz
        .or(s.options.controller_rate_hz)
        .unwrap_or(s.options.plant_rate_hz);
    let t = indi_sim::nominal_timing_at(&s.options, &q, obs)
        .map_err(|e| crate::errors::sim_error(py, e))?;
    let d = PyDict::new(py);
    d.set_item("mocap_latency_s", t.mocap_latency_s)?;
    d.set_item("mocap_velocity_lag_s", t.mocap_velocity_lag_s)?;
    d.set_item("imu_delay_s", t.imu_delay_s)?;
    d.set_item("encoder_delay_s", t.encoder_delay_s)?;
    d.set_item("actuator_delay_s", t.actuator_delay_s)?;
    Ok(d)
}

/// A random true vehicle for `seed` (`indi_sim::Perturbation::random` with the default
/// spread): the `indiquad.Plant` perturbation fields `mass_factor`, `inertia_factors`,
/// `k_tau_factors`, `k_mu_z_factors`, `j_rz_factor`, `motor_time_constant_factor`,
/// `com_offset_m` (arm and ω_max factors stay 1).
#[pyfunction]
pub fn random_perturbation(py: Python<'_>, seed: u64) -> PyResult<Bound<'_, PyDict>> {
    let p = Perturbation::random(seed, &indi_sim::PerturbationSpread::default());
    let d = PyDict::new(py);
    d.set_item("mass_factor", p.mass_factor)?;
    d.set_item("inertia_factors", to_py1(py, p.inertia_factors.as_slice()))?;
    d.set_item("k_tau_factors", to_py1(py, p.k_tau_factors.as_slice()))?;
    d.set_item("k_mu_z_factors", to_py1(py, p.k_mu_z_factors.as_slice()))?;
    d.set_item("j_rz_factor", p.j_rz_factor)?;
    d.set_item("motor_time_constant_factor", p.motor_time_constant_factor)?;
    d.set_item("com_offset_m", to_py1(py, p.com_offset_m.as_slice()))?;
    Ok(d)
}

/// Registers the plant functions of this module that `lib.rs` does not list itself.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(nominal_timing, m)?)?;
    m.add_function(wrap_pyfunction!(random_perturbation, m)?)?;
    Ok(())
}

/// Reads an `indiquad.Plant` (any object with its attributes). `disturbances` is a sequence
/// of objects with `t_start_s`, `t_end_s`, `force_n` (3,), `moment_nm` (3,); `rotor_faults`
/// of objects with `motor`, `t_start_s`, `effectiveness`.
pub fn plant_from_py(py: Python<'_>, o: &Bound<'_, PyAny>) -> PyResult<PlantSpec> {
    let mut s = PlantSpec::realistic();
    plant_fields!(get, s, o, py,);
    let mut dist = Vec::new();
    for (i, d) in o.getattr("disturbances")?.try_iter()?.enumerate() {
        let d = d?;
        let owner = format!("plant.disturbances[{i}]");
        dist.push(Disturbance {
            t_start_s: attr_f64(py, &owner, &d, "t_start_s")?,
            t_end_s: attr_f64(py, &owner, &d, "t_end_s")?,
            force_inertial_n: vector::<3>(py, &format!("{owner}.force_n"), &d.getattr("force_n")?)?,
            moment_body_nm: vector::<3>(
                py,
                &format!("{owner}.moment_nm"),
                &d.getattr("moment_nm")?,
            )?,
        });
    }
    s.options.disturbances = dist;
    let mut faults = Vec::new();
    for (i, f) in o.getattr("rotor_faults")?.try_iter()?.enumerate() {
        let f = f?;
        let owner = format!("plant.rotor_faults[{i}]");
        let fault = RotorFault {
            motor: f.getattr("motor")?.extract::<usize>()?,
            t_start_s: attr_f64(py, &owner, &f, "t_start_s")?,
            effectiveness: attr_f64(py, &owner, &f, "effectiveness")?,
        };
        fault
            .validate()
            .map_err(|e| crate::errors::sim_error(py, e))?;
        faults.push(fault);
    }
    s.options.rotor_faults = faults;
    Ok(s)
}
