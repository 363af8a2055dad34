//! docs/model.md §7: a replication's bits depend on its seed and the parameters alone.

use crate::common::{imsim, init, mixed, params_every, run, scratch};
use imsim_systems::Condition;
use imsim_systems::components::{Experts, ReplicaId, Selector};

#[test]
fn the_same_run_twice_gives_identical_bits() {
    let params = params_every(250);
    let inits = mixed(2, 1000);
    let (a, ha, _) = run(&params, &inits, true);
    let (b, hb, _) = run(&params, &inits, true);
    assert_eq!(a, b);
    assert_eq!(ha.evals, hb.evals);
    assert_eq!(ha.trials, hb.trials);
    assert_eq!(ha.moves, hb.moves);
    assert!(!ha.moves[0].is_empty(), "sampled trials were recorded move by move");
    for (moves, trials) in ha.moves.iter().zip(&ha.trials) {
        for m in moves {
            assert_eq!(m.trial % 97, 0, "only one trial in 97 is sampled");
            let t = &trials[m.trial as usize - 1];
            assert_eq!((t.trial, t.task), (m.trial, m.task));
            assert!(m.move_in_trial <= t.moves);
        }
        let first: Vec<u32> = moves.iter().filter(|m| m.trial == 97).map(|m| m.move_in_trial).collect();
        let n = trials[96].moves;
        assert_eq!(first, (0..=n).collect::<Vec<_>>(), "the start posture, then every move");
    }
    // The run is not trivial: some expert learned to touch.
    assert!(a.iter().any(|o| o.performance.iter().any(|&p| p > 0.5)));
}

#[test]
fn a_replication_alone_equals_itself_inside_a_mixed_batch_of_64() {
    let params = params_every(250);
    let cases = [(Condition::SapTd, 37u32), (Condition::Tp, 5), (Condition::Sp, 63), (Condition::TpPi, 20)];
    for (condition, position) in cases {
        let alone = init(0, condition, 0.05, 5, 1500);
        let (solo, solo_history, _) = run(&params, &[alone], false);
        // 63 others of every condition around it, in another order.
        let mut inits: Vec<_> = mixed(11, 1500).into_iter().take(63).collect();
        inits.insert(position as usize, alone);
        for (i, x) in inits.iter_mut().enumerate() {
            x.id = i as u32;
        }
        let (all, history, _) = run(&params, &inits, false);
        assert_eq!(all[position as usize], solo[0], "{condition} at position {position}");
        assert_eq!(history.evals[position as usize], solo_history.evals[0]);
    }
}

#[test]
fn eval_every_does_not_change_the_training_trajectory() {
    let inits = mixed(1, 2000);
    let (_, coarse, coarse_batch) = run(&params_every(1000), &inits, true);
    let (_, fine, fine_batch) = run(&params_every(7), &inits, true);
    assert_eq!(coarse.trials, fine.trials, "trial outcomes, predictions and R_s");
    assert_eq!(coarse.moves, fine.moves, "arm trajectories of sampled trials");
    assert!(fine.evals[0].len() > 10 * coarse.evals[0].len());
    let state = |b: &imsim::runner::batch::Batch| {
        let mut rows: Vec<_> = b
            .worlds()
            .flat_map(|w| {
                let mut q = w.try_query::<(&ReplicaId, &Selector, &Experts)>().unwrap();
                q.iter(w).map(|(id, s, e)| (*id, *s, e.clone())).collect::<Vec<_>>()
            })
            .collect();
        rows.sort_by_key(|r| r.0);
        rows
    };
    assert_eq!(state(&coarse_batch), state(&fine_batch), "selector K and expert weights");
}

/// Replications of the thread tests: a group of them holds four chunks.
const REPLICATIONS: usize = 4 * imsim::runner::batch::CHUNK;

/// Runs the binary on [`REPLICATIONS`] replications in groups of
/// `group_size` with the override `set` and returns its `replications.csv`
/// (which holds every replication's digest). A group of several chunks steps
/// them side by side on the threads; smaller groups run side by side on the
/// threads.
fn csv_at_threads(condition: &str, threads: u32, group_size: usize, set: &str) -> String {
    let dir = scratch(&format!("threads-{condition}-{threads}-{group_size}-{set}"));
    let reps = REPLICATIONS.to_string();
    let (t, w, r) = (threads.to_string(), group_size.to_string(), set);
    imsim(["run", "--condition", condition, "--replications", &reps, "--trials", "200"])
        .args(["--set", "evaluation.every=100", "--set", r, "--threads", &t, "--group-size", &w])
        .args(["--out", dir.to_str().unwrap()])
        .ok();
    std::fs::read_to_string(dir.join("replications.csv")).unwrap()
}

#[test]
fn thread_counts_and_group_sizes_give_identical_bits() {
    let whole = REPLICATIONS;
    // Every condition with deterministic touches, and the stochastic-touch
    // path (ρ < 1: one more training draw per contact) for tp and tp-pi.
    let runs =
        Condition::ALL.map(|c| (c, 1.0)).into_iter().chain([(Condition::Tp, 0.7), (Condition::TpPi, 0.7)]);
    for (condition, rho) in runs {
        let rho = format!("environment.touch_probability={rho}");
        let one = csv_at_threads(condition.name(), 1, whole, &rho);
        assert_eq!(one.lines().count(), whole + 1);
        for (threads, group) in [(2, whole), (4, whole), (2, 37), (1, 64)] {
            let other = csv_at_threads(condition.name(), threads, group, &rho);
            assert_eq!(other, one, "{condition} ({rho}) at {threads} threads, groups of {group}");
        }
    }
}

#[test]
fn every_predictor_reading_is_thread_and_group_size_independent_and_takes_effect() {
    // docs/model.md §4: H1 changes `sp`, H3 `sp` and `sap`, H2 all four.
    let readings: [(&str, &[Condition]); 4] = [
        ("predictor.state=reached", &[Condition::Sp]),
        ("predictor.target=trial", &[Condition::Sp, Condition::Sap]),
        ("predictor.signal=first", &[Condition::Sp, Condition::Sap, Condition::SpTd, Condition::SapTd]),
        ("predictor.signal=mean-error", &[Condition::Sp, Condition::Sap, Condition::SpTd, Condition::SapTd]),
    ];
    for (reading, conditions) in readings {
        for &condition in conditions {
            let one = csv_at_threads(condition.name(), 1, REPLICATIONS, reading);
            let default = csv_at_threads(condition.name(), 1, REPLICATIONS, "predictor.signal=last");
            assert_ne!(one, default, "{condition}: {reading} changes the replications");
            for (threads, group) in [(2, 37), (4, REPLICATIONS)] {
                let other = csv_at_threads(condition.name(), threads, group, reading);
                assert_eq!(other, one, "{condition} ({reading}) at {threads} threads, groups of {group}");
            }
        }
    }
}
