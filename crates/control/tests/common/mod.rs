//! Helpers shared by the integration tests.
#![allow(dead_code)]

use pmsm_control::{AdaptiveConfig, Switching};

/// The same switching law in f32 (for the f32/f64 agreement tests).
pub fn to_f32(sw: Switching<f64>) -> Switching<f32> {
    match sw {
        Switching::Sign { q } => Switching::Sign { q: q as f32 },
        Switching::Saturation { q, phi } => Switching::Saturation { q: q as f32, phi: phi as f32 },
        Switching::PowerRate { q, alpha } => {
            Switching::PowerRate { q: q as f32, alpha: alpha as f32 }
        }
        Switching::Implicit { q } => Switching::Implicit { q: q as f32 },
        Switching::Adaptive(a) => Switching::Adaptive(AdaptiveConfig {
            gamma: a.gamma as f32,
            e_hat0: a.e_hat0 as f32,
            dead_zone: a.dead_zone.map(|x| x as f32),
            leakage: a.leakage.map(|x| x as f32),
            e_hat_min: a.e_hat_min.map(|x| x as f32),
            e_hat_max: a.e_hat_max.map(|x| x as f32),
            freeze_on_saturation: a.freeze_on_saturation,
        }),
    }
}
