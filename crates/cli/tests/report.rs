//! `report.html`: self-contained, and rendered by headless Chromium (Debian's `chromium`,
//! which `.ci/run` installs; set `RIDEMAP_CHROMIUM` to use another binary). Where no browser
//! is found the rendering half is skipped with a message, unless `RIDEMAP_REQUIRE_BROWSER`
//! is set (as in CI), when that is a failure.

use std::path::{Path, PathBuf};
use std::process::Command;

fn ridemap(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridemap")).args(args).output().expect("run ridemap")
}

fn browser() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("RIDEMAP_CHROMIUM") {
        return Some(p.into());
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
        .find(|p| p.is_file())
}

fn headless(browser: &Path, args: &[&str], page: &Path) -> std::process::Output {
    let url = format!("file://{}", page.display());
    Command::new(browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"])
        .args(args)
        .arg(url)
        .output()
        .expect("run the browser")
}

/// A small map's report holds summary.md's tables, every PNG figure inline and the
/// manifest, and refers to nothing outside itself; headless Chromium runs its script (one
/// heat map per law and drawn objective, and the passive car's exact ones: 3 × 4 + 4) and
/// its screenshot shows the page: dark text and the heat maps' colours.
#[test]
fn the_report_is_self_contained_and_renders() {
    let dir = std::env::temp_dir().join(format!("ridemap-report-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().unwrap();
    let r = ridemap(&["map", "--points", "3", "--runs", "2", "--duration", "12", "--out", out]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let page = dir.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    for outside in ["src=\"http", "href=\"http", "src=\"//", "@import", "url(http"] {
        assert!(!html.contains(outside), "the report refers outside itself: {outside}");
    }
    let pngs = std::fs::read_dir(dir.join("figures"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "png"))
        .count();
    assert!(pngs > 20);
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), pngs);
    assert!(html.contains("<table>") && html.contains("Position (k_s N/m, c_s N·s/m)"));
    assert!(html.contains("&quot;seed&quot;: 1"), "the manifest");

    let Some(browser) = browser() else {
        assert!(
            std::env::var_os("RIDEMAP_REQUIRE_BROWSER").is_none(),
            "RIDEMAP_REQUIRE_BROWSER is set and no chromium was found"
        );
        eprintln!("skipped the rendering: no chromium on PATH (RIDEMAP_CHROMIUM names one)");
        return;
    };
    let dom = headless(&browser, &["--dump-dom"], &page);
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(dom.contains("<body data-heatmaps=\"16\">"), "the script did not draw 16 heat maps");
    let shot = dir.join("screenshot.png");
    let arg = format!("--screenshot={}", shot.display());
    let r = headless(&browser, &[&arg, "--window-size=1400,1800"], &page);
    assert!(shot.exists(), "no screenshot: {}", String::from_utf8_lossy(&r.stderr));
    let decoder = png::Decoder::new(std::fs::File::open(&shot).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (1400, 1800));
    let channels = info.color_type.samples();
    let (mut dark, mut coloured, mut total) = (0usize, 0usize, 0usize);
    for p in buf[..info.buffer_size()].chunks(channels) {
        let (r, g, b) = (i32::from(p[0]), i32::from(p[1]), i32::from(p[2]));
        total += 1;
        dark += usize::from(r + g + b < 200);
        coloured += usize::from(r.max(g).max(b) - r.min(g).min(b) > 80);
    }
    let (dark, coloured) = (dark as f64 / total as f64, coloured as f64 / total as f64);
    eprintln!("screenshot: {:.1} % dark (text), {:.1} % coloured", 100.0 * dark, 100.0 * coloured);
    assert!(dark > 0.005, "no text on the page: {dark}");
    assert!(coloured > 0.02, "no heat maps on the page: {coloured}");
    std::fs::remove_dir_all(&dir).unwrap();
}
