//! Battery: a LiPo pack whose terminal voltage sags with consumed charge and with current.
//!
//! Equivalent circuit (Thevenin, one RC branch):
//! `V = n_s · V_oc(SoC) − v_p − R₀ I`, `v̇_p = (R_p I − v_p) / τ_p`, `Q̇ = I`,
//! with the current drawn at the electrical power `P = Σᵢ k_μz,i ωᵢ³ / η + P_avionics`
//! (aerodynamic shaft power of the rotors over the motor + ESC efficiency, plus the computer).
//! Given P, the current solves `R₀ I² − (n_s V_oc − v_p) I + P = 0` (the smaller root).
//!
//! The ESC (see [`crate::esc`]) scales the steady motor speed by `V / V_nom`, so as the pack
//! sags the same PWM gives a few % less speed: this is why eq. (35) has an integrator.
//!
//! Defaults (4S 1500 mAh, a common pack for a 1 kg quadrotor; R₀ = 30 mΩ, R_p = 15 mΩ,
//! τ_p = 15 s, η = 0.75, 10 W avionics, SoC 0.90 at t = 0). The default vehicle draws ≈ 22 A
//! at hover (≈ 15.3 V under load) and ≈ 30 A on the k = 1.125 Lissajous (≈ 14.5 V). Over a 30 s
//! k = 1.125 flight it uses ≈ 0.25 Ah: SoC 0.90 → 0.73, V_oc 16.24 → 15.77 V (−2.9 %), plus
//! ≈ 0.1 V more polarisation — at equal current ω_ss drops by ≈ 3.5 %. Measured in the closed
//! loop (30 s, k = 1.125): lap-mean voltage 14.53 V in the first lap, 14.32 V in the last, and
//! the eq. (35) integrator raises the mean PWM by 1.7 % for the same mean speed.
use crate::error::{non_negative, positive, SimError};

/// Per-cell open-circuit voltage of a LiPo cell at rest vs. state of charge: a typical
/// discharge curve (≈ 3.3 V empty, 3.83 V at half charge, 4.20 V full), linear in between.
const OCV_TABLE: [(f64, f64); 12] = [
    (0.00, 3.30),
    (0.05, 3.50),
    (0.10, 3.60),
    (0.20, 3.70),
    (0.30, 3.75),
    (0.40, 3.79),
    (0.50, 3.83),
    (0.60, 3.87),
    (0.70, 3.92),
    (0.80, 3.98),
    (0.90, 4.06),
    (1.00, 4.20),
];

/// Open-circuit voltage of one cell at state of charge `soc` ∈ \[0, 1\] \[V\].
pub fn cell_ocv_v(soc: f64) -> f64 {
    let s = soc.clamp(0.0, 1.0);
    // Discharge runs from the top of the table down: search from the top.
    for i in (1..OCV_TABLE.len()).rev() {
        let ((s0, v0), (s1, v1)) = (OCV_TABLE[i - 1], OCV_TABLE[i]);
        if s >= s0 {
            return v0 + (v1 - v0) * (s - s0) / (s1 - s0);
        }
    }
    OCV_TABLE[0].1
}

/// Battery and power-train parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryOptions {
    /// Cells in series n_s (4 = 4S).
    pub cells: u32,
    /// Capacity \[Ah\] (1.5 Ah).
    pub capacity_ah: f64,
    /// State of charge at t = 0 (0.90: a charged pack after arming and take-off).
    pub initial_soc: f64,
    /// Ohmic resistance R₀ of pack, connectors and wiring \[Ω\] (0.030: 4 × ≈ 6 mΩ cells + 6 mΩ wiring).
    pub internal_resistance_ohm: f64,
    /// Polarisation resistance R_p \[Ω\] (0.015).
    pub polarisation_resistance_ohm: f64,
    /// Polarisation time constant τ_p \[s\] (15 s).
    pub polarisation_time_constant_s: f64,
    /// Motor + ESC efficiency η from electrical to shaft power (0.75).
    pub powertrain_efficiency: f64,
    /// Constant electrical load of computer and sensors \[W\] (10 W: Jetson TX2 class).
    pub avionics_power_w: f64,
}

impl Default for BatteryOptions {
    fn default() -> Self {
        BatteryOptions {
            cells: 4,
            capacity_ah: 1.5,
            initial_soc: 0.90,
            internal_resistance_ohm: 0.030,
            polarisation_resistance_ohm: 0.015,
            polarisation_time_constant_s: 15.0,
            powertrain_efficiency: 0.75,
            avionics_power_w: 10.0,
        }
    }
}

