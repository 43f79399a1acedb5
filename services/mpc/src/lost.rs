//! A vision interruption on the bus (thesis 7.3.1): `vision/features`
//! messages keep coming but with too few features. The phases are decided
//! by `mpc::VisionLoss`; here they act: coast (one MPC step on the features
//! predicted from the last pose estimate, at reduced velocity limits, under
//! the same collision check), then halt and retrace the recorded path
//! backwards (`mpc::SearchPath`, every command certified by the collision
//! service), then stop with `STOPPED_VISION_LOST`.

use common::bus::BusError;
use common::msg::{ControlStatus, JointState, MAX_PLAN_STEPS, control_state, write_text};
use common::robot::JointVector;
use mpc::{
    JointHistory, MpcController, ObjectEstimate, SearchPath, StepInputs, VisionLoss, VisionStep,
    predicted_features,
};

use crate::checked::{CheckedMove, Stop, check_move};
use crate::report::{StepReport, halt, publish_step, stop};
use crate::run::Settings;
use crate::step::{StepContext, StepEnd, command_velocity, control_step, held_or_exit};

/// After the end of the search path the arm settles and the tracker looks
/// for this long before the search counts as exhausted, s.
const SEARCH_SETTLE_S: f64 = 0.5;

/// A search under way.
struct Search {
    path: SearchPath,
    /// The halt ends and the path starts here, ns.
    start_ns: u64,
}

/// The loss timers, the recorded path and the search.
pub struct Interruption {
    loss: VisionLoss,
    history: JointHistory,
    search: Option<Search>,
    /// The coast of the current loss has been announced in the log.
    coasting: bool,
}

/// What the loop does after a lost-features message.
pub enum LostEnd {
    /// Commanded (or waited) this frame; the loop goes on.
    Continue,
    Exit(i32),
}

impl Interruption {
    pub fn new(s: &Settings) -> Self {
        let c = &s.config;
        Interruption {
            loss: VisionLoss::new(c.vision_coast_s, c.vision_search_s),
            history: JointHistory::new(c.vision_search_history_s),
            search: None,
            coasting: false,
        }
    }

    /// Features were seen since the start or the last reset: a loss is
    /// coasted and searched (before, the start-up timeouts apply).
    pub fn armed(&self) -> bool {
        self.loss.armed()
    }

    /// After a followed path: the tracker re-acquires under its own
    /// timeout, and the path recorded before it is no way back.
    pub fn reset(&mut self) {
        self.loss.reset();
        self.history.clear();
        self.search = None;
    }

    /// Enough features at `now_ns`, seen with the joints at `q_rad`. `Some`
    /// (how long they were lost, whether a search had moved the arm) when
    /// this ends a loss.
    pub fn seen(&mut self, now_ns: u64, q_rad: &JointVector) -> Option<(f64, bool)> {
        self.history.push(now_ns, q_rad);
        self.coasting = false;
        let searched = self.search.take().is_some();
        self.loss.seen(now_ns).map(|lost_s| (lost_s, searched))
    }

