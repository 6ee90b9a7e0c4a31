//! Sharding a study without Python, for array jobs (Slurm, Kubernetes): `quadsim montecarlo|sweep …
//! --shard K/N` runs the jobs of the unsharded run whose index i (in its order: controller-major) has
//! i mod N = K − 1, and writes them to `shard-K-of-N.cbor` in `--out`; `quadsim merge OUT_DIR SHARD…`
//! checks that the shards are the N parts of one study and writes the files the unsharded run writes,
//! through the same code from the same rows: identical bit for bit, wall times aside.
//!
//! Why exact: a job's result depends only on its own settings (Monte Carlo draws depend on (seed, run
//! index) only), the rows travel in CBOR (IEEE doubles as they are, NaN and infinities included; JSON
//! would round some and lose NaN), and the metrics go out through their registry `Serialize` and come
//! back through the derived `Deserialize`, whose keys are the same field names. A shard also holds its
//! study: the command line as given and the effective scenario (TOML), which `merge` parses again; it
//! flies nothing but the runs a recording asks for.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use super::Row;
use super::spec::Value;
use crate::control::ControllerKind;
use crate::metrics::Metrics;
use crate::support::output::Output;

/// The layout of a shard file; a merge refuses another. 2: the study's options as JSON (1: as Rust's
/// debug text).
const FORMAT: u32 = 2;

/// `--shard K/N`: part K (1 ≤ K ≤ N) of N.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShardSpec {
    pub k: usize,
    pub n: usize,
}

impl std::str::FromStr for ShardSpec {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let help = "give K/N with 1 ≤ K ≤ N, e.g. 3/8 (a Slurm array --array=1-8 passes ${SLURM_ARRAY_TASK_ID}/8)";
        let (k, n) = text.split_once('/').ok_or_else(|| format!("{text}: {help}"))?;
        let parse = |v: &str| v.trim().parse::<usize>().map_err(|_| format!("{text}: {help}"));
        let (k, n) = (parse(k)?, parse(n)?);
        if n == 0 || k == 0 || k > n {
            return Err(format!("{text}: {help}{}", if k == 0 { "; K counts from 1" } else { "" }));
        }
        Ok(Self { k, n })
    }
}

impl std::fmt::Display for ShardSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl Study {
    /// True when `other` is a shard of the same study.
    fn same(&self, other: &Study) -> bool {
        (&self.command, &self.options, &self.scenario, self.jobs)
            == (&other.command, &other.options, &other.scenario, other.jobs)
    }
}

impl ShardSpec {
    /// True when job `index` of the unsharded run is this shard's.
    pub fn takes(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }

    /// The file a shard writes in its `--out`.
    pub fn file_name(&self) -> String {
        format!("shard-{}-of-{}.cbor", self.k, self.n)
    }
}

/// The rows a shard ran: each one's job index in the unsharded run, and how many jobs that run has.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    pub jobs: Vec<usize>,
    pub total: usize,
}

/// A shard records nothing: the recording of a study's best and worst runs is `merge`'s.
pub fn refuse_recording(shard: Option<ShardSpec>, out: &super::Outputs) -> Result<()> {
    if shard.is_some() && out.records() {
        bail!(
            "--shard: a shard records nothing; give --rrd, --connect or --spawn to `quadsim merge`, which \
             records the whole study's best and worst runs"
        );
    }
    Ok(())
}

/// What a shard's rows belong to.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Study {
    /// `montecarlo` or `sweep`.
    pub command: String,
    /// The command line after `quadsim`, as given (its `--shard` and `--out` differ between shards).
    pub argv: Vec<String>,
    /// The study's options serialised ([`super::fingerprint_of`]), without `--shard` and the outputs:
    /// equal for every shard of one study.
    pub options: String,
    /// The effective scenario the command loaded (every `--set` applied), as TOML.
    pub scenario: String,
    /// Jobs of the unsharded run.
    pub jobs: usize,
}

/// One shard file.
#[derive(Debug, Serialize, Deserialize)]
pub struct ShardFile {
    pub format: u32,
    pub quadsim: String,
    pub study: Study,
    pub shard: usize,
    pub of: usize,
    /// Monte Carlo draws that fell outside their key's range and were drawn again, counted in the shard
    /// that runs the draw's first controller.
    pub redrawn: usize,
    pub rows: Vec<ShardRow>,
}

