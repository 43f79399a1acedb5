//! observer library: the EKF pose observer of thesis ch. 4 and app. D, pure
//! and clock-free (the time step is passed in).
//!
//! - [`state`]: the 12 states x_obsv (eqs. 4.23-4.25) and their layout;
//! - [`rate_inverse`]: the damped inverse of the z-y-x rate matrix (eq. 4.30, 4.3.5);
//! - [`motion`]: the continuous relative-motion model (eqs. 4.26-4.34, derived in full);
//! - [`transition`]: its RK4 discretisation F and Jacobian A (eqs. 4.40, D.1-D.2);
//! - [`measurement`]: the output equations G and Jacobian C (eqs. 4.35-4.38, D.4);
//! - [`correction`]: the standard EKF update in Joseph form, lost features (4.5.3);
//! - [`twist`]: the camera-twist input from two model camera poses;
//! - [`pnp`]: reprojection-error PnP for (re-)initialisation (`common::pnp`,
//!   shared with the tracker's correspondence check);
//! - [`observer`]: [`PoseObserver`], tying it together with the divergence test;
//! - [`estimate`]: the `vision/pose` payload.

pub mod correction;
pub mod error;
pub mod estimate;
pub mod measurement;
pub mod motion;
pub mod observer;
pub use common::pnp;
pub mod rate_inverse;
pub mod state;
pub mod transition;
pub mod twist;

#[cfg(test)]
mod observer_api_tests;
#[cfg(test)]
mod observer_tests;
#[cfg(test)]
mod tests_support;

pub use correction::{Innovation, MeasurementNoise};
pub use error::ObserverError;
pub use observer::{Outcome, PoseObserver, UpdateReport};
pub use pnp::{PnpSettings, PnpSolution};
pub use state::{STATE_DIM, StateMatrix, StateVector};
pub use twist::mean_camera_twist;
