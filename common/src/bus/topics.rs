//! Which payload travels on which topic, with one set of service settings per
//! topic so that every opener agrees with the creator (iceoryx2 rejects an
//! `open_or_create` whose settings exceed the existing service's).

use core::fmt::Debug;

use iceoryx2::prelude::*;

use crate::msg::{
    CollisionRequest, CollisionResponse, ControlStatus, Features, Header, ImageFrame,
    InjectedFault, JointCommand, JointState, PlanRequest, PlanResponse, PlannedPath, PoseEstimate,
    SimTruth, Status,
};

/// Service settings shared by every process that opens a topic.
#[derive(Debug, Clone, Copy)]
pub struct Qos {
    /// Samples a late-joining subscriber receives on connect.
    pub history: usize,
    /// Largest receive buffer a subscriber may ask for; older samples are
    /// overwritten when it is full (safe overflow).
    pub max_buffer: usize,
    pub max_subscribers: usize,
    pub max_publishers: usize,
}

/// Processes that may hold a port of one service at once (launcher, services,
/// recorder, latency tools, tests).
pub const MAX_NODES: usize = 32;

/// A payload of the contract (docs/DESIGN.md §4 (messages)) bound to its topic (docs/DESIGN.md §3 (topics)).
pub trait Message: Debug + ZeroCopySend + PlacementDefault + 'static {
    /// Topic name below the namespace, e.g. `robot/joint_state`.
    const TOPIC: &'static str;
    const QOS: Qos;
    fn header(&self) -> &Header;
    fn header_mut(&mut self) -> &mut Header;
}

macro_rules! message {
    ($ty:ty, $topic:expr, history: $h:expr, buffer: $b:expr, subscribers: $s:expr, publishers: $p:expr) => {
        impl Message for $ty {
            const TOPIC: &'static str = $topic;
            const QOS: Qos = Qos {
                history: $h,
                max_buffer: $b,
                max_subscribers: $s,
                max_publishers: $p,
            };
            fn header(&self) -> &Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
        }
    };
}

// 1 kHz: a 30 Hz reader (camera) needs ~34 samples to interpolate to an exposure time.
message!(JointState, "robot/joint_state", history: 1, buffer: 256, subscribers: 16, publishers: 1);
message!(JointCommand, "robot/joint_command", history: 0, buffer: 16, subscribers: 8, publishers: 2);
// 768 KiB each: keep few in flight.
message!(ImageFrame, "camera/image", history: 0, buffer: 4, subscribers: 4, publishers: 1);
message!(Features, "vision/features", history: 1, buffer: 16, subscribers: 8, publishers: 1);
message!(PoseEstimate, "vision/pose", history: 1, buffer: 16, subscribers: 8, publishers: 1);
message!(Status, "status", history: 1, buffer: 16, subscribers: 8, publishers: 1);
// One per control step of whichever controller runs (mpc, ibvs, ...).
message!(ControlStatus, "control/status", history: 1, buffer: 64, subscribers: 8, publishers: 2);
message!(SimTruth, "sim/truth", history: 1, buffer: 64, subscribers: 8, publishers: 1);
// At most one per camera frame (30 Hz), only for frames with an injected fault.
message!(InjectedFault, "sim/faults", history: 1, buffer: 16, subscribers: 8, publishers: 1);
// One per plan a controller follows (a handful per run).
message!(PlannedPath, "planning/path", history: 4, buffer: 8, subscribers: 8, publishers: 2);

/// A request-response pair of the contract.
pub trait Rpc: 'static {
    type Request: Message + Copy;
    type Response: Message + Copy;
    const SERVICE: &'static str;
}

message!(CollisionRequest, "safety/collision/request", history: 0, buffer: 4, subscribers: 4, publishers: 4);
message!(CollisionResponse, "safety/collision/response", history: 0, buffer: 4, subscribers: 4, publishers: 4);

message!(PlanRequest, "planning/plan/request", history: 0, buffer: 2, subscribers: 4, publishers: 4);
message!(PlanResponse, "planning/plan/response", history: 0, buffer: 2, subscribers: 4, publishers: 4);

/// `{ns}/planning/plan`: controller (or sequencer) <-> planner.
pub struct PlanCheck;

impl Rpc for PlanCheck {
    type Request = PlanRequest;
    type Response = PlanResponse;
    const SERVICE: &'static str = "planning/plan";
}

/// `{ns}/safety/collision`: controller <-> dcc.
pub struct CollisionCheck;

impl Rpc for CollisionCheck {
    type Request = CollisionRequest;
    type Response = CollisionResponse;
    const SERVICE: &'static str = "safety/collision";
}
