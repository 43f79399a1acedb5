//! EKF pose observer tuning ([model.observer], thesis ch. 4).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ConfigError;
use super::validate::Checker;

/// EKF pose observer tuning ([model.observer], thesis ch. 4).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverConfig {}

impl Default for ObserverConfig {
    fn default() -> Self {
        ObserverConfig {}
    }
}

impl ObserverConfig {
    /// Range checks; `key` is the table's dotted path for error messages.
    pub fn validate(&self, file: &Path, key: &str) -> Result<(), ConfigError> {
        let _ = (Checker::new(file), key);
        Ok(())
    }
}
