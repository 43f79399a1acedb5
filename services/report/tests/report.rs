//! The report on a synthetic run directory written to disk: every figure is
//! a PNG of the expected size and an SVG, and index.html shows them all.

use std::path::{Path, PathBuf};
use std::process::Command;

use common::msg::{
    ControlStatus, Feature, Features, Header, JointCommand, JointState, Joints, PlannedPath, Pose,
    PoseEstimate, SimTruth, active_constraint, plan_status,
};
use common::record::{Frame, Payload, RECORD_FILE, RecordHeader, RecordWriter};

const MS: u64 = 1_000_000;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cavs-report-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn h(seq: u64, stamp_ns: u64, origin_ns: u64) -> Header {
    Header {
        stamp_ns,
        seq,
        origin_ns,
        input_ns: 0,
    }
}

fn frames() -> Vec<Frame> {
    let mut out = Vec::new();
    let t0 = T0_NS;
    for i in 0..300u64 {
        let t = t0 + i * 10 * MS;
        let s = i as f64 / 300.0;
        let q = [0.1 * s, 1.0 - 0.2 * s, -2.0, 0.0, -1.5, 0.3 * s];
        let js = JointState {
            header: h(i, t, 0),
            q_rad: q,
            qd_rad_s: [0.05; 6],
            q_ref_rad: q,
            loop_lateness_ns: 20_000 + i * 100,
            ..Default::default()
        };
        out.push(Frame::new(t, Payload::JointState(Box::new(js))));
        let origin = t.saturating_sub(8 * MS);
        let mut f = Features {
            header: h(i, t, origin),
            count: 4,
            ..Default::default()
        };
        for k in 0..4 {
            f.items[k] = Feature {
                model_index: k as u32,
                valid: 1,
                u_px: 300.0 + 100.0 * k as f64 + 50.0 * s,
                v_px: 200.0 + 80.0 * k as f64 + 30.0 * s,
            };
        }
        out.push(Frame::new(t, Payload::Features(Box::new(f))));
        let pose = Pose {
            xyz_m: [0.0, 0.0, 0.4 - 0.1 * s],
            zyx_rad: [0.1, 0.0, 3.1 + 0.1 * s],
        };
        let mut cov = [0.0; 144];
        for d in 0..12 {
            cov[d * 13] = 1e-4;
        }
        let p = PoseEstimate {
            header: h(i, t + MS, origin),
            c_t_o: pose,
            object_twist_base: [0.001; 6],
            covariance: cov,
            b_t_o: pose,
            features_used: 4,
            valid: 1,
        };
        out.push(Frame::new(t + MS, Payload::PoseEstimate(Box::new(p))));
        let c = ControlStatus {
            header: h(i, t + 2 * MS, origin),
            rms_px: 40.0 * (1.0 - s),
            active_flags: if i % 2 == 0 {
                active_constraint::DCC_BOX
            } else {
                0
            },
            box_min_rad: q.map(|v| v - 0.2),
            box_max_rad: q.map(|v| v + 0.2),
            ..Default::default()
        };
        out.push(Frame::new(t + 2 * MS, Payload::ControlStatus(Box::new(c))));
        let cmd = JointCommand {
            header: h(i, t + 3 * MS, origin),
            ..Default::default()
        };
        out.push(Frame::new(t + 3 * MS, Payload::JointCommand(cmd)));
        let truth = SimTruth {
            header: h(i, t, 0),
            q_rad: q,
            b_t_c: Pose {
                xyz_m: [0.05 + 0.05 * s, 0.36 + 0.1 * s, 0.55 - 0.2 * s],
                zyx_rad: [0.0, 0.0, std::f64::consts::PI],
            },
            b_t_o: Pose {
                xyz_m: [0.13, 0.46, 0.17],
                zyx_rad: [0.0; 3],
            },
            clearance_m: 0.1 - 0.05 * s,
        };
        out.push(Frame::new(t, Payload::SimTruth(truth)));
    }
    out
}

fn write_run(dir: &Path, frames: &[Frame], with_scenario: bool) {
    let header = RecordHeader::now("test", "0", vec![]);
    let mut w = RecordWriter::create(&dir.join(RECORD_FILE), &header).expect("record");
    for f in frames {
        w.write(f).expect("frame");
    }
    w.finish().expect("finish");
    if with_scenario {
        let conrod = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/conrod.toml");
        std::fs::copy(conrod, dir.join("scenario.toml")).expect("scenario");
    }
}

