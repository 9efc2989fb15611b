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
    /// Scenario file (TOML; `-`: standard input); the built-in seed arm if left out.
    pub scenario: Option<PathBuf>,
    /// Override one key before validation: KEY is the dotted TOML path, VALUE a TOML value
    /// (a bare word is taken as a string). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = KeyHint::with("="), hide_possible_values = true)]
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

/// How `statespace --approximate` replaces `s^alpha`.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum ApproximateMethod {
    /// Oustaloup's recursive filter (IEEE TCS-I 47(1), 2000).
    Oustaloup,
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
        /// With --plot, also write link.svg: the deflected link, animated (SVG with SMIL; open
        /// it in a web browser).
        #[arg(long, requires = "plot")]
        animate: bool,
    },
    /// List the mode basis (joint free), or the closed-loop poles with --poles.
    ///
    /// Mode numbering: for a pinned hub (the default) mode 0 is the rigid mode and modes 1.. are
    /// flexible; for a clamped hub, and with --spin (which always uses clamped-free modes in the
    /// rotating frame), mode 0 is the first flexible mode.
    #[command(
        after_help = "Examples:\n  flexlink modes --count 10 --format csv\n  flexlink modes arm.toml --method fem --shapes shapes.csv\n  flexlink modes arm.toml --spin 10"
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
        after_help = "Example:\n  flexlink sweep arm.toml --vary joint.stiffness=1:4:1 --vary joint.damping=0.1,0.5 --plot --metric rms_tip_deflection_m"
    )]
    Sweep {
        /// Scenario file.
        scenario: PathBuf,
        /// KEY=a,b,c or KEY=start:stop:step (inclusive). Repeatable.
        #[arg(long, value_name = "KEY=LIST", required = true, value_parser = KeyHint::with("="), hide_possible_values = true)]
        vary: Vec<String>,
        /// Override one key of the base scenario before the varied keys are applied. Repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = KeyHint::with("="), hide_possible_values = true)]
        set: Vec<String>,
        /// Output directory (default: output.directory + "-sweep", else flexlink-out/<name>-sweep).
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
        /// Also write sweep.svg: the metric over the varied key (one key), a heat map over the
        /// grid (two keys), one line per combination of the other keys (more).
        #[arg(long)]
        plot: bool,
        /// The metric --plot draws: a metric column of sweep.csv (peak_tip_deflection_m,
        /// rms_tip_deflection_m, settling_time_s, final_hub_angle_rad, dominant_frequency_hz,
        /// min_damping_ratio, wall_s) [default: peak_tip_deflection_m].
        #[arg(long, value_name = "NAME", requires = "plot")]
        metric: Option<String>,
        /// Refuse a sweep of more runs than N (this shard's runs).
        #[arg(long, value_name = "N", default_value_t = 10_000)]
        max_runs: usize,
        /// Continue an interrupted sweep: run only the runs missing from sweep.partial.csv.
        #[arg(long)]
        resume: bool,
    },
    /// Frequency response of tip position over motor torque, from the transfer function.
    #[command(
        after_help = "Example:\n  flexlink frf arm.toml --from 0.1 --to 100 --points 301 -o frf.csv --plot"
    )]
    Frf {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Lowest frequency, Hz [default: 0.1].
        #[arg(long, value_name = "HZ")]
        from: Option<f64>,
        /// Highest frequency, Hz [default: 1.5 x the highest mode's frequency].
        #[arg(long, value_name = "HZ")]
        to: Option<f64>,
        /// Number of log-spaced points [default: 500].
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
    #[command(
        after_help = "Examples:\n  flexlink statespace arm.toml -o arm.json\n  flexlink statespace arm.toml --format csv -o arm-matrices/"
    )]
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
        /// reference, instead of the open-loop arm (a fractional damper: the commensurate form
        /// of alpha = k/m; with --approximate: the integer-order approximation's loop).
        #[arg(long)]
        closed_loop: bool,
        /// Export an integer-order A, B, C, D: the joint's s^alpha replaced by Oustaloup's
        /// recursive filter over --band with --order cells, with the measured FRF error
        /// (alpha = 1 or d = 0: the exact ODE). `--approximate` alone means oustaloup.
        #[arg(long, value_enum, num_args = 0..=1, require_equals = true, default_missing_value = "oustaloup", value_name = "METHOD")]
        approximate: Option<ApproximateMethod>,
        /// Band of the approximation, Hz [default: 1000 x below the arm's lowest frequency (mode
        /// or joint corner) to 1000 x above its highest].
        #[arg(long, value_name = "LO:HI", requires = "approximate")]
        band: Option<String>,
        /// Order of the approximation: pole-zero pairs, one state each [default: the least whose
        /// ripple 2 sin(pi alpha) exp(-pi^2 N / ln(HI/LO)) is at most 1e-4].
        #[arg(long, value_name = "N", requires = "approximate")]
        order: Option<usize>,
    },
    /// Fit free scenario keys to measured data (a time-domain log or a frequency response) and
    /// write fit.json, fitted.toml and fit.csv.
    #[command(
        after_help = "Examples:\n  flexlink fit scenarios/fit-seed-arm.toml --data scenarios/fit-seed-arm-log.csv \\\n      --free joint.stiffness --free joint.damping --free joint.order\n  flexlink fit arm.toml --data log.csv --free joint.damping=0.1:2 --column tip_deflection_m=defl --sigma tip_deflection_m=1e-5\n\nExit status: 0 converged, 1 not converged (the files are still written) or the model fails at the start, 2 bad data or arguments."
    )]
    Fit {
        /// Scenario file: its input (and controller) drives the model; its values are the start.
        scenario: PathBuf,
        /// The measured data: CSV with time_s and tip.csv output columns, or frequency_hz with
        /// magnitude_db, phase_deg (or real, imag).
        #[arg(long, value_name = "FILE", required = true)]
        data: PathBuf,
        /// A key to fit, with optional bounds (default: the key's valid range). Repeatable.
        #[arg(long, value_name = "KEY[=LO:HI]", required = true, value_parser = KeyHint::with(""), hide_possible_values = true)]
        free: Vec<String>,
        /// Map a log's header THEIRS to our column OURS. Repeatable.
        #[arg(long, value_name = "OURS=THEIRS")]
        column: Vec<String>,
        /// The noise level of a column, in its unit (default: estimated from the residual).
        /// Repeatable.
        #[arg(long, value_name = "COLUMN=VALUE")]
        sigma: Vec<String>,
        /// Override one key before fitting. Repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = KeyHint::with("="), hide_possible_values = true)]
        set: Vec<String>,
        /// Output directory (default: flexlink-out/<name>-fit), written as one set.
        #[arg(short = 'o', long = "output", value_name = "DIR")]
        output: Option<PathBuf>,
        /// Most Levenberg-Marquardt iterations.
        #[arg(long, value_name = "N", default_value_t = flexlink::fit::DEFAULT_MAX_ITERATIONS)]
        max_iterations: usize,
        /// Also write fit.svg (measured and fitted series).
        #[arg(long)]
        plot: bool,
    },
    /// Validate a scenario and print it resolved (defaults and --set applied) as TOML.
    #[command(
        after_help = "Examples:\n  flexlink check my-arm.toml --set joint.stiffness=4\n  flexlink init | flexlink check -"
    )]
    Check {
        /// Scenario file (`-`: standard input).
        scenario: PathBuf,
        /// Override one key before validation. Repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE", value_parser = KeyHint::with("="), hide_possible_values = true)]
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
    /// Write man pages: flexlink.1 and flexlink-COMMAND.1 for each command.
    #[command(
        after_help = "Example:\n  flexlink man ~/.local/share/man/man1 && man flexlink-simulate"
    )]
    Man {
        /// Folder to write the pages into (made if missing; pages of the same name are replaced).
        #[arg(default_value = "man")]
        dir: PathBuf,
    },
}

