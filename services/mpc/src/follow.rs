//! Plan-then-servo on the bus (thesis 6.7.5; docs/DESIGN.md §9): with the
//! arm at rest, ask `{ns}/planning/plan` for a certified path to the taught
//! view, publish it on `{ns}/planning/path`, and execute it as rest-to-rest
//! joint segments, one accepted and completed before the next is sent.
//! Every segment was certified collision free (DCC) by the planner, and a
//! rest-to-rest quintic stays on its straight joint line, so nothing
//! between waypoints is unchecked; if the controller dies, the segment in
//! progress ends at rest on its own.

use std::time::{Duration, Instant};

use common::bus::{BusError, Client, PlanCheck, Publisher, StatusReporter, shutdown_requested};
use common::msg::{
    ControlStatus, JointState, PlanResponse, PlannedPath, PoseEstimate, control_state,
    joint_status, plan_status, read_text, rejection, write_text,
};
use common::timing::now_ns;
use common::trajectory::CommandLimits;
use mpc::JointBox;
use mpc::path_plan::{PlanAsk, path_segments};

use crate::checked::Stop;
use crate::run::Ports;

/// How often the follower looks at the joint state.
const POLL: Duration = Duration::from_millis(10);
/// A segment not finished this long after its duration: the joint server
/// is not executing it.
const SEGMENT_GRACE_S: f64 = 2.0;
/// The arm must come to rest this soon before a plan is asked for.
const REST_TIMEOUT_S: f64 = 10.0;
/// Nobody serving the planning service this long: there is no planner, s.
const NO_SERVER_GRACE_S: f64 = 2.0;
/// A waypoint is reached when the reference is this close, rad.
const REACHED_RAD: f64 = 1e-6;

/// When the controller asks the planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlanMode {
    /// Never: a blocked route stops the arm.
    Never,
    /// When the collision-free joint boxes allow no progress (a blocked route).
    WhenBlocked,
    /// Once at the start (thesis 6.7.5), then again whenever blocked.
    FromStart,
}

#[derive(Debug, Clone)]
pub struct PlanSettings {
    pub mode: PlanMode,
    pub ask: PlanAsk,
    /// How long to wait for the planner (it may still be building its roadmap).
    pub timeout: Duration,
    /// Plans a run may follow before a blocked route stops the arm.
    pub max_plans: u32,
    /// Shortest and longest rest-to-rest segment sent, s (the joint
    /// server's `min_segment_s` / `max_segment_s`).
    pub min_segment_s: f64,
    pub max_segment_s: f64,
}

/// The planner's client, the path topic, and how many plans were followed.
pub struct Planning {
    pub settings: PlanSettings,
    client: Client<PlanCheck>,
    path: Publisher<PlannedPath>,
    followed: u32,
}

/// What servoing continues with after a followed path.
pub struct Followed {
    /// The certified goal box (eq. 6.61), if the planner could certify one.
    pub goal_box: Option<JointBox>,
    /// The joint state at the end of the path.
    pub joint: JointState,
}

impl Planning {
    pub fn new(
        settings: PlanSettings,
        client: Client<PlanCheck>,
        path: Publisher<PlannedPath>,
    ) -> Self {
        Planning {
            settings,
            client,
            path,
            followed: 0,
        }
    }

    /// True if another plan may be asked for.
    pub fn can_plan(&self) -> bool {
        self.settings.mode != PlanMode::Never && self.followed < self.settings.max_plans
    }

