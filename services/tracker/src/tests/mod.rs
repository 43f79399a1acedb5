//! Behaviour tests on synthetic frames (see [`crate::synthetic`]) and on the
//! simulator's rendered views of the conrod scenario.

mod clutter;
mod correspondence;
mod detection;
mod model_failures;
mod model_match;
mod scene;
mod support;
mod tracking;
