//! The object velocity figure: drawn and linked only when the true object
//! moved; `--summary` rewrites summary.json with the motion fields.

use std::path::{Path, PathBuf};
use std::process::Command;

use common::msg::{ControlStatus, Header, Pose, PoseEstimate, SimTruth, control_state};
use common::record::{Frame, Payload, RECORD_FILE, RecordHeader, RecordWriter, SUMMARY_FILE};

const MS: u64 = 1_000_000;
/// Receive stamp of the first frame (time zero of the plots).
const T0_NS: u64 = 7_000 * MS;
/// The object moves at this speed along base x over [1 s, 2 s), m/s.
const SPEED_M_S: f64 = 0.02;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cavs-report-ov-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn h(seq: u64, stamp_ns: u64) -> Header {
    Header {
        stamp_ns,
        seq,
        origin_ns: stamp_ns,
        input_ns: 0,
    }
}

/// 3 s of truth at 100 Hz, estimates at ~30 Hz 0.1 s late, servoing from
/// 0.5 s, converged at 2.8 s; the object moves over [1 s, 2 s) if `moving`.
fn frames(moving: bool) -> Vec<Frame> {
    let mut out = Vec::new();
    for (t_ms, state) in [
        (500, control_state::SERVOING),
        (2800, control_state::CONVERGED),
    ] {
        let c = ControlStatus {
            header: h(1, T0_NS + t_ms * MS),
            state,
            rms_px: 1.0,
            ..Default::default()
        };
        out.push(Frame::new(
            T0_NS + t_ms * MS,
            Payload::ControlStatus(Box::new(c)),
        ));
    }
    let x_at = |t_s: f64| {
        if moving {
            SPEED_M_S * (t_s - 1.0).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    for k in 0..=300u64 {
        let t = T0_NS + k * 10 * MS;
        let truth = SimTruth {
            header: h(k + 1, t),
            b_t_o: Pose {
                xyz_m: [0.1 + x_at(k as f64 / 100.0), 0.4, 0.2],
                zyx_rad: [0.2, 0.0, 3.0],
            },
            clearance_m: 0.1,
            ..Default::default()
        };
        out.push(Frame::new(t, Payload::SimTruth(truth)));
    }
    for k in 0..90u64 {
        let t = T0_NS + k * 33 * MS + 2 * MS;
        let t_s = (t - T0_NS) as f64 / 1e9;
        let vx = if moving && (1.1..2.1).contains(&t_s) {
            SPEED_M_S
        } else {
            0.0
        };
        let p = PoseEstimate {
            header: h(k + 1, t),
            c_t_o: Pose::default(),
            object_twist_base: [vx, 0.0, 0.0, 0.0, 0.0, 0.0],
            covariance: [0.0; 144],
            b_t_o: Pose::default(),
            features_used: 4,
            valid: 1,
        };
        out.push(Frame::new(t, Payload::PoseEstimate(Box::new(p))));
    }
    out.sort_by_key(|f| f.recv_ns);
    out
}

fn write_run(dir: &Path, frames: &[Frame]) {
    let header = RecordHeader::now("test", "0", vec![]);
    let mut w = RecordWriter::create(&dir.join(RECORD_FILE), &header).expect("record");
    for f in frames {
        w.write(f).expect("frame");
    }
    w.finish().expect("finish");
    let conrod = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/conrod.toml");
    std::fs::copy(conrod, dir.join("scenario.toml")).expect("scenario");
}

fn png_size(path: &Path) -> (u32, u32) {
    let file = std::fs::File::open(path).expect("png file");
    let reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("png header");
    (reader.info().width, reader.info().height)
}

#[test]
fn a_moving_object_gets_the_figure_and_a_still_one_does_not() {
    let (stem, _, w, h) = report::object_velocity::OBJECT_VELOCITY_PLOT;
    let moving = temp_dir("moving");
    let still = temp_dir("still");
    write_run(&moving, &frames(true));
    write_run(&still, &frames(false));
    for (dir, drawn) in [(&moving, true), (&still, false)] {
        let mut run = report::RunData::load(dir).expect("load");
        assert_eq!(report::object_velocity::applies(&run), drawn);
        let stems: Vec<&str> = report::plots_for(&run).iter().map(|p| p.0).collect();
        assert_eq!(stems.contains(&stem), drawn, "{stems:?}");
        let files = report::write_report(&mut run).expect("report");
        assert!(
            run.notes.iter().all(|n| !n.contains(stem)),
            "{:?}",
            run.notes
        );
        let extra = if drawn { 2 } else { 0 };
        assert_eq!(files.len(), 2 * report::PLOTS.len() + 1 + extra);
        let png = dir.join(format!("{stem}.png"));
        let index = std::fs::read_to_string(dir.join(report::INDEX_FILE)).expect("index");
        assert_eq!(index.contains(&format!("src=\"{stem}.png\"")), drawn);
        assert_eq!(png.is_file(), drawn);
        if drawn {
            assert_eq!(png_size(&png), (w, h));
            let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).expect("svg");
            for label in [
                "vx estimate",
                "vx truth",
                "wz truth",
                "object moving (truth)",
            ] {
                assert!(svg.contains(label), "{label}");
            }
            // Right after the pose estimate on the page.
            let pose = index.find("src=\"pose_estimate.png\"").expect("pose");
            let ov = index.find(&format!("src=\"{stem}.png\"")).expect("ov");
            let latency = index.find("src=\"latency.png\"").expect("latency");
            assert!(pose < ov && ov < latency);
            // Moving over [1 s, 2 s] on the plot axis.
            let bands: Vec<(f64, f64)> = run
                .object_motion
                .moving
                .iter()
                .map(|&(a, b)| (run.t(a), run.t(b)))
                .collect();
            assert_eq!(bands.len(), 1);
            assert!((bands[0].0 - 1.0).abs() < 1e-9 && (bands[0].1 - 2.0).abs() < 1e-9);
        }
    }
    let _ = std::fs::remove_dir_all(&moving);
    let _ = std::fs::remove_dir_all(&still);
}

#[test]
fn summary_flag_rewrites_the_summary_keeping_the_launchers_restarts() {
    let dir = temp_dir("resummary");
    write_run(&dir, &frames(true));
    let old = r#"{"converged": false, "process_restarts": {"camera": 2}}"#;
    std::fs::write(dir.join(SUMMARY_FILE), old).expect("old summary");
    let out = Command::new(env!("CARGO_BIN_EXE_report"))
        .arg("--summary")
        .arg(&dir)
        .output()
        .expect("run report");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join(SUMMARY_FILE)).expect("summary");
    let s: serde_json::Value = serde_json::from_str(&text).expect("json");
    assert_eq!(s["converged"], true);
    assert_eq!(s["process_restarts"]["camera"], 2);
    assert_eq!(s["object_moved"], true);
    // Servoing from 0.5 s, still from 2 s, converged at 2.8 s.
    let still = s["object_still_at_s"].as_f64().expect("still");
    assert!((still - 1.5).abs() < 1e-9, "{still}");
    let after = s["converged_after_object_still_s"].as_f64().expect("after");
    assert!((after - 0.8).abs() < 1e-9, "{after}");
    let err = &s["object_velocity_error"];
    assert!(err["linear_max_m_s"].as_f64().expect("max") > 0.5 * SPEED_M_S);
    assert!(err["angular_max_rad_s"].as_f64().expect("max") < 1e-9);
    assert!(
        err["angular_lag_s"].is_null(),
        "no rotation: no angular lag"
    );
    let index = std::fs::read_to_string(dir.join(report::INDEX_FILE)).expect("index");
    assert!(index.contains("object_still_at_s"));
    // A summary.json that does not parse is an error naming it, not lost.
    std::fs::write(dir.join(SUMMARY_FILE), "{").expect("bad summary");
    let out = Command::new(env!("CARGO_BIN_EXE_report"))
        .arg("--summary")
        .arg(&dir)
        .output()
        .expect("run report");
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains(SUMMARY_FILE));
    let _ = std::fs::remove_dir_all(&dir);
}
