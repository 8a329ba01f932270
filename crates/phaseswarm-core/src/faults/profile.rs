//! `faults.profile`: a named set of fault values ([`Profile`]); keys set explicitly override it,
//! whatever their order ([`super::Faults::set`] replays them).

use super::{Actuation, FailureKind, Faults, Noise, NoiseModel};
use crate::config::named_choices;
use serde::{Deserialize, Serialize};

/// A named set of fault values (`faults.profile`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Profile {
    /// Every model off (the default values).
    None,
    /// A realistic field robot: uniform sensing noise ±1 cm (m, m/s) on every channel with the
    /// margin; phase messages 2 periods late, 10 % lost; a disturbance of ±0.2 N per component
    /// and mass ±5 % per robot, with the margin; one random follower stops at a random
    /// (exponential, rate 0.02 /s: mean 50 s) time.
    Field,
}

named_choices!(Profile { None => "none", Field => "field" });

impl Profile {
    /// The values of this profile (everything it does not name is off).
    pub fn faults(self) -> Faults {
        let mut f = Faults::default();
        if self == Profile::Field {
            f.noise = Noise {
                model: NoiseModel::Uniform,
                position: 0.01,
                velocity: 0.01,
                obstacle: 0.01,
                margin: true,
            };
            f.messages.delay = 2;
            f.messages.loss = 0.1;
            f.actuation = Actuation {
                disturbance: 0.2,
                mass_scale: [0.95, 1.05],
                damping_scale: [1.0, 1.0],
                margin: true,
            };
            f.failures.mode = FailureKind::Stop;
            f.failures.count = 1;
            f.failures.rate = 0.02;
        }
        f.explicit.profile = Some(self);
        f
    }
}
