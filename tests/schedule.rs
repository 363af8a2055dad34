//! The step schedule: no ambiguous system order, and the documented order.

use bevy_ecs::world::World;
use imsim_systems::Params;
use imsim_systems::build_step_schedule;
use imsim_systems::components::{Model, Signals};

#[test]
fn the_schedule_has_no_ambiguity_and_runs_in_the_documented_order() {
    let mut world = World::new();
    world.insert_resource(Model::new(&Params::default()));
    world.insert_resource(Signals::default());
    let mut schedule = build_step_schedule();
    schedule.initialize(&mut world).expect("ambiguity detection is on and finds nothing");
    let names: Vec<String> = schedule
        .systems()
        .unwrap()
        .map(|(_, s)| s.name().as_string().rsplit("::").next().unwrap().to_string())
        .collect();
    assert_eq!(
        names,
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
