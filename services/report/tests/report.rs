//! The report on a synthetic run directory written to disk: every figure is
//! a PNG of the expected size and an SVG, and index.html shows them all.

use std::path::{Path, PathBuf};
use std::process::Command;

use common::msg::{
    ControlStatus, Feature, Features, Header, JointCommand, JointState, Pose, PoseEstimate,
    SimTruth, active_constraint,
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
    let t0 = 5_000 * MS;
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
