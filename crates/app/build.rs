//! Records the git commit the binary is built from, for the provenance in manifest.json.

use std::process::Command;

fn main() {
    let git = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = match git(&["rev-parse", "HEAD"]) {
        Some(c) if !c.is_empty() => {
            // `--no-optional-locks`: a plain `git status` refreshes and rewrites
            // .git/index (on a fresh clone, at its first run), which this script watches,
            // so the next cargo command would run it and rebuild the app and the CLI again.
            let dirty =
                git(&["--no-optional-locks", "status", "--porcelain", "--untracked-files=no"])
                    .is_some_and(|s| !s.is_empty());
            if dirty { format!("{c}-dirty") } else { c }
        }
        _ => "unknown".into(),
    };
    println!("cargo:rustc-env=RIDEMAP_GIT_COMMIT={commit}");
    for f in ["../../.git/HEAD", "../../.git/index", "../../.git/refs"] {
        println!("cargo:rerun-if-changed={f}");
    }
}
