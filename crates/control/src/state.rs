//! Saving and restoring the dynamic state of a runtime object ([`Stateful`]): what changes
//! while a controller, an estimator or the supervisor runs (integrators, estimates, the
//! adaptive gain, counters, the last sample's telemetry), never its configuration or the
//! constants derived from it. A host that rolls back (an FMU's `fmi2GetFMUstate` /
//! `fmi2SerializeFMUstate`) builds the object from its configuration as usual and moves
//! only the state in and out, so a restored state can never carry an unvalidated gain.
//!
//! The object calls the [`StateVisitor`] once per state variable, in a fixed order, so the
//! state of one configuration has a fixed layout and size. The same visit saves (the
//! visitor reads each value) and restores (the visitor overwrites it and checks it: a
//! [`StateVisitor::real`] must be finite, a [`StateVisitor::word`] within its range; an
//! implementation records the first violation and the host discards the object).

use crate::{Fault, Real, Telemetry};

/// Receives the state variables of a [`Stateful`] object, one call per variable.
pub trait StateVisitor {
    /// A real state variable that is finite while the object is healthy (the controllers
    /// leave their state untouched rather than store a non-finite value).
    fn real(&mut self, name: &'static str, x: &mut f64);
    /// A real value that may be NaN or infinite (an output of the last sample).
    fn signal(&mut self, name: &'static str, x: &mut f64);
    /// A flag.
    fn flag(&mut self, name: &'static str, b: &mut bool);
    /// An unsigned integer, at most `max`.
    fn word(&mut self, name: &'static str, w: &mut u64, max: u64);

    /// An optional value (a flag, then the value or 0).
    fn optional(&mut self, name: &'static str, x: &mut Option<f64>) {
        let mut some = x.is_some();
        let mut v = x.unwrap_or(0.0);
        self.flag(name, &mut some);
        self.signal(name, &mut v);
        *x = some.then_some(v);
    }

    /// A `u32`.
    fn word32(&mut self, name: &'static str, x: &mut u32) {
        let mut w = u64::from(*x);
        self.word(name, &mut w, u64::from(u32::MAX));
        *x = u32::try_from(w).unwrap_or(*x);
    }

    /// An `i64` (two's complement in the 64-bit word).
    fn int(&mut self, name: &'static str, x: &mut i64) {
        let mut w = *x as u64;
        self.word(name, &mut w, u64::MAX);
        *x = w as i64;
    }

    /// Fault bits.
    fn fault(&mut self, name: &'static str, f: &mut Fault) {
        let mut w = u64::from(f.0);
        self.word(name, &mut w, u64::from(u16::MAX));
        f.0 = u16::try_from(w).unwrap_or(f.0);
    }
}

/// The telemetry of the last sample: each field optional (a flag and a value).
impl<T: Real> Stateful for Telemetry<T> {
    fn visit_state(&mut self, v: &mut dyn StateVisitor) {
        for (name, x) in [
            ("telemetry.s", &mut self.s),
            ("telemetry.e_hat", &mut self.e_hat),
            ("telemetry.u_eq", &mut self.u_eq),
            ("telemetry.u_sw", &mut self.u_sw),
            ("telemetry.u_ks", &mut self.u_ks),
            ("telemetry.p", &mut self.p),
            ("telemetry.i", &mut self.i),
            ("telemetry.d", &mut self.d),
        ] {
            let mut y = x.map(Real::to_f64_lossy);
            v.optional(name, &mut y);
            *x = y.map(T::lit);
        }
    }
}

/// Visits a real of any [`Real`] type through a `dyn` visitor.
pub(crate) fn real<T: Real>(v: &mut dyn StateVisitor, name: &'static str, x: &mut T) {
    let mut y = x.to_f64_lossy();
    v.real(name, &mut y);
    *x = T::lit(y);
}

/// An object whose dynamic state can be saved and restored through a [`StateVisitor`].
pub trait Stateful {
    /// Calls `v` once per state variable, always in the same order.
    fn visit_state(&mut self, v: &mut dyn StateVisitor);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Measurement, PositionController, Reference, SlidingMode, SlidingModeConfig};
    use std::vec::Vec;

    /// Saves into a vector of f64 (flags and words as f64: exact below 2^53 here).
    struct Save(Vec<f64>);
    impl StateVisitor for Save {
        fn real(&mut self, _: &'static str, x: &mut f64) {
            self.0.push(*x);
        }
        fn signal(&mut self, _: &'static str, x: &mut f64) {
            self.0.push(*x);
        }
        fn flag(&mut self, _: &'static str, b: &mut bool) {
            self.0.push(f64::from(u8::from(*b)));
        }
        fn word(&mut self, _: &'static str, w: &mut u64, _: u64) {
            self.0.push(*w as f64);
        }
    }

    /// Restores from the vector.
    struct Load<'a>(core::slice::Iter<'a, f64>);
    impl StateVisitor for Load<'_> {
        fn real(&mut self, _: &'static str, x: &mut f64) {
            *x = *self.0.next().unwrap();
        }
        fn signal(&mut self, n: &'static str, x: &mut f64) {
            self.real(n, x);
        }
        fn flag(&mut self, _: &'static str, b: &mut bool) {
            *b = *self.0.next().unwrap() != 0.0;
        }
        fn word(&mut self, _: &'static str, w: &mut u64, _: u64) {
            *w = *self.0.next().unwrap() as u64;
        }
    }

    #[test]
    fn a_restored_adaptive_controller_continues_exactly_and_a_fresh_one_does_not() {
        let cfg = SlidingModeConfig::<f64>::paper_adaptive();
        let mut c = SlidingMode::new(cfg, 1e-4).unwrap();
        let r = Reference { theta: 4.0, omega: 0.0, alpha: 0.0 };
        let m = |k: u32| Measurement { theta: 1e-3 * f64::from(k), omega: 0.5, currents: None };
        for k in 0..50 {
            c.update(&r, &m(k));
        }
        let mut saved = Save(Vec::new());
        c.visit_state(&mut saved);
        assert_eq!(saved.0.len(), 7, "Ê, s, u_eq, u_sw, K·s, Ê used, valid");
        let ahead: Vec<f64> = (50..80).map(|k| c.update(&r, &m(k)).iq_ref).collect();
        // Into a freshly built controller (Ê(0) = 0): the same continuation.
        let mut fresh = SlidingMode::new(cfg, 1e-4).unwrap();
        let mut other = fresh.clone();
        fresh.visit_state(&mut Load(saved.0.iter()));
        let again: Vec<f64> = (50..80).map(|k| fresh.update(&r, &m(k)).iq_ref).collect();
        assert_eq!(again, ahead);
        assert_eq!(fresh.e_hat(), c.e_hat());
        // Without the state the continuation differs (Ê has grown over the 50 samples).
        let cold: Vec<f64> = (50..80).map(|k| other.update(&r, &m(k)).iq_ref).collect();
        assert_ne!(cold, ahead);
    }
}
