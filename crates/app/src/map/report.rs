//! `report.html`: a map's results as one self-contained page (no network): the summary's
//! tables rendered, every PNG figure inline (base64 data URIs; with the `figures` feature
//! and format), the files written,
//! an interactive heat map per law and drawn objective that reads out the cell under the
//! pointer (k_s, c_s, value ± standard error, unit), and the manifest. The page's script marks the `<body>` with
//! `data-heatmaps="N"` once it has drawn its N heat maps (for headless checks).

#[cfg(feature = "figures")]
use std::fmt::Write as _;
use std::fs;
use std::path::Path;

#[cfg(feature = "figures")]
use base64::Engine as _;
use ridemap_engine::{MapResult, SimError};
use serde_json::json;

use crate::map::product::MapProduct;
use crate::map::write::{Writer, Wrote, io_err, manifest_text, with_manifest};

const NAME: &str = "report.html";

/// `s` with `&`, `<`, `>` and `"` escaped for HTML text and attributes.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The heat maps' data: per law and drawn objective, the grid's values and standard errors
/// (k_s slow), with the objective's unit; the passive car's exact values where the map has
/// them.
fn heatmap_data(result: &MapResult) -> serde_json::Value {
    let grid = result.grid();
    let mut maps = Vec::new();
    for m in &result.maps {
        for o in result.objectives().iter().filter(|o| o.figure) {
            maps.push(json!({
                "title": format!("{} {}", m.control.name(), o.name),
                "name": o.name,
                "unit": o.unit,
                "values": m.cells.iter().map(|c| c.get(o).value).collect::<Vec<_>>(),
                "se": m.cells.iter().map(|c| c.get(o).se).collect::<Vec<_>>(),
            }));
        }
    }
    if !result.exact.is_empty() {
        for o in result.objectives().iter().filter(|o| o.figure) {
            maps.push(json!({
                "title": format!("passive {} (exact)", o.name),
                "name": o.name,
                "unit": o.unit,
                "values": result.exact.iter().map(|e| e[o]).collect::<Vec<_>>(),
                "se": serde_json::Value::Null,
            }));
        }
    }
    json!({ "ks": grid.ks.values(), "cs": grid.cs.values(), "maps": maps })
}

/// Every PNG figure among `files` inline, as base64 data URIs.
#[cfg(feature = "figures")]
fn figures_html(
    read: &dyn Fn(&str) -> Result<Vec<u8>, SimError>,
    files: &[String],
) -> Result<String, SimError> {
    let mut figures = String::new();
    for f in files.iter().filter(|f| f.starts_with("figures/") && f.ends_with(".png")) {
        let png = base64::engine::general_purpose::STANDARD.encode(read(f)?);
        let stem = f.trim_start_matches("figures/").trim_end_matches(".png");
        let _ = writeln!(
            figures,
            "<figure><img alt=\"{s}\" src=\"data:image/png;base64,{png}\">\
             <figcaption>{s}</figcaption></figure>",
            s = escape(stem)
        );
    }
    Ok(figures)
}

/// Without the `figures` feature a map has no figures to show.
#[cfg(not(feature = "figures"))]
fn figures_html(
    _: &dyn Fn(&str) -> Result<Vec<u8>, SimError>,
    _: &[String],
) -> Result<String, SimError> {
    Ok(String::new())
}

/// `report.html`: the map's results as one self-contained page.
#[derive(Debug, Clone, Copy)]
pub struct Report;

impl Writer for Report {
    fn name(&self) -> &'static str {
        "report"
    }
    fn describe(&self) -> &'static str {
        "report.html, the summary, heat maps, figures, files and manifest on one page"
    }
    fn reads_analysis(&self) -> bool {
        true
    }
    fn write(&self, p: &MapProduct, dir: &Path, before: &[Wrote]) -> Result<Vec<String>, SimError> {
        Ok(vec![write_report(p, dir, before)?])
    }
}

