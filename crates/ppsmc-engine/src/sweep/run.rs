//! Running a sweep: the runs of one shard in parallel chunks, each saved in
//! `OUT.partial/` as it completes (see `chunks`) and added to `runs.csv` and the summary
//! in run order by a writer thread while the next chunk runs (see `assemble`), then the
//! traces asked for, `summary.json` and `sweep.json`, into a [`ResultFolder`].

use super::assemble::{Assembler, Chunk};
use super::chunks::Partial;
use super::file::Manifest;
use super::load::Sweep;
use super::record::{Record, StopCode};
use super::summary::{Summary, summarize};
use crate::error::{Error, Result};
use crate::output::{ResultFolder, beside, write_json, write_trace};
use crate::scenario::ScenarioError;
use ppsmc_sim::prelude::*;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::mpsc::SyncSender;
use std::time::Instant;

/// `--shard K/N`: the runs i with i % N == K.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0-based.
    pub k: u64,
    /// Number of shards.
    pub n: u64,
}

impl Shard {
    /// The whole sweep (0/1).
    pub const ALL: Shard = Shard { k: 0, n: 1 };

    /// How many of `total` runs this shard holds.
    pub fn runs_of(&self, total: u64) -> u64 {
        if self.k < total {
            (total - self.k).div_ceil(self.n)
        } else {
            0
        }
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: expected K/N, e.g. 0/4"))?;
        let k: u64 = k
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: K is not a number"))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: N is not a number"))?;
        if n == 0 || k >= n {
            return Err(format!("`{s}`: need N >= 1 and 0 <= K < N"));
        }
        Ok(Self { k, n })
    }
}

/// How to run a sweep.
#[derive(Debug, Clone, Default)]
pub struct SweepOptions {
    /// Output folder (created if missing; replaced as one unit, see
    /// [`ResultFolder`]).
    pub out: PathBuf,
    /// Run only this shard (default: all runs).
    pub shard: Option<Shard>,
    /// Worker threads (default: one per core; 1 ..= [`MAX_THREADS`]).
    pub threads: Option<usize>,
    /// Continue from the chunks saved in `OUT.partial/` by an interrupted run.
    pub resume: bool,
}

/// At most this many worker threads (`--threads`).
pub const MAX_THREADS: usize = 1024;

/// Progress of a sweep, told from the worker threads.
pub trait Progress: Sync {
    /// Before the first run: the number of runs of the shard.
    fn start(&self, _runs: u64) {}
    /// `runs` more runs are done.
    fn advance(&self, runs: u64);
    /// After the last run (before the traces and the summary are written).
    fn finish(&self) {}
    /// Whether to stop (asked between chunks; the chunks saved so far are kept for
    /// `--resume`).
    fn cancelled(&self) -> bool {
        false
    }
}

/// No progress reports.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn advance(&self, _runs: u64) {}
}

impl<F: Fn(u64) + Sync> Progress for F {
    fn advance(&self, runs: u64) {
        self(runs);
    }
}

/// What a sweep did; its files are written.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// Output folder.
    pub out: PathBuf,
    /// Runs simulated (those of the shard).
    pub runs: u64,
    /// Wall time of the runs and `runs.csv`, s.
    pub seconds: f64,
    /// Threads used.
    pub threads: usize,
    /// Runs not simulated because they start outside the envelope.
    pub infeasible: u64,
    /// Runs listed in `traces` (of this shard) with no trace: not simulated.
    pub untraced: Vec<u64>,
    /// Runs taken from the chunks of an interrupted run (`--resume`).
    pub resumed: u64,
    /// Saved chunks that failed their check and were simulated again.
    pub recomputed_chunks: u64,
    /// `sweep.json` as written (with the shard).
    pub manifest: Manifest,
    /// `summary.json` as written.
    pub summary: Summary,
}

/// A sweep stopped by [`Progress::cancelled`]: its chunks are saved.
#[derive(Debug, Clone)]
pub struct Interrupted {
    /// Runs saved in chunks (with those resumed).
    pub saved: u64,
    /// Runs of the shard.
    pub runs: u64,
    /// The folder of the saved chunks (`OUT.partial`).
    pub partial: PathBuf,
}

