//! `index.html`: every plot and the summary table, self-contained.

use std::fmt::Write as _;

use serde_json::Value;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Flattens nested JSON objects into `(dotted.key, text)` rows.
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, v) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
        Value::Null => out.push((prefix.to_string(), "-".into())),
        Value::String(s) => out.push((prefix.to_string(), s.clone())),
        Value::Number(n) => out.push((
            prefix.to_string(),
            n.as_f64()
                .filter(|f| f.fract() != 0.0)
                .map(|f| format!("{f:.4}"))
                .unwrap_or_else(|| n.to_string()),
        )),
        other => out.push((prefix.to_string(), other.to_string())),
    }
}

/// The page: `plots` are `(title, png file name, svg file name)`.
pub fn index_html(
    run_name: &str,
    summary: Option<&Value>,
    plots: &[(&str, String, String)],
    notes: &[String],
) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>cavs run {0}</title>\n<style>\n\
         body {{ font-family: sans-serif; margin: 1.5em; }}\n\
         table {{ border-collapse: collapse; }}\n\
         td, th {{ border: 1px solid #ccc; padding: 2px 8px; text-align: left; font-size: 90%; }}\n\
         img {{ max-width: 100%; border: 1px solid #ddd; }}\n\
         figure {{ margin: 1em 0 2em 0; }}\n\
         </style>\n</head>\n<body>\n<h1>cavs run {0}</h1>\n",
        esc(run_name)
    );
    if !notes.is_empty() {
        h.push_str("<ul class=\"notes\">\n");
        for n in notes {
            let _ = writeln!(h, "<li>{}</li>", esc(n));
        }
        h.push_str("</ul>\n");
    }
    h.push_str("<h2>Summary</h2>\n");
    match summary {
        Some(v) => {
            let mut rows = Vec::new();
            flatten("", v, &mut rows);
            h.push_str("<table>\n<tr><th>field</th><th>value</th></tr>\n");
            for (k, v) in rows {
                let _ = writeln!(h, "<tr><td>{}</td><td>{}</td></tr>", esc(&k), esc(&v));
            }
            h.push_str("</table>\n");
        }
        None => h.push_str("<p>no summary</p>\n"),
    }
    h.push_str("<h2>Plots</h2>\n");
    for (title, png, svg) in plots {
        let _ = writeln!(
            h,
            "<figure id=\"{png}\"><img src=\"{png}\" alt=\"{t}\">\
             <figcaption>{t} (<a href=\"{svg}\">SVG</a>)</figcaption></figure>",
            png = esc(png),
            svg = esc(svg),
            t = esc(title)
        );
    }
    h.push_str("</body>\n</html>\n");
    h
}
