//! The `saltation` command line. Thin: parsing, file I/O and exit codes; the work is in the
//! library.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::{CommandFactory, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use saltation::integrators::Method;
use saltation::io::{
    OutputSet, ACCURACY_FILES, CALIBRATE_FILES, READINGS_FILES, REPRODUCE_FILES, RUN_FILES,
    SENSITIVITY_FILES,
};
use saltation::scene::{num, Scene, TEMPLATE};
use saltation::sim::{CollisionStats, Progress, RecordSink, SimError};
use saltation::studies::canonical::{self, Problem};
use saltation::studies::ProgressSink;

#[derive(Parser)]
#[command(
    name = "saltation",
    version,
    about = "Saltating sediment grains in a log-law flow (after Lee, You & Lin 2002)",
    disable_help_subcommand = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum StudyCommand {
    /// The paper's matrix under each reading of its text (≥ 8 seeds): writes readings.json,
    /// readings.csv, report.md and readings.png into DIR, as one set. `saltation reproduce`
    /// then quotes its findings when DIR is its own `readings/`.
    Readings {
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "figures/readings")]
        out: PathBuf,
        /// First seed.
        #[arg(long, allow_negative_numbers = true, default_value_t = 1, value_parser = whole)]
        seed: u64,
        /// Seeds per run (intervals need at least 4).
        #[arg(long, allow_negative_numbers = true, default_value_t = saltation::studies::readings::DEFAULT_SEEDS, value_parser = whole_or("a whole number in [4, 1000]"))]
        seeds: usize,
        /// The reduced matrix of `reproduce --quick` (3 s runs).
        #[arg(long)]
        quick: bool,
        /// Comma-separated reading names (default: each reading alone, not the combinations nor
        /// those without exclusion, which take about 70 times the CPU; see --all).
        #[arg(long, value_delimiter = ',', value_parser = clap::builder::PossibleValuesParser::new(saltation::studies::readings::NAMES))]
        readings: Option<Vec<String>>,
        /// Every reading, the combinations and those without exclusion too (about 10 minutes
        /// on 2 cores at 8 seeds).
        #[arg(long, conflicts_with = "readings")]
        all: bool,
    },
    /// Morris screening of the cited single-grain and bed choices at run C-3: writes
    /// sensitivity.json, sensitivity.csv, report.md and morris.png into DIR, as one set.
    Sensitivity {
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "figures/sensitivity")]
        out: PathBuf,
        /// Seed of the design and first seed of the runs.
        #[arg(long, allow_negative_numbers = true, default_value_t = 1, value_parser = whole)]
        seed: u64,
        /// Seeds per design point (common random numbers).
        #[arg(long, allow_negative_numbers = true, default_value_t = saltation::studies::sensitivity::DEFAULT_SEEDS, value_parser = whole_in(1, 100))]
        seeds: usize,
        /// Morris trajectories (at least 2; 20 by default).
        #[arg(long, allow_negative_numbers = true, default_value_t = saltation::studies::sensitivity::DEFAULT_TRAJECTORIES, value_parser = whole_in(2, 1000))]
        trajectories: usize,
        /// 3 s runs instead of 10 s.
        #[arg(long)]
        quick: bool,
        /// Cap of β in the multi runs (default 1; `inf`: the paper's uncapped lognormal).
        #[arg(long, allow_negative_numbers = true, default_value_t = 1.0, value_parser = number)]
        beta_max: f64,
    },
}

