//! The lockstep form against the per-replication reference, bit for bit:
//! the same replications of every condition (and a lone expert) stepped by
//! both schedules, under the default model and models that take the rare
//! branches (ρ < 1, random starts, terminal time-outs, random initial
//! weights, 1- and 3-move trials), on every instruction set this CPU has,
//! in bursts of several lengths, and under every predictor reading
//! (docs/model.md §4); after every burst each replication's digest, records
//! and snapshot bytes must agree.

use crate::components::{Exchange, Model, Outbox, ReplicaId};
use crate::params::{Params, PredictorSignal, PredictorState, PredictorTarget, StartPosture, TimeoutRule};
use crate::records::Record;
use crate::simd::Isa;
use crate::snapshot::{Encoder, save_replication};
use crate::spawn::{ReplicationInit, Role, spawn_replication};
use crate::state_digest::replication_digest;
use crate::{Condition, build_burst_schedule, build_reference_schedule};
use bevy_ecs::prelude::*;

/// A world of `n` replications cycling through every role, the conditions'
/// η_p from `lr` up, with every record collected.
fn world(model: &Model, n: u32, lr: f64) -> World {
    let mut w = World::new();
    w.insert_resource(model.clone());
    w.insert_resource(Exchange { record_trials: true, record_moves_every: 3, ..Default::default() });
    let roles: Vec<Role> = Condition::ALL
        .into_iter()
        .map(|c| Role::Condition(c, lr + 0.01 * c.name().len() as f64))
        .chain([Role::LoneExpert(2)])
        .collect();
    for id in 0..n {
        let role = roles[id as usize % roles.len()];
        let init =
            ReplicationInit { id, seed: 1000 + u64::from(id), role, trials: 40, stop_at_criterion: false };
        spawn_replication(&mut w, &init);
    }
    w
}

/// Every replication's digest, records (drained) and snapshot bytes (which
/// hold the per-trial sums of the readings, outside the digest), in id order.
fn state(w: &mut World) -> Vec<(u32, u64, Vec<String>, Vec<u8>)> {
    let mut rows = Vec::new();
    let mut q = w.query::<(Entity, &ReplicaId)>();
    let mut ids: Vec<(u32, Entity)> = q.iter(w).map(|(e, id)| (id.0, e)).collect();
    ids.sort();
    for (id, e) in ids {
        let digest = replication_digest(w.entity(e));
        let records = w.get_mut::<Outbox>(e).unwrap().0.drain(..).map(|r: Record| format!("{r:?}")).collect();
        let mut bytes = Encoder::default();
        save_replication(w.entity(e), &mut bytes);
        rows.push((id, digest, records, bytes.into_bytes()));
    }
    rows
}

fn compare(model: &Model, bursts: &[u64], n: u32) {
    compare_at(model, bursts, n, 0.05);
}

/// [`compare`] with the conditions' η_p from `lr` up.
fn compare_at(model: &Model, bursts: &[u64], n: u32, lr: f64) {
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        let (mut a, mut b) = (world(model, n, lr), world(model, n, lr));
        let (mut sa, mut sb) = (build_reference_schedule(), build_burst_schedule());
        for (k, &burst) in bursts.iter().cycle().take(40).enumerate() {
            for _ in 0..burst {
                sa.run(&mut a);
            }
            isa.with(|| {
                crate::lockstep::run_burst(&mut b, &mut sb, burst);
            });
            let (x, y) = (state(&mut a), state(&mut b));
            for (r, l) in x.iter().zip(&y) {
                assert_eq!(r, l, "{isa}: replication {} differs after burst {k}", r.0);
            }
        }
    }
}

#[test]
fn lockstep_equals_the_reference_under_the_default_model() {
    compare(&Model::new(&Params::default()), &[1, 7, 64, 3], 19);
}

#[test]
fn lockstep_equals_the_reference_on_the_rare_branches() {
    let mut p = Params::default();
    p.environment.touch_probability = 0.6;
    p.arm.start = StartPosture::Random;
    p.expert.timeout = TimeoutRule::Terminal;
    p.expert.init_half_width = 0.3;
    p.arm.max_moves = 3;
    p.evaluation.every = 5;
    p.evaluation.trials = 2;
    compare(&Model::new(&p), &[5, 1, 16], 23);
    p.arm.max_moves = 1;
    p.expert.timeout = TimeoutRule::Bootstrap;
    compare(&Model::new(&p), &[2, 9], 9);
}