/// Writes `report.html` into `dir` from the product (its summary's tables, its grids, its
/// manifest) and the files the writers before it wrote (`before`: the PNG figures inline,
/// every file listed). The report comes just before the manifest, which lists it: the page
/// shows the manifest as it is written.
///
/// # Errors
/// [`SimError::Io`] when a figure cannot be read or the page written.
fn write_report(p: &MapProduct, dir: &Path, before: &[Wrote]) -> Result<String, SimError> {
    let result = p.result;
    let path = dir.join(NAME);
    let read = |name: &str| {
        let p = dir.join(name);
        fs::read(&p).map_err(|e| SimError::Io(format!("could not read {}: {e}", p.display())))
    };
    let summary = crate::map::summary::summary(p, p.analysis()?);
    let mut wrote = before.to_vec();
    wrote.push(Wrote { format: "report", files: vec![NAME.into()] });
    let wrote = with_manifest(&wrote);
    let manifest = manifest_text(p, &wrote);
    let mut summary_html = String::new();
    let options = pulldown_cmark::Options::ENABLE_TABLES;
    pulldown_cmark::html::push_html(
        &mut summary_html,
        pulldown_cmark::Parser::new_ext(&summary, options),
    );
    let files: Vec<String> = before.iter().flat_map(|w| w.files.iter().cloned()).collect();
    let figures = if before.iter().any(|w| w.format == "figures") {
        figures_html(&read, &files)?
    } else if cfg!(feature = "figures") {
        "<p>No figures: the <code>figures</code> format was not chosen (<code>--formats</code>).</p>"
            .to_string()
    } else {
        "<p>No figures: this ridemap was built without its <code>figures</code> feature.</p>"
            .to_string()
    };
    let listed: String = wrote
        .iter()
        .map(|w| {
            let names: Vec<String> =
                w.files.iter().map(|f| format!("<code>{}</code>", escape(f))).collect();
            format!("<li>{}: {}</li>", escape(w.format), names.join(", "))
        })
        .collect();
    // `</` cannot end the script early: JSON has no other way to contain it.
    let data = heatmap_data(result).to_string().replace("</", "<\\/");
    let title = format!(
        "ridemap map: {} on the {} road",
        result.maps.iter().map(|m| m.control.name()).collect::<Vec<_>>().join(", "),
        result.spec.road.name()
    );
    let html = format!(
        r##"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>{STYLE}</style></head>
<body>
<h1>{title}</h1>
<nav><a href="#summary">Summary</a> · <a href="#heatmaps">Heat maps</a> · <a href="#figures">Figures</a> · <a href="#files">Files</a> · <a href="#manifest">Manifest</a></nav>
<section id="summary">{summary_html}</section>
<section id="heatmaps"><h2>Heat maps</h2>
<p>Cells coloured by value (viridis; a log scale where positive values span more than 30×). The readout gives the cell under the pointer.</p>
<div id="maps"></div></section>
<section id="figures"><h2>Figures</h2>{figures}</section>
<section id="files"><h2>Files</h2><p>What this output holds, by format (with <code>files.json</code>, their sizes and checksums):</p><ul>{listed}</ul></section>
<section id="manifest"><h2>Manifest</h2><pre>{manifest}</pre></section>
<script id="data" type="application/json">{data}</script>
<script>{SCRIPT}</script>
</body></html>
"##,
        title = escape(&title),
        manifest = escape(&manifest),
    );
    fs::write(&path, html).map_err(|e| io_err(&path, e))?;
    Ok(NAME.into())
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em auto;max-width:1400px;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:90%}\
td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}\
th{background:#eee}\
figure{display:inline-block;margin:0.5em;width:440px}\
figure img{width:100%}\
figcaption{font-size:80%;text-align:center}\
.map{display:inline-block;margin:0.5em;vertical-align:top}\
.map canvas{border:1px solid #888;cursor:crosshair}\
.readout{font-family:monospace;font-size:85%;min-height:2.6em;width:360px}\
pre{background:#f6f6f6;padding:1em;overflow:auto;font-size:80%}";

/// Draws each heat map on a canvas (k_s along x, c_s up, both on log axes as the grid is)
/// and reads out the cell under the pointer.
const SCRIPT: &str = r#"
(function () {
  const d = JSON.parse(document.getElementById('data').textContent);
  const nk = d.ks.length, nc = d.cs.length, W = 360, H = 300;
  const anchors = [[68,1,84],[59,82,139],[33,145,140],[94,201,98],[253,231,37]];
  function viridis(t) {
    t = Math.min(1, Math.max(0, t)) * (anchors.length - 1);
    const i = Math.min(anchors.length - 2, Math.floor(t)), f = t - i;
    const a = anchors[i], b = anchors[i + 1];
    return 'rgb(' + [0,1,2].map(k => Math.round(a[k] + f * (b[k] - a[k]))).join(',') + ')';
  }
  function fmt(v) { return Number.isFinite(v) ? v.toPrecision(4) : String(v); }
  const host = document.getElementById('maps');
  let drawn = 0;
  for (const m of d.maps) {
    const box = document.createElement('div'); box.className = 'map';
    const h = document.createElement('h3'); h.textContent = m.title + ' (' + m.unit + ')';
    const c = document.createElement('canvas'); c.width = W; c.height = H;
    const out = document.createElement('div'); out.className = 'readout';
    out.textContent = 'pointer over a cell for its value';
    box.append(h, c, out); host.append(box);
    const v = m.values.filter(Number.isFinite);
    const lo = Math.min(...v), hi = Math.max(...v);
    const log = lo > 0 && hi / lo > 30;
    const t = x => log ? Math.log(x / lo) / Math.log(hi / lo) : (hi > lo ? (x - lo) / (hi - lo) : 0.5);
    const g = c.getContext('2d'), cw = W / nk, ch = H / nc;
    for (let i = 0; i < nk; i++) for (let j = 0; j < nc; j++) {
      const x = m.values[i * nc + j];
      g.fillStyle = Number.isFinite(x) ? viridis(t(x)) : '#fff';
      g.fillRect(i * cw, H - (j + 1) * ch, Math.ceil(cw), Math.ceil(ch));
    }
    c.addEventListener('mousemove', e => {
      const r = c.getBoundingClientRect();
      const i = Math.min(nk - 1, Math.floor((e.clientX - r.left) / r.width * nk));
      const j = Math.min(nc - 1, Math.floor((r.bottom - e.clientY) / r.height * nc));
      const k = i * nc + j, se = m.se ? ' ± ' + fmt(m.se[k]) : ' (exact)';
      out.textContent = 'k_s = ' + fmt(d.ks[i]) + ' N/m, c_s = ' + fmt(d.cs[j]) + ' N·s/m: ' +
        m.name + ' = ' + fmt(m.values[k]) + se + ' ' + m.unit;
    });
    drawn++;
  }
  document.body.dataset.heatmaps = String(drawn);
})();
"#;
