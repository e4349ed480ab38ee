//! The plant: the true vehicle integrated with fixed-step RK4 at the plant rate, driven by
//! PWM commands through the ESC map and the battery, in wind.
//!
//! Per plant step of Δt = 1/plant_rate: the ESC turns the held PWM ζ into ω_ss at the battery
//! voltage at the start of the step; wind is held; [`Dynamics::rk4_step`] integrates the
//! 21-element state (position, velocity, quaternion, body rates, four motor speeds, four rotor
//! angles); then the quaternion is re-normalised, the battery is advanced by the shaft power of
//! the new state (explicit Euler on the slow charge/polarisation states) and the gust process
//! takes one step.
use indi_core::QuadrotorParams;
use nalgebra::{Vector3, Vector4};

use crate::aero::AeroModel;
use crate::battery::Battery;
use crate::dynamics::{Dynamics, HeldInputs, PlantState, StateDerivative};
use crate::error::SimError;
use crate::esc::Esc;
use crate::options::PlantOptions;
use crate::params::PlantParams;
use crate::wind::Wind;

/// The simulated vehicle and its environment.
#[derive(Debug, Clone)]
pub struct Plant {
    dynamics: Dynamics,
    esc: Esc,
    battery: Battery,
    wind: Wind,
    state: PlantState,
    held: HeldInputs,
    t_s: f64,
    step_index: u64,
    dt_s: f64,
}

impl Plant {
    /// A plant with true vehicle `params`, options `o`, the controller's vehicle model `model`
    /// (source of the ESC's PWM range and, without ESC mismatch, of its polynomial), starting in
    /// `initial` at t = 0. `seed` drives the gusts.
    pub fn new(
        params: PlantParams,
        o: &PlantOptions,
        model: &QuadrotorParams<f64>,
        initial: PlantState,
        seed: u64,
    ) -> Result<Self, SimError> {
        o.validate()?;
        indi_core::Quadrotor::new(*model)?;
        if !initial.is_finite() {
            return Err(SimError::InvalidArgument {
                name: "initial_state",
                value: f64::NAN,
            });
        }
        let dt_s = 1.0 / o.plant_rate_hz;
        let poly = if o.esc_mismatch {
            o.esc.true_poly(&model.pwm_poly)
        } else {
            model.pwm_poly
        };
        let esc = Esc::new(
            poly,
            o.esc.nominal_voltage_v,
            (model.pwm_min, model.pwm_max),
            params.omega_max_rad_s,
        )?;
        let aero = AeroModel::new(
            &o.aero,
            params.mass_kg,
            o.rotor_drag,
            o.body_drag,
            o.aero_moment,
        );
        let dynamics = Dynamics::new(
            params,
            aero,
            params.motor_time_constant_s,
            o.gravity_m_s2,
            o.rotor_gyroscopic,
            o.disturbances.clone(),
        )
        .with_motor_shape(
            o.motor_spin_down_ratio,
            o.motor_tau_speed_exponent,
            params.hover_speed_rad_s(o.gravity_m_s2),
        )
        .with_rotor_faults(o.rotor_faults.clone());
        let mut battery = Battery::new(o.battery, o.battery_sag, o.esc.nominal_voltage_v)?;
        battery.settle(dynamics.shaft_power_w(&initial));
        let wind = Wind::new(&o.wind, o.constant_wind, o.gusts, dt_s, seed)?;
        let mut state = initial;
        let n = state.attitude.norm();
        state.attitude /= n;
        let held = HeldInputs {
            omega_ss_rad_s: state.motor_speed_rad_s,
            wind_m_s: wind.velocity_m_s(),
        };
        Ok(Plant {
            dynamics,
            esc,
            battery,
            wind,
            state,
            held,
            t_s: 0.0,
            step_index: 0,
            dt_s,
        })
    }

    /// Advances one plant step under PWM duties `pwm` (motor order of eq. (6)).
    pub fn step(&mut self, pwm: &Vector4<f64>) {
        let v = self.battery.voltage_v();
        self.held.omega_ss_rad_s = pwm.map(|z| self.esc.steady_speed_rad_s(z, v));
        self.advance();
    }

    /// Advances one plant step with the ESC targets of the previous step held (no new command
    /// has reached the ESC yet; at the start of a flight: the initial motor speeds).
    pub fn step_hold(&mut self) {
        self.advance();
    }

    fn advance(&mut self) {
        self.held.wind_m_s = self.wind.velocity_m_s();
        self.state = self
            .dynamics
            .rk4_step(self.t_s, &self.state, &self.held, self.dt_s);
        self.step_index += 1;
        // Time as index × Δt: no accumulated rounding over long flights.
        self.t_s = self.step_index as f64 * self.dt_s;
        self.battery
            .advance(self.dynamics.shaft_power_w(&self.state), self.dt_s);
        self.wind.advance();
    }

    /// The state derivative at the current state with the ESC targets of the last step and the
    /// current wind (its `acceleration_m_s2` is the true linear acceleration).
    pub fn derivative(&self) -> StateDerivative {
        // The wind of the coming step: v̇ here equals the first RK4 stage of the next step
        // (v̇ does not depend on the PWM), so the accelerometer sees what the plant does.
        let u = HeldInputs {
            wind_m_s: self.wind.velocity_m_s(),
            ..self.held
        };
        self.dynamics.derivative(self.t_s, &self.state, &u)
    }

    /// True linear acceleration v̇ now \[m/s²\] (as [`Plant::derivative`], computed alone).
    pub fn acceleration_m_s2(&self) -> Vector3<f64> {
        self.dynamics
            .acceleration_m_s2(self.t_s, &self.state, &self.wind.velocity_m_s())
    }

    /// True body-frame specific force `Rᵀ (v̇ − g i_z)` \[m/s²\], what an ideal accelerometer reads.
    pub fn specific_force_body_m_s2(&self) -> Vector3<f64> {
        let a = self.acceleration_m_s2();
        let g = Vector3::new(0.0, 0.0, self.dynamics.gravity_m_s2);
        self.state.rotation().tr_mul(&(a - g))
    }

    /// Hover speed of the true vehicle \[rad/s\] ([`PlantParams::hover_speed_rad_s`]): the
    /// reference speed of the motor time constant and of the IMU vibration amplitude.
    pub fn hover_speed_rad_s(&self) -> f64 {
        self.dynamics
            .params
            .hover_speed_rad_s(self.dynamics.gravity_m_s2)
    }

    /// Current state.
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// Replaces the state (tests, resets). The time is not changed.
    pub fn set_state(&mut self, s: PlantState) {
        self.state = s;
    }

    /// Current time \[s\].
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// Plant step Δt \[s\].
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Battery terminal voltage \[V\].
    pub fn battery_voltage_v(&self) -> f64 {
        self.battery.voltage_v()
    }

    /// Battery current \[A\].
    pub fn battery_current_a(&self) -> f64 {
        self.battery.current_a()
    }

    /// Battery state of charge.
    pub fn battery_soc(&self) -> f64 {
        self.battery.soc()
    }

    /// Wind velocity of the current step, inertial \[m/s\].
    pub fn wind_m_s(&self) -> Vector3<f64> {
        self.wind.velocity_m_s()
    }

    /// ESC speed targets ω_ss of the last step \[rad/s\].
    pub fn esc_target_rad_s(&self) -> Vector4<f64> {
        self.held.omega_ss_rad_s
    }

    /// The equations of motion in use.
    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }

    /// The ESC map in use.
    pub fn esc(&self) -> &Esc {
        &self.esc
    }
}