impl BatteryOptions {
    /// Validates ranges: cells ≥ 1, capacity > 0, SoC ∈ (0, 1], resistances ≥ 0, τ_p > 0,
    /// η ∈ (0, 1], avionics power ≥ 0.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.cells == 0 {
            return Err(SimError::InvalidArgument {
                name: "battery.cells",
                value: 0.0,
            });
        }
        positive("battery.capacity_ah", self.capacity_ah)?;
        positive("battery.initial_soc", self.initial_soc)?;
        if self.initial_soc > 1.0 {
            return Err(SimError::InvalidArgument {
                name: "battery.initial_soc",
                value: self.initial_soc,
            });
        }
        non_negative(
            "battery.internal_resistance_ohm",
            self.internal_resistance_ohm,
        )?;
        non_negative(
            "battery.polarisation_resistance_ohm",
            self.polarisation_resistance_ohm,
        )?;
        positive(
            "battery.polarisation_time_constant_s",
            self.polarisation_time_constant_s,
        )?;
        positive("battery.powertrain_efficiency", self.powertrain_efficiency)?;
        if self.powertrain_efficiency > 1.0 {
            return Err(SimError::InvalidArgument {
                name: "battery.powertrain_efficiency",
                value: self.powertrain_efficiency,
            });
        }
        non_negative("battery.avionics_power_w", self.avionics_power_w)?;
        Ok(())
    }
}

/// Battery state. With sag disabled the voltage stays at a fixed value (the ESC's nominal
/// voltage), so the ESC map is not scaled.
#[derive(Debug, Clone)]
pub struct Battery {
    opts: BatteryOptions,
    enabled: bool,
    fixed_voltage_v: f64,
    charge_used_ah: f64,
    polarisation_v: f64,
    current_a: f64,
    voltage_v: f64,
    /// (Δt, e^{−Δt/τ_p}) of the last step, to avoid an `exp` per step.
    decay: (f64, f64),
}

impl Battery {
    /// A battery at `opts.initial_soc`; if `enabled` is false the terminal voltage is
    /// `fixed_voltage_v` for the whole flight.
    pub fn new(
        opts: BatteryOptions,
        enabled: bool,
        fixed_voltage_v: f64,
    ) -> Result<Self, SimError> {
        opts.validate()?;
        positive("esc.nominal_voltage_v", fixed_voltage_v)?;
        let v0 = opts.cells as f64 * cell_ocv_v(opts.initial_soc);
        Ok(Battery {
            opts,
            enabled,
            fixed_voltage_v,
            charge_used_ah: 0.0,
            polarisation_v: 0.0,
            current_a: 0.0,
            voltage_v: if enabled { v0 } else { fixed_voltage_v },
            decay: (0.0, 1.0),
        })
    }

    /// Sets the state as after a long steady load of `shaft_power_w` (polarisation settled):
    /// the vehicle was hovering before t = 0.
    pub fn settle(&mut self, shaft_power_w: f64) {
        if !self.enabled {
            return;
        }
        // Fixed point on the polarisation voltage: v_p = R_p I(v_p).
        for _ in 0..20 {
            self.solve_current(shaft_power_w);
            self.polarisation_v = self.opts.polarisation_resistance_ohm * self.current_a;
        }
        self.solve_current(shaft_power_w);
    }

    /// Advances by `dt_s` under `shaft_power_w` \[W\] of total rotor shaft power. The voltage
    /// reported is that of this load at the start of the step (explicit Euler).
    pub fn advance(&mut self, shaft_power_w: f64, dt_s: f64) {
        if !self.enabled {
            return;
        }
        self.solve_current(shaft_power_w);
        if self.decay.0 != dt_s {
            self.decay = (dt_s, (-dt_s / self.opts.polarisation_time_constant_s).exp());
        }
        let a = self.decay.1;
        let target = self.opts.polarisation_resistance_ohm * self.current_a;
        self.polarisation_v = target + (self.polarisation_v - target) * a;
        self.charge_used_ah += self.current_a * dt_s / 3600.0;
    }

    fn solve_current(&mut self, shaft_power_w: f64) {
        let p =
            shaft_power_w.max(0.0) / self.opts.powertrain_efficiency + self.opts.avionics_power_w;
        let e = self.opts.cells as f64 * cell_ocv_v(self.soc()) - self.polarisation_v;
        let r0 = self.opts.internal_resistance_ohm;
        let i = if r0 <= 0.0 {
            p / e.max(1e-3)
        } else {
            let disc = e * e - 4.0 * r0 * p;
            if disc > 0.0 {
                // Smaller root, written to avoid cancellation.
                2.0 * p / (e + disc.sqrt())
            } else {
                e / (2.0 * r0) // past maximum power transfer: the pack cannot deliver P
            }
        };
        self.current_a = i;
        self.voltage_v = (e - r0 * i).max(0.0);
    }

