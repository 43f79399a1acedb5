//! Feature tracker tuning ([model.tracker]).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ConfigError;
use super::validate::Checker;

/// Feature tracker tuning ([model.tracker]).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerConfig {}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {}
    }
}

impl TrackerConfig {
    /// Range checks; `key` is the table's dotted path for error messages.
    pub fn validate(&self, file: &Path, key: &str) -> Result<(), ConfigError> {
        let _ = (Checker::new(file), key);
        Ok(())
    }
}
