//! The results file: JSON lines.
//!
//! ```text
//! {"campaign": {...}}                      the header: what was run (one line, first)
//! {"index": 0, "seed": ..., "hits": 3, ...} one line per sequence, in index order
//! ...                                       (a resumed file: the new ones after the old)
//! {"summary": {...}}                       the statistics, written when every sequence
//!                                           of the file's shard is in (last line)
//! ```
//!
//! Each line is written whole and flushed, so a campaign stopped at any point
//! leaves a file that reads back up to its last finished sequence; `--resume`
//! drops a summary line and an unfinished last line and runs the missing indices.
//! A line that does not parse anywhere else is an error naming the file and the
//! line number.

use std::collections::BTreeMap;
use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Read as _, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::stats::Summary;

/// The most sequences a campaign may have (`--sequences`, a results file's
/// header): the indices alone take 8 bytes each, and at a second a sequence ten
/// million are four months of a core.
pub const MAX_SEQUENCES: u64 = 10_000_000;

/// A shard `k` of `m`: the sequences whose index `i` has `i mod m = k`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, `0 ≤ k < m`.
    pub k: u64,
    /// Number of shards.
    pub m: u64,
}

impl Shard {
    /// Parse `K/M` (`0 ≤ K < M`).
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad = || format!("--shard must be K/M with 0 ≤ K < M (e.g. 0/4), got `{s}`");
        let (k, m) = s.split_once('/').ok_or_else(bad)?;
        let k: u64 = k.trim().parse().map_err(|_| bad())?;
        let m: u64 = m.trim().parse().map_err(|_| bad())?;
        if m == 0 || k >= m {
            return Err(bad());
        }
        Ok(Shard { k, m })
    }

    /// Whether sequence `index` belongs to this shard.
    pub fn holds(&self, index: u64) -> bool {
        index % self.m == self.k
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.m)
    }
}

/// What a campaign ran: the first line of a results file. Files of one campaign
/// (its shards, a resumed run) agree on everything but `shard`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// dfc's version.
    pub dfc: String,
    /// The controller: the architecture file's name, or `scripted`.
    pub controller: String,
    /// FNV-1a hash of the architecture's sources (hex), `null` for `scripted`.
    pub source_hash: Option<String>,
    /// FNV-1a hash of the world configuration the sequences start from (hex).
    pub world_hash: String,
    /// Plane inclination, degrees.
    pub inclination_deg: f64,
    /// Half the hitting line's length, m (the figures' range).
    pub line_half_width_m: f64,
    /// Half the hitting region's length (the line minus the safety margins), m.
    pub region_half_width_m: f64,
    /// Sequences in the whole campaign (all shards).
    pub sequences: u64,
    /// Campaign seed `S` (sequence seeds: [`super::seed::sequence_seed`]).
    pub seed: u64,
    /// Simulated-time cap per sequence, s.
    pub max_seconds: f64,
    /// The shard this file holds (`null`: all of them).
    pub shard: Option<Shard>,
    /// The robot every sequence drove the racket through (`--robot`): its name
    /// and a hash of its joints and kinematics; absent for none (and in files
    /// from before the option).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<String>,
}

impl Header {
    /// The indices this header's file is to hold, ascending.
    pub fn indices(&self) -> Vec<u64> {
        (0..self.sequences)
            .filter(|i| self.shard.is_none_or(|s| s.holds(*i)))
            .collect()
    }

    /// Why `other` is not a file of the same campaign (shards aside), if it is
    /// not: the keys that differ, `key this vs other`.
    pub fn mismatch(&self, other: &Header) -> Option<String> {
        let mut a = self.clone();
        a.shard = other.shard;
        if a == *other {
            return None;
        }
        let a = serde_json::to_value(&a).unwrap_or_default();
        let b = serde_json::to_value(other).unwrap_or_default();
        let mut diffs = Vec::new();
        if let (Some(a), Some(b)) = (a.as_object(), b.as_object()) {
            // Keys either side (one left out when absent, as `robot` is).
            let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            for k in keys {
                let (va, vb) = (a.get(k), b.get(k));
                if va != vb {
                    let show = |v: Option<&serde_json::Value>| v.cloned().unwrap_or_default();
                    diffs.push(format!("{k} {} vs {}", show(va), show(vb)));
                }
            }
        }
        Some(diffs.join(", "))
    }
}

