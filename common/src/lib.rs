//! cavs shared library: the message contract, the bus over iceoryx2, scenario
//! configuration, geometry, the robot and camera models, and PnP.

pub mod bus;
pub mod camera;
pub mod campaign;
pub mod cli;
pub mod collision;
pub mod config;
pub mod control;
pub mod geometry;
pub mod image_io;
pub mod msg;
pub mod pnp;
pub mod record;
pub mod reference;
pub mod robot;
pub mod servo;
pub mod thesis;
pub mod timing;
pub mod trajectory;
