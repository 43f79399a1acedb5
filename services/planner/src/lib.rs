//! Planning library: inverse-kinematic selection by robust visibility
//! (thesis 5.4), dynamic visibility checking of joint segments (5.5.3) and
//! bounds on the closed-loop motion under pose uncertainty (6.7.2-6.7.3).
//!
//! Pure computation: no I/O, no global state.

pub mod bounds;
pub mod dvc;
pub mod ik_selection;
pub mod model_side;
pub mod prm;
pub mod service;
pub mod view_samples;
pub mod virtual_ibvs;