/// How a sweep into a [`ResultFolder`] ended.
#[derive(Debug, Clone)]
pub enum SweepEnd {
    /// Every file is written into the folder's temporary path; commit it.
    Done(Box<SweepReport>),
    /// Stopped; the folder holds part of `runs.csv` (drop it).
    Interrupted(Interrupted),
}

/// Runs a validated sweep into the folder `opts.out` as one unit: `runs.csv`, the
/// traces, `summary.json`, `sweep.json`, `manifest.json` (no figures: the caller that
/// draws them uses [`run_sweep_in`]).
pub fn run_sweep(
    sweep: &Sweep,
    opts: &SweepOptions,
    progress: &dyn Progress,
) -> Result<SweepReport> {
    let mut folder = ResultFolder::create(&opts.out, "sweep", "sweep (library call)")?;
    match run_sweep_in(sweep, opts, &mut folder, progress)? {
        SweepEnd::Done(r) => {
            folder.commit(Some(&r.manifest.fingerprint))?;
            Ok(*r)
        }
        SweepEnd::Interrupted(i) => Err(Error::Failed(format!(
            "interrupted: {} of {} runs saved in {}",
            i.saved,
            i.runs,
            i.partial.display()
        ))),
    }
}

/// Refuses `--threads` 0 or above [`MAX_THREADS`] and a sweep name that is not one
/// plain file name (the default output folder is `results/<name>`).
pub fn check_options(m: &Manifest, opts: &SweepOptions) -> Result<()> {
    let err = |source: &str, key: Option<&str>, message: String| -> Error {
        ScenarioError {
            source_name: source.into(),
            key: key.map(str::to_string),
            line: None,
            message,
        }
        .into()
    };
    if let Some(t) = opts.threads
        && !(1..=MAX_THREADS).contains(&t)
    {
        return Err(err(
            "--threads",
            None,
            format!("{t}: give 1 to {MAX_THREADS} worker threads (or leave it out: one per core)"),
        ));
    }
    let n = &m.name;
    if n.is_empty() || n.chars().all(|c| c == '.') || n.contains(['/', '\\', '\0']) {
        return Err(err(
            &format!("sweep `{n}`"),
            Some("name"),
            "a sweep name is one file name (no `/` or `\\`, not `.` or `..`): it names the \
             folder results/<name>"
                .into(),
        ));
    }
    Ok(())
}

/// Runs a validated sweep, saving its runs in chunks in `OUT.partial/` beside the
/// folder's target (read back with `opts.resume`), then writes `runs.csv`, the traces,
/// `summary.json` and `sweep.json` into `folder.path()` and asks the folder to remove
/// the chunks on commit. `opts.out` is not used (the folder's target is). Figures are
/// the caller's (see [`figures`](super::figures)).
pub fn run_sweep_in(
    sweep: &Sweep,
    opts: &SweepOptions,
    folder: &mut ResultFolder,
    progress: &dyn Progress,
) -> Result<SweepEnd> {
    check_options(&sweep.manifest, opts)?;
    let shard = opts.shard.unwrap_or(Shard::ALL);
    let mut m = sweep.manifest.clone();
    let in_shard = shard.runs_of(m.runs_total);
    m.shard = [shard.k, shard.n];
    m.runs_in_shard = in_shard;
    let partial = Partial::open(&beside(folder.target(), ".partial")?, &m, opts.resume)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Failed(format!("starting the worker threads: {e}")))?;
    let threads = pool.current_num_threads();
    progress.start(in_shard);
    let t0 = Instant::now();
    let out = folder.path().to_path_buf();
    let run = Chunks {
        sweep,
        m: &m,
        partial: &partial,
        pool: &pool,
        resume: opts.resume,
        progress,
    };
    let (saved, (summary, infeasible)) = match run.run_and_assemble(&out)? {
        Ok(done) => done,
        Err(i) => return Ok(SweepEnd::Interrupted(i)),
    };
    progress.finish();
    let seconds = t0.elapsed().as_secs_f64();
    let mut untraced = Vec::new();
    for &i in &m.traces {
        if i % shard.n == shard.k {
            let mut tr = Trace::default();
            let r = sweep.run_one(i, Some(&mut tr))?;
            if r.stop == StopCode::InfeasibleInitial {
                untraced.push(i);
            } else {
                write_trace(&out.join(format!("trace_{i}.csv")), &tr)?;
            }
        }
    }
    write_json(&out.join("summary.json"), &summary)?;
    write_json(&out.join("sweep.json"), &m)?;
    folder.remove_on_commit(partial.dir().to_path_buf());
    Ok(SweepEnd::Done(Box::new(SweepReport {
        out: folder.target().to_path_buf(),
        runs: in_shard,
        seconds,
        threads,
        infeasible,
        untraced,
        resumed: saved.resumed,
        recomputed_chunks: saved.recomputed,
        manifest: m,
        summary,
    })))
}

