//! The Foxglove well-known messages imsim logs, as the `foxglove` crate's
//! protobuf types: the arm's joints and scene for sampled trials, and run
//! events for the Log panel.

use super::{LogIdentity, LogLevel, sim_time};
use ::foxglove::messages::{
    Color, CylinderPrimitive, JointState, JointStates, KeyValuePair, LinePrimitive, Log, Point3, Pose,
    Quaternion, SceneEntity, SceneUpdate, TextPrimitive, Timestamp, Vector3, line_primitive, log,
};
use imsim_systems::Params;
use imsim_systems::components::Model;
use imsim_systems::params::TaskClass;
use imsim_systems::records::{EvalRecord, MoveRecord};

/// The `/arm/joints` topic.
pub const JOINTS_TOPIC: &str = "/arm/joints";
/// The `/arm/scene` topic.
pub const SCENE_TOPIC: &str = "/arm/scene";
/// The `/events` topic.
pub const EVENTS_TOPIC: &str = "/events";
/// The frame every scene entity is drawn in.
pub const FRAME: &str = "world";
/// Joint names in `/arm/joints`, in the order of [`MoveRecord::angles`].
pub const JOINT_NAMES: [&str; 2] = ["shoulder", "elbow"];

/// The Foxglove timestamp of simulated time `ns` (ns since the Unix epoch).
pub fn timestamp(ns: u64) -> Timestamp {
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

/// The arm's joint angles after move `m`, in radians.
pub fn joints(m: &MoveRecord) -> JointStates {
    JointStates {
        timestamp: Some(timestamp(sim_time(m.moves_total))),
        joints: JOINT_NAMES
            .iter()
            .zip(m.angles)
            .map(|(name, deg)| JointState {
                name: (*name).to_string(),
                position: Some(canonical(deg.to_radians())),
                ..Default::default()
            })
            .collect(),
    }
}

/// `v`, or the one quiet NaN `f64::NAN` for any NaN (an arm whose run
/// faulted): x86-64 and aarch64 make NaNs of different bits, and the
/// lockstep and reference forms NaNs of different signs, and a log's
/// bytes must depend on neither.
fn canonical(v: f64) -> f64 {
    if v.is_nan() { f64::NAN } else { v }
}

/// A point of the plane, a NaN coordinate written as [`canonical`].
fn point(x: f64, y: f64) -> Point3 {
    Point3 { x: canonical(x), y: canonical(y), z: 0.0 }
}

fn pose_at(x: f64, y: f64) -> Pose {
    Pose {
        position: Some(Vector3 { x, y, z: 0.0 }),
        orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
    }
}

/// The colour of an object of `class`: the selected object in its class's
/// full colour, opaque; the others the same colour, faint (translucent), so
/// the class stays readable and the selected one stands out on a light and
/// on a dark background alike.
pub fn object_color(class: TaskClass, selected: bool) -> Color {
    let (r, g, b) = match class {
        TaskClass::Easy => (0.20, 0.70, 0.30),
        TaskClass::Difficult => (0.95, 0.55, 0.10),
        TaskClass::Impossible => (0.55, 0.55, 0.60),
    };
    Color { r, g, b, a: if selected { 1.0 } else { 0.25 } }
}

/// The ring drawn around the selected object: a colour no other part of
/// the scene (or the viewers' grids) uses.
pub const SELECTED_RING: Color = Color { r: 0.85, g: 0.10, b: 0.40, a: 1.0 };

/// The arm's colour: dark blue, apart from the viewers' default grid blue.
pub const ARM: Color = Color { r: 0.10, g: 0.20, b: 0.55, a: 1.0 };

/// Points of a circle of radius `r` around (`x`, `y`), closed.
fn circle(x: f64, y: f64, r: f64) -> Vec<Point3> {
    const N: usize = 48;
    (0..=N)
        .map(|i| {
            let (s, c) = libm::sincos(2.0 * std::f64::consts::PI * i as f64 / N as f64);
            point(x + r * c, y + r * s)
        })
        .collect()
}

/// The scene at a run's start, at every log level: the objects, none
/// selected, and the arm at the configured start posture (`arm.start_deg`).
pub fn start_scene(params: &Params) -> SceneUpdate {
    let angles = params.arm.start_deg;
    let (elbow, hand) = Model::new(params).geometry.forward(angles);
    let rest = MoveRecord { trial: 0, moves_total: 0, move_in_trial: 0, task: 0, angles, elbow, hand };
    scene(params, &rest, None)
}

/// The scene after move `m`: entity `arm`, a line strip base → elbow → hand,
/// and entity `objects`, one flat disc per object coloured by class with the
/// `selected` task's (if any) ringed and labelled, all in frame [`FRAME`].
pub fn scene(params: &Params, m: &MoveRecord, selected: Option<usize>) -> SceneUpdate {
    let ts = timestamp(sim_time(m.moves_total));
    let entity = |id: &str| SceneEntity {
        timestamp: Some(ts),
        frame_id: FRAME.to_string(),
        id: id.to_string(),
        ..Default::default()
    };
    let arm = SceneEntity {
        metadata: vec![
            KeyValuePair { key: "trial".into(), value: m.trial.to_string() },
            KeyValuePair { key: "task".into(), value: m.task.to_string() },
            KeyValuePair { key: "move".into(), value: m.move_in_trial.to_string() },
        ],
        lines: vec![LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            pose: Some(pose_at(0.0, 0.0)),
            thickness: 0.02,
            scale_invariant: false,
            points: vec![point(0.0, 0.0), point(m.elbow[0], m.elbow[1]), point(m.hand[0], m.hand[1])],
            color: Some(ARM),
            ..Default::default()
        }],
        ..entity("arm")
    };
    let chosen = selected.and_then(|t| params.objects.get(t));
    let ring = chosen.map(|o| LinePrimitive {
        r#type: line_primitive::Type::LineStrip as i32,
        pose: Some(pose_at(0.0, 0.0)),
        thickness: 0.012,
        scale_invariant: false,
        points: circle(o.x, o.y, o.r + 0.02),
        color: Some(SELECTED_RING),
        ..Default::default()
    });
    let objects = SceneEntity {
        cylinders: params
            .objects
            .iter()
            .enumerate()
            .map(|(t, o)| CylinderPrimitive {
                pose: Some(pose_at(o.x, o.y)),
                size: Some(Vector3 { x: 2.0 * o.r, y: 2.0 * o.r, z: 0.001 }),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: Some(object_color(o.class, Some(t) == selected)),
            })
            .collect(),
        lines: ring.into_iter().collect(),
        texts: chosen
            .map(|o| TextPrimitive {
                pose: Some(pose_at(o.x, o.y + o.r + 0.06)),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: Some(SELECTED_RING),
                text: format!("T{} selected", selected.unwrap_or_default()),
            })
            .into_iter()
            .collect(),
        ..entity("objects")
    };
    SceneUpdate { deletions: vec![], entities: vec![arm, objects] }
}

