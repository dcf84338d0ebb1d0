//! Writing files so that a failure part-way never leaves a half-written one: the bytes go to
//! a temporary file beside the target, which is then renamed over it.

use std::path::Path;

/// Writes `bytes` to `path` atomically: on any error the old file, if there was one, is whole
/// and the temporary file is gone.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let temporary = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let written = std::fs::write(&temporary, bytes).and_then(|()| std::fs::rename(&temporary, path));
    if written.is_err() && temporary.is_file() {
        let _ = std::fs::remove_file(&temporary);
    }
    written
}