#[derive(Subcommand)]
enum Command {
    /// Solve a canonical problem (force model "ref-2002", docs/model.md §2) and print the result.
    BenchProblem {
        /// Which problem.
        #[arg(long, value_enum)]
        problem: Problem,
        /// Which integrator (every method of `saltation::integrators::Method`).
        #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(Method::NAMES))]
        integrator: String,
        /// Relative tolerance (the adaptive methods: dopri5, dop853, rodas). Default 1e-6.
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        rtol: Option<f64>,
        /// Absolute tolerance (the adaptive methods). Default rtol·1e-3.
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        atol: Option<f64>,
        /// Fixed step in seconds (the fixed-step methods: rk4, verlet). Default 1e-4.
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        dt: Option<f64>,
        /// Solve N times in-process and add `seconds_per_solve` (median over batches).
        #[arg(long, allow_negative_numbers = true, value_parser = whole_or("a whole number in [1, 100000000]"))]
        repeat: Option<usize>,
        /// Print one JSON object (the default and only format for now; kept for scripts).
        #[arg(long)]
        json: bool,
    },
    /// Run a scene: writes summary.json, hops.csv, collisions.csv (with a collision model) and
    /// trajectories.csv (if asked) into DIR, as one set.
    ///
    /// The files are written into a hidden staging directory beside DIR and swapped in only when
    /// all of them are complete: DIR then holds exactly this run's files, and a failed or
    /// interrupted run (Ctrl-C, SIGTERM: exit status 130) leaves DIR as it was. DIR may be
    /// missing (it is created), empty, or hold nothing but files of these four names (a
    /// previous run); anything else in it is refused before the run starts, and nothing is
    /// deleted. A progress bar is drawn when stderr is a terminal.
    Run {
        /// The scene file (TOML; `saltation scene --template` prints one).
        scene: PathBuf,
        /// Output directory DIR: created if missing; replaced if it holds only a previous
        /// run's files; refused (before the run) if it holds anything else or is a file.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Override the scene's seed.
        #[arg(long, allow_negative_numbers = true, value_parser = whole)]
        seed: Option<u64>,
    },
    /// Scene utilities.
    Scene {
        /// Print a commented default scene (the paper's run C-3, one grain).
        #[arg(long, conflicts_with = "check")]
        template: bool,
        /// Check a scene file and print what is wrong with it (exit 1), or "ok".
        #[arg(long)]
        check: Option<PathBuf>,
    },
    /// Dimensionless numbers of a grain and flow (SI in, SI out).
    Numbers {
        /// Grain diameter D (m).
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        diameter: f64,
        /// Grain density ρs (kg/m³).
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        density: f64,
        /// Shear velocity u* (m/s).
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        shear_velocity: Option<f64>,
        /// Critical shear velocity u*c (m/s); default from van Rijn's Shields curve.
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        critical_shear_velocity: Option<f64>,
        /// Flume width B (m), with --depth and --slope: u* = √(g R_h S0).
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        flume_width: Option<f64>,
        /// Flow depth H (m).
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        depth: Option<f64>,
        /// Bed slope S0.
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        slope: Option<f64>,
        /// Print JSON (the only format; kept for scripts).
        #[arg(long)]
        json: bool,
    },
    /// Analyse measured grain–grain collisions (the paper's Eqs. 4–10): adjust momentum,
    /// compute Φ and β, fit their laws.
    Calibrate {
        /// The measurements (CSV: id, dt, m (optional), d, rho_s, rho_f, xa, za, xb, zb, uai,
        /// wai, ubi, wbi, uaf, waf, ubf, wbf; SI).
        file: PathBuf,
        /// Output directory for calibration.json, collisions_analysed.csv, collision.toml and the
        /// figures k.png, phi.png, beta.png, beta_fits.png, written as one set like `run --out`: created if
        /// missing, replaced if it holds only these files, refused if it holds anything else.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Keep collisions with every |k| at most this (the paper: 0.5).
        #[arg(long, allow_negative_numbers = true, default_value_t = 0.5, value_parser = number)]
        k_threshold: f64,
        /// The fit reported as `beta`: `corrected` for the measurement noise (indirect
        /// inference, docs/model.md §8) or `naive` (the measured β as they are).
        #[arg(long, default_value = "corrected", value_parser = ["corrected", "naive"])]
        method: String,
        /// The multiplicative velocity noise, if known (default: estimated from the k factors).
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        noise: Option<f64>,
        /// Bootstrap resamples of the 95 % intervals: 0 (none) or 100 … 100 000.
        #[arg(long, allow_negative_numbers = true, default_value_t = 1000, value_parser = whole_or("0 (no intervals) or a whole number in [100, 100000]"))]
        resamples: usize,
        /// Seed of the bootstrap and of the corrected fit's simulation.
        #[arg(long, allow_negative_numbers = true, default_value_t = 1, value_parser = whole)]
        seed: u64,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Write synthetic collision measurements to stdout (CSV): from the forward model (--n), or
    /// filmed from a simulated run's collisions.csv (--from-run DIR).
    SynthCollisions {
        /// Number of collisions (from the forward model).
        #[arg(
            long,
            required_unless_present = "from_run",
            conflicts_with = "from_run",
            allow_negative_numbers = true,
            value_parser = whole_in(1, saltation::studies::synth::SYNTH_MAX)
        )]
        n: Option<usize>,
        /// Seed (of the noise, and of the forward model's draws).
        #[arg(long, allow_negative_numbers = true, default_value_t = 1, value_parser = whole)]
        seed: u64,
        /// Multiplicative velocity noise (standard deviation), default 0.
        #[arg(long, allow_negative_numbers = true, default_value_t = 0.0, value_parser = number)]
        noise: f64,
        /// A `saltation run --out` directory (collisions.csv, summary.json) of a scene with a
        /// collision model: film its collisions of equal grains.
        #[arg(long, value_name = "DIR")]
        from_run: Option<PathBuf>,
        /// Time between the two frames with --from-run (s; default 1/30 s); the contact is
        /// halfway. Only with --from-run (the forward model of --n draws its own).
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        dt: Option<f64>,
    },
    /// Measure the speed/accuracy trade (work–precision) of every integrator.
    Accuracy {
        /// Output directory (work_precision.png, work_precision.csv, accuracy.md,
        /// accuracy.json), written as one set like `run --out`: created if missing, replaced
        /// if it holds only these files, refused if it holds anything else.
        #[arg(long, value_name = "DIR", default_value = "figures/accuracy")]
        out: PathBuf,
        /// Fewer settings and shorter runs.
        #[arg(long)]
        quick: bool,
    },
    /// Regenerate the paper's Figs. 11–13 and the fits of Eqs. 15–16, single vs multi.
    Reproduce {
        /// Output directory. Its fig11.png, fig12.png, fig13.png, fig_published.png, report.json
        /// and report.md are replaced only once all six were produced (an interrupted or failed run replaces
        /// none); everything else in it (e.g. figures/accuracy/) is left alone.
        #[arg(long, value_name = "DIR", default_value = "figures")]
        out: PathBuf,
        /// Seed of every run.
        #[arg(long, allow_negative_numbers = true, default_value_t = 1, value_parser = whole)]
        seed: u64,
        /// A reduced matrix for smoke tests: 9 conditions (8 of the regression matrix, D = 4
        /// and 6 mm of s = 1.78 at T* = 1, 2, 4, 8, and run C-3), each run single and multi
        /// for 3 s of simulated time. Eight, so that the fits (3 coefficients) survive a few
        /// runs stopped by a runaway of the uncapped β.
        #[arg(long)]
        quick: bool,
        /// Cap β (default: the paper's lognormal, uncapped).
        #[arg(long, allow_negative_numbers = true, value_parser = number)]
        beta_max: Option<f64>,
        /// Seeds per run (seed, seed + 1, …): each condition's statistics are means over its
        /// seeds, and the fits and the multi/single ratios get 95 % bootstrap intervals over
        /// seeds (at least 4 seeds for an interval; 6, the default, cover at about 92-93 %,
        /// 8 at 94 %; report.md quotes the coverage it measures).
        #[arg(long, allow_negative_numbers = true, default_value_t = saltation::studies::reproduce::DEFAULT_SEEDS, value_parser = whole_in(1, 1000))]
        seeds: usize,
        /// Run a named reading of the paper's text instead of the default model (the readings
        /// of `saltation study readings`, docs/model.md §5.4); the report says which.
        #[arg(long, value_name = "NAME", value_parser = clap::builder::PossibleValuesParser::new(saltation::studies::readings::NAMES))]
        preset: Option<String>,
    },
    /// Studies of why our heights differ from the paper's: `readings` (the matrix under each
    /// reading of the paper's text) and `sensitivity` (Morris screening of the cited
    /// single-grain and bed choices at run C-3).
    Study {
        /// Which study.
        #[command(subcommand)]
        which: StudyCommand,
    },
    /// Run a sweep: a base scene over axes of scene keys × seeds, each run in DIR/runs/<id>/.
    ///
    /// The sweep file names a base scene (`base = "scene.toml"`, relative to the sweep file, or
    /// an inline [scene]), `seeds` (a count or a list), and [axes] of dotted scene keys
    /// (`"grains.diameter" = [0.004, 0.006]`, the derived `t_star = [1, 4]`) or [[points]].
    /// Every point is validated before anything runs. Each run is written as one set
    /// (scene.toml, summary.json or failure.json, and with `records = true` its CSV files);
    /// a run already in DIR is skipped, so a killed sweep resumes. `saltation merge DIR` then
    /// gathers the runs. On Ctrl-C the runs in progress are dropped (exit status 130) and the
    /// complete ones kept.
    Sweep {
        /// The sweep file (TOML).
        file: PathBuf,
        /// Output directory: created if missing; its sweep.json must be this sweep's. Needed
        /// to run; with --check, optional (given, its state is checked too).
        #[arg(long, value_name = "DIR", required_unless_present = "check")]
        out: Option<PathBuf>,
        /// Run only shard K of N (runs whose index is K mod N), K in 0..N. Default: from
        /// SLURM_ARRAY_TASK_ID/_MIN/_MAX (or _COUNT) inside a Slurm job array, else all runs.
        #[arg(long, value_name = "K/N", allow_hyphen_values = true)]
        shard: Option<String>,
        /// Worker threads (default: one per core). Results do not depend on it.
        #[arg(long, allow_negative_numbers = true, value_name = "J", value_parser = whole_in(1, MAX_THREADS))]
        threads: Option<usize>,
        /// Check the sweep file and print its points and runs without running anything; with
        /// --out, also whether DIR is new or holds this sweep (and how many runs are done).
        #[arg(long)]
        check: bool,
    },
    /// Gather a sweep's runs: DIR/runs.csv (one row per run), DIR/points.csv (per point: mean
    /// over seeds with a 95 % bootstrap interval resampling seeds) and, with --fit, DIR/fits.json.
    ///
    /// Refuses a directory with missing runs or runs that do not match its sweep.json, naming
    /// them. The bootstrap is seeded: merging twice gives the same bytes.
    Merge {
        /// The sweep's output directory.
        dir: PathBuf,
        /// Fit a power law a·D*^b·T*^c (Eqs. 15–16's form) of this statistic (a column of
        /// runs.csv, e.g. stats.sh_over_d.mean) over the points, with bootstrap intervals over
        /// seeds. May be repeated.
        #[arg(long, value_name = "STATISTIC")]
        fit: Vec<String>,
        /// Bootstrap resamples.
        #[arg(long, allow_negative_numbers = true, default_value_t = saltation::analysis::bootstrap::DEFAULT_RESAMPLES, value_parser = whole_or("a whole number in [100, 100000]"))]
        resamples: usize,
        /// Seed of the bootstrap.
        #[arg(long, allow_negative_numbers = true, default_value_t = saltation::analysis::bootstrap::DEFAULT_SEED, value_parser = whole)]
        bootstrap_seed: u64,
        /// Check these options against the sweep file SWEEP before its runs exist (what a job
        /// script does before it queues them: `examples/slurm/submit.sh`): each --fit against
        /// the statistics the sweep's runs will have, --resamples against its range. Reads
        /// and writes nothing in DIR.
        #[arg(long, value_name = "SWEEP")]
        check: Option<PathBuf>,
    },
    /// Print the help of saltation, or of a command (`saltation help run`).
    Help {
        /// The command to describe.
        command: Vec<String>,
    },
}

