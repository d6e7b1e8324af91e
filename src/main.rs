//! The `saltation` command line. Thin: parsing, file I/O and exit codes; the work is in the
//! library.

use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use saltation::benchmark::{self, MethodChoice, Problem};

#[derive(Parser)]
#[command(
    name = "saltation",
    version,
    about = "Saltating sediment grains in a log-law flow (after Lee, You & Lin 2002)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum IntegratorName {
    Rk4,
    Dopri5,
    Verlet,
}

#[derive(Subcommand)]
enum Command {
    /// Solve a canonical problem (BENCHMARK.md: force model "ref-2002") and print the result.
    BenchProblem {
        /// Which problem.
        #[arg(long, value_enum)]
        problem: Problem,
        /// Which integrator.
        #[arg(long, value_enum)]
        integrator: IntegratorName,
        /// Relative tolerance (dopri5). Default 1e-6.
        #[arg(long)]
        rtol: Option<f64>,
        /// Absolute tolerance (dopri5). Default rtol·1e-3.
        #[arg(long)]
        atol: Option<f64>,
        /// Fixed step in seconds (rk4, verlet). Default 1e-4.
        #[arg(long)]
        dt: Option<f64>,
        /// Solve N times in-process and add `seconds_per_solve` (median over batches).
        #[arg(long)]
        repeat: Option<usize>,
        /// Print one JSON object (the default and only format for now; kept for scripts).
        #[arg(long)]
        json: bool,
    },
    /// Regenerate the paper's figures and fits (not implemented yet: see the README's status).
    Reproduce {
        /// Output directory.
        #[arg(long, default_value = "figures")]
        out: String,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("saltation: error: {e:#}");
            ExitCode::FAILURE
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
            let method = method_choice(integrator, rtol, atol, dt)?;
            let out = match repeat {
                Some(n) => benchmark::solve_timed(problem, method, n)?,
                None => benchmark::solve(problem, method)?,
            };
            println!("{}", serde_json::to_string(&out)?);
            Ok(())
        }
        Command::Reproduce { .. } => anyhow::bail!(
            "`reproduce` is not implemented yet (the simulation layers it needs are open \
             issues); see README.md, section Status"
        ),
    }
}

fn method_choice(
    name: IntegratorName,
    rtol: Option<f64>,
    atol: Option<f64>,
    dt: Option<f64>,
) -> anyhow::Result<MethodChoice> {
    let positive = |flag: &str, v: f64| -> anyhow::Result<f64> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            anyhow::bail!("--{flag} = {v}: must be a finite number > 0")
        }
    };
    Ok(match name {
        IntegratorName::Dopri5 => {
            if dt.is_some() {
                anyhow::bail!("--dt applies to rk4 and verlet; dopri5 takes --rtol/--atol");
            }
            let rtol = positive("rtol", rtol.unwrap_or(benchmark::DEFAULT_RTOL))?;
            let atol = positive("atol", atol.unwrap_or(rtol * 1e-3))?;
            MethodChoice::Dopri5 { rtol, atol }
        }
        IntegratorName::Rk4 | IntegratorName::Verlet => {
            if rtol.is_some() || atol.is_some() {
                anyhow::bail!("--rtol/--atol apply to dopri5; rk4 and verlet take --dt");
            }
            let dt = positive("dt", dt.unwrap_or(benchmark::DEFAULT_DT))?;
            match name {
                IntegratorName::Rk4 => MethodChoice::Rk4 { dt },
                _ => MethodChoice::Verlet { dt },
            }
        }
    })
}
