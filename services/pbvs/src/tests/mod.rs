//! Tests of the PBVS library and law, one file per concept.

mod adaptive;
mod closed_loop;
mod control_law;
mod degenerate;
mod error;
mod interaction;
mod support;
