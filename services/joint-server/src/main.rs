//! `joint-server`: the 1 kHz real-time side (thesis 6.9.1). Every cycle, on
//! an absolute deadline: take the newest JointCommands, step the quintic
//! interpolator (with its safety layer and watchdog), drive the simulated
//! CRS A465 with it, publish JointState. On SIGINT/SIGTERM it brakes the arm
//! to rest before exiting.

use std::path::{Path, PathBuf};

use clap::Parser;
use common::bus::{Bus, install_shutdown_handler, shutdown_requested};
use common::cli::{CommonArgs, fatal, init_logging};
use common::collision::CollisionModel;
use common::config::Scenario;
use common::msg::{
    JOINTS, JointCommand, JointState, Joints, Pose, SimTruth, joint_status, process_state,
};
use common::robot::ArmModel;
use common::timing::{now_ns, run_start_ns, sleep_until_ns, try_enable_realtime};
use joint_server::commander::Commander;
use joint_server::encoders::{ENCODER_FILE, EncoderReading, EncoderWriter, read_encoders};
use joint_server::{Interpolator, Limits, State};
use sim::clearance::TrueClearance;
use sim::motion::pose_at;
use sim::plant::{DriveParams, PidGains, Plant};

/// Longest time the shutdown brake may take before the process exits anyway, s.
const SHUTDOWN_BRAKE_TIMEOUT_S: f64 = 10.0;
/// Longest gap the simulated drives are stepped through period by period
/// after an overrun (1 s at 1 kHz); beyond it the plant takes one long step.
const MAX_CATCH_UP_PERIODS: u64 = 1000;

/// Rate of `{ns}/sim/truth` (docs/DESIGN.md §3 (topics)), Hz.
const TRUTH_RATE_HZ: f64 = 100.0;

/// The 1 kHz joint server with a simulated CRS A465.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Do not ask for SCHED_FIFO and locked memory even if permitted.
    #[arg(long)]
    no_realtime: bool,
    /// The simulated arm's encoders: every measured state is written here,
    /// and a joint server started on the same namespace resumes from the
    /// newest one instead of the scenario's start pose. Default: the run
    /// directory's `joint_server_encoders.bin` when `CAVS_RUN_DIR` is set
    /// (the launcher sets it), otherwise none.
    #[arg(long, value_name = "PATH")]
    encoder_file: Option<PathBuf>,
    /// Start from the scenario's `robot.q_start_rad` even if the encoder
    /// file holds a state (the file is then overwritten).
    #[arg(long)]
    fresh_start: bool,
}

/// Where the arm is at start-up: the newest encoder reading of this
/// namespace (a restart within a run), else the scenario's start pose. The
/// arm is taken to be at rest: its brakes held it while no joint server ran.
fn start_configuration(args: &Args, scenario: &Scenario, encoders: Option<&Path>) -> Joints {
    let start = scenario.robot.q_start_rad;
    let Some(path) = encoders.filter(|_| !args.fresh_start) else {
        return start;
    };
    let reading = read_encoders(path, &args.common.ns).unwrap_or_else(|e| fatal("joint-server", e));
    let Some(r) = reading else {
        return start;
    };
    let r_min = &scenario.robot.q_min_rad;
    let r_max = &scenario.robot.q_max_rad;
    if let Some(j) = (0..JOINTS).find(|&j| r.q_rad[j] < r_min[j] || r.q_rad[j] > r_max[j]) {
        fatal(
            "joint-server",
            format!(
                "{}: the arm's last measured q[{j}] = {:.4} rad is outside robot.q_min_rad..q_max_rad \
                 = {:.4}..{:.4}; move it back by hand or pass --fresh-start",
                path.display(),
                r.q_rad[j],
                r_min[j],
                r_max[j]
            ),
        );
    }
    tracing::info!(
        "resuming from the arm's last measured state in {} ({:.2} s old): q = {:.4?}",
        path.display(),
        now_ns().saturating_sub(r.stamp_ns) as f64 * 1e-9,
        r.q_rad
    );
    r.q_rad
}

