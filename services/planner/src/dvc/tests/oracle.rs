//! The independent oracle of the DVC tests: its own DH forward kinematics
//! (4x4 matrices written out), projection through `CameraIntrinsics`, and the
//! ROI compared in pixels. It shares no code with the frustum planes, the
//! axis distances or the bisection it judges.

use common::msg::Joints;
use common::robot::DhRow;
use nalgebra::{Matrix4, Point3, Vector4};

use super::scene::{Scene, lerp};

/// Samples are refined until no point moves more than this between two.
pub const MAX_STEP_PX: f64 = 0.1;
/// Depth moves per sample are held below this (the near plane), m.
const MAX_STEP_DEPTH_M: f64 = 1e-4;
/// Most samples per segment.
const MAX_SAMPLES: usize = 1 << 16;
const FIRST_SAMPLES: usize = 64;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Every sample inside, consecutive samples within [`MAX_STEP_PX`].
    Inside { samples: usize },
    /// A sample at t has `point` outside the ROI or nearer than z_min.
    Leaves { t: f64, point: usize },
    /// No sample outside, but the cap was hit before the step bound held.
    Unresolved { samples: usize, max_step_px: f64 },
}

pub struct Oracle<'a> {
    scene: &'a Scene,
    points: &'a [Point3<f64>],
    e_t_c: Matrix4<f64>,
}

/// A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha), standard DH.
#[rustfmt::skip]
fn dh_matrix(row: &DhRow, theta: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = row.alpha_rad.sin_cos();
    Matrix4::new(
        ct, -st * ca, st * sa, row.a_m * ct,
        st, ct * ca, -ct * sa, row.a_m * st,
        0.0, sa, ca, row.d_m,
        0.0, 0.0, 0.0, 1.0,
    )
}

impl<'a> Oracle<'a> {
    pub fn new(scene: &'a Scene, points: &'a [Point3<f64>]) -> Self {
        Oracle {
            scene,
            points,
            e_t_c: scene.e_t_c.to_homogeneous(),
        }
    }

    /// bT0..bT6 as 4x4 matrices.
    pub fn link_frames(&self, q: &Joints) -> [Matrix4<f64>; 7] {
        let dh = self.scene.arm.dh();
        let mut frames = [Matrix4::identity(); 7];
        for i in 0..6 {
            frames[i + 1] = frames[i] * dh_matrix(&dh[i], q[i]);
        }
        frames
    }

    /// bTc as a 4x4 matrix.
    pub fn camera_pose(&self, q: &Joints) -> Matrix4<f64> {
        self.link_frames(q)[6] * self.e_t_c
    }

    /// Each point in camera coordinates at q: R^T (p - t).
    pub fn points_in_camera(&self, q: &Joints) -> Vec<Point3<f64>> {
        let b_t_c = self.camera_pose(q);
        let r = b_t_c.fixed_view::<3, 3>(0, 0);
        let t = b_t_c.fixed_view::<3, 1>(0, 3);
        self.points
            .iter()
            .map(|p| Point3::from(r.transpose() * (p.coords - t)))
            .collect()
    }

    /// Pixel and depth of each point at q; `Err(point)` for the first point
    /// outside the ROI (closed, px) or nearer than z_min.
    pub fn view(&self, q: &Joints) -> Result<Vec<([f64; 2], f64)>, usize> {
        let roi = &self.scene.roi;
        let z_min = self.scene.z_min_m;
        let mut out = Vec::with_capacity(self.points.len());
        for (k, p_c) in self.points_in_camera(q).iter().enumerate() {
            let uv = self.scene.camera.project(p_c).ok_or(k)?;
            let inside = p_c.z >= z_min
                && roi.u_min_px <= uv[0]
                && uv[0] <= roi.u_max_px
                && roi.v_min_px <= uv[1]
                && uv[1] <= roi.v_max_px;
            if !inside {
                return Err(k);
            }
            out.push((uv, p_c.z));
        }
        Ok(out)
    }

    /// Whether every point is inside at q.
    pub fn inside(&self, q: &Joints) -> bool {
        self.view(q).is_ok()
    }

