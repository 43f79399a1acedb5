//! Feature tracker of the cavs pipeline: "a visual tracker using adaptive
//! windowing and thresholding ... to track the centroid location of the
//! feature points" (thesis 6.9.1), plus the correspondence of the blobs of
//! the first image to the object model points (thesis Table 6.4).
//!
//! Pure library (no I/O, no clocks): `main.rs` wires it to the bus. The same
//! code serves the teach step on a single reference image:
//! [`Tracker::start_from_model`] (detect + correspond once to the 3-D model
//! at its rough pose, [`model_correspondence`]), then
//! [`teach::reference_features`]. [`Tracker::initialise`] matches to 2-D
//! predictions instead ([`correspond()`], for callers without a camera
//! model). Pixel (column c, row r) is centred on (u, v) = (c, r).
//!
//! Per feature the tracker keeps a window on its predicted position, sized
//! from the blob's size and speed; inside, a threshold midway between the
//! window's background and peak cuts the blob, and its centroid is weighted
//! by coverage over a locally fitted table background (sub-pixel accurate on
//! anti-aliased discs on a textured table). Lost features are searched for
//! around the caller's model prediction (or their last constellation)
//! carried by the tracked features, in a growing window, and taken back only
//! when unambiguous.

pub mod correspond;
pub mod detect;
pub mod features;
pub mod image;
pub mod model_correspondence;
pub mod pose_hypotheses;
pub mod rough_view;
pub mod similarity;
pub mod synthetic;
pub mod teach;
pub mod tracker;

mod assignment;
mod background;
mod centroid;
mod components;
mod error;
mod measure;
mod occlusion;
mod pose_fit;
mod predict;
mod search;
mod threshold;

pub use assignment::COST_UNITS_PER_PX2;
pub use correspond::{Correspondence, correspond};
pub use detect::{Detection, MAX_DETECTIONS, detect};
pub use error::CorrespondenceError;
pub use features::fill_features;
pub use image::{ImageError, ImageView};
pub use model_correspondence::{ModelCorrespondence, correspond_to_model};
pub use rough_view::RoughView;
pub use similarity::Similarity;
pub use tracker::{TrackedFeature, Tracker};

#[cfg(test)]
mod tests;
