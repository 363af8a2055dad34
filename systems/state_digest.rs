//! The digest of a replication's whole state (the `digest` column of
//! `replications.csv`, the golden tables): the one description of the state
//! (`crate::state`) visited with a [`Digest`].

use crate::digest::Digest;
use crate::state::{Cover, Given, ReplicationState, Visitor, describe};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::Rng;

/// The digest of one replication's whole state: every field
/// [`describe`] marks [`Cover::Digest`], in its order (every float of every
/// component, the counters and the running digest of its evaluation
/// records, and the next draw of each random stream, which pins the
/// streams' positions).
pub fn replication_digest(entity: bevy_ecs::world::EntityRef<'_>) -> u64 {
    let mut d = Digest::default();
    describe(&mut ReplicationState::of(entity), &mut d);
    d.value()
}

/// Mixes in the fields of a replication's state that the digest covers.
impl Visitor for Digest {
    fn u8(&mut self, x: &mut u8, cover: Cover) {
        self.u64(&mut u64::from(*x), cover);
    }

    fn u32(&mut self, x: &mut u32, cover: Cover) {
        self.u64(&mut u64::from(*x), cover);
    }

    fn u64(&mut self, x: &mut u64, cover: Cover) {
        if cover == Cover::Digest {
            self.word(*x);
        }
    }

    fn bool(&mut self, x: &mut bool, cover: Cover) {
        self.u64(&mut u64::from(*x), cover);
    }

    fn f64s(&mut self, xs: &mut [f64], cover: Cover) {
        if cover == Cover::Digest {
            self.floats(xs);
        }
    }

    fn opt_u64(&mut self, x: &mut Option<u64>, cover: Cover) {
        self.u64(&mut x.unwrap_or(u64::MAX), cover);
    }

    fn packed(&mut self, lo: &mut u32, hi: &mut u32, shift: u32, cover: Cover) {
        self.u64(&mut (u64::from(*lo) | u64::from(*hi) << shift), cover);
    }

    fn stream(&mut self, rng: &mut Xoshiro256PlusPlus, cover: Cover) {
        self.u64(&mut rng.clone().next_u64(), cover);
    }

    fn agree(&mut self, _: u64, _: Given) {}

    fn invalid(&mut self, _: &str) {}
}
