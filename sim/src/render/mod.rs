//! The simulated camera's renderer: draws the TRUE scene (thesis 6.9.1) as
//! the camera at `b_t_c` sees it, into an 8-bit mono frame.
//!
//! The scene is a textured table top (the plane z = table_height_m of the
//! base frame) with the object's features as bright discs in the object's
//! x-y plane; optionally ([`Scene`], `[truth.render]` clutter keys) the
//! object's body and the obstacles as opaque boxes, and bright distractor
//! discs on the obstacles. Per frame:
//!
//! 1. background: pixel centre rays meet the table plane and sample its
//!    mip-mapped texture there (exactly every 4 px, bilinear in between);
//! 2. solids: the front faces of the boxes, flat-shaded, nearest surface per
//!    pixel centre ray (`solids`), leaving a depth buffer;
//! 3. discs (features not hidden, distractors), farthest first: inside a
//!    conservative pixel box, each pixel's exact perspective coverage
//!    (super-sampled on the rim) blends the disc grey over the background,
//!    except where a solid is nearer;
//! 4. optional Gaussian blur;
//! 5. the lighting gain g(t), Gaussian noise and 8-bit quantisation into the
//!    caller's buffer.
//!
//! All memory is allocated in [`Renderer::new`]; a frame allocates nothing.
//! Pixel (col, row) is centred on (u, v) = (col, row), the convention of
//! `CameraIntrinsics::project`: an intensity centroid sum(col w) / sum(w) is
//! directly comparable with projected features.

mod blur;
mod coverage;
mod disc;
mod rays;
mod scene;
mod sensor;
mod solids;
mod table;
mod texture;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_centroid;
#[cfg(test)]
mod tests_scene;

use std::path::Path;

use common::camera::CameraIntrinsics;
use common::config::RenderConfig;
use nalgebra::{Isometry3, Point3};

use blur::GaussianBlur;
use coverage::{Canvas, CoverageScratch, OCCLUSION_TOLERANCE_M, draw_disc};
use disc::DiscView;
use rays::PixelRays;
use sensor::Sensor;
use solids::{Solids, TablePlane};
use table::{Table, TableView};
use texture::TableTexture;

pub use scene::{Scene, SolidBox, SpotDisc};
pub use solids::{AMBIENT_FRACTION, LIGHT_TOWARD_B};

/// What one frame showed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RenderStats {
    /// Features whose disc faces the camera, whose centre projects inside
    /// the image, and that are neither hidden nor behind a solid (what an
    /// ideal tracker could find).
    pub visible_features: usize,
    /// Features facing the camera with their centre inside the image whose
    /// centre ray meets a solid first.
    pub occluded_features: usize,
    /// Features not drawn because the caller hid them.
    pub hidden_features: usize,
    /// Pixels showing a solid (box).
    pub solid_px: usize,
    /// Discs that covered at least one pixel (includes discs cut by the
    /// image border whose centre is outside).
    pub drawn_discs: usize,
    /// Pixels whose ray misses the table (grey `outside_grey`).
    pub outside_px: usize,
}

/// Why a feature is (not) in the last frame, per object point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeatureVisibility {
    /// Drawn, its centre in the image and unobstructed.
    Visible,
    /// Not drawn: the caller's hidden mask.
    Hidden,
    /// Its centre ray meets a solid first (its rim may still show).
    Occluded,
    /// Seen from behind or edge-on, behind the camera, or its centre
    /// outside the image.
    OutOfView,
}

/// One frame to render: the camera and object poses (base frame), the
/// features, the features the caller hides, and the time.
#[derive(Debug, Clone, Copy)]
pub struct FrameInput<'a> {
    pub b_t_c: &'a Isometry3<f64>,
    pub b_t_o: &'a Isometry3<f64>,
    /// Feature points in the object frame, m.
    pub object_points_o: &'a [Point3<f64>],
    /// `hidden[i]`: feature i is not drawn (its spot shows what is behind
    /// it). May be shorter than the points (the rest are shown) or empty.
    pub hidden: &'a [bool],
    /// Time since the run start, s: the lighting gain's argument.
    pub time_s: f64,
}

/// The frame buffer does not match the camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RenderError {
    /// `out` must hold width x height pixels.
    BufferSize { expected_px: usize, got_px: usize },
}

impl core::fmt::Display for RenderError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RenderError::BufferSize {
                expected_px,
                got_px,
            } => write!(
                f,
                "frame buffer holds {got_px} px, the camera needs {expected_px}"
            ),
        }
    }
}