/// The run-start event of the replication `id` (of a configuration with
/// `tasks` objects) logged at `level`.
pub fn run_start_text(id: &LogIdentity, tasks: usize, level: LogLevel) -> String {
    format!(
        "run start: condition {}, η_p {}, replication {}, seed {}, {tasks} tasks, log level {level}",
        id.condition, id.predictor_lr, id.replication, id.seed
    )
}

/// The event of evaluation `r`, the first to meet the criterion.
pub fn criterion_text(r: &EvalRecord) -> String {
    let perf: Vec<String> = r.performance[..usize::from(r.n_tasks)].iter().map(|p| format!("{p}")).collect();
    format!("criterion reached at trial {}: performance [{}]", r.trial, perf.join(", "))
}

/// The run-end event after the evaluation `last` (none: the run made no
/// evaluation), the criterion first met at trial `criterion`, if it was.
pub fn run_end_text(last: Option<&EvalRecord>, criterion: Option<u64>) -> String {
    match last {
        Some(e) => format!(
            "run end: {} training trials, {} training moves, trials to criterion {}",
            e.trial,
            e.moves,
            criterion.map_or("not reached".to_string(), |t| t.to_string())
        ),
        None => "run end: no evaluation".to_string(),
    }
}

/// An info-level `/events` entry at simulated time `ns`.
pub fn event(ns: u64, message: String) -> Log {
    Log {
        timestamp: Some(timestamp(ns)),
        level: log::Level::Info as i32,
        message,
        name: "imsim".to_string(),
        file: String::new(),
        line: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A faulted arm's NaNs, in the scene and the joints, are written as
    /// `f64::NAN` whatever their bits (x86-64 makes a negative quiet NaN
    /// where aarch64 makes a positive one).
    #[test]
    fn a_nan_posture_has_one_encoding() {
        let params = Params::default();
        let x86_nan = f64::from_bits(0xFFF8_0000_0000_0000);
        let arm_points = |m: &MoveRecord| scene(&params, m, None).entities[0].lines[0].points.clone();
        let mut m = record();
        (m.elbow, m.hand) = ([x86_nan, 0.5], [f64::NAN, x86_nan]);
        let points = arm_points(&m);
        for p in &points[1..] {
            assert_eq!(p.x.to_bits(), f64::NAN.to_bits());
        }
        assert_eq!(points[2].y.to_bits(), f64::NAN.to_bits());
        assert_eq!(points[1].y, 0.5);
        m.angles = [x86_nan, -f64::NAN];
        for j in joints(&m).joints {
            assert_eq!(j.position.map(f64::to_bits), Some(f64::NAN.to_bits()), "{}", j.name);
        }
    }

    fn record() -> MoveRecord {
        MoveRecord {
            trial: 5,
            moves_total: 40,
            move_in_trial: 3,
            task: 2,
            angles: [90.0, 45.0],
            elbow: [0.0, 0.5],
            hand: [-0.35, 0.85],
        }
    }

    #[test]
    fn joints_are_in_radians_at_sim_time() {
        let j = joints(&record());
        assert_eq!(j.joints[0].position, Some(std::f64::consts::FRAC_PI_2));
        assert_eq!(j.joints[1].position, Some(std::f64::consts::FRAC_PI_4));
        assert_eq!(j.timestamp, Some(Timestamp::new(1_700_000_002, 0)), "40 moves × 50 ms");
    }

    #[test]
    fn the_scene_draws_the_arm_and_highlights_the_selected_object() {
        let params = Params::default();
        let s = scene(&params, &record(), Some(2));
        let arm = &s.entities[0];
        assert_eq!(arm.lines[0].points.len(), 3);
        assert_eq!(arm.lines[0].points[2], point(-0.35, 0.85));
        let discs = &s.entities[1].cylinders;
        assert_eq!(discs.len(), params.objects.len());
        let opaque: Vec<usize> = (0..discs.len()).filter(|&t| discs[t].color.unwrap().a == 1.0).collect();
        assert_eq!(opaque, vec![2]);
        // A ring and a label mark it too, in a colour nothing else uses.
        let objects = &s.entities[1];
        assert_eq!(objects.lines.len(), 1);
        assert_eq!(objects.lines[0].color, Some(SELECTED_RING));
        let o = &params.objects[2];
        let d = |p: &Point3| ((p.x - o.x) * (p.x - o.x) + (p.y - o.y) * (p.y - o.y)).sqrt();
        assert!(objects.lines[0].points.iter().all(|p| (d(p) - (o.r + 0.02)).abs() < 1e-12));
        assert_eq!(objects.texts[0].text, "T2 selected");
        assert_ne!(arm.lines[0].color, Some(SELECTED_RING));
        // At the run's start nothing is selected; the arm is at the start posture.
        let rest = start_scene(&params);
        assert!(rest.entities[1].lines.is_empty() && rest.entities[1].texts.is_empty());
        assert!(rest.entities[1].cylinders.iter().all(|c| c.color.unwrap().a < 1.0));
        let (_, hand) = Model::new(&params).geometry.forward(params.arm.start_deg);
        assert_eq!(rest.entities[0].lines[0].points[2], point(hand[0], hand[1]));
        assert!(s.entities.iter().all(|e| e.frame_id == FRAME));
    }
}
