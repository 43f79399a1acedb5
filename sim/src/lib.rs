pub mod clearance;
pub mod plant;
pub mod render;
