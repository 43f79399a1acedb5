//! `--set KEY=VALUE`: edits of the run's scenario copy, e.g.
//! `--set model.mpc.tuning=thesis-6.9.1`. KEY is a dotted path of tables
//! ending in a key; VALUE is a TOML value (`5`, `0.1`, `true`, `[1, 2]`,
//! `"text"`), or else taken as a string. The edited scenario is validated like
//! any other, so an unknown key is refused by name.

use std::path::Path;

/// One `KEY=VALUE` argument.
pub fn parse_setting(s: &str) -> Result<(String, String), String> {
    match s.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.trim().to_string())),
        _ => Err(format!(
            "`{s}`: expected KEY=VALUE, e.g. model.mpc.tuning=thesis-6.9.1"
        )),
    }
}

fn value_of(text: &str) -> toml::Value {
    // A bare word is a string; anything TOML can read as a value is that value.
    format!("v = {text}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}

/// Applies `settings` to the TOML table in place.
pub fn apply(table: &mut toml::Table, settings: &[(String, String)]) -> Result<(), String> {
    for (key, text) in settings {
        let parts: Vec<&str> = key.split('.').collect();
        let (last, tables) = parts
            .split_last()
            .ok_or_else(|| format!("--set {key}: empty key"))?;
        let mut at = &mut *table;
        for (i, part) in tables.iter().enumerate() {
            let entry = at
                .entry((*part).to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            at = entry.as_table_mut().ok_or_else(|| {
                format!("--set {key}: `{}` is not a table", parts[..=i].join("."))
            })?;
        }
        at.insert((*last).to_string(), value_of(text));
    }
    Ok(())
}

/// Rewrites the scenario file `path` with `settings` applied.
pub fn apply_to_file(path: &Path, settings: &[(String, String)]) -> Result<(), String> {
    if settings.is_empty() {
        return Ok(());
    }
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut table: toml::Table = text
        .parse()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    apply(&mut table, settings)?;
    let list: Vec<String> = settings.iter().map(|(k, v)| format!("{k}={v}")).collect();
    let out = format!(
        "# Scenario copy with --set {}\n{}",
        list.join(" --set "),
        toml::to_string(&table).map_err(|e| format!("cannot encode the scenario: {e}"))?
    );
    std::fs::write(path, out).map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_toml_or_else_strings_and_tables_are_walked() {
        let mut t: toml::Table = "[model.mpc]\nw_weight = 1.0\n".parse().expect("toml");
        let settings = [
            ("model.mpc.tuning".to_string(), "thesis-6.9.1".to_string()),
            ("model.mpc.w_weight".to_string(), "50".to_string()),
            (
                "robot.q_start_rad".to_string(),
                "[0, 1, 2, 3, 4, 5]".to_string(),
            ),
        ];
        apply(&mut t, &settings).expect("applies");
        assert_eq!(t["model"]["mpc"]["tuning"].as_str(), Some("thesis-6.9.1"));
        assert_eq!(t["model"]["mpc"]["w_weight"].as_integer(), Some(50));
        assert_eq!(t["robot"]["q_start_rad"].as_array().map(Vec::len), Some(6));
        let e =
            apply(&mut t, &[("model.mpc.tuning.x".into(), "1".into())]).expect_err("not a table");
        assert!(e.contains("`model.mpc.tuning` is not a table"), "{e}");
        assert!(parse_setting("novalue").is_err());
        assert_eq!(parse_setting("a.b = 3"), Ok(("a.b".into(), "3".into())));
    }
}
