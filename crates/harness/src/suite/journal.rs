//! A suite run's journal: one JSON line per finished job, appended as it finishes, so that a
//! long run interrupted by Ctrl-C, a kill or a crash resumes where it stopped.
//!
//! The first line is a header with the fingerprint of the whole job list; a journal resumes
//! only the run that wrote it. A line torn by the interruption (the last one) is dropped and its
//! job runs again; any other unreadable line is an error naming the line.

use std::collections::HashMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::{Deserialize, Serialize, de::DeserializeOwned};

use crate::error::{HarnessError, Result};

/// Format version of the header line.
const FORMAT: u32 = 1;

#[derive(Serialize, Deserialize)]
struct Header {
    journal: u32,
    /// What the run is, for the person reading the file.
    run: String,
    fingerprint: String,
    jobs: usize,
}

#[derive(Serialize, Deserialize)]
struct Entry<K, R> {
    job: K,
    record: R,
}

/// An open journal, appended to from any worker thread.
pub struct Journal {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

/// The fingerprint of a job list: FNV-1a over the keys, in order.
pub fn fingerprint<'a>(keys: impl IntoIterator<Item = &'a str>) -> String {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for key in keys {
        for byte in key.bytes().chain([b'\n']) {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{hash:016x}")
}

/// The error of journal `path`: `message`.
fn invalid(path: &Path, message: impl Into<String>) -> HarnessError {
    HarnessError::File {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The error of reading or writing journal `path`.
fn io(path: &Path) -> impl FnOnce(std::io::Error) -> HarnessError + '_ {
    |source| HarnessError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A line of JSON for journal `path`.
fn json_line<T: Serialize>(path: &Path, value: &T) -> Result<String> {
    serde_json::to_string(value)
        .map(|line| line + "\n")
        .map_err(|e| invalid(path, format!("cannot write a journal line: {e}")))
}

impl Journal {
    /// Starts a new journal at `path` (replacing one there) for `jobs` jobs of `run`.
    pub fn create(path: &Path, run: &str, fingerprint: &str, jobs: usize) -> Result<Self> {
        let header = Header {
            journal: FORMAT,
            run: run.into(),
            fingerprint: fingerprint.into(),
            jobs,
        };
        let line = json_line(path, &header)?;
        lfd_core::io::write_output(path, line.as_bytes())?;
        Self::append_to(path)
    }

    /// Reopens the journal at `path` written by the same job list: returns it with the records
    /// it holds, keyed by job. Drops a torn last line (rewriting the file without it).
    pub fn resume<R: DeserializeOwned + Serialize>(
        path: &Path,
        fingerprint: &str,
    ) -> Result<(Self, HashMap<String, R>)> {
        let text = std::fs::read_to_string(path).map_err(io(path))?;
        let mut lines = text.split_inclusive('\n');
        let header: Header = lines
            .next()
            .and_then(|l| serde_json::from_str(l).ok())
            .ok_or_else(|| {
                invalid(
                    path,
                    "line 1 is not a journal header; resume from the file a suite run wrote \
                     its journal to",
                )
            })?;
        if header.journal != FORMAT {
            return Err(invalid(
                path,
                format!("journal format {} is not {FORMAT}", header.journal),
            ));
        }
        if header.fingerprint != fingerprint {
            return Err(invalid(
                path,
                format!(
                    "the journal is of another run ({}); resume with the same job list (set, \
                     suite, frames, shard, weights and random Theta count), or start afresh",
                    header.run
                ),
            ));
        }
        let mut records = HashMap::new();
        let mut kept = text.len();
        let mut offset = text.find('\n').map_or(text.len(), |i| i + 1);
        let rest: Vec<&str> = lines.collect();
        for (k, line) in rest.iter().enumerate() {
            let last = k + 1 == rest.len();
            match serde_json::from_str::<Entry<String, R>>(line) {
                Ok(entry) if line.ends_with('\n') => {
                    records.insert(entry.job, entry.record);
                }
                // the interruption tore the last line: its job runs again
                _ if last => {
                    kept = offset;
                    break;
                }
                Err(e) => return Err(invalid(path, format!("line {}: {e}", k + 2))),
                Ok(_) => unreachable!("only the last line can lack its newline"),
            }
            offset += line.len();
        }
        if kept < text.len() {
            lfd_core::io::write_output(path, &text.as_bytes()[..kept])?;
        }
        Ok((Self::append_to(path)?, records))
    }

    fn append_to(path: &Path) -> Result<Self> {
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(io(path))?;
        Ok(Self {
            path: path.to_path_buf(),
            file: Mutex::new(file),
        })
    }

    /// Appends the finished `record` of job `key`, flushed before returning.
    pub fn append<R: Serialize>(&self, key: &str, record: &R) -> Result<()> {
        let line = json_line(&self.path, &Entry { job: key, record })?;
        let mut file = self
            .file
            .lock()
            .map_err(|_| invalid(&self.path, "the journal's writer panicked"))?;
        // one write per line: a kill tears at most the line being written
        file.write_all(line.as_bytes())
            .and_then(|()| file.flush())
            .map_err(io(&self.path))
    }

    /// Where the journal is.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_torn_last_line_is_dropped_and_a_foreign_journal_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.jsonl");
        let journal = Journal::create(&path, "test", "abc", 3).unwrap();
        journal.append("job 1", &1.5_f64).unwrap();
        journal.append("job 2", &2.5_f64).unwrap();
        drop(journal);
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str("{\"job\":\"job 3\",\"rec");
        std::fs::write(&path, &text).unwrap();

        let (journal, records) = Journal::resume::<f64>(&path, "abc").unwrap();
        assert_eq!(records.len(), 2);
        assert_eq!(records["job 2"], 2.5);
        journal.append("job 3", &3.5_f64).unwrap();
        let (_, records) = Journal::resume::<f64>(&path, "abc").unwrap();
        assert_eq!(records["job 3"], 3.5);

        let err = Journal::resume::<f64>(&path, "other")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("another run"), "{err}");
    }

    #[test]
    fn a_bad_line_inside_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.jsonl");
        let journal = Journal::create(&path, "test", "abc", 3).unwrap();
        journal.append("job 1", &1.0_f64).unwrap();
        drop(journal);
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(
            &path,
            text + "garbage\n{\"job\":\"job 2\",\"record\":2.0}\n",
        )
        .unwrap();
        let err = Journal::resume::<f64>(&path, "abc")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("line 3"), "{err}");
    }
}
