//! Writing files so that a failure part-way never leaves a half-written one (the bytes go to
//! a temporary file beside the target, which is then renamed over it), and the folder where
//! what is kept between runs lives.

use std::path::{Path, PathBuf};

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

/// The folder kept references and meshes live in when none is named: `$GROUPRAD_CACHE`, else
/// `$XDG_CACHE_HOME/grouprad`, else `~/.cache/grouprad`, else `.grouprad-cache`.
pub fn default_cache() -> PathBuf {
    let var = |name| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(dir) = var("GROUPRAD_CACHE") {
        return dir;
    }
    if let Some(dir) = var("XDG_CACHE_HOME") {
        return dir.join("grouprad");
    }
    match var("HOME") {
        Some(home) => home.join(".cache").join("grouprad"),
        None => PathBuf::from(".grouprad-cache"),
    }
}
