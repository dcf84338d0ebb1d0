//! Writing files so that a failure part-way never leaves a half-written one (the bytes go to
//! a temporary file beside the target, which is then renamed over it), and the folder where
//! what is kept between runs lives.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: on any error the old file, if there was one, is whole
/// and the temporary file is gone.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut file = Partial::create(path)?;
    file.write_all(bytes)?;
    file.commit()
}

/// A file written as it goes (a CSV row by row, a PNG as it is encoded), whole or not at all:
/// its bytes go to a temporary file beside `path`, renamed over it by [`Partial::commit`].
/// Dropped uncommitted (an error, an interrupted solve), the temporary file is removed and an
/// old file at `path` is left whole.
pub struct Partial {
    path: PathBuf,
    temporary: PathBuf,
    out: Option<std::io::BufWriter<std::fs::File>>,
}

impl Partial {
    pub fn create(path: &Path) -> std::io::Result<Partial> {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let temporary = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
        let out = std::io::BufWriter::new(std::fs::File::create(&temporary)?);
        Ok(Partial { path: path.to_path_buf(), temporary, out: Some(out) })
    }

    /// Puts the file in place, whole; on any error the temporary file is gone.
    pub fn commit(mut self) -> std::io::Result<()> {
        let out = self.out.take().expect("committed once");
        let done = out
            .into_inner()
            .map_err(std::io::IntoInnerError::into_error)
            .map(drop)
            .and_then(|()| std::fs::rename(&self.temporary, &self.path));
        if done.is_err() {
            let _ = std::fs::remove_file(&self.temporary);
        }
        done
    }
}

impl Write for Partial {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        self.out.as_mut().expect("not committed").write(bytes)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.out.as_mut().expect("not committed").flush()
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.temporary);
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Until committed, a file written as it goes is not in place: dropped half-written, the
    /// old file is whole and nothing else is left; committed, it is the new file.
    #[test]
    fn a_partial_file_is_in_place_whole_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rows.csv");
        std::fs::write(&path, "old\n").unwrap();
        let mut half = Partial::create(&path).unwrap();
        half.write_all(b"new, half").unwrap();
        drop(half);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old\n");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temporary file left");
        let mut whole = Partial::create(&path).unwrap();
        whole.write_all(b"new\n").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old\n", "not in place before the commit");
        whole.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new\n");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
