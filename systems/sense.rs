//! `sense`: forward kinematics and the RBF features φ(s') of the new posture.

use crate::components::{Arm, Model, Parallelism, TrialPhase, TrialState};
use bevy_ecs::prelude::*;

/// Computes the hand position and φ(s') after the move.
pub fn sense(parallel: Res<Parallelism>, model: Res<Model>, mut q: Query<(&mut TrialState, &mut Arm)>) {
    let model = &*model;
    crate::each_replication!(parallel, q, |(mut trial, mut arm)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let (elbow, hand) = model.geometry.forward(arm.angles);
        arm.elbow = elbow;
        arm.hand = hand;
        model.state_rbf.features_into(arm.angles[0], arm.angles[1], &mut trial.phi_next);
    });
}
