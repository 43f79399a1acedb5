//! 2 1/2-D visual servoing as a [`ControlLaw`] of the controller runtime:
//! pixels per model point in, qd = J_c(q)^+ v_c out (eq. 3.14 with the DLS
//! inverse of appendix C); the runtime scales, shapes and sends it.
//!
//! The library works on compact correspondence lists; features come and go
//! per frame, so the law keeps the plane triple, the reference point and
//! the B.4 memory in MODEL indices and re-maps them every step. d* (3.2.3:
//! "approximated off-line when the desired training image is acquired") is
//! the distance of the desired camera from the plane through the model
//! points of the triple in use, with the desired camera's pose taught by
//! PnP on the reference features (`common::pnp::taught_view`).

use common::camera::CameraIntrinsics;
use common::robot::ArmModel;
use controller::{ControlLaw, LawInput, LawOutcome, LawStop, StepReport};
use nalgebra::{Isometry3, Point3};

use crate::decomposition::HomographyDecomposition;
use crate::error::Vs25dError;
use crate::homography::MethodChoice;
use crate::plane::{select_plane_triple, select_reference};
use crate::servo::{Diagnostics, ServoMemory, Vs25dConfig, Vs25dInput, vs25d_twist};

/// What the law believes: kinematics, camera mounting, intrinsics, object.
#[derive(Debug, Clone)]
pub struct Vs25dModel {
    pub arm: ArmModel,
    /// Model eTc (hand-measured camera pose in the flange frame).
    pub e_t_c: Isometry3<f64>,
    /// Model intrinsics (C of eq. 3.3): pixels to normalized coordinates.
    pub camera: CameraIntrinsics,
    /// Object model points in the object frame, m: the correspondences
    /// index them, and d* is measured on them.
    pub object_points_m: Vec<Point3<f64>>,
}

/// Tuning of the law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vs25dGains {
    /// lambda of eq. 3.12, 1/s.
    pub lambda_per_s: f64,
    pub method: MethodChoice,
    /// [`MethodChoice::Auto`]: planar when all points fit one homography to
    /// this RMS, px (converted with the model focal length).
    pub planar_tolerance_px: f64,
    /// |t/d*| below which the normal is taken from the previous step.
    pub min_translation_for_normal: f64,
    /// DLS kappa_max and eps (eq. C.3) of J_c.
    pub dls_kappa_max: f64,
    pub dls_eps: f64,
    /// The runtime's --min-features (raised to what the method needs).
    pub min_features: usize,
}

/// The plane and reference point in use, in model indices, with d* of that
/// plane and the B.4 memory of the last step.
#[derive(Debug, Clone, Copy)]
struct Track {
    plane: [usize; 3],
    reference: usize,
    d_star_m: f64,
    memory: Option<(HomographyDecomposition, Option<f64>)>,
}

/// The 2 1/2-D law (thesis 3.2) on the runtime's inputs.
#[derive(Debug, Clone)]
pub struct Vs25dLaw {
    model: Vs25dModel,
    gains: Vs25dGains,
    config: Vs25dConfig,
    /// c*To: the object in the desired camera, from the taught view.
    c_star_t_o: Isometry3<f64>,
    track: Option<Track>,
    /// The last successful step's diagnostics.
    last: Option<Diagnostics>,
}

/// Distance (m) of the desired camera centre from the plane through the
/// model points `plane`, the object being at `c_star_t_o` in the desired
/// camera; `None` if the points are collinear or an index is out of range.
pub fn plane_distance(
    c_star_t_o: &Isometry3<f64>,
    points_m: &[Point3<f64>],
    plane: [usize; 3],
) -> Option<f64> {
    let [a, b, c] = plane.map(|i| points_m.get(i).map(|p| c_star_t_o * p));
    let (a, b, c) = (a?, b?, c?);
    let normal = (b - a).cross(&(c - a));
    let (area, scale) = (normal.norm(), (b - a).norm() * (c - a).norm());
    if !(area.is_finite() && area > 1e-9 * scale) {
        return None;
    }
    let d = normal.normalize().dot(&a.coords).abs();
    (d.is_finite() && d > 0.0).then_some(d)
}

impl Vs25dLaw {
    /// The law for the reference features `desired_px` (one per model
    /// point, `None` where not taught). Refused (with the reason) if PnP on
    /// the model finds no desired camera pose explaining them, or a gain is
    /// out of range.
    pub fn new(
        model: Vs25dModel,
        gains: Vs25dGains,
        desired_px: &[Option<[f64; 2]>],
    ) -> Result<Self, String> {
        let o_t_c_star =
            common::pnp::taught_view(&model.object_points_m, &model.camera, desired_px, &[])?;
        let c = model.camera.matrix();
        // Pixels to normalized units: the tolerance is a pixel RMS.
        let focal_px = (c[(0, 0)] * c[(1, 1)]).abs().sqrt();
        let mut config = Vs25dConfig::new(gains.lambda_per_s, 1.0, gains.method);
        config.planar_tolerance = gains.planar_tolerance_px / focal_px;
        config.min_translation_for_normal = gains.min_translation_for_normal;
        config.validate().map_err(|e| e.to_string())?;
        Ok(Vs25dLaw {
            model,
            gains,
            config,
            c_star_t_o: o_t_c_star.inverse(),
            track: None,
            last: None,
        })
    }

    /// c*To taught from the reference features.
    pub fn c_star_t_o(&self) -> &Isometry3<f64> {
        &self.c_star_t_o
    }

