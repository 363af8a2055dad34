use bevy_ecs::component::Component;

/// The replication's position in its world's list: the key every cross-entity
/// iteration sorts by (query order is unspecified).
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ReplicaId(pub u32);
