//! Command-line definition (SPEC.md "Commands"): one clap definition from which help and
//! completions are generated.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// flexlink: simulate single-link flexible robot arms.
#[derive(Debug, Parser)]
#[command(name = "flexlink", version, about, long_about = None, propagate_version = true)]
#[command(
    after_help = "Examples:\n  flexlink simulate                      # the built-in seed arm\n  flexlink modes scenarios/quanser-flexgage.toml --count 10\n  flexlink check my-arm.toml --set joint.stiffness=4"
)]
pub struct Cli {
    /// The command.
    #[command(subcommand)]
    pub command: Command,
    /// No progress bars and no informational lines on stderr.
    #[arg(long, short = 'q', global = true)]
    pub quiet: bool,
}

/// Scenario and `--set` edits, shared by most commands.
#[derive(Debug, Args, Clone)]
pub struct ScenarioArgs {
    /// Scenario file (TOML); the built-in seed arm if left out.
    pub scenario: Option<PathBuf>,
    /// Override one key before validation: KEY is the dotted TOML path, VALUE a TOML value
    /// (a bare word is taken as a string). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Output format of `modes`.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum ModesFormat {
    /// Aligned table with extra facts (modal mass, cut-off).
    Table,
    /// Exactly `modes.csv`: header row first, nothing else.
    Csv,
    /// One JSON object.
    Json,
}

/// How modes are computed.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum ModeMethodArg {
    /// The exact frequency equation.
    Exact,
    /// The independent finite-element model.
    Fem,
}

impl From<ModesFormat> for flexlink::output::format::Format {
    fn from(f: ModesFormat) -> Self {
        use flexlink::output::format::Format;
        match f {
            ModesFormat::Table => Format::Table,
            ModesFormat::Csv => Format::Csv,
            ModesFormat::Json => Format::Json,
        }
    }
}

/// Format of `statespace`.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum MatrixFormat {
    /// One JSON object with named matrices.
    Json,
    /// One CSV file per matrix in a directory.
    Csv,
}

/// Model of `init`.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum ModelArg {
    /// Euler-Bernoulli link with a fractional joint.
    EbFractional,
    /// Timoshenko link with Kelvin-Voigt damping.
    TimoshenkoKv,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the time simulation and write tip.csv, modal.csv, modes.csv, poles.csv, scenario.toml
    /// and summary.json.
    #[command(
        after_help = "Example:\n  flexlink simulate scenarios/seed-eb-fractional.toml --set joint.damping=1.0 -o out/"
    )]
    Simulate {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Output directory (default: output.directory, else flexlink-out/<name>), written as
        /// one set.
        #[arg(short = 'o', long = "output", value_name = "DIR")]
        output: Option<PathBuf>,
        /// Also write tip.svg and modes.svg.
        #[arg(long)]
        plot: bool,
    },
    /// List the mode basis (joint free), or the closed-loop poles with --poles.
    #[command(
        after_help = "Examples:\n  flexlink modes --count 10 --format csv\n  flexlink modes arm.toml --method fem --shapes shapes.csv"
    )]
    Modes {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Number of flexible modes (overrides modes.count).
        #[arg(long, value_name = "N")]
        count: Option<u32>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = ModesFormat::Table)]
        format: ModesFormat,
        /// Write to FILE instead of stdout (`-`: stdout).
        #[arg(short = 'o', long = "output", value_name = "FILE")]
        output: Option<PathBuf>,
        /// Exact frequency equation or finite elements.
        #[arg(long, value_enum, default_value_t = ModeMethodArg::Exact)]
        method: ModeMethodArg,
        /// Write the mode shapes x_m, phi0, psi0, phi1, psi1, ... to FILE.
        #[arg(long, value_name = "FILE")]
        shapes: Option<PathBuf>,
        /// List the closed-loop poles of the arm with its joint instead.
        #[arg(long)]
        poles: bool,
        /// Modes of the link spinning at RAD_S (clamped hub, rotating frame).
        #[arg(long, value_name = "RAD_S", allow_negative_numbers = true)]
        spin: Option<f64>,
    },
    /// Run the Cartesian product of parameter values and write sweep.csv.
    #[command(
        after_help = "Example:\n  flexlink sweep arm.toml --vary joint.stiffness=1:4:1 --vary joint.damping=0.1,0.5"
    )]
    Sweep {
        /// Scenario file.
        scenario: PathBuf,
        /// KEY=a,b,c or KEY=start:stop:step (inclusive). Repeatable.
        #[arg(long, value_name = "KEY=LIST", required = true)]
        vary: Vec<String>,
        /// Override one key of the base scenario before the varied keys are applied. Repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output directory.
        #[arg(short = 'o', long = "output", value_name = "DIR")]
        output: Option<PathBuf>,
        /// Parallel jobs (default: all cores; at most 4 x the cores).
        #[arg(short = 'j', long = "jobs", value_name = "N")]
        jobs: Option<usize>,
        /// Run only every N-th combination starting at I (1-based).
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Do not write each run's series.
        #[arg(long)]
        no_series: bool,
        /// Also plot a metric over the varied keys.
        #[arg(long)]
        plot: bool,
        /// Refuse a sweep of more runs than N (this shard's runs).
        #[arg(long, value_name = "N", default_value_t = 10_000)]
        max_runs: usize,
        /// Continue an interrupted sweep: run only the runs missing from sweep.partial.csv.
        #[arg(long)]
        resume: bool,
    },
    /// Frequency response of tip position over motor torque, from the transfer function.
    Frf {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Lowest frequency, Hz.
        #[arg(long, value_name = "HZ")]
        from: Option<f64>,
        /// Highest frequency, Hz.
        #[arg(long, value_name = "HZ")]
        to: Option<f64>,
        /// Number of log-spaced points.
        #[arg(long, value_name = "N")]
        points: Option<usize>,
        /// Output file (default, or `-`: stdout).
        #[arg(short = 'o', long = "output", value_name = "FILE")]
        output: Option<PathBuf>,
        /// Also write a Bode plot: FILE with the extension .svg, or frf.svg without -o.
        #[arg(long)]
        plot: bool,
    },
    /// Export the linear model's matrices for control design.
    Statespace {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// JSON object, or one CSV per matrix.
        #[arg(long, value_enum, default_value_t = MatrixFormat::Json)]
        format: MatrixFormat,
        /// Output file (json; `-`: stdout) or directory (csv).
        #[arg(short = 'o', long = "output", value_name = "PATH")]
        output: Option<PathBuf>,
        /// Export the closed loop of `[control]` (continuous, unsaturated), from the hub-angle
        /// reference, instead of the open-loop arm.
        #[arg(long)]
        closed_loop: bool,
    },
    /// Validate a scenario and print it resolved (defaults and --set applied) as TOML.
    Check {
        /// Scenario file.
        scenario: PathBuf,
        /// Override one key before validation. Repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Write a commented scenario template.
    #[command(after_help = "Example:\n  flexlink init my-arm.toml --model timoshenko-kv")]
    Init {
        /// File to write (default: stdout). An existing file is not overwritten.
        file: Option<PathBuf>,
        /// Which model.
        #[arg(long, value_enum, default_value_t = ModelArg::EbFractional)]
        model: ModelArg,
    },
    /// Print a shell completion script.
    #[command(
        after_help = "Example:\n  flexlink completions bash > ~/.local/share/bash-completion/completions/flexlink"
    )]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
}
