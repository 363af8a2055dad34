//! The channels of a log, one definition each (topic, schema, message
//! encoding): the log writer adds them to every file and the live view
//! (`crate::live`) advertises the very same ones.

use super::foxglove::{EVENTS_TOPIC, JOINTS_TOPIC, SCENE_TOPIC};
use super::messages::{
    EVAL_TOPIC, EVAL_TRIAL_TOPIC, EVALUATION_SCHEMA, EVALUATION_SCHEMA_NAME, EVALUATION_TRIAL_SCHEMA,
    EVALUATION_TRIAL_SCHEMA_NAME, TRIAL_SCHEMA, TRIAL_SCHEMA_NAME, TRIAL_TOPIC,
};
use ::foxglove::messages::{JointStates, Log, SceneUpdate};
use ::foxglove::{Encode, Schema};

/// One channel: its topic, schema and message encoding.
#[derive(Clone, Debug)]
pub struct ChannelDef {
    /// The topic.
    pub topic: &'static str,
    /// The schema (name, encoding, data).
    pub schema: Schema,
    /// The message encoding (`json`, `protobuf`).
    pub message_encoding: String,
}

/// An imsim channel: a JSON message with a JSON schema from `schemas/`.
pub fn json(topic: &'static str, name: &str, schema: &'static str) -> ChannelDef {
    ChannelDef {
        topic,
        schema: Schema::new(name, "jsonschema", schema.as_bytes()),
        message_encoding: "json".to_string(),
    }
}

/// A Foxglove well-known message's channel: protobuf, the `foxglove` crate's schema.
fn foxglove<T: Encode>(topic: &'static str) -> ChannelDef {
    ChannelDef {
        topic,
        schema: T::get_schema().expect("foxglove's well-known types carry their schema"),
        message_encoding: T::get_message_encoding(),
    }
}

/// `/eval`: every evaluation.
pub fn eval() -> ChannelDef {
    json(EVAL_TOPIC, EVALUATION_SCHEMA_NAME, EVALUATION_SCHEMA)
}

/// `/eval/trial`: the training trials of each `/eval` message.
pub fn eval_trial() -> ChannelDef {
    json(EVAL_TRIAL_TOPIC, EVALUATION_TRIAL_SCHEMA_NAME, EVALUATION_TRIAL_SCHEMA)
}

/// `/events`: run start, criterion, run end.
pub fn events() -> ChannelDef {
    foxglove::<Log>(EVENTS_TOPIC)
}

/// `/trial`: every training trial (levels `trials` and `steps`).
pub fn trial() -> ChannelDef {
    json(TRIAL_TOPIC, TRIAL_SCHEMA_NAME, TRIAL_SCHEMA)
}

/// `/arm/joints`: the moves of sampled trials (level `steps`).
pub fn joints() -> ChannelDef {
    foxglove::<JointStates>(JOINTS_TOPIC)
}

/// `/arm/scene`: the run-start scene, then the moves of sampled trials.
pub fn scene() -> ChannelDef {
    foxglove::<SceneUpdate>(SCENE_TOPIC)
}

/// Every channel a log can hold, in the order a log adds them.
pub fn all() -> Vec<ChannelDef> {
    vec![eval(), eval_trial(), events(), trial(), joints(), scene()]
}