/// Every scenario key, dotted (`joint.stiffness`), sorted, as the scenario reader itself
/// lists them: the built-in scenario is loaded with a probe key `PREFIX.zz_probe` set, and the
/// reader's "unknown key" diagnostic for it gives the keys of that table; a key whose own
/// probe is reported unknown is a table and is explored in turn, the others are leaves. So
/// the list is never out of step with what the reader accepts (one load per key and table,
/// about a hundred, done only when completions are generated).
pub fn scenario_keys() -> Vec<String> {
    use flexlink::scenario::{self, Problem, Source};
    const PROBE: &str = "zz_probe";
    let join = |table: &str, key: &str| {
        if table.is_empty() {
            key.to_owned()
        } else {
            format!("{table}.{key}")
        }
    };
    // the keys of `table`, or None if it is not a table
    let keys_of = |table: &str| -> Option<Vec<&'static str>> {
        let probe = join(table, PROBE);
        let err = scenario::load(&Source::builtin(), &[format!("{probe}=0")]).err()?;
        err.diagnostics().iter().find_map(|d| match &d.problem {
            Problem::UnknownKey { expected, .. } if d.key.as_deref() == Some(probe.as_str()) => {
                Some(expected.clone())
            }
            _ => None,
        })
    };
    let mut keys = std::collections::BTreeSet::new();
    let mut tables = vec![String::new()];
    while let Some(table) = tables.pop() {
        for key in keys_of(&table).unwrap_or_default() {
            let full = join(&table, key);
            if keys_of(&full).is_some() {
                tables.push(full);
            } else {
                keys.insert(full);
            }
        }
    }
    keys.into_iter().collect()
}

/// A value parser that takes any string (the command checks it) but lists the scenario keys,
/// each followed by `suffix`, as its possible values: the completion scripts offer them; help
/// hides them (`hide_possible_values`).
#[derive(Clone, Debug)]
pub struct KeyHint {
    suffix: &'static str,
}

impl KeyHint {
    /// The keys completed as `KEY` + `suffix` (`"="` for `--set`, `""` for `--free`).
    pub fn with(suffix: &'static str) -> Self {
        KeyHint { suffix }
    }
}

impl clap::builder::TypedValueParser for KeyHint {
    type Value = String;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<String, clap::Error> {
        clap::builder::StringValueParser::new().parse_ref(cmd, arg, value)
    }

    fn possible_values(
        &self,
    ) -> Option<Box<dyn Iterator<Item = clap::builder::PossibleValue> + '_>> {
        // computed once per process: clap asks once for each argument that uses it
        static KEYS: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
        let keys = KEYS.get_or_init(scenario_keys);
        Some(Box::new(keys.iter().map(|k| {
            clap::builder::PossibleValue::new(format!("{k}{}", self.suffix))
        })))
    }
}