fn png_size(path: &Path) -> (u32, u32) {
    let file = std::fs::File::open(path).expect("png file");
    let decoder = png::Decoder::new(std::io::BufReader::new(file));
    let reader = decoder.read_info().expect("png header");
    let info = reader.info();
    (info.width, info.height)
}

fn check_outputs(dir: &Path) {
    let index = std::fs::read_to_string(dir.join(report::INDEX_FILE)).expect("index.html");
    for (stem, _, w, h) in report::PLOTS {
        let png = dir.join(format!("{stem}.png"));
        assert_eq!(png_size(&png), (w, h), "{}", png.display());
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).expect("svg");
        assert!(
            svg.starts_with("<svg") || svg.starts_with("<?xml"),
            "{stem}.svg"
        );
        assert!(
            index.contains(&format!("src=\"{stem}.png\"")),
            "index lacks {stem}"
        );
        assert!(
            index.contains(&format!("href=\"{stem}.svg\"")),
            "index lacks {stem}.svg"
        );
    }
    assert!(!index.contains("http://") && !index.contains("https://"));
}

#[test]
fn binary_reports_a_synthetic_run() {
    let dir = temp_dir("full");
    write_run(&dir, &frames(), true);
    let out = Command::new(env!("CARGO_BIN_EXE_report"))
        .arg(&dir)
        .output()
        .expect("run report");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    check_outputs(&dir);
    let index = std::fs::read_to_string(dir.join(report::INDEX_FILE)).expect("index");
    // The summary was recomputed from the record (no summary.json).
    assert!(index.contains("final_rms_px"), "summary table missing");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn empty_record_without_scenario_still_renders() {
    let dir = temp_dir("empty");
    write_run(&dir, &[], false);
    let files = report::report_run_dir(&dir).expect("report");
    assert_eq!(files.len(), 2 * report::PLOTS.len() + 1);
    check_outputs(&dir);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn missing_record_is_exit_1_naming_the_file() {
    let dir = temp_dir("missing");
    let out = Command::new(env!("CARGO_BIN_EXE_report"))
        .arg(&dir)
        .output()
        .expect("run report");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(RECORD_FILE) && err.lines().count() == 1,
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_arguments_are_exit_2() {
    let out = Command::new(env!("CARGO_BIN_EXE_report"))
        .output()
        .expect("run report");
    assert_eq!(out.status.code(), Some(2));
}

/// Receive stamp of the first synthetic frame (time zero of the plots).
const T0_NS: u64 = 5_000 * MS;

/// A certified plan of two segments (1.0 s and 0.8 s) commanded 0.5 s into
/// the synthetic run.
fn planned_path() -> PlannedPath {
    let w: [Joints; 3] = [
        [0.02, 0.98, -2.0, 0.0, -1.5, 0.05],
        [0.3, 0.7, -1.6, 0.4, -1.2, 0.2],
        [0.05, 0.9, -2.0, 0.0, -1.5, 0.15],
    ];
    let mut p = PlannedPath {
        header: h(1, T0_NS + 500 * MS, 0),
        plan: 1,
        status: plan_status::PLANNED,
        waypoints: 3,
        box_certified: 1,
        q_goal_rad: w[2],
        box_min_rad: w[2].map(|v| v - 0.1),
        box_max_rad: w[2].map(|v| v + 0.1),
        ..Default::default()
    };
    p.path_rad[..3].copy_from_slice(&w);
    p.segment_duration_s[..2].copy_from_slice(&[1.0, 0.8]);
    p
}

/// The synthetic frames with the plan recorded 5 ms after its stamp.
fn frames_with_plan() -> Vec<Frame> {
    let mut out = frames();
    let plan = planned_path();
    let recv = plan.header.stamp_ns + 5 * MS;
    let at = out
        .iter()
        .position(|f| f.recv_ns > recv)
        .unwrap_or(out.len());
    out.insert(at, Frame::new(recv, Payload::PlannedPath(Box::new(plan))));
    out
}

/// Pixels of exactly `c` in an RGB PNG: the planned overlays and the goal
/// box edges are drawn opaque in colours no other line of these plots uses.
fn count_color(path: &Path, c: [u8; 3]) -> usize {
    let file = std::fs::File::open(path).expect("png file");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("png header");
    let mut buf = vec![0; reader.output_buffer_size().expect("png buffer size")];
    let info = reader.next_frame(&mut buf).expect("png data");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf[..info.buffer_size()]
        .chunks_exact(3)
        .filter(|p| *p == c)
        .count()
}

fn rgb(c: plotters::style::RGBColor) -> [u8; 3] {
    [c.0, c.1, c.2]
}

#[test]
fn loader_finds_the_planned_path_through_its_waypoints() {
    let dir = temp_dir("planned-load");
    write_run(&dir, &frames_with_plan(), true);
    let run = report::RunData::load(&dir).expect("load");
    assert_eq!(run.planned.len(), 1);
    let m = &run.planned[0];
    let plan = planned_path();
    assert_eq!(m.path.waypoints, 3);
    assert_eq!(m.waypoints.len(), 3);
    assert!((m.t_start_s - 0.5).abs() < 1e-9, "start {}", m.t_start_s);
    assert!((m.t_end_s() - 2.3).abs() < 1e-9, "end {}", m.t_end_s());
    // Each waypoint is a trajectory sample at its segment end.
    let ends = [0.5, 1.5, 2.3];
    for (i, t) in ends.iter().enumerate() {
        let (ts, q) = m
            .trajectory
            .iter()
            .find(|(ts, _)| (ts - t).abs() < 1e-9)
            .unwrap_or_else(|| panic!("no sample at {t} s"));
        assert!((ts - m.waypoints[i].0).abs() < 1e-9);
        for (j, (got, want)) in q.iter().zip(&plan.path_rad[i]).enumerate() {
            assert!(
                (got - want).abs() < 1e-12,
                "waypoint {i} joint {j}: {got} != {want}"
            );
        }
    }
    // Between the waypoints the samples stay on the straight joint line.
    let (a, b) = (plan.path_rad[0], plan.path_rad[1]);
    for (t, q) in m.trajectory.iter().filter(|(t, _)| *t < 1.5) {
        let s = (q[0] - a[0]) / (b[0] - a[0]);
        assert!((-1e-9..=1.0 + 1e-9).contains(&s), "t {t}: s {s}");
        for j in 1..6 {
            assert!(
                (q[j] - (a[j] + (b[j] - a[j]) * s)).abs() < 1e-9,
                "t {t} joint {j}"
            );
        }
    }
    // The camera path runs through the model kinematics, one point a sample.
    let scenario = run.scenario.as_ref().expect("scenario");
    let e_t_c = scenario.model.e_t_c.to_isometry().expect("eTc");
    let arm = common::robot::ArmModel::crs_a465();
    assert_eq!(m.camera_m.len(), m.trajectory.len());
    assert_eq!(m.camera_waypoints_m.len(), 3);
    for (i, p) in m.camera_waypoints_m.iter().enumerate() {
        let want = arm
            .camera_pose(&plan.path_rad[i], &e_t_c)
            .translation
            .vector;
        assert!(
            (nalgebra::Vector3::from(*p) - want).norm() < 1e-12,
            "waypoint {i}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn planned_path_is_drawn_in_joints_and_camera_path_only_when_recorded() {
    let with = temp_dir("planned-draw");
    let without = temp_dir("planned-none");
    write_run(&with, &frames_with_plan(), true);
    write_run(&without, &frames(), true);
    for dir in [&with, &without] {
        let mut run = report::RunData::load(dir).expect("load");
        report::write_report(&mut run).expect("report");
        let failed: Vec<_> = run
            .notes
            .iter()
            .filter(|n| n.contains(".png") || n.contains(".svg"))
            .collect();
        assert!(failed.is_empty(), "{failed:?}");
        check_outputs(dir);
    }
    let planned = rgb(report::draw::PLANNED_COLOR);
    let goal_box = rgb(report::draw::BAND_COLOR);
    for stem in ["joints", "camera_path"] {
        let png = format!("{stem}.png");
        assert!(
            count_color(&with.join(&png), planned) > 100,
            "{stem}: no planned path"
        );
        assert_eq!(
            count_color(&without.join(&png), planned),
            0,
            "{stem}: planned path drawn"
        );
    }
    // The certified goal box edges (opaque, in the DCC box colour).
    assert!(count_color(&with.join("joints.png"), goal_box) > 100);
    assert_eq!(count_color(&without.join("joints.png"), goal_box), 0);
    let svg = std::fs::read_to_string(with.join("joints.svg")).expect("svg");
    assert!(svg.contains("planned path") && svg.contains("certified goal box"));
    let svg = std::fs::read_to_string(with.join("camera_path.svg")).expect("svg");
    assert!(svg.contains("planned path"));
    let _ = std::fs::remove_dir_all(&with);
    let _ = std::fs::remove_dir_all(&without);
}