/// How a sequence ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum End {
    /// The ball crossed the hitting line, was not hit back and left the plane.
    Miss,
    /// The ball left the plane without crossing the hitting line since the last
    /// hit (e.g. pushed down by the racket).
    Lost,
    /// The run stopped: non-finite state, stale sensor, world error (see `error`).
    Failed,
    /// Still in play at the time cap.
    TimeCap,
}

impl End {
    /// Whether the sequence ended with the ball gone (a miss in Table 4.1's sense).
    pub fn is_miss(self) -> bool {
        matches!(self, End::Miss | End::Lost)
    }
}

/// One hit, from the world's `hit` event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hit {
    /// World time, s.
    pub t: f64,
    /// Ball centre x at the hit (plane frame), m.
    pub x: f64,
    /// Racket centre, m.
    pub racket_x: f64,
    /// Racket centre y, m.
    pub racket_y: f64,
    /// Offset of the ball centre from the racket centre along the face, mm.
    pub deviation_mm: f64,
    /// Time-to-impact at the hit, s: the world's last prediction carried to the
    /// hit, negative when the racket was late; `None` when the world had made no
    /// prediction since the last launch or hit.
    pub b_tim: Option<f64>,
    /// Speed of the racket face along its normal at the contact point, m/s
    /// (positive: into the ball).
    #[serde(default)]
    pub face_speed: f64,
    /// Ball speed before the hit, m/s.
    #[serde(default)]
    pub speed_in: f64,
    /// Ball speed after the hit, m/s.
    #[serde(default)]
    pub speed_out: f64,
    /// Racket orientation at the hit, °.
    #[serde(default)]
    pub racket_phi_deg: f64,
    /// The forward turn rate at the hit over the swing's peak forward rate (1: the
    /// hit came at peak speed, Fig. 4.19); 0 when the racket was not swinging.
    #[serde(default)]
    pub turn_fraction: f64,
}

/// One sequence's line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sequence {
    /// Index in the campaign.
    pub index: u64,
    /// Its seed (world and runtime noise).
    pub seed: u64,
    /// Hits.
    pub hits: u64,
    /// How it ended.
    pub end: End,
    /// World time at the end, s.
    pub t_end: f64,
    /// Plan steps taken.
    pub steps: u64,
    /// Re-injections after a ball was lost in a safety margin.
    pub reinjections: u64,
    /// The error, for `failed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Every hit, in order.
    pub hit: Vec<Hit>,
}

#[derive(Serialize, Deserialize)]
struct HeaderLine {
    campaign: Header,
}

#[derive(Serialize, Deserialize)]
struct SummaryLine {
    summary: Summary,
}

/// One line of a results file.
enum Line {
    Header(Header),
    Sequence(Sequence),
    Summary,
}

fn parse_line(text: &str) -> Result<Line, String> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let obj = v.as_object().ok_or("not a JSON object")?;
    if obj.contains_key("campaign") {
        let h: HeaderLine = serde_json::from_value(v).map_err(|e| e.to_string())?;
        Ok(Line::Header(h.campaign))
    } else if obj.contains_key("summary") {
        Ok(Line::Summary)
    } else {
        serde_json::from_value(v)
            .map(Line::Sequence)
            .map_err(|e| e.to_string())
    }
}

/// A results file read back.
#[derive(Debug, Clone)]
pub struct ResultsFile {
    /// Where it is.
    pub path: PathBuf,
    /// Its header.
    pub header: Header,
    /// Its sequences, by index.
    pub sequences: BTreeMap<u64, Sequence>,
    /// Whether it ends with a summary line.
    pub has_summary: bool,
    /// Bytes up to the end of the last sequence (or header) line.
    valid_len: u64,
    /// An unfinished last line (no newline, does not parse) that was skipped.
    pub torn_tail: bool,
}

/// A problem with a results file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct ResultsError {
    /// What is wrong, naming the file and line.
    pub message: String,
}

fn err(message: String) -> ResultsError {
    ResultsError { message }
}

