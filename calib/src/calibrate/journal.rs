//! The journal: one JSON line per finished test, appended and flushed before the next result is used. A run
//! started again with the same arguments reads it back; every test the search asks for is looked up by its
//! key first, so the optimizer retraces its path from recorded values and goes on where the killed run
//! stopped. A half-written last line (the kill came mid-write) is dropped with a note.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::evaluate::TestValues;
use super::targets::TestKind;
use crate::Failure;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Hash of everything that decides the result (tier, test, test settings, the whole micro set).
    pub key: String,
    pub purpose: String,
    pub tier: String,
    pub test: TestKind,
    pub seed: u64,
    /// The free parameters, SI.
    pub params: BTreeMap<String, f64>,
    pub result: TestValues,
}

pub struct Journal {
    path: PathBuf,
    file: File,
    records: Vec<Record>,
    index: HashMap<String, usize>,
    /// Keys this run has used, each counted once in the time spent.
    used: HashSet<String>,
    spent_s: f64,
    replayed: usize,
    /// Lines read back when the run started.
    recorded: usize,
}

impl Journal {
    /// Opens the journal in `dir`, reading back what an earlier run with the same output folder recorded.
    /// `notes` receives what the user should know (lines dropped).
    pub fn open(dir: &Path, notes: &mut dyn FnMut(String)) -> Result<Journal, Failure> {
        let path = dir.join("journal.jsonl");
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => {
                return Err(Failure::Input(format!(
                    "out: cannot read {}: {e}",
                    path.display()
                )))
            }
        };
        let lines: Vec<&str> = text.lines().collect();
        let mut records = vec![];
        for (k, line) in lines.iter().enumerate() {
            match serde_json::from_str::<Record>(line) {
                Ok(r) => records.push(r),
                Err(_) if k + 1 == lines.len() => notes(format!(
                    "journal: dropped a half-written last line ({} bytes) of {}",
                    line.len(),
                    path.display()
                )),
                Err(e) => {
                    return Err(Failure::Input(format!(
                        "out: {} line {} is not a journal record ({e}); move the file away to start afresh",
                        path.display(),
                        k + 1
                    )))
                }
            }
        }
        // Rewritten whole, so that a dropped partial line does not run into the next record.
        let mut clean = String::new();
        for r in &records {
            clean.push_str(&line_of(r)?);
        }
        std::fs::write(&path, clean)
            .map_err(|e| Failure::Input(format!("out: cannot write {}: {e}", path.display())))?;
        let file = OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|e| Failure::Input(format!("out: cannot open {}: {e}", path.display())))?;
        let index = records
            .iter()
            .enumerate()
            .map(|(k, r)| (r.key.clone(), k))
            .collect();
        Ok(Journal {
            path,
            file,
            recorded: records.len(),
            records,
            index,
            used: HashSet::new(),
            spent_s: 0.0,
            replayed: 0,
        })
    }

    /// A recorded test, counted as used (its recorded time joins the time spent, once).
    pub fn get(&mut self, key: &str) -> Option<&TestValues> {
        let &k = self.index.get(key)?;
        if self.used.insert(key.to_string()) {
            self.spent_s += self.records[k].result.wall_s;
            if k < self.recorded {
                self.replayed += 1;
            }
        }
        Some(&self.records[k].result)
    }

    pub fn append(&mut self, record: Record) -> Result<(), Failure> {
        let line = line_of(&record)?;
        self.file
            .write_all(line.as_bytes())
            .and_then(|()| self.file.flush())
            .and_then(|()| self.file.sync_data())
            .map_err(|e| Failure::Run(format!("cannot append to {}: {e}", self.path.display())))?;
        self.index.insert(record.key.clone(), self.records.len());
        self.records.push(record);
        Ok(())
    }

    pub fn spent_s(&self) -> f64 {
        self.spent_s
    }

    /// Tests taken from an earlier run.
    pub fn replayed(&self) -> usize {
        self.replayed
    }

    pub fn len(&self) -> usize {
        self.records.len()
    }

    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    pub fn records(&self) -> &[Record] {
        &self.records
    }
}

fn line_of(r: &Record) -> Result<String, Failure> {
    serde_json::to_string(r)
        .map(|s| s + "\n")
        .map_err(|e| Failure::Run(format!("journal: cannot write a record: {e}")))
}
