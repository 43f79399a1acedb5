pub mod plant;
pub mod render;
