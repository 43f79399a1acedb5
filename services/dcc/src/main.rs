//! `dcc`: the collision service. Answers `{ns}/safety/collision` requests
//! (the controller's current q and planned sequence) with a verdict, the
//! certified joint box and the clearance d(q_k), on the MODEL's geometry
//! (`[model.collision]`). Event driven: sleeps until a request arrives.

use clap::Parser;
use common::bus::{
    Bus, CollisionCheck, SHUTDOWN_POLL, install_shutdown_handler, shutdown_requested,
};
use common::cli::{CommonArgs, fatal, init_logging};
use common::config::Scenario;
use common::msg::{collision_verdict, process_state};
use common::timing::now_ns;
use dcc::{CollisionModel, answer, validate};

/// Collision service: distances, dynamic collision checking, joint boxes.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
}

fn main() {
    init_logging();
    let args = Args::parse();
    let scenario = Scenario::load_or_exit(&args.common.scenario);
    let fail = |e: &dyn std::fmt::Display| -> ! { fatal("dcc", e) };
    let model = CollisionModel::new(&scenario.model.collision).unwrap_or_else(|e| {
        fail(&format!(
            "{}: key `model.collision`: {e}",
            args.common.scenario.display()
        ))
    });
    if let Err(e) = install_shutdown_handler() {
        fail(&e);
    }
    let bus = Bus::open(&args.common.ns, "dcc").unwrap_or_else(|e| fail(&e));
    let server = bus.server::<CollisionCheck>().unwrap_or_else(|e| fail(&e));
    let mut status = bus.status_reporter(0).unwrap_or_else(|e| fail(&e));
    status.set_state(process_state::RUNNING);
    let _ = status.publish_now();
    tracing::info!(
        obstacles = model.obstacles().len(),
        parts = model.parts().len(),
        radii_m = ?model.radius_bounds(),
        "dcc serving {}/{}",
        args.common.ns,
        "safety/collision"
    );
    let mut last_verdict = u32::MAX;
    while !shutdown_requested() {
        let _ = status.tick();
        let served = server.serve_for(SHUTDOWN_POLL, |request| {
            let woke = now_ns();
            if let Err(e) = validate(request) {
                tracing::warn!("{e}");
                status.record_error(&e.to_string());
            }
            let response = answer(&model, request);
            if response.verdict != last_verdict {
                tracing::info!(
                    clearance_m = response.clearance_m,
                    certified_steps = response.certified_steps,
                    "verdict {}",
                    verdict_name(response.verdict)
                );
                last_verdict = response.verdict;
            }
            status.record_cycle(
                woke.saturating_sub(request.header.stamp_ns),
                now_ns() - woke,
            );
            response
        });
        if let Err(e) = served {
            fail(&e);
        }
    }
    status.set_state(process_state::FINISHED);
    let _ = status.publish_now();
}

fn verdict_name(verdict: u32) -> &'static str {
    match verdict {
        collision_verdict::FREE => "free",
        collision_verdict::BOUNDED => "bounded",
        _ => "collision",
    }
}