    /// Terminal voltage \[V\].
    pub fn voltage_v(&self) -> f64 {
        if self.enabled {
            self.voltage_v
        } else {
            self.fixed_voltage_v
        }
    }

    /// Current drawn \[A\] (0 when disabled).
    pub fn current_a(&self) -> f64 {
        if self.enabled {
            self.current_a
        } else {
            0.0
        }
    }

    /// State of charge ∈ \[0, 1\].
    pub fn soc(&self) -> f64 {
        (self.opts.initial_soc - self.charge_used_ah / self.opts.capacity_ah).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ocv_is_monotonic_and_bounded() {
        let mut last = 0.0;
        for i in 0..=100 {
            let v = cell_ocv_v(i as f64 / 100.0);
            assert!(v >= last);
            last = v;
        }
        assert_eq!(cell_ocv_v(1.0), 4.2);
        assert_eq!(cell_ocv_v(-1.0), 3.3);
    }

    /// Past the maximum power transfer (P > e²/4R₀) the pack gives what it can: I = e/2R₀, the
    /// terminal voltage e/2 (at the first step, before any polarisation).
    #[test]
    fn past_the_maximum_power_the_current_is_e_over_two_r0() {
        let o = BatteryOptions::default();
        let mut b = Battery::new(o, true, 15.6).unwrap();
        let e = o.cells as f64 * cell_ocv_v(o.initial_soc);
        b.advance(1e9, 1e-3);
        let r0 = o.internal_resistance_ohm;
        assert!(
            (b.current_a() - e / (2.0 * r0)).abs() < 1e-9 * e / r0,
            "{}",
            b.current_a()
        );
        assert!(
            (b.voltage_v() - 0.5 * e).abs() < 1e-9 * e,
            "{}",
            b.voltage_v()
        );
    }

    /// Without internal resistance the pack is a voltage source: I = P / e (at the first step,
    /// before any polarisation).
    #[test]
    fn without_internal_resistance_the_current_is_power_over_emf() {
        let o = BatteryOptions {
            internal_resistance_ohm: 0.0,
            ..BatteryOptions::default()
        };
        let mut b = Battery::new(o, true, 15.6).unwrap();
        let e = o.cells as f64 * cell_ocv_v(o.initial_soc);
        let shaft_w = 200.0;
        b.advance(shaft_w, 1e-3);
        let p = shaft_w / o.powertrain_efficiency + o.avionics_power_w;
        assert!(
            (b.current_a() - p / e).abs() < 1e-12 * p / e,
            "{} vs {}",
            b.current_a(),
            p / e
        );
    }

    /// A full pack (initial state of charge 1) is accepted, above 1 refused by name; so is a
    /// powertrain efficiency above 1.
    #[test]
    fn a_full_pack_is_accepted_and_more_than_full_refused() {
        let full = BatteryOptions {
            initial_soc: 1.0,
            ..BatteryOptions::default()
        };
        full.validate().unwrap();
        // A lossless powertrain too, but not one that gives more than it takes.
        BatteryOptions {
            powertrain_efficiency: 1.0,
            ..full
        }
        .validate()
        .unwrap();
        assert!(matches!(
            BatteryOptions {
                powertrain_efficiency: 1.2,
                ..full
            }
            .validate(),
            Err(SimError::InvalidArgument {
                name: "battery.powertrain_efficiency",
                ..
            })
        ));
        let over = BatteryOptions {
            initial_soc: 1.0 + 1e-12,
            ..full
        };
        assert!(matches!(
            over.validate(),
            Err(SimError::InvalidArgument {
                name: "battery.initial_soc",
                ..
            })
        ));
    }

    #[test]
    fn voltage_sags_a_few_percent_in_an_aggressive_flight() {
        let mut b = Battery::new(BatteryOptions::default(), true, 15.6).unwrap();
        b.settle(4.0 * 53.0); // hover shaft power of the default vehicle
        let v_hover = b.voltage_v();
        for _ in 0..30_000 {
            b.advance(320.0, 1e-3); // ≈ 1.5× hover power for 30 s
        }
        let v_end = b.voltage_v();
        let drop = 1.0 - v_end / v_hover;
        assert!(v_hover > 15.0 && v_hover < 16.5, "{v_hover}");
        assert!(drop > 0.02 && drop < 0.08, "{v_hover} -> {v_end}");
    }
}
