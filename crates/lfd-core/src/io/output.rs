//! Writing an output file without harming what is there.
//!
//! A regular file (or a new path) is written to a temporary file beside it and renamed over
//! it, so an interrupted write never leaves a partial file that looks complete. A special file
//! (a device such as `/dev/null`, a FIFO, a socket) is written directly: renaming over it would
//! replace the device with a regular file. A directory is refused. A symbolic link is followed,
//! so the file it points at is replaced and the link stays.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{LfdError, Result};

/// An output being written: write to [`StagedOutput::path`], then [`StagedOutput::commit`].
/// Dropped uncommitted, it removes its temporary file.
#[derive(Debug)]
pub struct StagedOutput {
    target: PathBuf,
    temporary: Option<PathBuf>,
}

impl StagedOutput {
    /// Decides how `path` is written; refuses a directory. Creates nothing.
    ///
    /// The temporary name keeps the target's extension, so writers that choose a format by
    /// extension (image encoders) still see `.png`.
    pub fn new(path: &Path) -> Result<Self> {
        let target = resolve_links(path)?;
        match std::fs::metadata(&target) {
            Ok(meta) if meta.is_dir() => Err(LfdError::file(
                path,
                "is a directory; name a file to write the output to",
            )),
            Ok(meta) if !meta.is_file() => Ok(Self {
                target,
                temporary: None,
            }),
            _ => {
                let dir = match target.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
                    _ => PathBuf::from("."),
                };
                let name = target
                    .file_stem()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "out".into());
                let ext = target
                    .extension()
                    .map(|e| format!(".{}", e.to_string_lossy()))
                    .unwrap_or_default();
                let temporary = dir.join(format!(".{name}.tmp-{}{ext}", std::process::id()));
                Ok(Self {
                    target,
                    temporary: Some(temporary),
                })
            }
        }
    }

    /// Where to write now: the temporary file, or the special file itself.
    pub fn path(&self) -> &Path {
        self.temporary.as_deref().unwrap_or(&self.target)
    }

    /// Whether the target is a special file written directly.
    pub fn is_direct(&self) -> bool {
        self.temporary.is_none()
    }

    /// Moves the finished temporary file onto the target.
    pub fn commit(mut self) -> Result<()> {
        if let Some(temporary) = self.temporary.take()
            && let Err(source) = std::fs::rename(&temporary, &self.target)
        {
            let _ = std::fs::remove_file(&temporary);
            return Err(LfdError::Io {
                path: self.target.clone(),
                source,
            });
        }
        Ok(())
    }
}

impl Drop for StagedOutput {
    fn drop(&mut self) {
        if let Some(temporary) = self.temporary.take() {
            let _ = std::fs::remove_file(temporary);
        }
    }
}

/// Writes `bytes` to `path`: through a temporary file and a rename for a regular file or a new
/// path, directly for a special file; a directory is refused.
pub fn write_output(path: &Path, bytes: &[u8]) -> Result<()> {
    let staged = StagedOutput::new(path)?;
    let io_err = |source| LfdError::Io {
        path: path.to_path_buf(),
        source,
    };
    if staged.is_direct() {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .open(staged.path())
            .map_err(io_err)?;
        f.write_all(bytes).map_err(io_err)?;
        return f.flush().map_err(io_err);
    }
    let mut f = std::fs::File::create(staged.path()).map_err(io_err)?;
    f.write_all(bytes).map_err(io_err)?;
    f.sync_all().map_err(io_err)?;
    staged.commit()
}

/// Checks before long work that `path` can be written: not a directory, its folder exists (or
/// can be created) and takes a new file. Leaves no file behind (the folder may be created).
pub fn check_output(path: &Path) -> Result<()> {
    let staged = StagedOutput::new(path)?;
    let Some(temporary) = staged.temporary.as_deref() else {
        return Ok(());
    };
    if let Some(dir) = temporary.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| LfdError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::File::create(temporary).map_err(|source| LfdError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(())
}

/// Checks before long work that `dir` is (or can be made) a folder that takes new files.
pub fn check_output_dir(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(LfdError::file(
            dir,
            "is not a directory; name a folder for the outputs",
        ));
    }
    std::fs::create_dir_all(dir).map_err(|source| LfdError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    check_output(&dir.join(".autolfd-write-check"))
}

/// Follows symbolic links to the file they name, so a link is not replaced by its target.
fn resolve_links(path: &Path) -> Result<PathBuf> {
    let mut current = path.to_path_buf();
    // a bound on the chain: a loop of links is an error, not a hang
    for _ in 0..40 {
        match std::fs::symlink_metadata(&current) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let link = std::fs::read_link(&current).map_err(|source| LfdError::Io {
                    path: current.clone(),
                    source,
                })?;
                current = match current.parent() {
                    Some(dir) if link.is_relative() => dir.join(link),
                    _ => link,
                };
            }
            _ => return Ok(current),
        }
    }
    Err(LfdError::file(path, "too many levels of symbolic links"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("autolfd-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_regular_file_is_replaced_and_no_temporary_stays() {
        let dir = scratch("regular");
        let path = dir.join("out.json");
        std::fs::write(&path, b"old").unwrap();
        write_output(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    }

    #[test]
    fn a_directory_is_refused_and_left_clean() {
        let dir = scratch("directory");
        let target = dir.join("figure.png");
        std::fs::create_dir(&target).unwrap();
        let err = write_output(&target, b"x").unwrap_err().to_string();
        assert!(err.contains("is a directory"), "{err}");
        assert!(check_output(&target).is_err());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    }

    #[test]
    fn a_device_is_written_directly_and_stays_a_device() {
        let null = Path::new("/dev/null");
        if !null.exists() {
            return;
        }
        write_output(null, b"discarded").unwrap();
        check_output(null).unwrap();
        let meta = std::fs::metadata(null).unwrap();
        assert!(!meta.is_file(), "/dev/null became a regular file");
    }

    #[cfg(unix)]
    #[test]
    fn a_symbolic_link_stays_a_link() {
        let dir = scratch("link");
        let real = dir.join("real.csv");
        std::fs::write(&real, b"old").unwrap();
        let link = dir.join("link.csv");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write_output(&link, b"new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
    }

    #[test]
    fn a_missing_folder_is_reported_before_work() {
        let dir = scratch("unwritable");
        let blocker = dir.join("file");
        std::fs::write(&blocker, b"").unwrap();
        // a folder below a regular file can never be created
        let err = check_output(&blocker.join("out.json"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("file"), "{err}");
        assert!(check_output_dir(&blocker).is_err());
        let fine = dir.join("new/sub/out.json");
        check_output(&fine).unwrap();
        assert!(!fine.exists());
    }
}
