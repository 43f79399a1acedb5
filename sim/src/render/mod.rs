//! The simulated camera's renderer: draws the TRUE scene (thesis 6.9.1) as
//! the camera at `b_t_c` sees it, into an 8-bit mono frame.
//!
//! The scene is a textured table top (the plane z = table_height_m of the
//! base frame) with the object's features as bright discs in the object's
//! x-y plane. Per frame:
//!
//! 1. background: pixel centre rays meet the table plane and sample its
//!    mip-mapped texture there (exactly every 4 px, bilinear in between);
//! 2. discs, farthest first: inside a conservative pixel box, each pixel's
//!    exact perspective coverage (super-sampled on the rim) blends the disc
//!    grey over the background;
//! 3. optional Gaussian blur;
//! 4. Gaussian noise and 8-bit quantisation into the caller's buffer.
//!
//! All memory is allocated in [`Renderer::new`]; a frame allocates nothing.
//! Pixel (col, row) is centred on (u, v) = (col, row), the convention of
//! `CameraIntrinsics::project`: an intensity centroid sum(col w) / sum(w) is
//! directly comparable with projected features.

mod blur;
mod coverage;
mod disc;
mod rays;
mod sensor;
mod table;
mod texture;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_centroid;

use std::path::Path;

use common::camera::CameraIntrinsics;
use common::config::RenderConfig;
use nalgebra::{Isometry3, Point3};

use blur::GaussianBlur;
use coverage::{CoverageScratch, draw_disc};
use disc::DiscView;
use rays::PixelRays;
use sensor::Sensor;
use table::{Table, TableView};
use texture::TableTexture;

/// What one frame showed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RenderStats {
    /// Features whose disc faces the camera and whose centre projects inside
    /// the image (what an ideal tracker could find).
    pub visible_features: usize,
    /// Discs that covered at least one pixel (includes discs cut by the
    /// image border whose centre is outside).
    pub drawn_discs: usize,
    /// Pixels whose ray misses the table (grey `outside_grey`).
    pub outside_px: usize,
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
    blur: Option<GaussianBlur>,
    sensor: Sensor,
    /// Noise-free grey levels of the frame being drawn.
    radiance: Vec<f32>,
    /// This frame's visible discs, reused between frames.
    discs: Vec<DiscView>,
    scratch: CoverageScratch,
}

impl Renderer {
    /// Checks the camera and the configuration (the same ranges as the
    /// scenario validation) and allocates the frame buffers.
    pub fn new(camera: &CameraIntrinsics, config: &RenderConfig) -> Result<Renderer, String> {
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
            blur: GaussianBlur::new(config.blur_sigma_px, width, height),
            sensor: Sensor::new(config.noise_sigma_grey, config.noise_seed, width),
            radiance: vec![0.0; width * height],
            discs: Vec::with_capacity(common::msg::MAX_FEATURES),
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

    /// Renders the view of the camera at `b_t_c` (base frame) of the object
    /// at `b_t_o` with features `object_points_o` (object frame, m) into
    /// `out` (row-major, width x height). Every pixel is written.
    pub fn render(
        &mut self,
        b_t_c: &Isometry3<f64>,
        b_t_o: &Isometry3<f64>,
        object_points_o: &[Point3<f64>],
        out: &mut [u8],
    ) -> Result<RenderStats, RenderError> {
        if out.len() != self.frame_len_px() {
            return Err(RenderError::BufferSize {
                expected_px: self.frame_len_px(),
                got_px: out.len(),
            });
        }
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
        let c_t_o = b_t_c.inverse() * b_t_o;
        self.discs.clear();
        for point in object_points_o {
            if let Some(disc) = DiscView::new(&c_t_o, point, self.disc_radius_m) {
                let centre = self.camera.project(&disc.centre_c_m());
                if centre.is_some_and(|uv| self.camera.visible(uv, 0.0)) {
                    stats.visible_features += 1;
                }
                self.discs.push(disc);
            }
        }
        // Painter's order: a nearer disc covers a farther one.
        self.discs
            .sort_unstable_by(|a, b| b.depth_m().total_cmp(&a.depth_m()));
        for disc in &self.discs {
            let Some(pixels) = disc.pixel_box(&self.camera) else {
                continue;
            };
            let touched = draw_disc(
                disc,
                &self.rays,
                &pixels,
                self.disc_grey,
                &mut self.radiance,
                self.width,
                &mut self.scratch,
            );
            stats.drawn_discs += usize::from(touched);
        }
        if let Some(blur) = &mut self.blur {
            blur.apply(&mut self.radiance, self.width);
        }
        self.sensor.expose(&self.radiance, out);
        Ok(stats)
    }
}
