//! The vision front end as real processes on a unique namespace: joint
//! server + camera + tracker + observer, driven through the demo motion by
//! jog. The pose estimate must track the truth and no frame may be lost.

use std::time::Duration;

use cavs_tests::{Proc, config, scratch, unique_ns};
use common::bus::Bus;
use common::config::Scenario;
use common::msg::{Features, PoseEstimate};
use common::timing::now_ns;
use nalgebra::Isometry3;

/// Runs the pipeline on `scenario` and returns (estimates, features).
fn run_pipeline(tag: &str, scenario: &Scenario) -> (Vec<PoseEstimate>, Vec<Features>) {
    let ns = unique_ns(tag);
    let dir = scratch(tag);
    let path = dir.join("scenario.toml");
    std::fs::write(&path, toml::to_string(scenario).expect("serialise")).expect("write");
    let path = path.to_str().expect("utf8").to_string();
    let common_args = ["--ns", ns.as_str(), "--scenario", path.as_str()];
    let bus = Bus::open(&ns, "test").expect("bus");
    let poses = bus.subscriber::<PoseEstimate>().expect("sub");
    let features = bus.subscriber::<Features>().expect("sub");
    let mut server_args = common_args.to_vec();
    server_args.push("--no-realtime");
    let _server = Proc::spawn("joint-server", &server_args, &dir);
    let _camera = Proc::spawn("camera", &common_args, &dir);
    let _tracker = Proc::spawn("tracker", &common_args, &dir);
    let observer = Proc::spawn("observer", &common_args, &dir);
    // Wait for the first estimate before moving.
    let start = now_ns();
    while poses.latest().expect("poses").is_none_or(|p| p.valid == 0) {
        assert!(
            now_ns() - start < 30_000_000_000,
            "no valid pose estimate within 30 s; observer log:\n{}",
            observer.log_text()
        );
        poses.wait(Duration::from_millis(100)).expect("wait");
    }
    let mut jog = Proc::spawn("jog", &common_args, &dir);
    let (mut estimates, mut tracked) = (Vec::new(), Vec::new());
    while jog.child.try_wait().expect("try_wait").is_none() {
        poses.wait(Duration::from_millis(50)).expect("wait");
        poses.drain(|p| estimates.push(*p)).expect("drain");
        features.drain(|f| tracked.push(*f)).expect("drain");
        assert!(
            now_ns() - start < 120_000_000_000,
            "jog did not finish; log:\n{}",
            jog.log_text()
        );
    }
    assert!(
        jog.wait(Duration::from_secs(1)).success(),
        "jog failed:\n{}",
        jog.log_text()
    );
    (estimates, tracked)
}

/// Largest position (m) and angle (rad) error of bTo after `settle_s`.
fn errors(estimates: &[PoseEstimate], truth: &Isometry3<f64>, settle_s: f64) -> (f64, f64) {
    let t0 = estimates.first().expect("estimates").header.origin_ns;
    let (mut pos, mut ang) = (0.0f64, 0.0f64);
    for e in estimates
        .iter()
        .filter(|e| (e.header.origin_ns - t0) as f64 * 1e-9 > settle_s)
    {
        let est = e.b_t_o.to_isometry();
        pos = pos.max((est.translation.vector - truth.translation.vector).norm());
        ang = ang.max(est.rotation.angle_to(&truth.rotation));
    }
    (pos, ang)
}

#[test]
fn vision_pipeline_tracks_the_truth_through_the_demo_motion_without_losing_frames() {
    let mut scenario = Scenario::load(&config("conrod.toml")).expect("conrod");
    // A calibrated camera (model = truth) so the estimate can be held to the
    // truth; the shipped scenario's hand-measured model biases it.
    scenario.model.camera = scenario.truth.camera;
    scenario.model.e_t_c = scenario.truth.e_t_c.clone();
    scenario.model.object_points_m = scenario.truth.object_points_m.clone();
    let truth = scenario.truth.object_pose.to_isometry().expect("pose");
    let (estimates, features) = run_pipeline("vis", &scenario);
    assert!(estimates.len() > 300, "only {} estimates", estimates.len());
    let seqs: Vec<u64> = features.iter().map(|f| f.frame_seq).collect();
    let gaps: Vec<&[u64]> = seqs.windows(2).filter(|w| w[1] != w[0] + 1).collect();
    assert!(
        gaps.is_empty(),
        "frames lost between camera and tracker: {gaps:?}"
    );
    let valid_in = |f: &Features| {
        f.items[..f.count as usize]
            .iter()
            .filter(|i| i.valid != 0)
            .count()
    };
    let short: Vec<(u64, usize)> = features
        .iter()
        .map(|f| (f.frame_seq, valid_in(f)))
        .filter(|(_, n)| *n < 10)
        .collect();
    println!("frames with lost features (seq, valid): {short:?}");
    let valid: usize = features.iter().map(valid_in).sum();
    assert!(
        valid as f64 >= 0.99 * (10 * features.len()) as f64,
        "features lost: {valid} of {}",
        10 * features.len()
    );
    let (pos, ang) = errors(&estimates, &truth, 3.0);
    println!(
        "calibrated: max bTo error after 3 s: {:.2} mm, {:.3} deg over {} estimates",
        pos * 1e3,
        ang.to_degrees(),
        estimates.len()
    );
    assert!(pos <= 0.005, "position error {pos} m");
    assert!(
        ang <= 1f64.to_radians(),
        "angle error {} deg",
        ang.to_degrees()
    );
}
