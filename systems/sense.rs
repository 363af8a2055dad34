//! `sense`: forward kinematics and the RBF features φ(s') of the new posture.

use crate::components::{Arm, Model, TrialPhase, TrialState};
use bevy_ecs::prelude::*;

/// Computes the hand position and φ(s') after the move.
pub fn sense(model: Res<Model>, mut q: Query<(&mut TrialState, &mut Arm)>) {
    let model = &*model;
    q.iter_mut().for_each(|(mut trial, mut arm)| {
        if trial.phase != TrialPhase::Moving {
            return;
        }
        let (elbow, hand) = model.geometry.forward(arm.angles);
        arm.elbow = elbow;
        arm.hand = hand;
        model.state_rbf.features_into(arm.angles[0], arm.angles[1], &mut trial.phi_next);
    });
}
