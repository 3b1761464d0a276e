//! Restitution laws r(v): the ratio of normal relative velocities after and before an impact,
//! as a function of the impact speed v (SPEC §2).
//!
//! A law is a value; the engine asks it for `coefficient(v)` and never branches on which law
//! is in use (the way rapier's `CoefficientCombineRule` is a value, not a code path).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// A normal restitution law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Restitution {
    /// r(v) = r for every impact speed; r = 1 is elastic.
    Constant {
        /// The coefficient r, in (0, 1].
        restitution: f64,
    },
    /// McNamara & Falcon, PRE 71, 031302 (2005), Eq. (1): viscoelastic (1 − r ∝ v^{1/5}) below
    /// the yield velocity v0, plastic (r ∝ v^{−1/4}) above it, joined continuously at r(v0) = r0.
    #[serde(rename = "mcnamara-falcon")]
    McNamaraFalcon {
        /// r at the yield velocity, in (0, 1].
        r0: f64,
        /// Yield velocity [m/s], > 0.
        v0: f64,
    },
}

impl Restitution {
    /// The paper's law with its parameters r0 = 0.95, v0 = 0.3 m/s.
    pub const PAPER: Restitution = Restitution::McNamaraFalcon { r0: 0.95, v0: 0.3 };

    /// r for an impact at normal speed `impact_speed` [m/s] (≥ 0).
    #[inline]
    pub fn coefficient(&self, impact_speed: f64) -> f64 {
        match *self {
            Restitution::Constant { restitution } => restitution,
            Restitution::McNamaraFalcon { r0, v0 } => {
                let s = impact_speed / v0;
                if s <= 1.0 {
                    1.0 - (1.0 - r0) * s.powf(0.2)
                } else {
                    r0 * s.powf(-0.25)
                }
            }
        }
    }

    /// Checks the parameters; `key` is the config prefix used in error messages.
    pub fn validate(&self, key: &str) -> Result<()> {
        let in_unit = |name: &str, r: f64| {
            if r > 0.0 && r <= 1.0 {
                Ok(())
            } else {
                Err(Error::config(&format!("{key}.{name}"), r, "must be in (0, 1]"))
            }
        };
        match *self {
            Restitution::Constant { restitution } => in_unit("restitution", restitution),
            Restitution::McNamaraFalcon { r0, v0 } => {
                in_unit("r0", r0)?;
                if v0 > 0.0 && v0.is_finite() {
                    Ok(())
                } else {
                    Err(Error::config(&format!("{key}.v0"), v0, "must be a finite speed > 0 m/s"))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_law_at_one_metre_per_second() {
        // SPEC §2: r(1 m/s) ≈ 0.703; exactly 0.95 (1/0.3)^(-1/4).
        let r = Restitution::PAPER.coefficient(1.0);
        assert!((r - 0.95 * (1.0f64 / 0.3).powf(-0.25)).abs() < 1e-15);
        assert!((r - 0.703).abs() < 5e-4, "{r}");
    }

    #[test]
    fn paper_law_is_continuous_at_v0_and_elastic_at_rest() {
        let law = Restitution::PAPER;
        assert!((law.coefficient(0.3 * (1.0 - 1e-12)) - 0.95).abs() < 1e-10);
        assert!((law.coefficient(0.3 * (1.0 + 1e-12)) - 0.95).abs() < 1e-10);
        assert_eq!(law.coefficient(0.0), 1.0);
    }

    #[test]
    fn bad_parameters_name_their_key() {
        let e = Restitution::Constant { restitution: 1.2 }.validate("pair_law").unwrap_err();
        assert_eq!(e.to_string(), "pair_law.restitution = 1.2: must be in (0, 1]");
    }
}