impl std::error::Error for RenderError {}

/// Renders frames of one camera; holds every buffer a frame needs.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: CameraIntrinsics,
    width: usize,
    height: usize,
    rays: PixelRays,
    table: Table,
    disc_radius_m: f64,
    disc_grey: f32,
    /// The object's body, in the object frame.
    body: Option<SolidBox>,
    scene: Scene,
    solids: Solids,
    config: RenderConfig,
    blur: Option<GaussianBlur>,
    sensor: Sensor,
    /// Noise-free grey levels of the frame being drawn.
    radiance: Vec<f32>,
    /// This frame's visible discs and their greys, reused between frames.
    discs: Vec<(DiscView, f32)>,
    visibility: Vec<FeatureVisibility>,
    scratch: CoverageScratch,
}

impl Renderer {
    /// Checks the camera and the configuration (the same ranges as the
    /// scenario validation) and allocates the frame buffers. Draws no
    /// obstacles nor distractors (the object's body if configured): see
    /// [`Renderer::with_scene`].
    pub fn new(camera: &CameraIntrinsics, config: &RenderConfig) -> Result<Renderer, String> {
        Renderer::with_scene(camera, config, Scene::default())
    }

    /// [`Renderer::new`] with the obstacles and distractors of `scene`
    /// (usually [`Scene::from_collision`] of the true collision geometry).
    pub fn with_scene(
        camera: &CameraIntrinsics,
        config: &RenderConfig,
        scene: Scene,
    ) -> Result<Renderer, String> {
        camera.validate().map_err(|e| e.to_string())?;
        config
            .validate(Path::new("render config"), "truth.render")
            .map_err(|e| e.to_string())?;
        let (width, height) = (camera.width_px as usize, camera.height_px as usize);
        let supersampling = config.supersampling as usize;
        Ok(Renderer {
            camera: *camera,
            width,
            height,
            rays: PixelRays::new(camera),
            table: Table::new(
                config.table_height_m,
                TableTexture::new(
                    config.table_texture_cell_m,
                    config.table_grey_mean,
                    config.table_texture_contrast_grey,
                    config.table_texture_seed,
                ),
                config.outside_grey as f32,
                width,
                height,
            ),
            disc_radius_m: config.disc_radius_m,
            disc_grey: config.disc_grey as f32,
            body: config.object_body.as_ref().map(|b| SolidBox {
                name: "object_body".into(),
                pose: Isometry3::translation(b.center_m[0], b.center_m[1], b.center_m[2]),
                half_extents_m: b.half_extents_m.into(),
                grey: b.grey,
            }),
            scene,
            solids: Solids::new(width, height),
            config: config.clone(),
            blur: GaussianBlur::new(config.blur_sigma_px, width, height),
            sensor: Sensor::new(config.noise_sigma_grey, config.noise_seed, width),
            radiance: vec![0.0; width * height],
            discs: Vec::with_capacity(common::msg::MAX_FEATURES),
            visibility: Vec::with_capacity(common::msg::MAX_FEATURES),
            scratch: CoverageScratch::new(width, supersampling),
        })
    }

    pub fn camera(&self) -> &CameraIntrinsics {
        &self.camera
    }

    /// Pixels per frame, width x height: the length `out` must have.
    pub fn frame_len_px(&self) -> usize {
        self.width * self.height
    }

    /// Replaces the obstacles and distractors (e.g. a scene that changes
    /// during a run); the next frame draws the new scene.
    pub fn set_scene(&mut self, scene: Scene) {
        self.scene = scene;
    }

    /// Why each feature of the last frame was (not) drawn, by object point.
    pub fn visibility(&self) -> &[FeatureVisibility] {
        &self.visibility
    }

    /// Renders the view of the camera at `b_t_c` (base frame) of the object
    /// at `b_t_o` with features `object_points_o` (object frame, m) into
    /// `out` (row-major, width x height), every feature shown, at time 0
    /// (lighting gain 1). Every pixel is written.
    pub fn render(
        &mut self,
        b_t_c: &Isometry3<f64>,
        b_t_o: &Isometry3<f64>,
        object_points_o: &[Point3<f64>],
        out: &mut [u8],
    ) -> Result<RenderStats, RenderError> {
        self.render_frame(
            &FrameInput {
                b_t_c,
                b_t_o,
                object_points_o,
                hidden: &[],
                time_s: 0.0,
            },
            out,
        )
    }