/// The worlds of [`compare`] make frozen trials (`frozen.rs`) without the
/// lanes, so the comparisons cover them; random initial weights make none.
#[test]
fn frozen_trials_are_made_without_the_lanes_and_only_with_zero_experts() {
    let frozen = |p: &Params| {
        let mut w = world(&Model::new(p), 19, 0.05);
        crate::lockstep::run_burst(&mut w, &mut build_burst_schedule(), 400);
        w.resource::<Exchange>().frozen_moves.load(std::sync::atomic::Ordering::Relaxed)
    };
    let mut p = Params::default();
    let made = frozen(&p);
    assert!(made > 500 && made < 19 * 400, "{made} of {} moves frozen", 19 * 400);
    p.expert.init_half_width = 0.3;
    assert_eq!(frozen(&p), 0);
}

/// Predictor rows that overflow (η_p = 1e308): a replication stops on the
/// same trial with the same fault in both forms (its row resident in its
/// lane until then), and every per-move predictor kind has such a fault.
#[test]
fn lockstep_finds_the_reference_predictor_faults() {
    let mut p = Params::default();
    p.evaluation.every = 5;
    let model = Model::new(&p);
    compare_at(&model, &[1, 7, 64, 3], 19, 1e308);
    let mut w = world(&model, 19, 1e308);
    let mut schedule = build_burst_schedule();
    crate::lockstep::run_burst(&mut w, &mut schedule, 2000);
    use crate::components::{Fault, SapPredictor, SapTdPredictor, SpPredictor, SpTdPredictor, TrialState};
    let mut q = w
        .query::<(&TrialState, Has<SpPredictor>, Has<SapPredictor>, Has<SpTdPredictor>, Has<SapTdPredictor>)>(
        );
    let mut faults = [0; 4];
    for (t, kinds) in q.iter(&w).map(|(t, a, b, c, d)| (t, [a, b, c, d])) {
        for (n, has) in faults.iter_mut().zip(kinds) {
            *n += u32::from(has && matches!(t.fault, Some(Fault::Predictor(_))));
        }
    }
    assert!(faults.iter().all(|&n| n > 0), "predictor faults of sp, sap, sp-td, sap-td: {faults:?}");
}

/// Experts that overflow (η_c = 1e300): a replication stops on the same
/// trial with the same fault in both forms, found through the witness sums
/// of the kernel (`Packet::expert_sum`, `Packet::row_sum`); random initial
/// weights, so every replication faults in its first trial, some by their
/// expert.
#[test]
fn lockstep_finds_the_reference_expert_faults() {
    use crate::components::{Competence, Fault};
    let mut p = Params::default();
    p.expert.critic_lr = 1e300;
    p.expert.init_half_width = 0.3;
    p.evaluation.every = 5;
    let model = Model::new(&p);
    compare(&model, &[1, 7, 64, 3], 19);
    let mut w = world(&model, 19, 0.05);
    crate::lockstep::run_burst(&mut w, &mut build_burst_schedule(), 2000);
    let faults: Vec<_> = w.query::<&Competence>().iter(&w).map(|c| c.fault.map(|(_, f)| f)).collect();
    let experts = faults.iter().filter(|f| matches!(f, Some(Fault::Expert(_)))).count();
    assert!(faults.iter().all(Option::is_some) && experts > 0, "{faults:?}");
}

/// The witness sums decide only what they prove: a finite sum proves a
/// lane finite; a lane whose sum is not finite (an overflow of finite
/// weights, or a NaN) gets the exact pass's answer, under every
/// instruction set.
#[test]
fn a_witness_sum_that_overflows_falls_back_to_the_exact_pass() {
    use super::packet::{MovePredictor, Packet};
    let mut p = Packet::new(MovePredictor::Sap);
    for x in p.critic.iter_mut().chain(p.actor.as_flattened_mut()).chain(&mut p.w) {
        x.0 = [f64::MAX; 8];
    }
    p.expert_sum.0 = [f64::INFINITY, 1.0, f64::NAN, 1.0, 1.0, f64::INFINITY, 1.0, 1.0];
    p.row_sum.0 = p.expert_sum.0;
    p.critic[7].0[2] = f64::NAN;
    p.w[150].0[5] = f64::NEG_INFINITY;
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        assert_eq!(super::kernel::expert_finite(isa, &p, 0xFF), !(1u8 << 2), "{isa:?}");
        assert_eq!(
            super::kernel::expert_finite(isa, &p, 0b1101_1010),
            0b1101_1010,
            "{isa:?}: only proven lanes asked"
        );
    }
    let rows = (0..8).filter(|&i| p.row_finite_after_end(i)).fold(0u8, |b, i| b | 1 << i);
    assert_eq!(rows, !(1u8 << 5));
}