/// A row with its job index in the unsharded run.
#[derive(Debug, Serialize, Deserialize)]
pub struct ShardRow {
    pub job: usize,
    pub controller: ControllerKind,
    pub keys: Vec<(String, Value)>,
    pub metrics: Metrics,
}

/// Writes shard `spec`'s rows (`jobs[i]` the job index of `rows[i]`) into `dir`.
pub fn save(
    dir: &Path,
    study: Study,
    spec: ShardSpec,
    redrawn: usize,
    jobs: &[usize],
    rows: Vec<Row>,
) -> Result<PathBuf> {
    let rows = jobs
        .iter()
        .zip(rows)
        .map(|(&job, r)| ShardRow { job, controller: r.controller, keys: r.keys, metrics: r.metrics })
        .collect();
    let file = ShardFile {
        format: FORMAT,
        quadsim: env!("CARGO_PKG_VERSION").into(),
        study,
        shard: spec.k,
        of: spec.n,
        redrawn,
        rows,
    };
    let mut bytes = Vec::new();
    ciborium::into_writer(&file, &mut bytes).context("encoding the shard")?;
    let path = dir.join(spec.file_name());
    Output::create_binary("--out", &path)?.commit_bytes(&bytes)?;
    Ok(path)
}

/// The shards merged: their study, every row in the unsharded run's order, and the redraws.
#[derive(Debug)]
pub struct Merged {
    pub study: Study,
    pub rows: Vec<Row>,
    pub redrawn: usize,
}

/// The shard files named by `paths`: a shard file, or a folder holding any number of them.
fn shard_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for path in paths {
        if path.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(path)
                .with_context(|| format!("{}: cannot read the folder", path.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("shard-") && n.ends_with(".cbor"))
                })
                .collect();
            if found.is_empty() {
                bail!("{}: holds no shard-K-of-N.cbor (written by --shard K/N into its --out)", path.display());
            }
            found.sort();
            files.extend(found);
        } else {
            files.push(path.clone());
        }
    }
    Ok(files)
}

/// Reads every shard under `paths` and checks that they are the N parts of one study, each once and
/// whole, made by this build.
pub fn merge(paths: &[PathBuf]) -> Result<Merged> {
    let files = shard_files(paths)?;
    let mut shards: Vec<(PathBuf, ShardFile)> = Vec::new();
    for path in files {
        let bytes = std::fs::read(&path).with_context(|| format!("{}: cannot read the shard", path.display()))?;
        let shard: ShardFile = ciborium::from_reader(bytes.as_slice())
            .map_err(|e| anyhow::anyhow!("{}: not a quadsim shard ({e})", path.display()))?;
        if shard.format != FORMAT {
            bail!("{}: a shard of format {} (this build reads {FORMAT})", path.display(), shard.format);
        }
        if shard.quadsim != env!("CARGO_PKG_VERSION") {
            bail!(
                "{}: made by quadsim {}, this is {}: merge shards with the build that ran them",
                path.display(),
                shard.quadsim,
                env!("CARGO_PKG_VERSION")
            );
        }
        if shard.of == 0 || shard.shard == 0 || shard.shard > shard.of {
            bail!("{}: says it is shard {}/{}, which no --shard makes", path.display(), shard.shard, shard.of);
        }
        shards.push((path, shard));
    }
    let Some((first_path, first)) = shards.first() else { bail!("merge: give the shards' folders or files") };
    let (study, of) = (first.study.clone(), first.of);
    for (path, s) in &shards {
        if !s.study.same(&study) || s.of != of {
            let what = if s.of != of {
                format!("it is one of {} shards, {} one of {of}", s.of, first_path.display())
            } else if s.study.scenario != study.scenario {
                "its scenario differs".to_string()
            } else {
                format!("its options differ:\n  {}\n  {}", s.study.argv.join(" "), study.argv.join(" "))
            };
            bail!("{}: from another study than {} ({what})", path.display(), first_path.display());
        }
    }
    let mut seen: std::collections::BTreeMap<usize, &Path> = std::collections::BTreeMap::new();
    for (path, s) in &shards {
        if let Some(other) = seen.insert(s.shard, path) {
            bail!("shard {}/{of} is given twice: {} and {}", s.shard, other.display(), path.display());
        }
        let spec = ShardSpec { k: s.shard, n: of };
        let expected: Vec<usize> = (0..study.jobs).filter(|&j| spec.takes(j)).collect();
        let mut held: Vec<usize> = s.rows.iter().map(|r| r.job).collect();
        held.sort_unstable();
        if held.len() != expected.len() {
            bail!("{}: holds {} rows where shard {spec} has {}", path.display(), held.len(), expected.len());
        }
        if held != expected {
            bail!("{}: holds rows that are not shard {spec}'s (a job repeated, or another shard's)", path.display());
        }
    }
    let missing: Vec<String> = (1..=of).filter(|k| !seen.contains_key(k)).map(|k| format!("{k}/{of}")).collect();
    if !missing.is_empty() {
        bail!("merge: shard {} missing (every one of the {of} is needed)", missing.join(", "));
    }
    let redrawn = shards.iter().map(|(_, s)| s.redrawn).sum();
    let rows = in_order(shards.into_iter().flat_map(|(_, s)| s.rows).collect());
    Ok(Merged { study, rows, redrawn })
}