    /// Waits for rest, plans from there with `estimate`, and follows the path.
    pub fn plan_and_follow(
        &mut self,
        ports: &Ports,
        status: &mut StatusReporter,
        limits: &CommandLimits,
        step: &mut u64,
        estimate: &PoseEstimate,
    ) -> Result<Followed, Stop> {
        let js = wait_for_rest(ports, status)?;
        report(
            ports,
            *step,
            control_state::PLANNING,
            &js.q_ref_rad,
            "asking the planner",
        );
        let response = self.ask(&js, estimate, status)?;
        let goal_box = (response.status == plan_status::PLANNED).then_some(JointBox {
            q_min_rad: response.box_min_rad,
            q_max_rad: response.box_max_rad,
        });
        let waypoints = &response.path_rad[..response.waypoints as usize];
        if waypoints.len() < 2 || !waypoints[0].iter().zip(&js.q_ref_rad).all(|(a, b)| a == b) {
            return Err(Stop::new(
                control_state::STOPPED_FAULT,
                "planner: the path does not start where the arm is",
            ));
        }
        let s = &self.settings;
        let segments = path_segments(waypoints, limits, s.min_segment_s, s.max_segment_s)
            .map_err(|e| Stop::new(control_state::STOPPED_FAULT, format!("planned path: {e}")))?;
        self.followed += 1;
        let published = self.path.publish_with(0, |p| {
            *p = PlannedPath {
                header: p.header,
                plan: self.followed,
                status: response.status,
                waypoints: response.waypoints,
                box_certified: u32::from(goal_box.is_some()),
                q_goal_rad: response.q_goal_rad,
                path_rad: response.path_rad,
                bounds_min_rad: response.bounds_min_rad,
                bounds_max_rad: response.bounds_max_rad,
                box_min_rad: response.box_min_rad,
                box_max_rad: response.box_max_rad,
                ..PlannedPath::default()
            };
            for (k, w) in (1..response.waypoints as usize).enumerate() {
                p.segment_duration_s[k] = segments
                    .iter()
                    .filter(|seg| seg.waypoint == w)
                    .map(|seg| seg.command.duration_s)
                    .sum();
            }
        });
        published.map_err(|e| bus_stop(&e))?;
        let total_s: f64 = segments.iter().map(|seg| seg.command.duration_s).sum();
        tracing::info!(
            "following plan {} ({}): {} waypoints in {} segments, {total_s:.1} s{}",
            self.followed,
            read_text(&response.reason),
            response.waypoints,
            segments.len(),
            if goal_box.is_some() {
                ", then servoing in the certified goal box"
            } else {
                ", then servoing under the per-step collision check (no certified goal box)"
            }
        );
        let mut joint = js;
        for seg in &segments {
            *step += 1;
            let why = format!("waypoint {} of {}", seg.waypoint, response.waypoints - 1);
            report(
                ports,
                *step,
                control_state::FOLLOWING_PATH,
                &seg.command.q_target_rad,
                &why,
            );
            joint = execute(ports, status, &seg.command, joint.commands_rejected)?;
        }
        Ok(Followed { goal_box, joint })
    }

    /// One request, retried until the planner answers or the timeout; a
    /// path kept in view first, then any path (the tracker re-acquires).
    fn ask(
        &self,
        js: &JointState,
        estimate: &PoseEstimate,
        status: &mut StatusReporter,
    ) -> Result<PlanResponse, Stop> {
        let mut ask = self.settings.ask;
        loop {
            let request = ask.request(&js.q_ref_rad, estimate);
            let response = self.call(&request, status)?;
            let why = read_text(&response.reason);
            match response.status {
                plan_status::PLANNED => return Ok(response),
                plan_status::POSE_TOO_UNCERTAIN if response.waypoints >= 2 => {
                    tracing::warn!("planner: {why}; following its path without a goal box");
                    return Ok(response);
                }
                plan_status::NO_PATH if ask.keep_visible => {
                    tracing::warn!(
                        "planner: no path keeps the object in view ({why}); asking for any path"
                    );
                    ask.keep_visible = false;
                }
                other => {
                    return Err(Stop::new(
                        control_state::STOPPED_COLLISION,
                        format!("planner: {}: {why}", plan_status::name(other)),
                    ));
                }
            }
        }
    }

