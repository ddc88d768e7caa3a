//! A saved copy of a [`Stateful`] object's dynamic state, for hosts and tests that roll a
//! run back (save at sample k, run on, restore, run again): every value the object visits,
//! reals, flags and words kept exactly (words as `u64`, so a noise generator's state
//! survives).

use crate::error::SimError;
use pmsm_control::{StateVisitor, Stateful};

/// The visited state of one object, in visiting order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Snapshot {
    reals: Vec<f64>,
    flags: Vec<bool>,
    words: Vec<u64>,
}

impl Snapshot {
    /// The state of `object` now.
    pub fn of<S: Stateful + ?Sized>(object: &mut S) -> Self {
        let mut s = Snapshot::default();
        object.visit_state(&mut Saver(&mut s));
        s
    }

    /// Writes the saved state back into `object` (which must be of the kind it was saved
    /// from). An error naming `snapshot` if the numbers of reals, flags or words differ from
    /// what `object` visits (then `object` may be partly restored: restore a good snapshot).
    pub fn restore<S: Stateful + ?Sized>(&self, object: &mut S) -> Result<(), SimError> {
        let mut r = Restorer { s: self, at: (0, 0, 0), short: false };
        object.visit_state(&mut r);
        if r.short || r.at != (self.reals.len(), self.flags.len(), self.words.len()) {
            return Err(SimError::invalid(
                "snapshot",
                "the snapshot does not match the object's state (saved from another kind)",
            ));
        }
        Ok(())
    }
}

struct Saver<'a>(&'a mut Snapshot);

impl StateVisitor for Saver<'_> {
    fn real(&mut self, _: &'static str, x: &mut f64) {
        self.0.reals.push(*x);
    }
    fn signal(&mut self, _: &'static str, x: &mut f64) {
        self.0.reals.push(*x);
    }
    fn flag(&mut self, _: &'static str, b: &mut bool) {
        self.0.flags.push(*b);
    }
    fn word(&mut self, _: &'static str, w: &mut u64, _: u64) {
        self.0.words.push(*w);
    }
}

struct Restorer<'a> {
    s: &'a Snapshot,
    /// Next real, flag and word.
    at: (usize, usize, usize),
    /// A value was asked for beyond the saved ones (it was left unchanged).
    short: bool,
}

impl Restorer<'_> {
    fn next<T: Copy>(v: &[T], i: &mut usize, short: &mut bool, x: &mut T) {
        match v.get(*i) {
            Some(&y) => *x = y,
            None => *short = true,
        }
        *i += 1;
    }
}

impl StateVisitor for Restorer<'_> {
    fn real(&mut self, _: &'static str, x: &mut f64) {
        Self::next(&self.s.reals, &mut self.at.0, &mut self.short, x);
    }
    fn signal(&mut self, _: &'static str, x: &mut f64) {
        Self::next(&self.s.reals, &mut self.at.0, &mut self.short, x);
    }
    fn flag(&mut self, _: &'static str, b: &mut bool) {
        Self::next(&self.s.flags, &mut self.at.1, &mut self.short, b);
    }
    fn word(&mut self, _: &'static str, w: &mut u64, max: u64) {
        let mut v = *w;
        Self::next(&self.s.words, &mut self.at.2, &mut self.short, &mut v);
        if v <= max {
            *w = v;
        } else {
            self.short = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn a_restored_generator_repeats_its_stream_and_a_foreign_snapshot_is_refused() {
        let mut r = Rng::new(3);
        r.normal();
        let saved = Snapshot::of(&mut r);
        // xoshiro's state words use all 64 bits: stored as f64 they would lose the low ones.
        assert!(saved.words.iter().any(|&w| w > 1 << 53), "{saved:?}");
        let first: Vec<f64> = (0..50).map(|_| r.normal()).collect();
        saved.restore(&mut r).unwrap();
        let again: Vec<f64> = (0..50).map(|_| r.normal()).collect();
        assert_eq!(first, again);
        let e = Snapshot::default().restore(&mut r).unwrap_err();
        assert!(matches!(e, SimError::Invalid { ref path, .. } if path == "snapshot"), "{e}");
    }
}