    /// Renders `frame` into `out` (row-major, width x height). Every pixel
    /// is written.
    pub fn render_frame(
        &mut self,
        frame: &FrameInput<'_>,
        out: &mut [u8],
    ) -> Result<RenderStats, RenderError> {
        if out.len() != self.frame_len_px() {
            return Err(RenderError::BufferSize {
                expected_px: self.frame_len_px(),
                got_px: out.len(),
            });
        }
        let (b_t_c, b_t_o) = (frame.b_t_c, frame.b_t_o);
        let mut stats = RenderStats {
            outside_px: self.table.fill(
                &TableView {
                    rays: self.rays.rotated(&b_t_c.rotation),
                    camera_b_m: b_t_c.translation.vector,
                },
                &mut self.radiance,
            ),
            ..RenderStats::default()
        };
        let c_t_b = b_t_c.inverse();
        let c_t_o = c_t_b * b_t_o;
        self.solids.begin_frame();
        if let Some(body) = &self.body {
            let b_t_box = b_t_o * body.pose;
            self.solids.add(
                body,
                &(c_t_b * b_t_box),
                &b_t_box,
                &self.camera,
                self.config.table_height_m,
            );
        }
        for solid in &self.scene.obstacles {
            self.solids.add(
                solid,
                &(c_t_b * solid.pose),
                &solid.pose,
                &self.camera,
                self.config.table_height_m,
            );
        }
        let has_solids = !self.solids.is_empty();
        if has_solids {
            let table = TablePlane {
                normal_c: c_t_b.rotation * nalgebra::Vector3::z(),
                offset_m: self.config.table_height_m - b_t_c.translation.vector.z,
            };
            stats.solid_px = self.solids.draw(&self.rays, &table, &mut self.radiance);
        }
        self.collect_discs(frame, &c_t_o, &c_t_b, &mut stats);
        // Painter's order: a nearer disc covers a farther one.
        self.discs
            .sort_unstable_by(|a, b| b.0.depth_m().total_cmp(&a.0.depth_m()));
        let mut canvas = Canvas {
            radiance: &mut self.radiance,
            width: self.width,
            solid_depth_m: has_solids.then(|| self.solids.depth_m()),
        };
        for (disc, grey) in &self.discs {
            let Some(pixels) = disc.pixel_box(&self.camera) else {
                continue;
            };
            let touched = draw_disc(
                disc,
                &self.rays,
                &pixels,
                *grey,
                &mut canvas,
                &mut self.scratch,
            );
            stats.drawn_discs += usize::from(touched);
        }
        if let Some(blur) = &mut self.blur {
            blur.apply(&mut self.radiance, self.width);
        }
        let gain = self.config.lighting_gain(frame.time_s) as f32;
        self.sensor.expose(&self.radiance, gain, out);
        Ok(stats)
    }

    /// This frame's discs (features not hidden, distractors) and every
    /// feature's visibility.
    fn collect_discs(
        &mut self,
        frame: &FrameInput<'_>,
        c_t_o: &Isometry3<f64>,
        c_t_b: &Isometry3<f64>,
        stats: &mut RenderStats,
    ) {
        self.discs.clear();
        self.visibility.clear();
        for (i, point) in frame.object_points_o.iter().enumerate() {
            if frame.hidden.get(i).copied().unwrap_or(false) {
                stats.hidden_features += 1;
                self.visibility.push(FeatureVisibility::Hidden);
                continue;
            }
            let Some(disc) = DiscView::new(c_t_o, point, self.disc_radius_m) else {
                self.visibility.push(FeatureVisibility::OutOfView);
                continue;
            };
            let centre = disc.centre_c_m();
            let in_image = self
                .camera
                .project(&centre)
                .is_some_and(|uv| self.camera.visible(uv, 0.0));
            let blocked = self.solids.nearest_along(&(centre.coords / centre.z))
                < centre.z - OCCLUSION_TOLERANCE_M;
            self.visibility.push(match (in_image, blocked) {
                (false, _) => FeatureVisibility::OutOfView,
                (true, true) => FeatureVisibility::Occluded,
                (true, false) => FeatureVisibility::Visible,
            });
            stats.visible_features += usize::from(in_image && !blocked);
            stats.occluded_features += usize::from(in_image && blocked);
            self.discs.push((disc, self.disc_grey));
        }
        for spot in &self.scene.distractors {
            let c_t_spot = c_t_b * spot.b_t_disc;
            if let Some(disc) = DiscView::new(&c_t_spot, &Point3::origin(), spot.radius_m) {
                self.discs.push((disc, spot.grey as f32));
            }
        }
    }
}