fn limits(s: &Scenario) -> Limits {
    Limits {
        q_min_rad: s.robot.q_min_rad,
        q_max_rad: s.robot.q_max_rad,
        qd_max_rad_s: s.robot.scaled_qd_max_rad_s(),
        qdd_max_rad_s2: s.robot.qdd_max_rad_s2,
        min_duration_s: s.joint_server.min_segment_s,
        max_duration_s: s.joint_server.max_segment_s,
        max_command_age_s: s.joint_server.command_max_age_s,
        watchdog_segments: s.joint_server.watchdog_segments,
    }
}

fn plant(s: &Scenario, q_start_rad: Joints) -> Plant {
    let d = &s.truth.drives;
    let g = &s.joint_server;
    let params = std::array::from_fn(|j| DriveParams {
        inertia_kgm2: d.inertia_kgm2[j],
        viscous_nms_per_rad: d.viscous_nms_per_rad[j],
        coulomb_nm: d.coulomb_nm[j],
        torque_limit_nm: d.torque_limit_nm[j],
    });
    let gains = std::array::from_fn(|j| PidGains {
        kp: g.kp[j],
        ki: g.ki[j],
        kd: g.kd[j],
    });
    Plant::new(q_start_rad, params, gains)
}

fn main() {
    init_logging();
    let args = Args::parse();
    let scenario = Scenario::load_or_exit(&args.common.scenario);
    let encoder_path = args
        .encoder_file
        .clone()
        .or_else(|| std::env::var_os("CAVS_RUN_DIR").map(|d| PathBuf::from(d).join(ENCODER_FILE)));
    let q_start = start_configuration(&args, &scenario, encoder_path.as_deref());
    let mut encoders = encoder_path.as_deref().map(|p| {
        EncoderWriter::open(p, &args.common.ns).unwrap_or_else(|e| fatal("joint-server", e))
    });
    let mut interpolator =
        Interpolator::new(q_start, limits(&scenario)).unwrap_or_else(|e| fatal("joint-server", e));
    let mut plant = plant(&scenario, q_start);
    if let Err(e) = install_shutdown_handler() {
        fatal("joint-server", e);
    }
    let bus =
        Bus::open(&args.common.ns, "joint-server").unwrap_or_else(|e| fatal("joint-server", e));
    let states = bus
        .publisher::<JointState>()
        .unwrap_or_else(|e| fatal("joint-server", e));
    let commands = bus
        .subscriber::<JointCommand>()
        .unwrap_or_else(|e| fatal("joint-server", e));
    let truth_pub = bus
        .publisher::<SimTruth>()
        .unwrap_or_else(|e| fatal("joint-server", e));
    // Validation guarantees these parse.
    let true_e_t_c = scenario
        .truth
        .e_t_c
        .to_isometry()
        .unwrap_or_else(|e| fatal("joint-server", e));
    let true_b_t_o = scenario
        .truth
        .object_pose
        .to_isometry()
        .unwrap_or_else(|e| fatal("joint-server", e));
    let object_motion = scenario.truth.object_motion.as_ref();
    let run_start = run_start_ns(now_ns()).unwrap_or_else(|e| fatal("joint-server", e));
    let arm = ArmModel::crs_a465();
    // The TRUE geometry (sim side): the model's obstacles unless the scenario
    // says where the real ones are.
    let true_geometry = scenario
        .truth
        .collision
        .as_ref()
        .unwrap_or(&scenario.model.collision);
    // Measured by the oracle, not by the controller side's d(q): the truth
    // must not share a distance bug with the collision service.
    let true_clearance = TrueClearance::new(
        &CollisionModel::new(true_geometry).unwrap_or_else(|e| fatal("joint-server", e)),
    );
    let truth_every = (scenario.joint_server.rate_hz / TRUTH_RATE_HZ)
        .round()
        .max(1.0) as u64;
    let period_ns = (1e9 / scenario.joint_server.rate_hz).round() as u64;
    let period_s = period_ns as f64 * 1e-9;
    let mut status = bus
        .status_reporter(period_ns)
        .unwrap_or_else(|e| fatal("joint-server", e));

    if let Some(cpu) = scenario.joint_server.cpu_affinity {
        match common::timing::set_cpu_affinity(&[cpu]) {
            Ok(()) => tracing::info!("loop pinned to CPU {cpu} (joint_server.cpu_affinity)"),
            Err(e) => fatal(
                "joint-server",
                format!("joint_server.cpu_affinity = {cpu}: {e}"),
            ),
        }
    }
    let priority = scenario.joint_server.realtime_priority;
    let realtime = if args.no_realtime || priority == 0 {
        tracing::info!("real-time setup not requested");
        false
    } else {
        let report = try_enable_realtime(priority);
        tracing::info!("real-time setup: {report}");
        report.fifo_priority.is_some()
    };
    tracing::info!(
        rate_hz = scenario.joint_server.rate_hz,
        service = states.service(),
        "joint server running at q = {q_start:?}"
    );
    status.set_state(process_state::RUNNING);
    let _ = status.publish_now();

    let mut deadline = now_ns() + period_ns;
    let mut last_deadline = deadline - period_ns;
    let mut overruns: u64 = 0;
    let mut stopping_since: Option<u64> = None;
    let mut last_command_seq = 0;
    let js = &scenario.joint_server;
    let mut commander = Commander::new(js.command_max_age_s, js.watchdog_segments);
    let mut foreign_rejected = 0_u64;
    // When the command `last_command_seq` was taken from the bus, ns.
    let mut last_command_received_ns = 0_u64;
    loop {
        sleep_until_ns(deadline);
        let woke = now_ns();
        let lateness = woke.saturating_sub(deadline);
        let mut flags = if realtime { joint_status::REALTIME } else { 0 };
        if lateness >= period_ns {
            // Do not catch up with a burst of bus cycles: skip the missed
            // deadlines. The simulated drives, whose PID runs in their own
            // 1 kHz loop on a real robot, do catch up period by period: one
            // PID update held over a long gap would make them unstable.
            let missed = lateness / period_ns;
            overruns += missed;
            deadline += missed * period_ns;
            let catch_up = missed.min(MAX_CATCH_UP_PERIODS);
            for k in 1..=catch_up {
                let reference = interpolator.step(last_deadline + k * period_ns);
                plant.step(&reference.q, &reference.qd, &reference.qdd, period_s);
            }
            last_deadline += catch_up * period_ns;
            flags |= joint_status::OVERRUN;
            status.record_overrun();
        }
        let now = deadline;

        let mut rejected_now = false;
        let mut foreign_line: Option<String> = None;
        let drained = commands.drain_with_source(|source, c| {
            if stopping_since.is_some() {
                return;
            }
            // The JointState counters describe the commander's own commands:
            // a foreign one must not read as the commander's rejection.
            if let Err(r) = commander.admit(source, now) {
                foreign_rejected += 1;
                foreign_line = Some(format!(
                    "{r} (code {}, foreign_source; {foreign_rejected} so far)",
                    r.code()
                ));
                if foreign_rejected.is_power_of_two() {
                    tracing::warn!(
                        seq = c.header.seq,
                        "command {r} ({foreign_rejected} so far)"
                    );
                }
                return;
            }
            match interpolator.accept(
                now,
                c.header.stamp_ns,
                &c.q_target_rad,
                &c.qd_target_rad_s,
                c.duration_s,
            ) {
                Ok(()) => {
                    commander.accepted(source, now, c.duration_s);
                    last_command_seq = c.header.seq;
                    last_command_received_ns = now_ns();
                }
                Err(r) => {
                    rejected_now = true;
                    tracing::warn!(seq = c.header.seq, "command {r}");
                }
            }
        });
        if let Err(e) = drained {
            status.record_error(&e.to_string());
        }
        if let Some(line) = foreign_line {
            status.record_error(&line);
        }
        if shutdown_requested() && stopping_since.is_none() {
            tracing::info!("shutdown requested: braking the arm to rest");
            stopping_since = Some(now);
            status.set_state(process_state::STOPPING);
        }
        if stopping_since.is_some() {
            interpolator.request_stop(now);
        }

        let reference = interpolator.step(now);
        let dt_s = (now - last_deadline) as f64 * 1e-9;
        last_deadline = now;
        plant.step(&reference.q, &reference.qd, &reference.qdd, dt_s);
        let (q, qd) = plant.measured();

        let state = interpolator.state();
        if rejected_now {
            flags |= joint_status::COMMAND_REJECTED;
        }
        if interpolator.watchdog_fired() {
            flags |= joint_status::WATCHDOG;
        }
        match state {
            State::Braking => flags |= joint_status::BRAKING,
            State::Holding => flags |= joint_status::AT_REST,
            _ => {}
        }
        let published = states.publish_with(0, |m| {
            m.q_rad = q;
            m.qd_rad_s = qd;
            m.q_ref_rad = reference.q;
            m.qd_ref_rad_s = reference.qd;
            m.qdd_ref_rad_s2 = reference.qdd;
            m.torque_nm = plant.torque();
            m.status_flags = flags;
            m.last_rejection = interpolator.last_rejection().map(|r| r.code()).unwrap_or(0);
            m.last_command_seq = last_command_seq;
            m.header.input_ns = last_command_received_ns;
            m.commands_accepted = interpolator.accepted_count();
            m.commands_rejected = interpolator.rejected_count();
            m.loop_lateness_ns = lateness;
            m.overruns = overruns;
        });
        if let Err(e) = published {
            status.record_error(&e.to_string());
        }
        if let Some(w) = encoders.as_mut() {
            let reading = EncoderReading {
                stamp_ns: now,
                q_rad: q,
                qd_rad_s: qd,
            };
            if let Err(e) = w.write(&reading) {
                status.record_error(&e);
            }
        }
        if status.cycles().is_multiple_of(truth_every) {
            // The simulated world is the sim side's to publish; controllers never read it.
            let b_t_c = arm.camera_pose(&q, &true_e_t_c);
            // The object moves on the run clock ([truth.object_motion]).
            let t_s = now.saturating_sub(run_start) as f64 * 1e-9;
            let b_t_o = pose_at(&true_b_t_o, object_motion, t_s);
            let published = truth_pub.publish_with(0, |t| {
                t.q_rad = q;
                t.b_t_c = Pose::from_isometry(&b_t_c);
                t.b_t_o = Pose::from_isometry(&b_t_o);
                // 0 when touching or penetrating: a collision.
                t.clearance_m = true_clearance.distance(&q);
            });
            if let Err(e) = published {
                status.record_error(&e.to_string());
            }
        }
        status.record_cycle(lateness, now_ns() - woke);
        let _ = status.tick();

        if let Some(since) = stopping_since {
            let at_rest = state == State::Holding && qd.iter().all(|v| v.abs() < 1e-4);
            let waited_s = (now - since) as f64 * 1e-9;
            if at_rest || waited_s > SHUTDOWN_BRAKE_TIMEOUT_S {
                if !at_rest {
                    tracing::error!(
                        "the arm did not come to rest within {SHUTDOWN_BRAKE_TIMEOUT_S} s of the stop request"
                    );
                }
                tracing::info!(cycles = status.cycles(), overruns, "stopped at q = {q:?}");
                status.set_state(process_state::FINISHED);
                let _ = status.publish_now();
                return;
            }
        }
        deadline += period_ns;
    }
}