impl ResultsFile {
    /// Read a results file. A last line without a newline that does not parse
    /// (a run killed while writing it) is skipped when `allow_torn_tail`, else it
    /// is an error like any other bad line.
    pub fn read(path: &Path, allow_torn_tail: bool) -> Result<ResultsFile, ResultsError> {
        let (f, _) =
            crate::files::open_regular(path, crate::files::MAX_RESULTS_BYTES, "results files")
                .map_err(|e| err(e.to_string()))?;
        let mut reader = BufReader::new(f.take(crate::files::MAX_RESULTS_BYTES));
        let mut header = None;
        let mut sequences = BTreeMap::new();
        let mut has_summary = false;
        let mut valid_len = 0u64;
        let mut offset = 0u64;
        let mut torn_tail = false;
        let mut buf = String::new();
        let mut no = 0usize;
        loop {
            buf.clear();
            let n = reader
                .read_line(&mut buf)
                .map_err(|e| err(format!("{}: line {}: {e}", path.display(), no + 1)))?;
            if n == 0 {
                break;
            }
            no += 1;
            offset += n as u64;
            let complete = buf.ends_with('\n');
            let text = buf.trim();
            let at = |m: &str| err(format!("{}: line {no}: {m}", path.display()));
            if text.is_empty() {
                if complete {
                    continue;
                }
                break;
            }
            let line = match parse_line(text) {
                Ok(l) => l,
                Err(e) if !complete && allow_torn_tail && header.is_some() => {
                    let _ = e;
                    torn_tail = true;
                    break;
                }
                Err(e) => return Err(at(&format!("not a results line ({e})"))),
            };
            if has_summary {
                return Err(at("a line after the summary line"));
            }
            match line {
                Line::Header(h) => {
                    if header.is_some() {
                        return Err(at("a second header line"));
                    }
                    if h.sequences > MAX_SEQUENCES {
                        return Err(at(&format!(
                            "a campaign of {} sequences; campaigns have at most {MAX_SEQUENCES}",
                            h.sequences
                        )));
                    }
                    if no != 1 {
                        return Err(at("the header must be the first line"));
                    }
                    header = Some(h);
                    valid_len = offset;
                }
                Line::Sequence(s) => {
                    let Some(h) = &header else {
                        return Err(at("a sequence before the header line"));
                    };
                    if s.index >= h.sequences || h.shard.is_some_and(|sh| !sh.holds(s.index)) {
                        return Err(at(&format!(
                            "sequence {} does not belong to this file's campaign ({} sequences, shard {})",
                            s.index,
                            h.sequences,
                            h.shard.map_or("all".to_owned(), |s| s.to_string())
                        )));
                    }
                    if s.seed != super::seed::sequence_seed(h.seed, s.index) {
                        return Err(at(&format!(
                            "sequence {} has seed {}, not the campaign's {}",
                            s.index,
                            s.seed,
                            super::seed::sequence_seed(h.seed, s.index)
                        )));
                    }
                    if sequences.insert(s.index, s).is_some() {
                        return Err(at("a sequence index seen before"));
                    }
                    valid_len = offset;
                }
                Line::Summary => has_summary = true,
            }
        }
        let header = header.ok_or_else(|| {
            err(format!(
                "{}: no header line (is it a `dfc campaign` results file?)",
                path.display()
            ))
        })?;
        Ok(ResultsFile {
            path: path.to_path_buf(),
            header,
            sequences,
            has_summary,
            valid_len,
            torn_tail,
        })
    }

    /// The indices of the file's shard that are not in it yet.
    pub fn missing(&self) -> Vec<u64> {
        self.header
            .indices()
            .into_iter()
            .filter(|i| !self.sequences.contains_key(i))
            .collect()
    }
}

/// Appends lines to a results file, each flushed whole.
pub struct Writer {
    file: File,
}

