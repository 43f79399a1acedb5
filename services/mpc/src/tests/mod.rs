//! Tests on the thesis 6.5 simulation setting (kinematic plant).

mod closed_loop;
mod conrod;
mod fast_paths;
mod gradient;
mod inputs;
mod path_plan;
mod scenario;
