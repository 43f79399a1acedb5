//! Tests on the thesis 6.5 simulation setting (kinematic plant).

mod closed_loop;
mod conrod;
mod fast_paths;
mod gradient;
mod inputs;
mod moving;
mod path_plan;
pub(crate) mod scenario;
