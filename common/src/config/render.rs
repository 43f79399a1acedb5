//! How the simulated camera renders frames (sim side, [truth.render]).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ConfigError;
use super::validate::Checker;

/// How the simulated camera renders frames (sim side, [truth.render]).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RenderConfig {}

impl Default for RenderConfig {
    fn default() -> Self {
        RenderConfig {}
    }
}

impl RenderConfig {
    /// Range checks; `key` is the table's dotted path for error messages.
    pub fn validate(&self, file: &Path, key: &str) -> Result<(), ConfigError> {
        let _ = (Checker::new(file), key);
        Ok(())
    }
}
