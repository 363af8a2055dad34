//! The step schedules: no ambiguous system order, and the documented order.

use bevy_ecs::schedule::Schedule;
use bevy_ecs::world::World;
use imsim_systems::Params;
use imsim_systems::components::{Exchange, Model};
use imsim_systems::{build_burst_schedule, build_reference_schedule};

/// The systems of `schedule`, in the order it runs them.
fn names(mut schedule: Schedule) -> Vec<String> {
    let mut world = World::new();
    world.insert_resource(Model::new(&Params::default()));
    world.insert_resource(Exchange::default());
    schedule.initialize(&mut world).expect("ambiguity detection is on and finds nothing");
    schedule
        .systems()
        .unwrap()
        .map(|(_, s)| s.name().as_string().rsplit("::").next().unwrap().to_string())
        .collect()
}

#[test]
fn the_schedule_has_no_ambiguity_and_runs_in_the_documented_order() {
    // One system makes the burst, every packet's moves in a row, each move
    // evaluate, select, the fused move and trial end per lane.
    assert_eq!(names(build_burst_schedule()), ["burst"]);
}

#[test]
fn the_reference_schedule_runs_one_system_per_stage_in_the_same_order() {
    assert_eq!(
        names(build_reference_schedule()),
        [
            "evaluate",
            "select",
            "act",
            "sense",
            "reward",
            "td_update",
            "sp",
            "sap",
            "sp_td",
            "sap_td",
            "trial_end"
        ]
    );
}
