//! # indi-sim
//!
//! A realistic closed-loop simulator for the **indiquad** controller (`indi-core`), the
//! INDI + differential-flatness tracking controller of Tal & Karaman (CDC 2018). Pure Rust,
//! `std`, f64, deterministic for a given seed.
//!
//! The plant is honest about what real flight throws at a controller and **is not** the
//! controller's model:
//! * rigid body eqs. (1)–(4) on a unit quaternion, classical RK4 at 1 kHz ([`dynamics`], [`plant`]);
//! * per-rotor thrust and drag torque quadratic in speed, first-order motors (τ_m = the model's 30 ms × 1.1 in the typical perturbation),
//!   rotor-inertia reaction with the true ω̇ (G2), rotor gyroscopic moment ([`dynamics`]);
//! * an ESC map a few % off the controller's polynomial, scaled by a sagging 4S battery
//!   ([`esc`], [`battery`]);
//! * rotor drag (Faessler et al. 2018), quadratic body drag, optional drag plate, rotational
//!   damping ([`aero`]); constant wind and Ornstein–Uhlenbeck gusts ([`wind`]); scheduled
//!   force/moment steps ([`disturbance`]);
//! * IMU 100 Hz (2 ms filter/transport delay, rotor-harmonic vibration), mocap 360 Hz with
//!   18 ms latency (TCST 2021) and 1 ms jitter and a tracker velocity differentiated from its
//!   own positions, period-measuring encoders 400 Hz (0.5 ms skew), each sample-and-hold to the
//!   500 Hz controller, with BMI088-class noise and biases ([`sensors`]); 1 ms actuation delay
//!   and asymmetric, speed-dependent motor time constants; [`timing`] gives the mean delay of
//!   each path;
//! * per-run perturbation of mass, inertia, rotor coefficients, motor time constant, CoM
//!   ([`params`]; [`Perturbation::random`] draws one per seed).
//!
//! [`PlantOptions::default`] is that realistic plant; [`PlantOptions::ideal`] switches every
//! effect off. Trajectories implement [`Trajectory`]; [`Lissajous`] is the paper's eq. (36);
//! [`Maneuver`] the aerobatic maneuvers through inverted flight (loop, barrel roll, split-S, flip).
//! A [`Scenario`] (vehicle model, gains, controller configuration, plant options and the true
//! vehicle's perturbation) flies a trajectory: [`Scenario::simulate`] checks feasibility, starts
//! on the reference state, flies, and returns a [`Flight`] log with the Table II [`Metrics`];
//! [`Scenario::simulate_metrics`] flies the same flight keeping only the metrics (no log,
//! nothing allocated per step).
//!
//! Conventions (paper Sec. II): inertial frame z down, gravity +g i_z, body FRD, R body →
//! inertial, thrust along −b_z, motor order of eq. (6). SI units; names carry them.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod aero;
pub mod battery;
pub mod disturbance;
pub mod dynamics;
pub mod error;
pub mod esc;
pub mod fault;
pub mod feasibility;
pub mod flight;
pub mod jet;
pub mod lissajous;
pub mod maneuvers;
pub mod math;
pub mod metrics;
pub mod options;
pub mod params;
pub mod plant;
pub mod polynomial;
pub mod reference;
pub mod rng;
pub mod sensors;
pub mod sim;
pub mod suite;
pub mod timing;
pub mod trajectory;
pub mod wind;

pub use aero::AeroOptions;
pub use battery::BatteryOptions;
pub use disturbance::Disturbance;
pub use dynamics::PlantState;
pub use error::SimError;
pub use esc::EscOptions;
pub use fault::RotorFault;
pub use feasibility::{check_feasibility, FeasibilityLimits, FeasibilityReport};
pub use flight::{Flight, FLIGHT_COLUMNS};
pub use lissajous::Lissajous;
pub use maneuvers::{FlipAxis, Maneuver, ManeuverKind, ManeuverParams};
pub use metrics::{Metrics, MetricsAccumulator, METRICS_FIELDS};
pub use options::PlantOptions;
pub use params::{Perturbation, PerturbationSpread, PlantParams};
pub use plant::Plant;
pub use polynomial::Polynomial;
pub use reference::{reference_state, thrust_axis, ReferenceState, ThrustAxis};
pub use sensors::{EncoderOptions, ImuOptions, MocapOptions};
pub use sim::{initial_state, state_on_reference, Scenario};
pub use suite::SensorSuite;
pub use timing::{nominal_timing, nominal_timing_at, SensorTiming};
pub use trajectory::{Hover, Trajectory};
pub use wind::WindOptions;