/// What [`run_chunks`] found on disk.
struct Saved {
    resumed: u64,
    recomputed: u64,
}

/// What the chunks found on disk, the summary and the number of infeasible initial
/// conditions.
type Assembled = (Saved, (Summary, u64));

/// The chunks of one shard to simulate (those not saved yet; with `resume`: those not
/// on disk or failing their check) and where they go.
struct Chunks<'a> {
    sweep: &'a Sweep,
    m: &'a Manifest,
    partial: &'a Partial,
    pool: &'a rayon::ThreadPool,
    resume: bool,
    progress: &'a dyn Progress,
}

impl Chunks<'_> {
    /// Simulates the chunks in order on the pool while a writer thread saves each,
    /// writes `runs.csv` (its rows in run order: the bytes the row writer of
    /// `runs_csv` gives, which the golden files and the merge test check) and
    /// `shard.json` into `out` and accumulates the summary in one pass (see
    /// `assemble`; memory independent of the number of runs: at most two chunks wait
    /// for the writer). `Err` when cancelled (the chunks simulated are saved first).
    fn run_and_assemble(&self, out: &Path) -> Result<Result<Assembled, Interrupted>> {
        std::thread::scope(|s| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<Chunk>(1);
            let (m, partial) = (self.m, self.partial);
            let writer = s.spawn(move || -> Result<Assembler<'_>> {
                let mut a = Assembler::create(m, partial, out)?;
                for chunk in rx {
                    a.add(chunk)?;
                }
                Ok(a)
            });
            let fed = self.feed(&tx);
            drop(tx);
            // The writer's error first: it is why the feeding stopped.
            let a = writer
                .join()
                .map_err(|_| Error::Failed("the thread writing runs.csv stopped".into()))??;
            match fed? {
                Ok(saved) => Ok(Ok((saved, a.finish(out)?))),
                Err(i) => Ok(Err(i)),
            }
        })
    }

    /// Sends every chunk in order to the writer: read from disk (a resume) or
    /// simulated; stops early when the writer has stopped (its error says why).
    fn feed(&self, tx: &SyncSender<Chunk>) -> Result<Result<Saved, Interrupted>> {
        let (m, partial, progress) = (self.m, self.partial, self.progress);
        let isa = super::lanes::isa_from_env()?;
        let shard = m.shard;
        let mut saved = Saved {
            resumed: 0,
            recomputed: 0,
        };
        let mut done = 0;
        let mut batch: Vec<u64> = Vec::new();
        for c in 0..partial.chunks() {
            let n = partial.runs_in(c);
            if self.resume {
                let on_disk = partial.path_exists(c);
                if let Some((recs, rows)) = partial.read(m, c) {
                    saved.resumed += n;
                    done += n;
                    progress.advance(n);
                    if tx.send(Chunk::Loaded(recs, rows)).is_err() {
                        break;
                    }
                    continue;
                }
                saved.recomputed += u64::from(on_disk);
            }
            if progress.cancelled() {
                return Ok(Err(Interrupted {
                    saved: done,
                    runs: m.runs_in_shard,
                    partial: partial.dir().to_path_buf(),
                }));
            }
            let first = shard[0] + c * partial.chunk_runs() * shard[1];
            batch.clear();
            batch.extend((0..n).map(|j| first + j * shard[1]));
            let res: Vec<Result<Vec<Record>>> = self.pool.install(|| {
                batch
                    .par_chunks(super::lanes::LANES)
                    .map(|idx| {
                        let r = self.sweep.run_group(idx, isa);
                        progress.advance(idx.len() as u64);
                        r
                    })
                    .collect()
            });
            let mut recs = Vec::with_capacity(batch.len());
            for r in res {
                recs.extend(r?);
            }
            if tx.send(Chunk::Computed(c, recs)).is_err() {
                break;
            }
            done += n;
        }
        Ok(Ok(saved))
    }
}