fn main() -> ExitCode {
    // A closed stdout (`saltation synth-collisions … | head -1`) ends the program quietly, as
    // it does any Unix filter, instead of an error (or a panic of `println!`) on the next
    // write: Rust ignores SIGPIPE unless told otherwise (trial 13).
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: setting a signal's disposition to its default before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => match one_line(&e) {
            Some(msg) => {
                eprintln!("saltation: error: {msg}");
                return ExitCode::FAILURE;
            }
            None => e.exit(),
        },
    };
    if let Err(e) = ctrlc::set_handler(on_signal) {
        eprintln!(
            "saltation: warning: cannot catch Ctrl-C/SIGTERM ({e}); an interrupted run may leave \
             a hidden staging directory behind"
        );
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is::<Interrupted>() => {
            eprintln!("saltation: {e}");
            ExitCode::from(130)
        }
        // Where SIGPIPE is not reset: a write to a closed stdout ends quietly too.
        Err(e) if broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("saltation: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// An integer flag's value: a whole number in [0, 2^64); the flag's own range, if
/// narrower, is checked with the command. Given as the parser of every integer flag, so that
/// `--seed -1` or `--seeds 1e300` gets one line naming the flag, the value and what is allowed
/// ([`one_line`]), not clap's usage error (trial 13).
fn whole(s: &str) -> Result<u64, String> {
    s.parse::<u64>()
        .map_err(|_| "must be a whole number in [0, 2^64)".to_string())
}

/// [`whole`] for a flag whose range is `[lo, hi]`, named in the refusal of a value outside
/// it or not a whole number (`--n -1`: "must be in [1, 10000000]").
fn whole_in(lo: usize, hi: usize) -> impl Fn(&str) -> Result<usize, String> + Clone {
    move |s| match s.parse::<usize>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        Ok(_) => Err(format!("must be in [{lo}, {hi}]")),
        Err(_) => Err(format!("must be a whole number in [{lo}, {hi}]")),
    }
}

/// [`whole`] for a flag whose range the command checks with its own message: a value that is
/// not a whole number is refused saying what is allowed (`allowed`, after "must be").
fn whole_or(allowed: &'static str) -> impl Fn(&str) -> Result<usize, String> + Clone {
    move |s| s.parse::<usize>().map_err(|_| format!("must be {allowed}"))
}

/// A number flag's value (`f64`, as Rust reads it: `inf` and `nan` too, which the command
/// then checks against the flag's range): a word is refused as not a number, not with the
/// parser's "invalid float literal" (trial 14).
fn number(s: &str) -> Result<f64, String> {
    s.parse::<f64>()
        .map_err(|_| "must be a number (as 0.5, 1e-6 or inf)".to_string())
}

/// A flag's value that clap refused, as the other refusals are worded: one line, `--flag =
/// value: what is allowed` (exit status 1). `None` for clap's other errors (an unknown flag, a
/// missing argument, `--help`), which keep clap's own message.
fn one_line(e: &clap::Error) -> Option<String> {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    let text = |k: ContextKind| match e.get(k) {
        Some(ContextValue::String(s)) => Some(s.clone()),
        _ => None,
    };
    let arg = text(ContextKind::InvalidArg)?;
    let flag = arg.split_whitespace().next()?.to_string();
    let value = text(ContextKind::InvalidValue)?;
    if value.is_empty() {
        // No value given ("a value is required"): clap's usage message (trial 14).
        return None;
    }
    let value = saltation::scene::clip(&value, saltation::scene::MAX_ECHO_CHARS);
    match e.kind() {
        ErrorKind::ValueValidation => {
            let why = std::error::Error::source(e).map(|s| s.to_string())?;
            Some(format!("{flag} = {value}: {why}"))
        }
        ErrorKind::InvalidValue => match e.get(ContextKind::ValidValue) {
            Some(ContextValue::Strings(v)) if !v.is_empty() => {
                Some(format!("{flag} = {value}: must be one of {}", v.join(", ")))
            }
            _ => None,
        },
        _ => None,
    }
}

/// Whether `e` comes from writing to a closed pipe.
fn broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            || c.downcast_ref::<csv::Error>().is_some_and(|c| {
                matches!(c.kind(), csv::ErrorKind::Io(io) if io.kind() == std::io::ErrorKind::BrokenPipe)
            })
    })
}

/// The run was stopped by SIGINT or SIGTERM (exit status 130).
#[derive(Debug)]
struct Interrupted {
    /// What became of the outputs.
    note: &'static str,
}

