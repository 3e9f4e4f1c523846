//! A suite run that survives interruption: its jobs (or one shard of them) executed in
//! parallel, each finished record appended to a [`Journal`] as it comes, a resumed run skipping
//! the jobs its journal holds, and the records returned in job order as an uninterrupted run
//! gives them.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::execute::{Encoders, Scenarios, execute_all};
use super::job::{Job, Record};
use super::journal::{Journal, fingerprint};
use crate::error::{HarnessError, Result};

/// Keeps part `I` of `N` of `jobs` (`shard` is `I/N`, 0-based): every job whose index is `I`
/// modulo `N`.
pub fn shard(jobs: Vec<Job>, shard: &str) -> Result<Vec<Job>> {
    let parsed = shard
        .split_once('/')
        .and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
    let (i, n): (usize, usize) = match parsed {
        Some((i, n)) if n > 0 && i < n => (i, n),
        _ => {
            return Err(HarnessError::Invalid(format!(
                "--shard must be I/N with 0 <= I < N, e.g. 0/4; got `{shard}`"
            )));
        }
    };
    Ok(jobs
        .into_iter()
        .enumerate()
        .filter(|(k, _)| k % n == i)
        .map(|(_, j)| j)
        .collect())
}

/// Where a run's journal is.
pub enum JournalAt<'a> {
    /// A new journal at this path (its folder is made).
    New(PathBuf),
    /// The journal of an interrupted run to continue.
    Resume(&'a Path),
}

/// What [`run_journaled`] tells as it goes.
pub enum JournalEvent<'a> {
    /// The journal is open: its path, the jobs finished before and all jobs.
    Opened(&'a Path, usize, usize),
    /// One more job finished.
    Finished,
}

/// Executes `jobs` (described by `run`, which with the jobs fingerprints the journal) on
/// `threads` workers, journalled at `at`; `tell` hears the journal opened and each job
/// finished. The records come back in job order.
pub fn run_journaled(
    scenarios: &Scenarios,
    jobs: &[Job],
    encoders: &Encoders,
    threads: Option<usize>,
    run: &str,
    at: JournalAt,
    tell: &(dyn Fn(JournalEvent) + Sync),
) -> Result<Vec<Record>> {
    let keys: Vec<String> = jobs.iter().map(|job| format!("{job:?}")).collect();
    let fingerprint = fingerprint(std::iter::once(run).chain(keys.iter().map(String::as_str)));
    let (journal, mut finished) = match at {
        JournalAt::Resume(path) => Journal::resume::<Record>(path, &fingerprint)
            .map_err(|e| HarnessError::Invalid(format!("--resume {}: {e}", path.display())))?,
        JournalAt::New(path) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|source| HarnessError::Io {
                    path: dir.to_path_buf(),
                    source,
                })?;
            }
            let journal = Journal::create(&path, run, &fingerprint, jobs.len()).map_err(|e| {
                HarnessError::Invalid(format!("starting the journal {}: {e}", path.display()))
            })?;
            (journal, HashMap::new())
        }
    };
    let pending: Vec<usize> = (0..jobs.len())
        .filter(|&k| !finished.contains_key(&keys[k]))
        .collect();
    tell(JournalEvent::Opened(
        journal.path(),
        jobs.len() - pending.len(),
        jobs.len(),
    ));
    let pending_jobs: Vec<Job> = pending.iter().map(|&k| jobs[k].clone()).collect();
    let results = execute_all::<HarnessError>(
        scenarios,
        &pending_jobs,
        encoders,
        threads,
        &|k, executed| {
            tell(JournalEvent::Finished);
            journal.append(&keys[pending[k]], &executed.record)
        },
    )?;
    for (k, executed) in pending.into_iter().zip(results) {
        finished.insert(keys[k].clone(), executed.record);
    }
    // in job order, as an uninterrupted run reports them
    keys.iter()
        .map(|key| {
            finished.remove(key).ok_or_else(|| {
                HarnessError::Invalid("a job of the run has no record (it was listed twice)".into())
            })
        })
        .collect()
}

/// The records of a shard's JSON output (`regress --json`), for merging.
pub fn read_records(path: &Path) -> Result<Vec<Record>> {
    let file_error = |message: String| HarnessError::File {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|source| HarnessError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| file_error(format!("not JSON: {e}")))?;
    let records: Vec<Record> = serde_json::from_value(
        value
            .get("records")
            .cloned()
            .ok_or_else(|| file_error("no `records` field".into()))?,
    )
    .map_err(|e| file_error(format!("field `records`: {e}")))?;
    if records.is_empty() {
        return Err(file_error(
            "`records` is empty; merge the JSON that `regress --json` wrote".into(),
        ));
    }
    Ok(records)
}
