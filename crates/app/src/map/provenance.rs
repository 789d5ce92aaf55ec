//! Where a map's numbers came from: the command line, the configuration's fingerprint, the
//! code's commit, when, on what CPU with which instruction set, on how many threads.

use ridemap_engine::MapSpec;
use serde_json::{Value, json};

/// A map run's provenance, for manifest.json.
#[derive(Debug, Clone)]
pub struct Provenance {
    command_line: Vec<String>,
    started_utc: String,
    threads: usize,
    fingerprint: Option<u64>,
}

impl Provenance {
    /// This process's run of `spec`, starting now.
    pub fn now(spec: &MapSpec) -> Self {
        let threads = match spec.parallelism {
            ridemap_engine::Parallelism::Threads(n) => n,
            ridemap_engine::Parallelism::Global => rayon_threads(),
        };
        Self {
            command_line: std::env::args().collect(),
            started_utc: utc_now(),
            threads,
            fingerprint: None,
        }
    }

    /// With the plan's configuration fingerprint.
    pub fn with_fingerprint(mut self, fingerprint: u64) -> Self {
        self.fingerprint = Some(fingerprint);
        self
    }

    /// As JSON.
    pub fn json(&self) -> Value {
        json!({
            "command_line": self.command_line,
            "configuration_fingerprint": self.fingerprint.map(|f| format!("{f:016x}")),
            "git_commit": env!("RIDEMAP_GIT_COMMIT"),
            "started_utc": self.started_utc,
            "cpu": cpu_model(),
            "instruction_set": ridemap_engine::integrators::detected_isa(),
            "threads": self.threads,
        })
    }
}

fn rayon_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get()).min(
        std::env::var("RAYON_NUM_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(usize::MAX),
    )
}

/// The CPU's model name (Linux's /proc/cpuinfo), or the architecture.
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

/// Now, as ISO 8601 UTC (`2026-12-15T03:04:05Z`).
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let (year, month, day) = civil(days);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem / 60 % 60, rem % 60)
}

/// The civil date `(year, month, day)` of a day counted from 1970-01-01 (H. Hinnant's
/// algorithm).
fn civil(days: i64) -> (i64, i64, i64) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    (yoe + era * 400 + i64::from(month <= 2), month, day)
}

#[cfg(test)]
mod tests {
    /// The civil-date conversion on known days.
    #[test]
    fn utc_dates() {
        assert_eq!(super::civil(0), (1970, 1, 1));
        assert_eq!(super::civil(11_016), (2000, 2, 29));
        assert_eq!(super::civil(20_802), (2026, 12, 15));
        assert!(super::utc_now().ends_with('Z'));
    }
}