impl Interrupted {
    /// A command that writes one set.
    const ONE_SET: Interrupted = Interrupted {
        note: "the output directory was left as it was",
    };
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted; {}", self.note)
    }
}

impl std::error::Error for Interrupted {}

/// What the SIGINT/SIGTERM handler must know.
struct SignalState {
    /// The set being written: its staging directory (and the directories made for it)
    /// removed on a signal.
    staging: Option<saltation::io::Abandon>,
    /// A simulation that stops by itself when cancelled (`run`): the first signal cancels it
    /// and the main thread cleans up; a second one exits at once.
    cooperative: Option<Arc<Progress>>,
    /// A signal arrived.
    interrupted: bool,
    /// The set is in place: a signal now changes nothing.
    finished: bool,
}

static SIGNAL: Mutex<SignalState> = Mutex::new(SignalState {
    staging: None,
    cooperative: None,
    interrupted: false,
    finished: false,
});

fn signal_state() -> MutexGuard<'static, SignalState> {
    SIGNAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// SIGINT/SIGTERM (on the handler's own thread): cancel a cooperative simulation, or remove
/// the staging directory and exit with 130. Holding the lock, it waits for a commit in
/// progress to end, and after a commit it does nothing.
fn on_signal() {
    let mut s = signal_state();
    if s.finished {
        return;
    }
    let first = !s.interrupted;
    s.interrupted = true;
    if let (true, Some(p)) = (first, &s.cooperative) {
        p.cancel();
        return;
    }
    match s.staging.take() {
        Some(set) => {
            remove_tree(set.staging());
            set.remove_created();
            eprintln!("saltation: interrupted; the output directory was left as it was");
        }
        None => eprintln!("saltation: interrupted"),
    }
    std::process::exit(130);
}

/// Removes a directory tree, retrying while the main thread may still be adding to it.
fn remove_tree(dir: &Path) {
    for _ in 0..50 {
        match std::fs::remove_dir_all(dir) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                std::thread::sleep(Duration::from_millis(10))
            }
            _ => return,
        }
    }
}

/// An output set known to the signal handler, which removes its staging directory on
/// SIGINT/SIGTERM; dropped uncommitted, it removes it itself.
struct Staged(Option<OutputSet>);

impl Staged {
    /// Makes the set (checking the output directory before any work) and registers it, under
    /// the handler's lock so that no signal falls between the two.
    fn create(
        make: impl FnOnce() -> Result<OutputSet, saltation::io::OutputError>,
    ) -> anyhow::Result<Self> {
        let mut s = signal_state();
        let set = make()?;
        s.staging = Some(set.abandon());
        Ok(Self(Some(set)))
    }

    fn set(&self) -> &OutputSet {
        self.0.as_ref().expect("a set until committed")
    }

    fn dir(&self) -> &Path {
        self.set().dir()
    }

