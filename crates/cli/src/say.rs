//! Messages to the user on stderr: progress lines, warnings and errors. A stderr that
//! cannot be written (closed, `2>/dev/full`) is not a reason to fail: [`say!`] drops the
//! line where `eprintln!` would panic (exit code 101), so that the exit code stays the
//! command's own. The numbers of a message are written readably by the app
//! (`ridemap_app::say::readable`).

use std::io::Write as _;

/// Writes one line to stderr, ignoring a failure to write it.
pub fn line(args: std::fmt::Arguments<'_>) {
    let _ = writeln!(std::io::stderr().lock(), "{args}");
}

/// `eprintln!` that never panics: the line is dropped when stderr cannot take it.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::say::line(::std::format_args!($($arg)*))
    };
}
