use crate::records::Record;
use bevy_ecs::component::Component;

/// Records waiting for the application to drain them, in the order they were
/// made (which is the order of simulated time). Capacity is kept across
/// drains, so steady state allocates nothing.
#[derive(Component, Clone, Debug, Default)]
pub struct Outbox(pub Vec<Record>);