/// `kernel::finite` finds a NaN or an infinity in any weight of any lane's
/// working expert, and only in that lane, under every instruction set; and
/// `Packet::row_finite` in a lane's predictor row (the first NF weights for
/// `sp`, all NXI for `sap`, none without a per-move predictor).
#[test]
fn the_finiteness_check_finds_each_bad_weight_in_its_lane() {
    use super::kernel::finite_on;
    use super::packet::{MovePredictor, Packet};
    use crate::components::NXI;
    use crate::model::rbf::NF;
    let mut p = Packet::new(MovePredictor::None);
    for (f, x) in p.critic.iter_mut().chain(p.actor.as_flattened_mut()).chain(&mut p.bias).enumerate() {
        x.0 = std::array::from_fn(|i| (f as f64 - 150.0) * (i as f64 + 0.5) * 1e300);
    }
    for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
        assert_eq!(finite_on(isa, &p), 0xFF, "{isa:?}: all finite (some near f64::MAX)");
        for (lane, at) in [(0, 0), (3, NF - 1), (5, NF), (7, 2 * NF + 7), (2, 3 * NF), (6, 3 * NF + 1)] {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let weights = || p.critic.iter().chain(p.actor.as_flattened()).chain(&p.bias);
                let keep = weights().nth(at).unwrap().0[lane];
                let set = |p: &mut Packet, x: f64| {
                    let w = p.critic.iter_mut().chain(p.actor.as_flattened_mut()).chain(&mut p.bias);
                    w.into_iter().nth(at).unwrap().0[lane] = x;
                };
                set(&mut p, bad);
                assert_eq!(
                    finite_on(isa, &p),
                    !(1u8 << lane),
                    "{isa:?}: {bad} at weight {at} of lane {lane}"
                );
                set(&mut p, keep);
            }
        }
    }
    for (kind, len) in [(MovePredictor::None, 0), (MovePredictor::Sp, NF), (MovePredictor::Sap, NXI)] {
        p.kind = kind;
        for (f, x) in p.w.iter_mut().enumerate() {
            x.0 = std::array::from_fn(|i| (f as f64 - 150.0) * (i as f64 + 0.5) * 1e300);
        }
        let lanes = |p: &Packet| (0..8).filter(|&i| p.row_finite(i)).fold(0u8, |b, i| b | 1 << i);
        assert_eq!(lanes(&p), 0xFF, "{kind:?}: all finite");
        for (lane, at) in [(0, 0), (4, NF - 1), (1, NF), (7, NXI - 1)] {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let keep = p.w[at].0[lane];
                p.w[at].0[lane] = bad;
                let row = if at < len { !(1u8 << lane) } else { 0xFF };
                assert_eq!(lanes(&p), row, "{kind:?}: {bad} at {at} of lane {lane}");
                p.w[at].0[lane] = keep;
            }
        }
    }
}

/// Every predictor reading (docs/model.md §4): the lockstep form against
/// the reference, as above.
#[test]
fn lockstep_equals_the_reference_under_every_predictor_reading() {
    use PredictorSignal::{First, Last, MeanError};
    let readings = [
        (PredictorState::Reached, PredictorTarget::Move, Last),
        (PredictorState::Before, PredictorTarget::Trial, Last),
        (PredictorState::Before, PredictorTarget::Move, MeanError),
        (PredictorState::Before, PredictorTarget::Move, First),
        (PredictorState::Reached, PredictorTarget::Trial, First),
        (PredictorState::Reached, PredictorTarget::Move, MeanError),
    ];
    for (state, target, signal) in readings {
        let mut p = Params::default();
        (p.predictor.state, p.predictor.target, p.predictor.signal) = (state, target, signal);
        p.validate().unwrap();
        compare(&Model::new(&p), &[1, 7, 64, 3], 19);
        // ρ < 1 (failed contacts) and 3-move trials (time-outs).
        (p.environment.touch_probability, p.arm.max_moves, p.evaluation.every) = (0.6, 3, 5);
        compare(&Model::new(&p), &[5, 1, 16], 13);
    }
}