/// Writes summary.json and sweep.json.
pub(super) fn finish(out: &Path, m: &Manifest, recs: &[Record]) -> Result<Summary> {
    let s = summarize(m, recs);
    write_json(&out.join("summary.json"), &s)?;
    write_json(&out.join("sweep.json"), m)?;
    Ok(s)
}

impl Sweep {
    /// Simulates run `i` alone (metrics only, or also into `trace`): the same record as
    /// in a whole sweep's `runs.csv`.
    pub fn run_one(&self, i: u64, trace: Option<&mut Trace>) -> Result<Record> {
        Ok(match self.prepare(i)? {
            super::lanes::Prep::Done(r) => *r,
            super::lanes::Prep::Ready(r) => r.simulate(trace),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cancelling progress: stops before chunk `after` (counted in runs advanced).
    struct StopAfter(std::sync::atomic::AtomicU64, u64);

    impl Progress for StopAfter {
        fn advance(&self, runs: u64) {
            self.0.fetch_add(runs, std::sync::atomic::Ordering::SeqCst);
        }
        fn cancelled(&self) -> bool {
            self.0.load(std::sync::atomic::Ordering::SeqCst) >= self.1
        }
    }

    const TEXT: &str = "name = \"u\"\nbase = \"paper-second-order\"\ncontroller = \"ppf\"\n\
                        [grid]\n\"sim.t_end\" = [0.05]\n\
                        [monte_carlo]\nruns = 300\nseed = 4\n";

    #[test]
    fn a_cancelled_sweep_resumes_to_the_same_files_and_removes_its_chunks() {
        let sweep = Sweep::from_text(TEXT, "u.toml", None, "u").unwrap();
        let d = tempfile::tempdir().unwrap();
        let opts = |out: &str, resume| SweepOptions {
            out: d.path().join(out),
            threads: Some(2),
            resume,
            ..Default::default()
        };
        let whole = run_sweep(&sweep, &opts("a", false), &NoProgress).unwrap();
        assert_eq!(whole.runs, 300);
        // 300 runs: chunks of 64; stop after the first two.
        let stop = StopAfter(0.into(), 128);
        let mut f = ResultFolder::create(&d.path().join("b"), "sweep", "test").unwrap();
        let SweepEnd::Interrupted(i) =
            run_sweep_in(&sweep, &opts("b", false), &mut f, &stop).unwrap()
        else {
            panic!("not interrupted")
        };
        drop(f);
        assert_eq!((i.saved, i.runs), (128, 300));
        assert!(!d.path().join("b").exists());
        let r = run_sweep(&sweep, &opts("b", true), &NoProgress).unwrap();
        assert_eq!((r.resumed, r.recomputed_chunks), (128, 0));
        for n in ["runs.csv", "summary.json", "sweep.json", "manifest.json"] {
            let (x, y) = (d.path().join("a").join(n), d.path().join("b").join(n));
            assert!(
                std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
                "{n}"
            );
        }
        assert!(!d.path().join("b.partial").exists());
    }

    #[test]
    fn threads_and_names_are_checked() {
        let sweep = Sweep::from_text(TEXT, "u.toml", None, "u").unwrap();
        for t in [0, MAX_THREADS + 1] {
            let o = SweepOptions {
                threads: Some(t),
                ..Default::default()
            };
            assert!(check_options(&sweep.manifest, &o).unwrap_err().is_input());
        }
        let mut m = sweep.manifest.clone();
        for bad in ["..", "", "a/b", "a\\b"] {
            m.name = bad.into();
            assert!(
                check_options(&m, &SweepOptions::default()).is_err(),
                "{bad}"
            );
        }
    }

    #[test]
    fn shard_parses_and_rejects() {
        assert_eq!("1/4".parse::<Shard>(), Ok(Shard { k: 1, n: 4 }));
        assert!("4/4".parse::<Shard>().is_err());
        assert!("0/0".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
    }
}