    /// Puts the set in place, unless a signal came first.
    fn commit(mut self) -> anyhow::Result<()> {
        let set = self.0.take().expect("a set until committed");
        let mut s = signal_state();
        s.staging = None;
        if s.interrupted {
            drop(set);
            return Err(Interrupted::ONE_SET.into());
        }
        set.commit()?;
        s.finished = true;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if let Some(set) = self.0.take() {
            // Under the lock, so that a signal cannot exit between the two.
            let mut s = signal_state();
            s.staging = None;
            drop(set);
            drop(s);
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::BenchProblem {
            problem,
            integrator,
            rtol,
            atol,
            dt,
            repeat,
            json: _,
        } => {
            let method = method_choice(&integrator, rtol, atol, dt)?;
            // At most 10⁸ solves (about 20 minutes of the slowest canonical solve here);
            // 10¹⁴ ran until interrupted (a new user's trial).
            const REPEAT_MAX: usize = 100_000_000;
            if let Some(n) = repeat.filter(|n| !(1..=REPEAT_MAX).contains(n)) {
                anyhow::bail!(
                    "--repeat = {n}: must be in [1, {REPEAT_MAX}] (leave it out for one untimed solve)"
                );
            }
            let out = match repeat {
                Some(n) => canonical::solve_timed(problem, method, n)?,
                None => canonical::solve(problem, method)?,
            };
            println!("{}", serde_json::to_string(&out)?);
            Ok(())
        }
        Command::Run { scene, out, seed } => run_scene(&scene, &out, seed),
        Command::Scene { template, check } => {
            if template {
                print!("{TEMPLATE}");
            }
            if let Some(path) = &check {
                load_scene(path, None)?;
                println!("ok");
            }
            if !template && check.is_none() {
                anyhow::bail!("give --template or --check FILE");
            }
            Ok(())
        }
        Command::Numbers {
            diameter,
            density,
            shear_velocity,
            critical_shear_velocity,
            flume_width,
            depth,
            slope,
            json: _,
        } => {
            let v = saltation::embed::numbers(
                diameter,
                density,
                shear_velocity,
                critical_shear_velocity,
                flume_width,
                depth,
                slope,
            )?;
            println!("{}", serde_json::to_string(&v)?);
            Ok(())
        }
        Command::Accuracy { out, quick } => {
            let staged = Staged::create(|| OutputSet::replace(&out, ACCURACY_FILES))?;
            let t = Instant::now();
            let s = saltation::studies::accuracy::study(staged.dir(), quick)?;
            staged.commit()?;
            eprintln!(
                "saltation: {} points in {:.1} s; sampling error of mean SH {:.2} %, crossover rtol {}; wrote {}",
                s.rows.len(),
                t.elapsed().as_secs_f64(),
                100.0 * s.sampling_error,
                s.crossover_rtol
                    .map_or_else(|| "none in the sweep".to_string(), |r| format!("{r:e}")),
                out.display()
            );
            Ok(())
        }
        Command::Calibrate {
            file,
            out,
            k_threshold,
            method,
            noise,
            resamples,
            seed,
            json,
        } => {
            use saltation::analysis::calibration as cal;
            if !(k_threshold.is_finite() && k_threshold > 0.0) {
                anyhow::bail!(
                    "--k-threshold = {}: must be a finite number > 0",
                    num(k_threshold)
                );
            }
            if let Some(x) = noise {
                if !(x.is_finite() && (0.0..=0.5).contains(&x)) {
                    anyhow::bail!("--noise = {}: must be a number in [0, 0.5]", num(x));
                }
            }
            {
                use saltation::analysis::bootstrap::{RESAMPLES_MAX, RESAMPLES_MIN};
                // 0: no intervals; else as `merge` (trial 10: 1 resample printed a
                // zero-width "95 %" interval that excluded its own estimate).
                if resamples != 0 && !(RESAMPLES_MIN..=RESAMPLES_MAX).contains(&resamples) {
                    anyhow::bail!(
                        "--resamples = {resamples}: must be 0 (no intervals) or in \
                         [{RESAMPLES_MIN}, {RESAMPLES_MAX}]"
                    );
                }
            }
            let mut opts = cal::Options::new(k_threshold, 9.81);
            opts.method = if method == "naive" {
                cal::Method::Naive
            } else {
                cal::Method::Corrected
            };
            opts.noise = noise;
            opts.eiv.seed = seed;
            opts.bootstrap = (resamples > 0).then_some(saltation::analysis::bootstrap::Bootstrap {
                resamples,
                seed,
                level: 0.95,
            });
            let staged = out
                .as_deref()
                .map(|d| Staged::create(|| OutputSet::replace(d, CALIBRATE_FILES)))
                .transpose()?;
            let (rows, bad) = cal::read_csv(&file)?;
            for b in &bad {
                eprintln!(
                    "saltation: {}: line {}: {} (row not used)",
                    file.display(),
                    b.line,
                    b.reason
                );
            }
            let c = cal::calibrate_with(&rows, bad, &opts)?;
            if let Some(staged) = staged {
                saltation::io::write_calibration_into(staged.set(), &c)?;
                staged.commit()?;
            }
            let j = saltation::embed::calibration_json(&c);
            if json {
                println!("{j}");
            } else {
                let ci = |v: &serde_json::Value| match (v[0].as_f64(), v[1].as_f64()) {
                    (Some(lo), Some(hi)) => format!(" [{lo:.3}, {hi:.3}]"),
                    _ => String::new(),
                };
                println!(
                    "{} rows, {} kept; k within ±0.5: {:.1} %, ±1: {:.1} %; noise {:.4}{}; beta lognormal ({}) mu_ln = {:.3} ± {:.3}{}, sigma_ln = {:.3} ± {:.3}{} ({} censored, share {:.3}{}); naive mu_ln = {:.3}, sigma_ln = {:.3}; angle chi2 = {:.2}, dof {}, p = {:.3}",
                    c.n_rows, c.n_kept, 100.0 * c.k_share_05, 100.0 * c.k_share_1,
                    c.noise.sigma, if c.noise.given { " (given)" } else { " (estimated from k)" },
                    method, c.beta.mu_ln, c.beta.se_mu, ci(&j["beta"]["mu_ln_ci"]),
                    c.beta.sigma_ln, c.beta.se_sigma, ci(&j["beta"]["sigma_ln_ci"]),
                    c.beta.n_censored, c.censored_share, ci(&j["beta"]["censored_share_ci"]),
                    c.beta_naive.mu_ln, c.beta_naive.sigma_ln,
                    c.angle.chi2, c.angle.dof, c.angle.p_value
                );
            }
            Ok(())
        }
        Command::SynthCollisions {
            n,
            seed,
            noise,
            from_run,
            dt,
        } => {
            if !(noise.is_finite() && (0.0..=0.5).contains(&noise)) {
                anyhow::bail!("--noise = {}: must be a number in [0, 0.5]", num(noise));
            }
            // Trial 14: with --n a given --dt was ignored in silence.
            if let (Some(dt), None) = (dt, &from_run) {
                anyhow::bail!(
                    "--dt = {}: applies to films of a run (--from-run DIR) only; the forward model of --n draws its own",
                    num(dt)
                );
            }
            let dt = dt.unwrap_or(1.0 / 30.0);
            if !(dt.is_finite() && dt > 0.0 && dt <= 1.0) {
                anyhow::bail!("--dt = {}: must be a number in (0, 1] s", num(dt));
            }
            let rows = match from_run {
                Some(dir) => {
                    let film = saltation::studies::synth::Film {
                        dt,
                        noise,
                        seed,
                        gravity: 9.81,
                    };
                    let (rows, unequal) = saltation::studies::synth::from_run(&dir, &film)?;
                    if unequal > 0 {
                        eprintln!("saltation: {unequal} collisions of unequal grains not filmed");
                    }
                    rows
                }
                None => {
                    let n = n.unwrap_or(0);
                    let max = saltation::studies::synth::SYNTH_MAX;
                    if !(1..=max).contains(&n) {
                        anyhow::bail!("--n = {n}: must be in [1, {max}]");
                    }
                    saltation::studies::synth::synthesize(n, seed, noise, 9.81)
                }
            };
            let mut w = csv::Writer::from_writer(std::io::stdout().lock());
            for r in rows {
                w.serialize(r)?;
            }
            w.flush()?;
            Ok(())
        }
        Command::Reproduce {
            out,
            seed,
            quick,
            beta_max,
            seeds,
            preset,
        } => {
            if !(1..=1000).contains(&seeds) {
                anyhow::bail!("--seeds = {seeds}: must be in [1, 1000]");
            }
            seed_range(seed, seeds as u64)?;
            // `inf` is no cap, as in a scene.
            let beta_max = beta_max.filter(|b| *b != f64::INFINITY);
            if let Some(b) = beta_max {
                let (lo, hi) = saltation::scene::limits::BETA_MAX;
                if !(b.is_finite() && (lo..=hi).contains(&b)) {
                    anyhow::bail!(
                        "--beta-max = {}: must be in [{lo:e}, {hi:e}], or inf (no cap), as collision.beta_max", num(b)
                    );
                }
            }
            if let (Some(name), Some(_)) = (&preset, beta_max) {
                if saltation::studies::readings::preset(name).is_some_and(|r| {
                    r.overrides
                        .iter()
                        .any(|(k, _)| k.starts_with("collision.beta"))
                }) {
                    anyhow::bail!(
                        "--preset {name} sets β itself; leave out --beta-max (or choose a preset that does not set β)"
                    );
                }
            }
            let staged = Staged::create(|| OutputSet::merge(&out, REPRODUCE_FILES))?;
            let opts = saltation::studies::reproduce::Options {
                out: staged.dir().to_path_buf(),
                seed,
                quick,
                beta_max,
                seeds,
                bootstrap: Default::default(),
                reading: preset
                    .as_deref()
                    .and_then(saltation::studies::readings::preset),
                readings_dir: Some(out.join("readings")),
            };
            let r = if std::io::stderr().is_terminal() {
                let bar = Bar::new("reproduce");
                saltation::studies::reproduce::reproduce_with_progress(&opts, &bar)?
            } else {
                saltation::studies::reproduce::reproduce(&opts)?
            };
            staged.commit()?;
            eprintln!(
                "saltation: {} conditions in {:.1} s; SH/D mean fit a = {:.3}, b = {:.3}, c = {:.3} \
                 (paper 1.112, 0.325, 0.511); multi/single SH {:.2}; wrote {}",
                r.runs.len(),
                r.wall_seconds,
                r.fits.sh_mean.a,
                r.fits.sh_mean.b,
                r.fits.sh_mean.c,
                r.single_vs_multi.sh_mean.mean,
                out.display()
            );
            Ok(())
        }
        Command::Study { which } => study(which),
        Command::Sweep {
            file,
            out,
            shard,
            threads,
            check,
        } => sweep(&file, out.as_deref(), shard.as_deref(), threads, check),
        Command::Merge {
            dir,
            fit,
            resamples,
            bootstrap_seed,
            check,
        } => {
            use saltation::analysis::bootstrap::{RESAMPLES_MAX, RESAMPLES_MIN};
            if !(RESAMPLES_MIN..=RESAMPLES_MAX).contains(&resamples) {
                anyhow::bail!(
                    "--resamples = {resamples}: must be in [{RESAMPLES_MIN}, {RESAMPLES_MAX}]"
                );
            }
            if let Some(file) = check {
                use saltation::studies::sweep::Sweep;
                let sweep =
                    Sweep::from_path(&file).with_context(|| format!("{}", file.display()))?;
                saltation::studies::merge::check_fits(&sweep, &fit)?;
                println!(
                    "ok: merge options for {} ({} fits, {resamples} resamples)",
                    file.display(),
                    fit.len()
                );
                return Ok(());
            }
            let boot = saltation::analysis::bootstrap::Bootstrap {
                resamples,
                seed: bootstrap_seed,
                ..Default::default()
            };
            let m = saltation::studies::merge::merge(&dir, &fit, &boot)?;
            eprintln!(
                "saltation: merged {} runs ({} failed) of {} points -> {}",
                m.runs,
                m.failed,
                m.points,
                dir.join("runs.csv").display()
            );
            for f in &m.fits {
                let iv = |i: Option<saltation::analysis::bootstrap::Interval>| {
                    i.map_or_else(
                        || "(no interval: fewer than 4 seeds)".to_string(),
                        |i| format!("[{:.3}, {:.3}]", i.lo, i.hi),
                    )
                };
                let sp = f.seeds_per_point;
                let per_point = if sp.min == f.fit.seeds && sp.max == f.fit.seeds {
                    String::new()
                } else if sp.min == sp.max {
                    format!("; {} with the statistic at each point", sp.min)
                } else {
                    format!("; {}–{} with the statistic at a point", sp.min, sp.max)
                };
                eprintln!(
                    "saltation: {} = {:.4} D*^{:.3} T*^{:.3}; 95 % intervals a {}, b {}, c {} ({} points, {} seeds{per_point})",
                    f.statistic, f.fit.fit.a, f.fit.fit.b, f.fit.fit.c,
                    iv(f.fit.a), iv(f.fit.b), iv(f.fit.c), f.points_used, f.fit.seeds
                );
            }
            Ok(())
        }
        Command::Help { command } => {
            let mut cmd = Cli::command();
            cmd.build();
            let mut c = &cmd;
            for name in &command {
                c = c.find_subcommand(name).ok_or_else(|| {
                    anyhow::anyhow!("no command `{name}`: `saltation --help` lists them")
                })?;
            }
            match c.clone().print_long_help() {
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
                _ => Ok(()),
            }
        }
    }
}

/// Most worker threads `sweep --threads` takes (far above any machine's cores; a larger
/// number only spawns threads).
const MAX_THREADS: usize = 1024;

fn sweep(
    file: &Path,
    out: Option<&Path>,
    shard: Option<&str>,
    threads: Option<usize>,
    check: bool,
) -> anyhow::Result<()> {
    use saltation::studies::sweep::{execute, Shard, Sweep, SweepError};
    let sweep = Sweep::from_path(file).with_context(|| format!("{}", file.display()))?;
    let shard = match shard {
        Some(s) => Shard::parse(s).map_err(|e| anyhow::anyhow!("--{e}"))?,
        None => Shard::from_slurm(|v| std::env::var(v).ok())?.unwrap_or(Shard::ALL),
    };
    match threads {
        Some(j) if !(1..=MAX_THREADS).contains(&j) => {
            anyhow::bail!("--threads = {j}: must be in [1, {MAX_THREADS}]")
        }
        _ => {}
    }
    if check {
        let resumes = match out {
            Some(out) => Some(saltation::studies::sweep::check_dir(&sweep, out)?),
            None => None,
        };
        for p in &sweep.points {
            println!("point {}: {}", p.index, p.label());
        }
        let mine = sweep.shard(shard).count();
        let state = match (out, resumes) {
            (Some(out), Some(true)) => {
                let done = saltation::studies::sweep::complete_count(&sweep, out, shard);
                format!(
                    "; {} holds this sweep: {done} of the shard's {mine} runs complete (skipped), {} to run",
                    out.display(),
                    mine - done
                )
            }
            (Some(out), _) => format!("; {} is new", out.display()),
            (None, _) => String::new(),
        };
        println!(
            "ok: {} points × {} seeds = {} runs; shard {shard}: {mine} runs{state}",
            sweep.points.len(),
            sweep.seeds.len(),
            sweep.runs.len(),
        );
        return Ok(());
    }
    let out = out.expect("clap requires --out unless --check");
    let progress = Arc::new(Progress::new());
    signal_state().cooperative = Some(Arc::clone(&progress));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()?;
    let start = Instant::now();
    let result = pool.install(|| {
        if std::io::stderr().is_terminal() {
            execute(&sweep, out, shard, &Bar::new("sweep"), &progress)
        } else {
            execute(
                &sweep,
                out,
                shard,
                &saltation::studies::NoProgress,
                &progress,
            )
        }
    });
    let r = match result {
        Err(SweepError::Cancelled) => {
            return Err(Interrupted {
                note: "the runs completed so far are kept; run the sweep again to resume",
            }
            .into())
        }
        r => r?,
    };
    eprintln!(
        "saltation: shard {shard}: {} runs, {} complete before, {} run now ({} failed) in {:.1} s -> {}",
        r.runs,
        r.skipped,
        r.done + r.failed,
        r.failed,
        start.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

fn load_scene(path: &Path, seed: Option<u64>) -> anyhow::Result<Scene> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read scene {}", path.display()))?;
    let mut file =
        saltation::scene::SceneFile::parse(&text).with_context(|| format!("{}", path.display()))?;
    file.resolve_paths(path.parent().unwrap_or(Path::new(".")));
    if let Some(s) = seed {
        file.seed = Some(s);
    }
    let scene = file
        .validate()
        .with_context(|| format!("{}", path.display()));
    drop((text, file));
    release_free_memory();
    scene
}

/// A note on standard error when the flow is below the threshold of motion of the released
/// grains (u* < u*c, T* < 0): the run is valid, but its hops are not saltation driven by the
/// flow, only the releases (and relaunches) falling back to the bed, which a reader of its
/// statistics should know (found by a sweep of random geometric-bed scenes: all counted hops
/// of such runs were bounces in the valleys between bed grains). Each grain is judged by its
/// own u*c: the scene's (`flow.critical_shear_velocity` or van Rijn's for `[grains]`) for a
/// grain of `[grains]`'s size and density, van Rijn's for a listed grain of its own (trial 7:
/// the note had judged `[grains]`'s grain even when no such grain was released).
/// Speeds to 4 significant digits (`{:.4}` printed u* = 1e-7 m/s as 0.0000; trial 16).
fn below_threshold_note(scene: &saltation::scene::Scene) {
    use saltation::physics::numbers::critical_shear_velocity_van_rijn;
    use saltation::scene::sig;
    let us = scene.flow.shear_velocity;
    let usc_of = |g: &saltation::physics::Grain| {
        if *g == scene.grain {
            (
                scene.critical_shear_velocity,
                scene.critical_shear_velocity_source,
            )
        } else {
            (
                critical_shear_velocity_van_rijn(g, &scene.fluid),
                "van_rijn_1984",
            )
        }
    };
    let first = scene.grain_of(0);
    let (mut below, mut one_kind) = (0usize, true);
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for i in 0..scene.count {
        let g = scene.grain_of(i);
        one_kind &= g == first;
        let (usc, _) = usc_of(&g);
        if us < usc {
            below += 1;
            (lo, hi) = (lo.min(usc), hi.max(usc));
        }
    }
    if below == 0 {
        return;
    }
    let what = "the flow cannot set it in motion: its hops are released and relaunched grains falling back to the bed and bouncing, not saltation";
    if one_kind {
        let (usc, source) = usc_of(&first);
        // As many digits as tell the two apart (trial 17: just below the threshold "u* = 0.014
        // m/s is below … u*c = 0.014 m/s (T* = -0.00"), and T* to two significant digits.
        let digits = (4..=17).find(|&d| sig(us, d) != sig(usc, d)).unwrap_or(17);
        eprintln!(
            "saltation: note: u* = {} m/s is below the grain's critical shear velocity u*c = {} m/s (T* = {}, {source}): {what}",
            sig(us, digits),
            sig(usc, digits),
            sig((us / usc).powi(2) - 1.0, 2)
        );
    } else {
        // One value when the grains below share it (trial 17: "0.1048–0.1048 m/s").
        let (lo, hi) = (sig(lo, 4), sig(hi, 4));
        let range = if below == 1 {
            format!("its u*c {lo} m/s")
        } else if lo == hi {
            format!("their u*c {lo} m/s, each grain's own")
        } else {
            format!("their u*c {lo}–{hi} m/s, each grain's own")
        };
        eprintln!(
            "saltation: note: u* = {} m/s is below the critical shear velocity of {below} of the {} grains ({range}): for those {what}",
            sig(us, 4),
            scene.count,
        );
    }
}

/// Hands the allocator's free memory back to the system (glibc: `malloc_trim(0)`, which
/// releases free pages in the middle of the heap too, not only at its top).
fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `malloc_trim` only walks the allocator's own free lists.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// Bytes of `hops.csv`'s (and `trajectories.csv`'s) rows `saltation run` holds in memory
/// before spilling them to the staging directory (the writer's default is 8 MB). Memory
/// (issue 12): the hop rows were 8.8 MB of the 30 000-grain strip's heap at its peak (1 s,
/// 69 383 hops, about 240 B a row); 1 MB makes 17 spill files there, merged at the end (a
/// 16 kB read buffer each), the same bytes.
const RUN_SPILL_BUDGET: usize = 1 << 20;

fn run_scene(path: &Path, out: &Path, seed: Option<u64>) -> anyhow::Result<()> {
    let scene = load_scene(path, seed)?;
    below_threshold_note(&scene);
    // The output directory is checked, and the staging directory made, before simulating.
    let staged = Staged::create(|| OutputSet::replace(out, RUN_FILES))?;
    let progress = Arc::new(Progress::new());
    signal_state().cooperative = Some(Arc::clone(&progress));
    let start = Instant::now();
    // The records are streamed into the staging directory as the run produces them.
    let mut writer =
        saltation::io::RunWriter::new(staged.set(), &scene)?.with_spill_budget(RUN_SPILL_BUDGET);
    let stats = match simulate_with_bar(&scene, &progress, &mut writer) {
        Err(SimError::Cancelled) => return Err(Interrupted::ONE_SET.into()),
        r => r?,
    };
    let wall = start.elapsed().as_secs_f64();
    let summary = writer.finish(stats.clone(), wall)?;
    staged.commit()?;
    let c = summary.counters.run;
    if let Some(note) = lasting_note(&stats) {
        eprintln!("{note}");
    }
    eprintln!(
        "saltation: {} grain{}, {} hops ({} counted), {} grain-grain collisions, {} relaunches, {} surface hits, {:.3} s -> {}",
        scene.count,
        if scene.count == 1 { "" } else { "s" },
        c.hops,
        c.hops_counted,
        stats.count,
        c.relaunches,
        c.surface_hits,
        wall,
        out.display()
    );
    Ok(())
}

/// The note a run that met lasting contacts ends with: how many, the first, and what became
/// of their hops (docs/model.md §5.2); `None` without one.
fn lasting_note(stats: &CollisionStats) -> Option<String> {
    let first = stats.lasting_contact_list.first()?;
    let n = stats.lasting_contacts;
    Some(format!(
        "saltation: note: {n} lasting contact{} (the first: grains {} and {}, {} contacts from t = {:.7} to {:.7} s); \
         the model has no resting contact between grains, so the {} hops that overlap {} and would otherwise be counted \
         are in hops.csv with counted = false and not in the statistics (summary.json: collisions.lasting_contact_list; \
         docs/model.md §5.2)",
        if n == 1 { "" } else { "s" },
        first.a,
        first.b,
        first.contacts,
        first.t_first,
        first.t_last,
        stats.hops_in_lasting_contacts,
        if n == 1 { "it" } else { "them" },
    ))
}

/// `saltation study …`.
fn study(which: StudyCommand) -> anyhow::Result<()> {
    use saltation::studies::{readings, sensitivity};
    match which {
        StudyCommand::Readings {
            out,
            seed,
            seeds,
            quick,
            readings: names,
            all,
        } => {
            if !(4..=1000).contains(&seeds) {
                anyhow::bail!(
                    "--seeds = {seeds}: must be in [4, 1000] (the intervals need at least 4 seeds; the study's verdicts read them)"
                );
            }
            seed_range(seed, seeds as u64)?;
            if let Some(names) = &names {
                for (i, n) in names.iter().enumerate() {
                    if names[..i].contains(n) {
                        anyhow::bail!("--readings names {n} twice");
                    }
                }
            }
            let staged = Staged::create(|| OutputSet::replace(&out, READINGS_FILES))?;
            let opts = readings::Options {
                out: staged.dir().to_path_buf(),
                seed,
                seeds,
                quick,
                readings: names,
                all,
                bootstrap: Default::default(),
            };
            let st = if std::io::stderr().is_terminal() {
                readings::study(&opts, &Bar::new("readings"))?
            } else {
                readings::study(&opts, &saltation::studies::NoProgress)?
            };
            staged.commit()?;
            for f in &st.findings {
                eprintln!("saltation: {f}");
            }
            eprintln!(
                "saltation: {} readings in {:.1} s; wrote {}",
                st.rows.len(),
                st.wall_seconds,
                out.display()
            );
            Ok(())
        }
        StudyCommand::Sensitivity {
            out,
            seed,
            seeds,
            trajectories,
            quick,
            beta_max,
        } => {
            if !(1..=100).contains(&seeds) {
                anyhow::bail!("--seeds = {seeds}: must be in [1, 100]");
            }
            seed_range(seed, seeds as u64)?;
            if !(2..=1000).contains(&trajectories) {
                anyhow::bail!("--trajectories = {trajectories}: must be in [2, 1000]");
            }
            let beta_max = (beta_max != f64::INFINITY).then_some(beta_max);
            if let Some(b) = beta_max {
                let (lo, hi) = saltation::scene::limits::BETA_MAX;
                if !(b.is_finite() && (lo..=hi).contains(&b)) {
                    anyhow::bail!(
                        "--beta-max = {}: must be in [{lo:e}, {hi:e}], or inf (no cap), as collision.beta_max", num(b)
                    );
                }
            }
            let staged = Staged::create(|| OutputSet::replace(&out, SENSITIVITY_FILES))?;
            let opts = sensitivity::Options {
                out: staged.dir().to_path_buf(),
                seed,
                seeds,
                trajectories,
                quick,
                beta_max,
                bootstrap: Default::default(),
            };
            let st = if std::io::stderr().is_terminal() {
                sensitivity::study(&opts, &Bar::new("sensitivity"))?
            } else {
                sensitivity::study(&opts, &saltation::studies::NoProgress)?
            };
            staged.commit()?;
            eprintln!(
                "saltation: {} points, {} failed runs, in {:.1} s; friction and crest level {} with Maldonado & Borthwick (2015); wrote {}",
                st.points,
                st.failed_runs,
                st.wall_seconds,
                if st.agrees_with_maldonado_borthwick {
                    "agree"
                } else {
                    "do not agree"
                },
                out.display()
            );
            Ok(())
        }
    }
}

/// A study's progress drawn as a bar on stderr: `<prefix> [bar] pos/len <what> <elapsed>`.
/// Cleared when the study finishes, or when it is dropped (the study failed).
struct Bar {
    prefix: &'static str,
    bar: OnceLock<ProgressBar>,
}

impl Bar {
    fn new(prefix: &'static str) -> Self {
        Self {
            prefix,
            bar: OnceLock::new(),
        }
    }
}

impl ProgressSink for Bar {
    fn start(&self, total: u64, what: &str) {
        // Configured while hidden, so that the first frame already has its text.
        let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden())
            .with_style(
                ProgressStyle::with_template("{prefix} {bar:40} {pos}/{len} {msg} {elapsed}")
                    .expect("a valid template"),
            )
            .with_prefix(self.prefix)
            .with_message(what.to_string());
        b.set_draw_target(ProgressDrawTarget::stderr());
        let _ = self.bar.set(b);
    }

    fn inc(&self, n: u64) {
        if let Some(b) = self.bar.get() {
            b.inc(n);
        }
    }

    fn finish(&self) {
        if let Some(b) = self.bar.get() {
            b.finish_and_clear();
        }
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.finish();
    }
}

/// Steps of the progress bar.
const BAR_STEPS: u64 = 1000;

/// Simulates on a worker thread; on a terminal, draws the progress (simulated time over the
/// duration, grains, hops) every 100 ms. Nothing is drawn when stderr is not a terminal.
fn simulate_with_bar(
    scene: &Scene,
    progress: &Progress,
    sink: &mut (dyn RecordSink + Send),
) -> Result<CollisionStats, SimError> {
    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::with_draw_target(Some(BAR_STEPS), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template("run {bar:30} {percent:>3}% of {msg} [{elapsed}]")
                .expect("a valid template"),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let draw = || {
        bar.set_message(format!(
            "{} s simulated, {} grains, {} hops",
            scene.duration,
            scene.count,
            progress.hops()
        ));
        bar.set_position((progress.fraction() * BAR_STEPS as f64) as u64);
    };
    std::thread::scope(|s| {
        let (done, wait) = std::sync::mpsc::channel::<()>();
        let worker = s.spawn(move || {
            let r = saltation::sim::simulate_scene_into(scene, progress, sink);
            let _ = done.send(());
            r
        });
        loop {
            draw();
            match wait.recv_timeout(Duration::from_millis(100)) {
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                _ => break,
            }
        }
        bar.finish_and_clear();
        worker
            .join()
            .unwrap_or_else(|p| std::panic::resume_unwind(p))
    })
}

fn method_choice(
    name: &str,
    rtol: Option<f64>,
    atol: Option<f64>,
    dt: Option<f64>,
) -> anyhow::Result<Method> {
    use saltation::integrators::{MethodSettingError, MethodSettings, Setting};
    let positive = |flag: &str, v: Option<f64>| -> anyhow::Result<()> {
        match v {
            Some(v) if !(v.is_finite() && v > 0.0) => {
                anyhow::bail!("--{flag} = {}: must be a finite number > 0", num(v))
            }
            _ => Ok(()),
        }
    };
    let settings = MethodSettings {
        rtol,
        atol,
        dt,
        implicit: None,
    };
    let method = Method::from_settings(name, settings).map_err(|e| match e {
        MethodSettingError::NotApplicable {
            method,
            setting: Setting::Dt,
        } => anyhow::anyhow!(
            "--dt applies to the fixed-step methods (rk4, verlet); {method} takes --rtol/--atol"
        ),
        MethodSettingError::NotApplicable { method, .. } => anyhow::anyhow!(
            "--rtol/--atol apply to the adaptive methods; {method} has a fixed step: give --dt"
        ),
        other => anyhow::Error::new(other),
    })?;
    positive("rtol", method.tolerances().map(|t| t.0))?;
    positive("atol", method.tolerances().map(|t| t.1))?;
    positive("dt", method.fixed_step())?;
    Ok(method)
}

/// The seeds `seed, seed + 1, …, seed + seeds − 1` of a study must not pass the largest seed
/// (they would wrap round to 0, 1, … and repeat other seeds' runs; found by a trial).
fn seed_range(seed: u64, seeds: u64) -> anyhow::Result<()> {
    if seed.checked_add(seeds.saturating_sub(1)).is_none() {
        anyhow::bail!(
            "--seed = {seed} with --seeds = {seeds}: the last seed would pass {}; --seed must be at most {}",
            u64::MAX,
            u64::MAX - (seeds - 1)
        );
    }
    Ok(())
}
