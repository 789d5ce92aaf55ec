//! The memory guard of every command that holds its results in memory: a run estimated
//! (by the engine's `memory_bytes`) to need more than `--max-memory`, or than the system
//! has available, is refused before it starts. The command line and the Python package
//! share it, and so its message.

use ridemap_engine::{SimError, invalid};

/// How much memory a command may use.
#[derive(Debug, Clone, Copy)]
pub struct Memory {
    /// Bytes, and whether the user set them.
    pub limit: Option<(f64, bool)>,
}

impl Memory {
    /// `--max-memory`, else the system's available memory (Linux's `MemAvailable`), else
    /// no limit.
    pub fn from_flag(flag: Option<&str>) -> Result<Self, SimError> {
        if let Some(text) = flag {
            let t = text.trim().trim_end_matches(['B', 'b']);
            let (num, scale) = match t.char_indices().last() {
                Some((i, c)) if c.is_ascii_alphabetic() => {
                    let scale = match c.to_ascii_uppercase() {
                        'K' => 1024f64,
                        'M' => 1024f64.powi(2),
                        'G' => 1024f64.powi(3),
                        'T' => 1024f64.powi(4),
                        _ => 0.0,
                    };
                    (&t[..i], scale)
                }
                _ => (t, 1.0),
            };
            return match num.trim().parse::<f64>() {
                Ok(v) if v > 0.0 && v.is_finite() && scale > 0.0 => {
                    Ok(Self { limit: Some((v * scale, true)) })
                }
                _ => Err(invalid(
                    "max-memory",
                    text,
                    "a size such as 4G, 512M or 100000000 (bytes), > 0",
                )),
            };
        }
        let available = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
            m.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
                .map(|kb| kb * 1024.0)
        });
        Ok(Self { limit: available.map(|b| (b, false)) })
    }

    /// Refuses a run estimated to need more than the limit.
    pub fn check(self, need: f64) -> Result<(), SimError> {
        match self.limit {
            Some((limit, set)) if need > limit => Err(invalid(
                "memory",
                format!("{:.3} GB", need / 1e9),
                format!(
                    "the run is estimated to need that, and at most {:.3} GB may be used ({}); \
                     fewer runs or cells, or shorter runs, need less",
                    limit / 1e9,
                    if set {
                        "--max-memory"
                    } else {
                        "what the system has available; --max-memory sets another limit"
                    }
                ),
            )),
            _ => Ok(()),
        }
    }
}