    /// d* of the plane in use, m (`None` before the first step).
    pub fn d_star_m(&self) -> Option<f64> {
        self.track.map(|t| t.d_star_m)
    }

    /// The model indices of the plane triple and of the reference point in
    /// use (`None` before the first step).
    pub fn plane_and_reference(&self) -> Option<([usize; 3], usize)> {
        self.track.map(|t| (t.plane, t.reference))
    }

    /// How the last successful step estimated and chose (B.3 / B.4).
    pub fn last_diagnostics(&self) -> Option<&Diagnostics> {
        self.last.as_ref()
    }

    /// A new track on the current correspondences (`used` holds their model
    /// indices): the triple of 3.4.2 / A.1, its reference point and d*.
    fn new_track(
        &self,
        used: &[usize],
        current: &[[f64; 2]],
        desired: &[[f64; 2]],
    ) -> Result<Track, String> {
        let plane = select_plane_triple(current, desired).map_err(|e| e.to_string())?;
        let reference = select_reference(desired)
            .map(|i| used[i])
            .ok_or("no points")?;
        let plane = plane.map(|i| used[i]);
        let d_star_m = plane_distance(&self.c_star_t_o, &self.model.object_points_m, plane)
            .ok_or_else(|| format!("model points {plane:?} are collinear: no d*"))?;
        tracing::info!(?plane, reference, d_star_m, "vs25d: virtual plane chosen");
        Ok(Track {
            plane,
            reference,
            d_star_m,
            memory: None,
        })
    }
}

fn wait(reason: impl Into<String>) -> Result<LawOutcome, LawStop> {
    Ok(LawOutcome::Wait {
        reason: reason.into(),
    })
}

impl ControlLaw for Vs25dLaw {
    fn name(&self) -> &str {
        "vs25d"
    }

    fn min_features(&self) -> usize {
        self.gains.min_features.max(self.gains.method.min_points())
    }

    fn step(&mut self, input: &LawInput<'_>) -> Result<LawOutcome, LawStop> {
        let camera = &self.model.camera;
        let (mut used, mut current, mut desired) = (Vec::new(), Vec::new(), Vec::new());
        let pairs = input.frame.measured_px.iter().zip(input.desired_px);
        for (i, (m, d)) in pairs.enumerate() {
            let (Some(m), Some(d)) = (m, d) else { continue };
            if !m.iter().chain(d).all(|c| c.is_finite()) {
                continue;
            }
            used.push(i);
            current.push(camera.normalized_from_pixel(*m));
            desired.push(camera.normalized_from_pixel(*d));
        }
        let needed = self.min_features();
        if used.len() < needed {
            return wait(format!(
                "{} usable features, the homography needs {needed}",
                used.len()
            ));
        }
        let compact = |model_index: usize| used.iter().position(|&u| u == model_index);
        // Keep the plane while its points and the reference are seen: the
        // B.4 memory and d* belong to it.
        let kept = self.track.filter(|t| {
            t.plane
                .iter()
                .chain([&t.reference])
                .all(|&i| compact(i).is_some())
        });
        let mut track = match kept {
            Some(t) => t,
            None => match self.new_track(&used, &current, &desired) {
                Ok(t) => t,
                Err(e) => return wait(format!("no virtual plane: {e}")),
            },
        };
        let (Some(a), Some(b), Some(c), Some(reference)) = (
            compact(track.plane[0]),
            compact(track.plane[1]),
            compact(track.plane[2]),
            compact(track.reference),
        ) else {
            return Err(LawStop::fault("vs25d: the plane's features vanished"));
        };
        let plane = [a, b, c];
        let previous = track
            .memory
            .map(|(decomposition, reference_parallax)| ServoMemory {
                plane,
                decomposition,
                reference,
                reference_parallax,
            });
        self.config.d_star_m = track.d_star_m;
        let step_input = Vs25dInput {
            current: &current,
            desired: &desired,
            plane: Some(plane),
            reference,
            previous: previous.as_ref(),
        };
        let out = match vs25d_twist(&step_input, &self.config) {
            Ok(out) => out,
            Err(e @ (Vs25dError::NotFinite | Vs25dError::InvalidParameter { .. })) => {
                return Err(LawStop::fault(format!("vs25d: {e}")));
            }
            Err(e) => {
                // Keep the plane and its memory for the next frame.
                self.track = Some(track);
                return wait(format!("degenerate frame: {e}"));
            }
        };
        let qd_rad_s = common::servo::joint_velocity(
            &self.model.arm,
            &input.joint_state.q_rad,
            &self.model.e_t_c,
            &out.twist,
            self.gains.dls_kappa_max,
            self.gains.dls_eps,
        )
        .map_err(|e| LawStop::fault(format!("vs25d: {e}")))?;
        tracing::debug!(
            error = ?out.error.as_slice(),
            twist = ?out.twist.as_slice(),
            qd = ?qd_rad_s,
            method = ?out.homography.method,
            rule = ?out.diagnostics.rule,
            visible = out.diagnostics.visible,
            "vs25d step"
        );
        track.memory = Some((out.memory.decomposition, out.memory.reference_parallax));
        self.track = Some(track);
        self.last = Some(out.diagnostics);
        let (rms_px, _) = controller::image_rms_px(&input.frame.measured_px, input.desired_px);
        let rms_px = rms_px.unwrap_or(f64::NAN);
        Ok(LawOutcome::Move {
            qd_rad_s,
            report: StepReport::image_error(rms_px, used.len()),
        })
    }
}
