//! Small aligned text tables.

/// A row of a quantity table.
pub fn row(name: &str, value: f64, unit: &str, meaning: &str) -> Vec<String> {
    vec![
        name.to_string(),
        ridemap_app::format::sig(value, 6),
        unit.to_string(),
        meaning.to_string(),
    ]
}

/// `rows` under `header` as text, columns left-aligned to their widest cell.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut width: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (w, c) in width.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let mut out = String::new();
    let mut line = |cells: Vec<&str>| {
        let s: Vec<String> =
            cells.iter().zip(&width).map(|(c, w)| format!("{c:<w$}", w = *w)).collect();
        out.push_str(s.join("  ").trim_end());
        out.push('\n');
    };
    line(header.to_vec());
    let rule: Vec<String> = width.iter().map(|w| "-".repeat(*w)).collect();
    line(rule.iter().map(String::as_str).collect());
    for r in rows {
        line(r.iter().map(String::as_str).collect());
    }
    out
}