    /// Dense uniform sampling of [qa, qb], refined until no point moves more
    /// than [`MAX_STEP_PX`] between samples.
    pub fn judge(&self, qa: &Joints, qb: &Joints) -> Verdict {
        let mut n = FIRST_SAMPLES;
        loop {
            let mut prev: Option<Vec<([f64; 2], f64)>> = None;
            // Depth steps are scaled to compare with the pixel bound.
            let mut max_step: f64 = 0.0;
            for i in 0..=n {
                let t = i as f64 / n as f64;
                let now = match self.view(&lerp(qa, qb, t)) {
                    Ok(v) => v,
                    Err(point) => return Verdict::Leaves { t, point },
                };
                if let Some(before) = &prev {
                    for ((a, za), (b, zb)) in before.iter().zip(&now) {
                        let px = (a[0] - b[0]).hypot(a[1] - b[1]);
                        let depth = (za - zb).abs() / MAX_STEP_DEPTH_M * MAX_STEP_PX;
                        max_step = max_step.max(px).max(depth);
                    }
                }
                prev = Some(now);
            }
            if max_step <= MAX_STEP_PX {
                return Verdict::Inside { samples: n + 1 };
            }
            if n >= MAX_SAMPLES {
                return Verdict::Unresolved {
                    samples: n + 1,
                    max_step_px: max_step,
                };
            }
            let factor = (max_step / MAX_STEP_PX).ceil() as usize;
            n = (n * factor.next_power_of_two()).min(MAX_SAMPLES);
        }
    }
}

/// Homogeneous point helper for tests comparing with `Isometry3`.
pub fn apply(m: &Matrix4<f64>, p: &Point3<f64>) -> Point3<f64> {
    let h = m * Vector4::new(p.x, p.y, p.z, 1.0);
    Point3::new(h.x, h.y, h.z)
}

/// What the oracle found about one DVC answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Judged {
    pub verdict: Verdict,
    pub certified: bool,
}

/// Judges `result` for [qa, qb] and panics on any unsound claim: a
/// certificate for a segment the samples leave the ROI on, an exit (end or
/// bisection point) the oracle does not see, or a certified prefix that
/// leaves. `what` names the case in the message.
pub fn assert_sound(
    oracle: &Oracle,
    qa: &Joints,
    qb: &Joints,
    result: &crate::dvc::DvcResult,
    what: &str,
) -> Judged {
    use crate::dvc::{DvcOutcome, SegmentEnd};
    let verdict = oracle.judge(qa, qb);
    let prefix_sound = |first_uncertified_t: f64| {
        let end = lerp(qa, qb, first_uncertified_t);
        let prefix = oracle.judge(qa, &end);
        assert!(
            !matches!(prefix, Verdict::Leaves { .. }),
            "{what}: certified prefix [0, {first_uncertified_t}] leaves: {prefix:?} ({result:?})"
        );
    };
    match result.outcome {
        DvcOutcome::Certified {
            guaranteed_margin_m,
        } => {
            assert!(
                !matches!(verdict, Verdict::Leaves { .. }),
                "{what}: UNSOUND certificate, oracle {verdict:?} ({result:?}) qa {qa:?} qb {qb:?}"
            );
            assert!(guaranteed_margin_m > 0.0 && guaranteed_margin_m <= result.min_margin_m);
        }
        DvcOutcome::EndpointOutside { which, point, .. } => {
            let q = if which == SegmentEnd::A { qa } else { qb };
            let seen = oracle.view(q);
            assert!(
                seen.is_err(),
                "{what}: end {which:?} point {point} is inside: {result:?}"
            );
        }
        DvcOutcome::LeavesView {
            t,
            point,
            first_uncertified_t,
            ..
        } => {
            let seen = oracle.view(&lerp(qa, qb, t));
            assert!(
                seen.is_err(),
                "{what}: point {point} inside at t = {t}: {result:?}"
            );
            prefix_sound(first_uncertified_t);
        }
        DvcOutcome::NotCertified {
            first_uncertified_t,
        } => prefix_sound(first_uncertified_t),
    }
    Judged {
        verdict,
        certified: result.is_certified(),
    }
}