    /// Too few features in the newest message: coast, search or stop.
    /// `servo`: the step a servo step would take (model pose, twist, goal
    /// box, time budget); the coast replaces its features and velocity scale.
    pub fn lost(
        &mut self,
        cx: &mut StepContext<'_>,
        controller: &mut MpcController,
        js: &JointState,
        estimate: Option<&ObjectEstimate>,
        servo: &StepInputs<'_>,
    ) -> Result<LostEnd, BusError> {
        let (s, now) = (cx.s, cx.now_ns);
        let c = &s.config;
        // The estimate must be from while the features were still seen (or
        // later: the observer predicts on through the loss); an older one
        // means the observer is gone too.
        let fresh_ns = (c.vision_timeout_s * 1e9) as u64;
        let predicted = estimate
            .filter(|e| e.at_ns.saturating_add(fresh_ns) >= self.loss_start_ns(now))
            .map(|e| predicted_features(controller.model(), &js.q_rad, e, now))
            .filter(|px| px.iter().any(Option::is_some));
        match self.loss.lost(now, predicted.is_some()) {
            VisionStep::Coast { lost_s } => {
                let measured = predicted.unwrap_or_default();
                let scale = c.vision_coast_velocity_scale;
                if !std::mem::replace(&mut self.coasting, true) {
                    tracing::warn!(
                        "features lost: coasting on the model prediction for up to {:.1} s",
                        c.vision_coast_s
                    );
                }
                let inputs = StepInputs {
                    measured_px: &measured,
                    velocity_scale: scale,
                    ..*servo
                };
                let (planned, command, solve_ns) = match control_step(cx, controller, js, &inputs)?
                {
                    StepEnd::Commanded {
                        planned,
                        command,
                        solve_ns,
                    } => (planned, command, solve_ns),
                    StepEnd::Held => return Ok(LostEnd::Continue),
                    StepEnd::Exit(code) => return Ok(LostEnd::Exit(code)),
                };
                let reason = format!(
                    "coasting: features lost {lost_s:.2} s, servoing on the model prediction at {:.0} % velocity",
                    100.0 * scale
                );
                publish_step(
                    cx.ports,
                    &StepReport {
                        step: cx.step_k,
                        state: control_state::SERVOING,
                        planned: &planned,
                        solve_ns,
                        measured: &measured,
                        command: &command,
                        now_ns: now,
                        origin_ns: cx.origin_ns,
                        reason: &reason,
                    },
                )?;
                Ok(LostEnd::Continue)
            }
            VisionStep::StartSearch { lost_s } => {
                let stop_cmd = halt(cx.ports, &s.limits, js, c.dt_s);
                let from = stop_cmd.map_or(js.q_ref_rad, |cmd| cmd.q_target_rad);
                let halt_ns = stop_cmd.map_or(0, |cmd| (cmd.duration_s * 1e9) as u64);
                let qd = controller
                    .qd_max_rad_s()
                    .map(|v| v * c.vision_search_velocity_scale);
                let Some(path) =
                    SearchPath::retrace(&self.history, &from, &qd, c.dt_s, c.vision_search_s)
                else {
                    let why = Stop::new(control_state::STOPPED_FAULT, "no search path");
                    return Ok(LostEnd::Exit(stop(
                        cx.ports,
                        &s.limits,
                        Some(js),
                        c.dt_s,
                        cx.step_k,
                        why,
                    )));
                };
                let line = format!(
                    "features lost {lost_s:.2} s: halting, then back along up to {:.1} s of path at {:.0} % velocity",
                    path.history_age_s(f64::INFINITY),
                    100.0 * c.vision_search_velocity_scale
                );
                tracing::warn!("searching: {line}");
                report(cx, &format!("searching: {line}"), None);
                self.search = Some(Search {
                    path,
                    start_ns: now + halt_ns,
                });
                Ok(LostEnd::Continue)
            }
            VisionStep::Search { lost_s, .. } => self.search_step(cx, controller, js, lost_s),
            VisionStep::GiveUp { lost_s, .. } => {
                let back_s = self.search.as_ref().map_or(0.0, |sr| {
                    sr.path.history_age_s(seconds_since(now, sr.start_ns))
                });
                let why = if c.vision_search_s > 0.0 {
                    "the search time is spent"
                } else {
                    "no search: model.mpc.vision_search_s = 0"
                };
                Ok(LostEnd::Exit(self.give_up(cx, js, lost_s, back_s, why)))
            }
        }
    }

    /// When the current loss began (the last sighting), ns.
    fn loss_start_ns(&self, now_ns: u64) -> u64 {
        self.history.newest_ns().unwrap_or(now_ns)
    }