    /// Waits for the answer up to the timeout; gives up after
    /// [`NO_SERVER_GRACE_S`] if no planner receives the request at all.
    fn call(
        &self,
        request: &common::msg::PlanRequest,
        status: &mut StatusReporter,
    ) -> Result<PlanResponse, Stop> {
        let started = Instant::now();
        let refused = |why: String| Stop::new(control_state::STOPPED_COLLISION, why);
        loop {
            let _ = status.tick();
            let left = self.settings.timeout.saturating_sub(started.elapsed());
            let pending = self
                .client
                .send(request, 0)
                .map_err(|e| refused(format!("planner: {e}")))?;
            if pending.servers() == 0 {
                if started.elapsed().as_secs_f64() > NO_SERVER_GRACE_S || shutdown_requested() {
                    return Err(refused(format!(
                        "no planner serves {} (is the `planner` process running?)",
                        self.client.service()
                    )));
                }
                std::thread::sleep(Duration::from_millis(200));
                continue;
            }
            match pending.wait(left.min(Duration::from_secs(2))) {
                Ok(r) => return Ok(r),
                Err(BusError::Timeout { .. }) if !left.is_zero() && !shutdown_requested() => {}
                Err(e) => {
                    return Err(refused(format!(
                        "the planner did not answer within {:.0} s ({e})",
                        self.settings.timeout.as_secs_f64()
                    )));
                }
            }
        }
    }
}

fn report(ports: &Ports, step: u64, state: u32, q_target: &[f64; 6], why: &str) {
    let _ = ports.control.publish_with(0, |c| {
        *c = ControlStatus {
            header: c.header,
            step,
            state,
            q_target_rad: *q_target,
            ..ControlStatus::default()
        };
        write_text(&mut c.reason, why);
    });
}

fn bus_stop(e: &BusError) -> Stop {
    Stop::new(control_state::STOPPED_FAULT, format!("bus: {e}"))
}

fn fresh_state(ports: &Ports) -> Result<Option<JointState>, Stop> {
    ports.joint_state.latest().map_err(|e| bus_stop(&e))
}

fn wait_for_rest(ports: &Ports, status: &mut StatusReporter) -> Result<JointState, Stop> {
    let started = Instant::now();
    loop {
        let _ = status.tick();
        // At rest after the controller's last command (the stop) was taken.
        if let Some(js) = fresh_state(ports)?
            && js.status_flags & joint_status::AT_REST != 0
            && js.last_command_seq == ports.command.last_seq()
        {
            return Ok(js);
        }
        if started.elapsed().as_secs_f64() > REST_TIMEOUT_S || shutdown_requested() {
            return Err(Stop::new(
                control_state::STOPPED_FAULT,
                format!("the arm did not come to rest within {REST_TIMEOUT_S} s to plan"),
            ));
        }
        std::thread::sleep(POLL);
    }
}

/// Sends one rest-to-rest segment and waits until the reference rests at
/// its end; returns the joint state there.
fn execute(
    ports: &Ports,
    status: &mut StatusReporter,
    command: &common::trajectory::SegmentCommand,
    rejected_before: u64,
) -> Result<JointState, Stop> {
    let seq = ports
        .command
        .publish_with(0, |c| {
            c.header.input_ns = now_ns();
            c.q_target_rad = command.q_target_rad;
            c.qd_target_rad_s = command.qd_target_rad_s;
            c.duration_s = command.duration_s;
        })
        .map_err(|e| bus_stop(&e))?;
    let started = Instant::now();
    let deadline_s = command.duration_s + SEGMENT_GRACE_S;
    loop {
        let _ = status.tick();
        std::thread::sleep(POLL);
        if shutdown_requested() {
            // The segment in progress ends at rest on its own.
            return Err(Stop::new(
                control_state::STOPPED_FAULT,
                "shut down while following the path",
            ));
        }
        let Some(js) = fresh_state(ports)? else {
            continue;
        };
        if js.commands_rejected > rejected_before && js.last_command_seq != seq {
            return Err(Stop::new(
                control_state::STOPPED_FAULT,
                format!(
                    "the joint server rejected a path segment: {}",
                    rejection::name(js.last_rejection)
                ),
            ));
        }
        let reached = js.last_command_seq == seq
            && js.status_flags & joint_status::AT_REST != 0
            && (0..6).all(|j| (js.q_ref_rad[j] - command.q_target_rad[j]).abs() < REACHED_RAD);
        if reached {
            return Ok(js);
        }
        if started.elapsed().as_secs_f64() > deadline_s {
            return Err(Stop::new(
                control_state::STOPPED_FAULT,
                format!(
                    "a path segment of {:.2} s was not completed within {:.2} s",
                    command.duration_s, deadline_s
                ),
            ));
        }
    }
}