impl Writer {
    /// Start a new file with `header` (fails when it exists). The file appears
    /// whole: the header is written to a temporary file beside it, synced, and
    /// linked into place, so a start that fails (a full disk) leaves nothing that
    /// blocks a rerun, with or without `--resume`.
    pub fn create(path: &Path, header: &Header) -> Result<Writer, ResultsError> {
        let exists = || {
            err(format!(
                "{} exists: --resume continues it; remove it to start again",
                path.display()
            ))
        };
        if path.symlink_metadata().is_ok() {
            return Err(exists());
        }
        let cannot = |e: std::io::Error| err(format!("cannot create {}: {e}", path.display()));
        let tmp = temp_beside(path);
        let made = Self::new_file(&tmp).and_then(|mut w| {
            w.line(&HeaderLine {
                campaign: header.clone(),
            })?;
            w.file.sync_all()?;
            Ok(w)
        });
        let w = match made {
            Ok(w) => w,
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                return Err(cannot(e));
            }
        };
        // A hard link fails when `path` appeared meanwhile; where links are not
        // supported, a rename (after the check above).
        let placed = match std::fs::hard_link(&tmp, path) {
            Ok(()) => std::fs::remove_file(&tmp),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let _ = std::fs::remove_file(&tmp);
                return Err(exists());
            }
            Err(_) => std::fs::rename(&tmp, path),
        };
        if let Err(e) = placed {
            let _ = std::fs::remove_file(&tmp);
            return Err(cannot(e));
        }
        Ok(w)
    }

    /// A new, empty file at `path` (which must not exist).
    fn new_file(path: &Path) -> std::io::Result<Writer> {
        let file = OpenOptions::new().write(true).create_new(true).open(path)?;
        Ok(Writer { file })
    }

    /// Write a whole file: header, the sequences in index order, the summary. It
    /// is built beside `path` and renamed over it, so `path` is always either the
    /// old file or the whole new one.
    pub fn write_all(
        path: &Path,
        header: &Header,
        sequences: &BTreeMap<u64, Sequence>,
        summary: &Summary,
    ) -> Result<(), ResultsError> {
        let tmp = temp_beside(path);
        let _ = std::fs::remove_file(&tmp);
        let built = Self::new_file(&tmp).and_then(|mut w| {
            w.line(&HeaderLine {
                campaign: header.clone(),
            })?;
            for s in sequences.values() {
                w.sequence(s)?;
            }
            w.summary(summary)
        });
        let r = built.and_then(|()| std::fs::rename(&tmp, path));
        if let Err(e) = r {
            let _ = std::fs::remove_file(&tmp);
            return Err(err(format!("cannot write {}: {e}", path.display())));
        }
        Ok(())
    }

    /// Continue `existing`: cut it after its last sequence line (dropping a
    /// summary line and an unfinished tail) and append from there.
    pub fn resume(existing: &ResultsFile) -> Result<Writer, ResultsError> {
        let path = &existing.path;
        let io = |e: std::io::Error| err(format!("{}: {e}", path.display()));
        use std::io::{Read, Seek, SeekFrom};
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .map_err(io)?;
        file.set_len(existing.valid_len).map_err(io)?;
        // The kept part must end with a newline.
        let mut last = [b'\n'];
        if existing.valid_len > 0 {
            file.seek(SeekFrom::Start(existing.valid_len - 1))
                .map_err(io)?;
            file.read_exact(&mut last).map_err(io)?;
        }
        file.seek(SeekFrom::End(0)).map_err(io)?;
        if last[0] != b'\n' {
            file.write_all(b"\n").map_err(io)?;
        }
        let w = Writer { file };
        Ok(w)
    }

    fn line<T: Serialize>(&mut self, v: &T) -> std::io::Result<()> {
        let mut text = serde_json::to_string(v).map_err(std::io::Error::other)?;
        text.push('\n');
        self.file.write_all(text.as_bytes())?;
        self.file.flush()
    }

    /// Append a sequence.
    pub fn sequence(&mut self, s: &Sequence) -> std::io::Result<()> {
        self.line(s)
    }

    /// Append the summary (the file's last line).
    pub fn summary(&mut self, s: &Summary) -> std::io::Result<()> {
        self.line(&SummaryLine { summary: s.clone() })?;
        self.file.sync_all()
    }
}

/// A temporary name beside `path` (same directory, so a rename is atomic), of
/// this process.
fn temp_beside(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_else(|| "results".into());
    name.push(format!(".{}.tmp", std::process::id()));
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition() {
        assert_eq!(Shard::parse("1/3"), Ok(Shard { k: 1, m: 3 }));
        for bad in ["3/3", "1", "a/2", "1/0", "-1/2", "1/2/3", ""] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let shards: Vec<Shard> = (0..3).map(|k| Shard { k, m: 3 }).collect();
        for i in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.holds(i)).count(), 1);
        }
    }
}