    /// One command along the search path, certified by the collision service.
    fn search_step(
        &mut self,
        cx: &mut StepContext<'_>,
        controller: &MpcController,
        js: &JointState,
        lost_s: f64,
    ) -> Result<LostEnd, BusError> {
        let (s, now) = (cx.s, cx.now_ns);
        let c = &s.config;
        let Some(search) = self.search.as_ref() else {
            // Defensive: `StartSearch` always sets the path.
            return Ok(LostEnd::Exit(self.give_up(
                cx,
                js,
                lost_s,
                0.0,
                "no path to retrace",
            )));
        };
        if now < search.start_ns {
            report(
                cx,
                &format!("searching: features lost {lost_s:.2} s: halting"),
                None,
            );
            return Ok(LostEnd::Continue);
        }
        let t_s = seconds_since(now, search.start_ns);
        let back_s = search.path.history_age_s(t_s);
        if search.path.is_done(t_s - SEARCH_SETTLE_S) {
            let why = "the recorded path ends there";
            return Ok(LostEnd::Exit(self.give_up(cx, js, lost_s, back_s, why)));
        }
        let dt = c.dt_s;
        let qd = controller
            .qd_max_rad_s()
            .map(|v| v * c.vision_search_velocity_scale);
        let steps: Vec<JointVector> = (1..=(c.horizon_np as usize).min(MAX_PLAN_STEPS))
            .map(|i| search.path.at(t_s + i as f64 * dt))
            .collect();
        let checked = match cx.ports.dcc.as_ref() {
            Some(client) => {
                let reach = qd.map(|v| v * dt);
                let q = &js.q_ref_rad;
                match check_move(client, q, &reach, &steps, s.dcc_timeout, cx.origin_ns) {
                    Ok(m) => m,
                    Err(why) if why.retryable => {
                        return Ok(match held_or_exit(cx, Some(js), why) {
                            StepEnd::Exit(code) => LostEnd::Exit(code),
                            _ => LostEnd::Continue,
                        });
                    }
                    Err(why) => {
                        let reason = format!("searching for the features: {}", why.reason);
                        let why = Stop::new(why.state, reason);
                        let code = stop(cx.ports, &s.limits, Some(js), dt, cx.step_k, why);
                        return Ok(LostEnd::Exit(code));
                    }
                }
            }
            None => CheckedMove {
                q_target_rad: steps[0],
                dcc_verdict: u32::MAX,
                clearance_m: f64::NAN,
                dcc_ns: 0,
            },
        };
        if let Some(held_s) = cx.dcc_hold.resumed(now) {
            tracing::info!("the collision service answers again after {held_s:.1} s: resuming");
        }
        // Toward the next path point at no more than the search speed.
        let v: [f64; 6] = core::array::from_fn(|j| {
            ((checked.q_target_rad[j] - js.q_ref_rad[j]) / dt).clamp(-qd[j], qd[j])
        });
        let Some(command) = command_velocity(cx, js, &v)? else {
            return Ok(LostEnd::Exit(1));
        };
        let line =
            format!("searching: features lost {lost_s:.2} s, {back_s:.1} s back along the path");
        report(cx, &line, Some((&command.q_target_rad, &checked)));
        Ok(LostEnd::Continue)
    }

    fn give_up(
        &mut self,
        cx: &StepContext<'_>,
        js: &JointState,
        lost_s: f64,
        back_s: f64,
        why: &str,
    ) -> i32 {
        self.search = None;
        let reason = format!(
            "vision lost for {lost_s:.1} s; search back along {back_s:.1} s of path found no features ({why})"
        );
        let why = Stop::new(control_state::STOPPED_VISION_LOST, reason);
        stop(
            cx.ports,
            &cx.s.limits,
            Some(js),
            cx.s.config.dt_s,
            cx.step_k,
            why,
        )
    }
}

/// A search status: `FOLLOWING_PATH` (a joint path, servoing follows) with
/// what it does, and the command's target, DCC verdict and clearance.
fn report(cx: &StepContext<'_>, line: &str, command: Option<(&JointVector, &CheckedMove)>) {
    let (step, now) = (cx.step_k, cx.now_ns);
    let _ = cx.ports.control.publish_with(cx.origin_ns, |c| {
        *c = ControlStatus {
            header: c.header,
            step,
            state: control_state::FOLLOWING_PATH,
            ..ControlStatus::default()
        };
        c.header.input_ns = now;
        if let Some((q, checked)) = command {
            c.q_target_rad = *q;
            c.dcc_verdict = checked.dcc_verdict;
            c.clearance_m = checked.clearance_m;
            c.dcc_ns = checked.dcc_ns;
        }
        write_text(&mut c.reason, line);
    });
}

fn seconds_since(now_ns: u64, t_ns: u64) -> f64 {
    now_ns.saturating_sub(t_ns) as f64 * 1e-9
}