/// Rows of distinct jobs, in the unsharded run's order.
fn in_order(mut rows: Vec<ShardRow>) -> Vec<Row> {
    rows.sort_by_key(|r| r.job);
    rows.into_iter().map(|r| Row { controller: r.controller, keys: r.keys, metrics: r.metrics }).collect()
}

/// The rows of any set of a study's jobs — a chunk a Python executor ran — in a shard's encoding, so they
/// cross processes and machines exactly.
#[derive(Debug, Serialize, Deserialize)]
pub struct Chunk {
    pub format: u32,
    pub quadsim: String,
    /// A fingerprint of the study the chunk belongs to (its scenario and options), checked on assembly.
    pub study: u64,
    /// The redraws of the chunk's draws whose first controller's job it ran (see `montecarlo::select`).
    pub redrawn: usize,
    pub rows: Vec<ShardRow>,
}

impl Chunk {
    /// The chunk of jobs `indices` (`rows[i]` is job `indices[i]`'s) of the study `study`.
    pub fn new(study: u64, indices: &[usize], rows: Vec<Row>, redrawn: usize) -> Self {
        let rows = indices
            .iter()
            .zip(rows)
            .map(|(&job, r)| ShardRow { job, controller: r.controller, keys: r.keys, metrics: r.metrics })
            .collect();
        Self { format: FORMAT, quadsim: env!("CARGO_PKG_VERSION").into(), study, redrawn, rows }
    }

    pub fn encode(&self) -> Result<Vec<u8>> {
        let mut bytes = Vec::new();
        ciborium::into_writer(self, &mut bytes).context("encoding the chunk")?;
        Ok(bytes)
    }

    /// A chunk from its bytes, made by this build.
    pub fn decode(bytes: &[u8]) -> Result<Self> {
        let chunk: Self =
            ciborium::from_reader(bytes).map_err(|e| anyhow::anyhow!("not a quadsim chunk of rows ({e})"))?;
        if (chunk.format, chunk.quadsim.as_str()) != (FORMAT, env!("CARGO_PKG_VERSION")) {
            bail!(
                "a chunk from quadsim {} (format {}), this is {} (format {FORMAT}): the workers must run the \
                 same quadsim as the client",
                chunk.quadsim,
                chunk.format,
                env!("CARGO_PKG_VERSION")
            );
        }
        Ok(chunk)
    }
}

/// The rows of the study `study` of `total` jobs from chunks that hold each job exactly once, in the
/// study's order, and their redraws.
pub fn assemble(chunks: Vec<Chunk>, study: u64, total: usize) -> Result<(Vec<Row>, usize)> {
    if chunks.iter().any(|c| c.study != study) {
        bail!("a chunk of another study (another scenario, seed, variation or controller set) was given");
    }
    let redrawn = chunks.iter().map(|c| c.redrawn).sum();
    let rows: Vec<ShardRow> = chunks.into_iter().flat_map(|c| c.rows).collect();
    let mut held = vec![0usize; total];
    for r in &rows {
        match held.get_mut(r.job) {
            Some(count) => *count += 1,
            None => bail!("a chunk holds job {} of a study of {total}", r.job),
        }
    }
    if let Some(job) = held.iter().position(|&c| c != 1) {
        bail!("the chunks hold job {job} {} times (each job once is needed)", held[job]);
    }
    Ok((in_order(rows), redrawn))
}
