//! Behaviour tests on synthetic frames (see [`crate::synthetic`]).

mod correspondence;
mod detection;
mod support;
mod tracking;
