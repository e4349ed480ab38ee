//! Propeller damage: from `t_start_s` on, rotor `motor` produces `effectiveness` times its
//! thrust `k_τ,i ωᵢ²` and its drag torque `k_μz,i ωᵢ²` (column i of the true G1 of eq. (6)
//! scaled; the rotor inertia J_rz, hence row 3 of G2, is kept: the motor and hub are intact).
use nalgebra::Vector4;

use crate::error::{finite, SimError};

/// Damage of one rotor from `t_start_s` on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorFault {
    /// Motor 1–4 in the order of eq. (6).
    pub motor: usize,
    /// Onset \[s\]; the fault stays for the rest of the flight.
    pub t_start_s: f64,
    /// Remaining thrust and torque fraction, 0 < effectiveness ≤ 1.
    pub effectiveness: f64,
}

impl RotorFault {
    /// A validated fault (typed errors naming the offending field).
    pub fn new(motor: usize, t_start_s: f64, effectiveness: f64) -> Result<Self, SimError> {
        let f = RotorFault {
            motor,
            t_start_s,
            effectiveness,
        };
        f.validate()?;
        Ok(f)
    }

    /// `motor` in 1–4, finite `t_start_s`, `effectiveness` in (0, 1].
    pub fn validate(&self) -> Result<(), SimError> {
        if !(1..=4).contains(&self.motor) {
            return Err(SimError::OutOfRange {
                name: "rotor_fault.motor",
                value: self.motor as f64,
                min: 0.0,
                max: 4.0,
            });
        }
        finite("rotor_fault.t_start_s", self.t_start_s)?;
        if !(self.effectiveness > 0.0 && self.effectiveness <= 1.0) {
            return Err(SimError::OutOfRange {
                name: "rotor_fault.effectiveness",
                value: self.effectiveness,
                min: 0.0,
                max: 1.0,
            });
        }
        Ok(())
    }
}

/// Per-rotor effectiveness at `t_s` (product over the active faults; 1 without).
#[inline]
pub fn effectiveness_at(list: &[RotorFault], t_s: f64) -> Vector4<f64> {
    let mut e = Vector4::repeat(1.0);
    for f in list.iter().filter(|f| t_s >= f.t_start_s) {
        e[f.motor - 1] *= f.effectiveness;
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_bad_fields_by_name() {
        for (m, t, e, name) in [
            (0, 1.0, 0.5, "rotor_fault.motor"),
            (5, 1.0, 0.5, "rotor_fault.motor"),
            (1, f64::NAN, 0.5, "rotor_fault.t_start_s"),
            (1, 1.0, 0.0, "rotor_fault.effectiveness"),
            (1, 1.0, 1.5, "rotor_fault.effectiveness"),
            (1, 1.0, f64::NAN, "rotor_fault.effectiveness"),
        ] {
            match RotorFault::new(m, t, e) {
                Err(SimError::OutOfRange { name: n, .. })
                | Err(SimError::InvalidArgument { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{m} {t} {e}: {other:?}"),
            }
        }
    }

    #[test]
    fn effectiveness_switches_on_at_onset_and_compounds() {
        let l = [
            RotorFault::new(2, 5.0, 0.7).unwrap(),
            RotorFault::new(2, 6.0, 0.5).unwrap(),
        ];
        assert_eq!(effectiveness_at(&l, 4.999), Vector4::repeat(1.0));
        assert_eq!(effectiveness_at(&l, 5.0), Vector4::new(1.0, 0.7, 1.0, 1.0));
        assert_eq!(effectiveness_at(&l, 7.0)[1], 0.7 * 0.5);
    }
}
