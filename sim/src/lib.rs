pub mod clearance;
pub mod faults;
pub mod motion;
pub mod plant;
pub mod render;
