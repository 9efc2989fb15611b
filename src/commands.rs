//! The commands, each `fn(...) -> Result<(), CommandError>`: build typed options, validate,
//! run, export through the one formatter per format of [`flexlink::output::format`]. Errors
//! are typed here; `main.rs` turns them into text and the exit code (2 for the user's input,
//! scenario and flags, 1 for a failure while running).

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::CommandFactory;

use flexlink::arm::StateSpace;
use flexlink::beam::RootBoundary;
use flexlink::build::{self, BuildError};
use flexlink::model::rotating::RotatingError;
use flexlink::model::Pole;
use flexlink::modes::{self, ModeError, ModeSet};
use flexlink::output::format::csv::table_string;
use flexlink::output::format::Format;
use flexlink::output::records::{self, listing, ModeRecord, PoleRecord, SpinRecord};
use flexlink::output::statespace::StateSpaceExport;
use flexlink::output::{self, OutputError, Table};
use flexlink::plot::PlotError;
use flexlink::progress::ProgressObserver;
use flexlink::run::{self, RunError};
use flexlink::scenario::{self, ModelKind, Override, Scenario, ScenarioError, Source};
use flexlink::sweep::{SweepArgError, SweepError};

use crate::cli::{
    ApproximateMethod, Cli, Command, MatrixFormat, ModeMethodArg, ModelArg, ModesFormat,
    ScenarioArgs,
};

/// What a command can fail with.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    /// A bad command line (exit 2).
    #[error("{0}")]
    Usage(String),
    /// A bad `--vary` or `--shard` (exit 2).
    #[error(transparent)]
    SweepArg(#[from] SweepArgError),
    /// A bad scenario (exit 2).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// No combination of a sweep is a valid scenario (exit 2).
    #[error("no combination of the sweep is a valid scenario")]
    NoValidCombination(#[source] ScenarioError),
    /// The mode solver failed; `what` says which modes.
    #[error("{what}")]
    Modes {
        /// Which modes were being computed.
        what: &'static str,
        /// The solver's error.
        source: ModeError,
    },
    /// The modes of a spinning link.
    #[error(transparent)]
    Spin(#[from] RotatingError),
    /// The closed-loop poles could not be computed reliably.
    #[error("the closed-loop poles of joint.order = {order} (c = {stiffness}, d = {damping}) could not be verified: {reason}")]
    NoPoles {
        /// `joint.order`.
        order: f64,
        /// `joint.stiffness`.
        stiffness: f64,
        /// `joint.damping`.
        damping: f64,
        /// The pole and the check it failed ([`flexlink::poles::PoleError`]).
        reason: String,
    },
    /// A run.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A fit (exit 2 for bad data or arguments, 1 for a model that fails at the start).
    #[error(transparent)]
    Fit(#[from] flexlink::fit::FitError),
    /// A fit that did not converge (exit 1); its files are written.
    #[error("the fit did not converge ({reason}); the files in {} hold the last iterate (\"converged\": false); raise --max-iterations or start closer with --set KEY=VALUE", dir.display())]
    NotConverged {
        /// Which test ended the optimiser.
        reason: &'static str,
        /// The output folder.
        dir: PathBuf,
    },
    /// A sweep that could not start.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// Drawing a plot.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// Writing a file.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Writing to stdout.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// Every run of a sweep failed (exit 1); `sweep.csv` holds their errors.
    #[error("all {runs} runs of the sweep failed (their errors are in {}); the first: {first}", path.display())]
    AllRunsFailed {
        /// Number of runs.
        runs: usize,
        /// `sweep.csv`.
        path: PathBuf,
        /// The first run's error.
        first: String,
    },
}

impl CommandError {
    /// Whether the error is the user's input (scenario, flags) rather than a failed run.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            CommandError::Usage(_)
                | CommandError::SweepArg(_)
                | CommandError::Scenario(_)
                | CommandError::NoValidCombination(_)
                | CommandError::Run(RunError::TooLarge { .. })
                | CommandError::Run(RunError::Build(BuildError::Design { .. }))
                // a fractional damper on a clamped hub: the scenario's choice, known before a step
                | CommandError::Run(RunError::Build(BuildError::Rotating(
                    RotatingError::FractionalJoint { .. }
                )))
        ) || matches!(self, CommandError::Fit(e) if e.is_usage())
    }
}

fn usage<T>(msg: String) -> Result<T> {
    Err(CommandError::Usage(msg))
}

type Result<T> = std::result::Result<T, CommandError>;

/// Run one command.
pub fn run(cli: Cli) -> Result<()> {
    let quiet = cli.quiet;
    QUIET.store(quiet, std::sync::atomic::Ordering::Relaxed);
    match cli.command {
        Command::Check { scenario, set } => {
            let scn = load(
                &ScenarioArgs {
                    scenario: Some(scenario),
                    set,
                },
                &[],
            )?;
            emit(None, &scn.to_toml())
        }
        Command::Init { file, model } => init(file.as_deref(), model, quiet),
        Command::Completions { shell } => {
            let mut cmd = Cli::command();
            // into memory first: clap_complete panics on a failed write
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut cmd, "flexlink", &mut script);
            Ok(output::write_stdout(|w| w.write_all(&script))?)
        }
        Command::Man { dir } => man_pages(&dir),
        Command::Modes {
            scenario,
            count,
            format,
            output,
            method,
            shapes,
            poles,
            spin,
        } => {
            let extra: Vec<Override> = count
                .map(|c| Override::new("modes.count", c.to_string(), "--count"))
                .into_iter()
                .collect();
            let scn = load(&scenario, &extra)?;
            if let Some(w) = spin {
                if !w.is_finite() {
                    return usage(format!("--spin {w}: must be a finite rate in rad/s"));
                }
                return modes_spin(&scn, w, format, output.as_deref());
            }
            if poles {
                return modes_poles(&scn, format, output.as_deref());
            }
            modes_cmd(&scn, format, output.as_deref(), method, shapes.as_deref())
        }
        Command::Simulate {
            scenario,
            output,
            plot,
            animate,
        } => simulate(&scenario, output, (plot, animate), quiet),
        Command::Sweep {
            scenario,
            vary,
            set,
            output,
            jobs,
            shard,
            no_series,
            plot,
            metric,
            max_runs,
            resume,
        } => sweep(SweepFlags {
            scenario: &scenario,
            vary: &vary,
            set: &set,
            output,
            jobs,
            shard: shard.as_deref(),
            no_series,
            plot,
            metric: metric
                .as_deref()
                .unwrap_or(flexlink::output::columns::metric::PEAK_TIP_DEFLECTION.name),
            max_runs,
            resume,
            quiet,
        }),
        Command::Frf {
            scenario,
            from,
            to,
            points,
            output,
            plot,
        } => frf(&scenario, (from, to, points), output, plot),
        Command::Fit {
            scenario,
            data,
            free,
            column,
            sigma,
            set,
            output,
            max_iterations,
            plot,
        } => fit(
            FitFlags {
                scenario,
                data,
                free,
                column,
                sigma,
                set,
                max_iterations,
            },
            output,
            plot,
            quiet,
        ),
        Command::Statespace {
            scenario,
            format,
            output,
            closed_loop,
            approximate,
            band,
            order,
        } => {
            let scn = load(&scenario, &[])?;
            let form = match approximate {
                Some(ApproximateMethod::Oustaloup) => Form::Approximate {
                    band: band.as_deref().map(parse_band).transpose()?,
                    order,
                    closed_loop,
                },
                None if closed_loop => Form::ClosedLoop,
                None => Form::Open,
            };
            statespace(&scn, format, output.as_deref(), form)
        }
    }
}

/// Load the scenario of `args` (the built-in one if no file), applying `overrides` (options
/// that set a key, such as `--count`, named by the option in errors) after the user's `--set`s;
/// print the warnings (keys that do not apply) on stderr unless `--quiet`.
pub fn load(args: &ScenarioArgs, overrides: &[Override]) -> Result<Scenario> {
    let source = match &args.scenario {
        Some(p) if p == Path::new("-") => stdin_source()?,
        Some(p) => Source::read(p)?,
        None => Source::builtin(),
    };
    let loaded = scenario::load_with(&source, &args.set, overrides)?;
    check_name(&loaded.scenario.name)?;
    if !QUIET.load(std::sync::atomic::Ordering::Relaxed) {
        for w in &loaded.warnings {
            eprintln!("warning: {w}");
        }
    }
    Ok(loaded.scenario)
}

/// The scenario file `-`: standard input, named `<stdin>` in errors; a relative `input.file`
/// resolves against the working directory.
fn stdin_source() -> Result<Source> {
    let mut text = String::new();
    std::io::Read::read_to_string(&mut std::io::stdin(), &mut text).map_err(|source| {
        ScenarioError::Read {
            path: PathBuf::from("-"),
            source,
        }
    })?;
    Ok(Source {
        text,
        path: Some(PathBuf::from("<stdin>")),
    })
}

/// `--quiet` of this invocation (set once by [`run`]): silences the scenario's warnings.
static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn init(file: Option<&Path>, model: ModelArg, quiet: bool) -> Result<()> {
    let kind = match model {
        ModelArg::EbFractional => ModelKind::EbFractional,
        ModelArg::TimoshenkoKv => ModelKind::TimoshenkoKv,
    };
    let text = scenario::template::template(kind);
    match file {
        None => emit(None, text),
        Some(p) => {
            if p.exists() {
                return usage(format!(
                    "{} exists already; flexlink init does not overwrite files",
                    p.display()
                ));
            }
            output::write_atomic(p, |w| w.write_all(text.as_bytes()))?;
            if !quiet {
                eprintln!(
                    "wrote {} (model {}); check it with: flexlink check {}",
                    p.display(),
                    kind.name(),
                    p.display()
                );
            }
            Ok(())
        }
    }
}

/// Number of finite elements for `--method fem`: enough for the highest requested mode to be
/// resolved (about 8 elements per half wavelength), at least 64.
fn fem_elements(count: usize) -> usize {
    (8 * (count + 2)).max(64)
}

/// Largest `--count` of `--method fem`: the finite-element model takes at most 1000 elements
/// (`flexlink::fem`), and [`fem_elements`] gives `8 (count + 2)`, so 123 modes.
pub const FEM_MAX_COUNT: usize = 1000 / 8 - 2;

/// Most frequencies of `flexlink frf --points`: 1e6 (a 24 MB table of three columns).
pub const MAX_FRF_POINTS: usize = 1_000_000;

/// Frequency range of `flexlink frf`, Hz: from a period of about 30 years to 1 THz. Outside it
/// `s^2` and `s^alpha` of the transfer functions under- or overflow for real arms (the NaN rows
/// of `--from 1e-80`), and no arm has a dynamics there.
pub const FRF_RANGE_HZ: (f64, f64) = (1e-9, 1e12);

fn solve_modes(scn: &Scenario, method: ModeMethodArg, joint_stiffness: f64) -> Result<ModeSet> {
    let link = scn.link();
    let count = scn.modes.count;
    if method == ModeMethodArg::Fem && count > FEM_MAX_COUNT {
        return usage(format!(
            "--method fem: modes.count = {count} is more than the {FEM_MAX_COUNT} modes the finite-element model resolves (8 elements per mode, at most 1000 elements); use --method exact or at most {FEM_MAX_COUNT} modes"
        ));
    }
    let set = match method {
        ModeMethodArg::Exact => modes::solve_exact(&link, count, joint_stiffness),
        ModeMethodArg::Fem => {
            flexlink::fem::solve(&link, count, joint_stiffness, fem_elements(count))
        }
    };
    set.map_err(|source| CommandError::Modes {
        what: "computing the modes",
        source,
    })
}

/// Write `text` to `-o FILE` (atomically, or into a device or FIFO directly; `-` is stdout) or
/// to stdout (a closed stdout ends the process quietly, a full one is exit 1).
/// `flexlink man DIR`: `flexlink.1` and one `flexlink-COMMAND.1` per command (clap_mangen,
/// from the same clap definition as `--help`), each written atomically; says `wrote ...`.
fn man_pages(dir: &Path) -> Result<()> {
    let mut cmd = Cli::command();
    cmd.build();
    let mut pages = vec![("flexlink.1".to_owned(), cmd.clone())];
    for sub in cmd.get_subcommands() {
        if sub.get_name() == "help" {
            continue;
        }
        let name = format!("flexlink-{}", sub.get_name());
        pages.push((
            format!("{name}.1"),
            sub.clone()
                .name(name)
                .version(cmd.get_version().unwrap_or_default().to_owned()),
        ));
    }
    output::create_dir(dir)?;
    let mut paths = Vec::new();
    for (file, page) in pages {
        let path = dir.join(file);
        output::write_atomic(&path, |w| clap_mangen::Man::new(page).render(w))?;
        paths.push(path);
    }
    let refs: Vec<&Path> = paths.iter().map(PathBuf::as_path).collect();
    wrote(&refs);
    Ok(())
}

fn emit(output: Option<&Path>, text: &str) -> Result<()> {
    let bytes = |w: &mut dyn Write| w.write_all(text.as_bytes());
    match output {
        None => output::write_stdout(bytes)?,
        Some(p) => {
            output::write_atomic(p, bytes)?;
            wrote(&[p]);
        }
    }
    Ok(())
}

/// Say on stderr which files a command wrote, `wrote A, B` (every command says it the same
/// way; silent with `--quiet`).
fn wrote(paths: &[&Path]) {
    if !QUIET.load(std::sync::atomic::Ordering::Relaxed) && !paths.is_empty() {
        let list: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
        eprintln!("wrote {}", list.join(", "));
    }
}

/// `flexlink modes`: the mode basis (`modes.csv`'s columns); the table adds the modal mass,
/// the Timoshenko cut-off and, for a pinned hub with a joint spring, the undamped natural
/// frequencies of the arm.
fn modes_cmd(
    scn: &Scenario,
    format: ModesFormat,
    out: Option<&Path>,
    method: ModeMethodArg,
    shapes: Option<&Path>,
) -> Result<()> {
    let set = solve_modes(scn, method, 0.0)?;
    let (method_word, method_name) = match method {
        ModeMethodArg::Exact => ("exact", "exact"),
        ModeMethodArg::Fem => ("fem", "finite-element"),
    };
    let mut listing = listing(&ModeRecord::of(&set), "modes")
        .fact("scenario", scn.name.clone())
        .fact("model", scn.model.name())
        .fact("theory", scn.beam.theory.name())
        .fact("method", method_word)
        .fact("modal_mass_kg_m2", set.modal_mass)
        .fact("cutoff_rad_s", set.cutoff());
    if format == ModesFormat::Table {
        listing.heading = format!(
            "{} ({}, {} theory, {} hub), {} modes\nmodal mass J = {:.6e} kg m^2\n",
            scn.name,
            scn.model.name(),
            scn.beam.theory.name(),
            match scn.hub.boundary {
                RootBoundary::Pinned => "pinned",
                RootBoundary::Clamped => "clamped",
            },
            method_name,
            set.modal_mass
        );
        if let Some(wc) = set.cutoff() {
            listing.heading.push_str(&format!(
                "Timoshenko cut-off omega_c = {wc:.6e} rad/s ({:.6e} Hz)\n",
                wc / (2.0 * std::f64::consts::PI)
            ));
        }
        if scn.hub.boundary == RootBoundary::Pinned && scn.joint.stiffness > 0.0 {
            listing.footer = spring_footer(scn, &solve_modes(scn, method, scn.joint.stiffness)?);
        }
    }
    if let Some(p) = shapes {
        records::shape_table(&set, 201).save(p)?;
        wrote(&[p]);
    }
    emit(out, &Format::from(format).render(&listing)?)
}

/// The table's lines of the arm's undamped natural frequencies with the joint spring `c`.
fn spring_footer(scn: &Scenario, with: &ModeSet) -> String {
    let mut s = format!(
        "\nwith the joint spring c = {} N m/rad (undamped natural frequencies of the arm):\n",
        scn.joint.stiffness
    );
    for (i, m) in with.modes.iter().enumerate() {
        s.push_str(&format!(
            "{:>5}  {:>16.8} rad/s  {:>16.8} Hz\n",
            i,
            m.omega,
            m.omega / (2.0 * std::f64::consts::PI)
        ));
    }
    s
}

/// `modes --spin RAD_S`: the constant-rate modes of the link about a clamped hub in the rotating
/// frame, eigenvalues of `(J W2 - Omega^2 M_e, J)` over the clamped-free modes (MODEL.md
/// section 3), with geometric stiffening unless `simulation.geometric_stiffening = false`.
/// The columns of `modes.csv` plus `omega_squared_rad2_s2`: a negative value is a divergent
/// mode (growth rate `sqrt(-omega^2)` 1/s), whose frequency columns are then empty.
fn modes_spin(scn: &Scenario, spin: f64, format: ModesFormat, out: Option<&Path>) -> Result<()> {
    let mut link = scn.link();
    if link.root == RootBoundary::Pinned && !QUIET.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!(
            "note: modes --spin uses the clamped-free modes of the link in the rotating frame, \
             although the hub is pinned: mode 0 is the first flexible mode, there is no rigid mode"
        );
    }
    link.root = RootBoundary::Clamped;
    let set =
        modes::solve_exact(&link, scn.modes.count, 0.0).map_err(|source| CommandError::Modes {
            what: "computing the clamped-free modes",
            source,
        })?;
    let stiffening = scn.simulation.geometric_stiffening;
    let w2 = flexlink::model::rotating::spinning_eigenvalues(&set, spin, stiffening)?;
    if let Some(v) = w2.iter().find(|v| !v.is_finite()) {
        return Err(RunError::from(flexlink::sanity::SanityError::NonFinite {
            what: format!("modes --spin {spin:e}"),
            column: "omega_squared_rad2_s2".into(),
            row: 1,
            value: *v,
        })
        .into());
    }
    let mut listing = listing(&SpinRecord::of(&link, &w2), "modes")
        .fact("scenario", scn.name.clone())
        .fact("spin_rad_s", spin)
        .fact("geometric_stiffening", stiffening)
        .fact("modal_mass_kg_m2", set.modal_mass);
    let gamma =
        spin * (link.mass_per_length() * link.length.powi(4) / link.flexural_rigidity()).sqrt();
    listing.heading = format!(
        "{}: clamped-free modes spinning at {spin} rad/s (gamma = Omega sqrt(rho A L^4/EI) = {gamma:.6}), geometric stiffening {}\n",
        scn.name,
        if stiffening { "on" } else { "off" }
    );
    emit(out, &Format::from(format).render(&listing)?)
}

/// The closed-loop poles of a scenario's arm with its joint, and how they were found.
struct ClosedLoopPoles {
    /// The poles, or why they could not be verified.
    poles: std::result::Result<Vec<Pole>, flexlink::poles::PoleError>,
    /// How they were computed, in words.
    how: String,
}

/// The closed-loop poles of a scenario's arm with its joint, through the model interface
/// ([`flexlink::arm::Arm::poles`]): the linear timoshenko-kv model with its full damping
/// matrix `H` (MODEL.md section 3), or the eb-fractional poles (MODEL.md section 2).
fn closed_loop_poles(scn: &Scenario, set: &ModeSet) -> Result<ClosedLoopPoles> {
    match build::fractional_loop_poles(scn, set) {
        Ok(Some(poles)) => {
            return Ok(ClosedLoopPoles {
                poles: Ok(poles),
                how: "closed loop on the fractional damper: zeros of det(I + K P) = 1 + K_L G + H \
                      (for a hub PD without kd, the arm with c + kp), homotopy from the free joint, \
                      Newton, argument-principle count"
                    .into(),
            })
        }
        Ok(None) => {}
        Err(e @ BuildError::NotRepresentable { .. }) => {
            return usage(format!("modes --poles: {e}"))
        }
        Err(e) => return Err(RunError::from(e).into()),
    }
    if let Some(lp) = linear_loop(scn, set, "modes --poles")? {
        return Ok(ClosedLoopPoles {
            poles: lp.try_poles(),
            how: lp.pole_method(),
        });
    }
    let arm = match build::linear_arm(scn, set) {
        Err(BuildError::NotLti { .. }) => return usage(
            "modes --poles: a clamped hub has its angle prescribed, so the arm has no closed-loop poles; use modes --spin for the modes of a spinning link".into(),
        ),
        arm => arm.map_err(RunError::from)?,
    };
    Ok(ClosedLoopPoles {
        poles: arm.try_poles(),
        how: arm.pole_method().unwrap_or_default(),
    })
}

/// The closed loop of a scenario with `[control]` as an LTI system ([`build::closed_loop`];
/// `None` without a controller); a loop that is not LTI is a bad request naming the key
/// (exit 2), never the open loop's answer in its place.
fn linear_loop(
    scn: &Scenario,
    set: &ModeSet,
    what: &str,
) -> Result<Option<flexlink::arm::ClosedLoop>> {
    match build::closed_loop(scn, set) {
        Ok(l) => Ok(l),
        Err(e @ BuildError::NotRepresentable { .. }) => usage(format!("{what}: {e}")),
        Err(BuildError::NotLti { reason }) => usage(format!("{what}: {reason}")),
        Err(e) => Err(RunError::from(e).into()),
    }
}

/// `modes --poles`: the closed-loop poles (`poles.csv`'s columns) and the stability verdict.
fn modes_poles(scn: &Scenario, format: ModesFormat, out: Option<&Path>) -> Result<()> {
    let set = solve_modes(scn, ModeMethodArg::Exact, 0.0)?;
    let ClosedLoopPoles { poles, how } = closed_loop_poles(scn, &set)?;
    let poles = match poles {
        Ok(p) => p,
        Err(e) => {
            return Err(CommandError::NoPoles {
                order: scn.joint.order,
                stiffness: scn.joint.stiffness,
                damping: scn.joint.damping,
                reason: e.to_string(),
            })
        }
    };
    // Stable iff no pole on the principal sheet has Re s >= 0 (for commensurate orders this is
    // Matignon's |arg mu| > pi/(2m) on the eigenvalues of A_r).
    // A pole at s = 0 is the free rigid rotation of a hub without joint spring: marginal.
    let at_origin = poles.iter().any(|p| p.s.norm() == 0.0);
    let stable = poles.iter().all(|p| p.s.re < 0.0 || p.s.norm() == 0.0);
    let verdict = match (stable, at_origin) {
        (false, _) => "UNSTABLE",
        (true, true) => {
            "marginally stable: a pole at s = 0 (free rigid rotation; joint.stiffness = 0)"
        }
        (true, false) => "stable",
    };
    let mut listing = listing(&PoleRecord::of(&poles), "poles")
        .fact("scenario", scn.name.clone())
        .fact("order", scn.joint.order)
        .fact("method", how.clone())
        .fact("stable", stable)
        .fact("pole_at_origin", at_origin);
    let with = if scn.control.is_some() {
        "the controller ([control]) and the joint"
    } else {
        "the joint"
    };
    listing.heading = format!(
        "{}: closed-loop poles with {with} (c = {}, d = {}, alpha = {}; {how}): {}\n",
        scn.name, scn.joint.stiffness, scn.joint.damping, scn.joint.order, verdict
    );
    emit(out, &Format::from(format).render(&listing)?)
}

/// `flexlink frf`: `frf.csv` to `-o FILE` or stdout, and with `--plot` its Bode plot.
fn frf(
    args: &ScenarioArgs,
    (from, to, points): (Option<f64>, Option<f64>, Option<usize>),
    output: Option<PathBuf>,
    plot: bool,
) -> Result<()> {
    let scn = load(args, &[])?;
    let table = frf_table(&scn, from, to, points)?;
    let output = output.filter(|p| p != Path::new("-"));
    match output.as_deref() {
        Some(p) => {
            table.save(p)?;
            wrote(&[p]);
        }
        None => emit(None, &table_string(&table))?,
    }
    if plot {
        // the Bode plot: FILE.svg beside -o FILE (a regular one), else frf.svg
        let svg = flexlink::plot::bode_svg(&table, &scn.name)?;
        let path = output
            .filter(|p| !std::fs::metadata(p).is_ok_and(|m| !m.is_file()))
            .map_or_else(|| PathBuf::from("frf.svg"), |p| p.with_extension("svg"));
        output::write_atomic(&path, |w| w.write_all(svg.as_bytes()))?;
        wrote(&[&path]);
    }
    Ok(())
}

fn frf_table(
    scn: &Scenario,
    from: Option<f64>,
    to: Option<f64>,
    points: Option<usize>,
) -> Result<Table> {
    for (flag, v) in [("--from", from), ("--to", to)] {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                return usage(format!("{flag} {v}: must be a positive frequency in Hz"));
            }
            if !(FRF_RANGE_HZ.0..=FRF_RANGE_HZ.1).contains(&v) {
                return usage(format!(
                    "{flag} {v:e}: must be between {:e} and {:e} Hz",
                    FRF_RANGE_HZ.0, FRF_RANGE_HZ.1
                ));
            }
        }
    }
    let points = points.unwrap_or(500);
    if points < 2 {
        return usage(format!("--points {points}: need at least 2"));
    }
    if points > MAX_FRF_POINTS {
        return usage(format!(
            "--points {points}: at most {MAX_FRF_POINTS} frequencies"
        ));
    }
    let set = solve_modes(scn, ModeMethodArg::Exact, 0.0)?;
    let top = set
        .modes
        .last()
        .map_or(100.0, |m| m.omega / (2.0 * std::f64::consts::PI));
    let from = from.unwrap_or(0.1);
    let to = to.unwrap_or(1.5 * top);
    if from >= to {
        return usage(format!("--from {from} Hz must be below --to {to} Hz"));
    }
    let freqs = records::log_space(from, to, points);
    frequency_response(scn, &set, &freqs)
}

/// The impulses `(t_i, A_i)` of `control.shaper` as the run applies them (designed on
/// `shaper_frequency` or on the driven system's lowest lightly damped pole,
/// [`build::shaper_mode`]), taken from the run's own assembly ([`build::simulation`]: the
/// shaped reference of a loop, else the shaped input); `None` without a shaper.
fn shaper_impulses(scn: &Scenario) -> Result<Option<Vec<(f64, f64)>>> {
    if scn.shaper.is_none() {
        return Ok(None);
    }
    let sim = build::simulation(scn).map_err(RunError::from)?;
    let shaped = if sim.control.is_some() {
        &sim.reference
    } else {
        &sim.input
    };
    Ok(match shaped {
        flexlink::input::Input::Shaped { impulses, .. } => Some(impulses.clone()),
        _ => None,
    })
}

/// `frf.csv` of tip position over motor torque at `freqs` Hz, through the model interface
/// ([`flexlink::arm::Arm::frf`]): timoshenko-kv from the matrices the simulator steps,
/// `C (j omega I - A)^-1 B` (with the fractional damper's feedback for `alpha < 1`);
/// eb-fractional from the modal closed loop of MODEL.md section 2.
///
/// With `control.shaper` the response includes the shaper's transfer function
/// `S(s) = sum_i A_i exp(-s t_i)` ([`flexlink::input::Shaper::transfer`]) on the reference of
/// a loop, or on the open-loop input: the impulses the run applies ([`shaper_impulses`]).
fn frequency_response(scn: &Scenario, set: &ModeSet, freqs: &[f64]) -> Result<Table> {
    let impulses = shaper_impulses(scn)?;
    let shaper = |s: num_complex::Complex64| {
        impulses
            .as_deref()
            .map_or(num_complex::Complex64::new(1.0, 0.0), |imp| {
                flexlink::input::Shaper::transfer(imp, s)
            })
    };
    let jw = |f: f64| num_complex::Complex64::new(0.0, 2.0 * std::f64::consts::PI * f);
    // a clamped hub (hub angle prescribed) or a nonlinear arm has no motor-torque FRF: a bad
    // request, not a failed run
    match build::fractional_loop(scn, set) {
        Ok(Some((arm, ctl))) => {
            // the loop on a fractional damper: tip position over the reference by algebra
            let table = records::frf_table(freqs, |f| {
                arm.loop_response(&ctl, jw(f))
                    .map_or(f64::NAN.into(), |y| y[1] * shaper(jw(f)))
            });
            flexlink::sanity::finite_table(&table, "frf.csv").map_err(RunError::from)?;
            return Ok(table);
        }
        Ok(None) => {}
        Err(e @ BuildError::NotRepresentable { .. }) => return usage(format!("frf: {e}")),
        Err(e) => return Err(RunError::from(e).into()),
    }
    if let Some(lp) = linear_loop(scn, set, "frf")? {
        // with a controller: tip position over the hub-angle reference, rad
        let table = records::frf_table(freqs, |f| lp.frequency_response(jw(f))[1] * shaper(jw(f)));
        flexlink::sanity::finite_table(&table, "frf.csv").map_err(RunError::from)?;
        return Ok(table);
    }
    let arm = build::linear_arm(scn, set).map_err(|e| {
        CommandError::Usage(format!(
            "frf: {e}; the frequency response is of the motor torque of a pinned hub"
        ))
    })?;
    let Some(frf) = arm.frf() else {
        return usage("frf: the arm is not linear time-invariant".into());
    };
    let table = records::frf_table(freqs, |f| frf.eval(jw(f))[1] * shaper(jw(f)));
    flexlink::sanity::finite_table(&table, "frf.csv").map_err(RunError::from)?;
    Ok(table)
}

/// The matrices of `flexlink statespace`, through the model interface
/// ([`flexlink::arm::Arm::state_space`]): timoshenko-kv as `A, B, C, D` of `[q, dq]`;
/// eb-fractional in the commensurate form of seed 000 (`alpha = k/m`, `m <= 16`).
fn state_space_export(scn: &Scenario, set: &ModeSet) -> Result<StateSpaceExport> {
    let arm = build::linear_arm(scn, set).map_err(RunError::from)?;
    match arm.state_space(16) {
        Some(StateSpace::Ode(ss)) => Ok(StateSpaceExport::ode(&scn.name, &ss)),
        Some(StateSpace::Commensurate { order, ss }) => {
            Ok(StateSpaceExport::commensurate(&scn.name, order, &ss))
        }
        None => usage(format!(
            "joint.order = {}: the commensurate state space needs alpha = k/m with m <= 16",
            scn.joint.order
        )),
    }
}

/// `statespace --closed-loop`: the closed loop of `[control]` ([`build::closed_loop`]) as
/// `A_cl, B_r, C, D`; a loop that is not LTI is a bad request (exit 2).
fn closed_loop_export(scn: &Scenario, set: &ModeSet) -> Result<StateSpaceExport> {
    const WHAT: &str = "statespace --closed-loop";
    if let Some(export) = commensurate_loop_export(scn, set)? {
        return Ok(export);
    }
    match linear_loop(scn, set, WHAT)? {
        None => usage(format!(
            "{WHAT}: the scenario has no [control] (control.law): there is no loop to close; \
             statespace without --closed-loop exports the open-loop arm"
        )),
        Some(l) => Ok(StateSpaceExport::closed_loop(
            &scn.name,
            scn.model.name(),
            1.0,
            &l,
        )),
    }
}

/// `statespace --closed-loop` on a fractional damper (eb-fractional, linear timoshenko-kv):
/// the loop in the arm's commensurate form of `alpha = k/m`, `m <= 16` (the open-loop export's
/// rule; [`flexlink::model::commensurate::CommensurateStateSpace::close`]); `None` for any other
/// scenario ([`closed_loop_export`] answers). A sampled or saturating loop is refused naming
/// the key, an order with no such form naming `joint.order` (exit 2).
fn commensurate_loop_export(scn: &Scenario, set: &ModeSet) -> Result<Option<StateSpaceExport>> {
    const WHAT: &str = "statespace --closed-loop";
    let (arm, ctl) = match build::fractional_loop(scn, set) {
        Ok(Some(pair)) => pair,
        Ok(None) => return Ok(None),
        Err(e @ BuildError::NotRepresentable { .. }) => return usage(format!("{WHAT}: {e}")),
        Err(e) => return Err(RunError::from(e).into()),
    };
    let (ss, length) = match &arm {
        flexlink::arm::Arm::EbFractional(m) => (m.commensurate_state_space(16), m.length),
        flexlink::arm::Arm::TimoshenkoKv(m) => (m.commensurate_state_space(16), m.length),
        flexlink::arm::Arm::Rotating(_) => return Ok(None),
    };
    let Some(ss) = ss else {
        return usage(format!(
            "{WHAT}: joint.order = {}: the closed loop on the fractional damper is exported in the \
             commensurate form, which needs alpha = k/m with m <= 16; statespace --approximate \
             --closed-loop gives the loop of an integer-order approximation at any order",
            scn.joint.order
        ));
    };
    let l = ss.close(&ctl, length);
    Ok(Some(StateSpaceExport::commensurate_closed_loop(
        &scn.name,
        scn.model.name(),
        scn.joint.order,
        &l,
    )))
}

/// Which matrices `flexlink statespace` exports.
enum Form {
    /// The open-loop arm.
    Open,
    /// `--closed-loop`.
    ClosedLoop,
    /// `--approximate`: band in rad/s and order, each defaulted when `None`; with
    /// `--closed-loop`, the approximation's loop.
    Approximate {
        band: Option<(f64, f64)>,
        order: Option<usize>,
        closed_loop: bool,
    },
}

/// `--band LO:HI` (Hz) as rad/s: `0 < LO < HI`, both finite.
fn parse_band(text: &str) -> Result<(f64, f64)> {
    let bad = || {
        CommandError::Usage(format!(
            "--band {text}: expected LO:HI in Hz with 0 < LO < HI (for example --band 0.01:1e5)"
        ))
    };
    let (lo, hi) = text.split_once(':').ok_or_else(bad)?;
    let lo: f64 = lo.trim().parse().map_err(|_| bad())?;
    let hi: f64 = hi.trim().parse().map_err(|_| bad())?;
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Err(bad());
    }
    // The filter's poles span HI/LO, and so does the conditioning of its resolvent: the FRF
    // carries a round-off of about (HI/LO) eps (measured in-band: 7e-2 at 1e14, 0.25 at 1e15,
    // 1.35 at 1e16), so from HI/LO = 1/eps no digit of the approximation is left.
    if hi / lo * f64::EPSILON >= 1.0 {
        return Err(CommandError::Usage(format!(
            "--band {text}: HI/LO = {:e} spans more than double precision resolves (1/eps = \
             {:e}); the filter's round-off (HI/LO) eps would swamp it: narrow the band (the \
             default is 1000 x around the arm's frequencies)",
            hi / lo,
            1.0 / f64::EPSILON
        )));
    }
    let tau = 2.0 * std::f64::consts::PI;
    Ok((lo * tau, hi * tau))
}

/// `statespace --approximate`: the arm with its fractional damper replaced by Oustaloup's
/// filter ([`flexlink::model::oustaloup`]), the exact ODE where there is no fractional damper,
/// with the measured FRF error against [`flexlink::arm::Arm::transfer`]. With `closed_loop`
/// (`--closed-loop`) the loop of `[control]` closed around that approximation
/// ([`flexlink::arm::Arm::approximate_closed_loop`]), its error measured against the exact
/// fractional loop's frequency response ([`flexlink::arm::Arm::loop_response`]), and the
/// filter's own error by the identity of [`flexlink::model::oustaloup::filter_error`] with
/// the exact loop's hub response to a hub torque in place of the open arm's. Cost: `O(n^3)`
/// once (Hessenberg form, eigenvalues) and `O(n^2)` per frequency of the error grid.
fn approximate_export(
    scn: &Scenario,
    set: &ModeSet,
    band: Option<(f64, f64)>,
    order: Option<usize>,
    closed_loop: bool,
) -> Result<StateSpaceExport> {
    use flexlink::model::oustaloup::{self as ou, FastFrf};
    use flexlink::model::timoshenko_kv::LinearStateSpace;
    use flexlink::output::statespace::ApproximationReport;
    const WHAT: &str = "statespace --approximate";
    if closed_loop && scn.control.is_none() {
        return usage(format!(
            "{WHAT} --closed-loop: the scenario has no [control] (control.law): there is no loop \
             to close; statespace --approximate without --closed-loop exports the open-loop arm"
        ));
    }
    let arm = build::linear_arm(scn, set).map_err(RunError::from)?;
    let Some((plant, freqs)) = arm.fractional_plant() else {
        return usage(format!("{WHAT}: the arm is not linear time-invariant"));
    };
    let alpha = scn.joint.order;
    let tau = 2.0 * std::f64::consts::PI;
    let Some(_) = plant.fractional_feedback else {
        let cl = if closed_loop {
            linear_loop(scn, set, "statespace --approximate --closed-loop")?
        } else {
            None
        };
        let a = cl.as_ref().map_or(&plant.a, |l| &l.a).clone();
        let approx = ou::Approximation {
            system: plant,
            filter: None,
        };
        let report = ApproximationReport {
            method: "exact".into(),
            band_hz: None,
            filter_order: 0,
            gain: None,
            zeros_rad_s: vec![],
            poles_rad_s: vec![],
            ripple: None,
            error_in_band: None,
            error_over_the_arm: None,
            error_below_band: None,
            error_above_band: None,
            max_eigenvalue_real_part: max_real_eigenvalue(&a),
            filter_error_over_the_arm: None,
            max_abs_a: Some(a.amax()),
        };
        if let Some(l) = cl {
            return Ok(StateSpaceExport::approximate_closed_loop(
                &scn.name,
                scn.model.name(),
                alpha,
                &l,
                report,
            ));
        }
        let report = ApproximationReport {
            method: "exact".into(),
            band_hz: None,
            filter_order: 0,
            gain: None,
            zeros_rad_s: vec![],
            poles_rad_s: vec![],
            ripple: None,
            error_in_band: None,
            error_over_the_arm: None,
            error_below_band: None,
            error_above_band: None,
            max_eigenvalue_real_part: max_real_eigenvalue(&approx.system.a),
            filter_error_over_the_arm: None,
            max_abs_a: Some(approx.system.a.amax()),
        };
        return Ok(StateSpaceExport::approximate(
            &scn.name,
            scn.model.name(),
            alpha,
            &approx,
            report,
        ));
    };
    let (lo, hi) = match band.or_else(|| ou::default_band(&freqs)) {
        Some(b) => b,
        None => {
            return usage(format!(
                "{WHAT}: the arm has no positive frequency to centre a band on: give --band LO:HI"
            ))
        }
    };
    let n = order.unwrap_or_else(|| ou::order_for_ripple(alpha, lo, hi, ou::DEFAULT_RIPPLE));
    let filter = ou::check_band(lo, hi, &freqs).and_then(|()| ou::Oustaloup::new(alpha, lo, hi, n));
    let filter = filter.map_err(|e| {
        CommandError::Usage(format!(
            "{WHAT} (--band {}:{} Hz, --order {n}): {e}",
            lo / tau,
            hi / tau
        ))
    })?;
    // the loop: the controller of the exact fractional loop (refusing a sampled or saturating
    // one naming the key), closed around the approximation
    let (approx, looped) = if closed_loop {
        let ctl = match build::fractional_loop(scn, set) {
            Ok(Some((_, ctl))) => ctl,
            Ok(None) => return usage(format!("{WHAT} --closed-loop: the arm is not linear")),
            Err(e @ BuildError::NotRepresentable { .. }) => {
                return usage(format!("{WHAT} --closed-loop: {e}"))
            }
            Err(e) => return Err(RunError::from(e).into()),
        };
        let l = arm
            .approximate_closed_loop(filter.clone(), &ctl)
            .map_err(|why| CommandError::Usage(format!("{WHAT} --closed-loop: {why}")))?;
        let system = LinearStateSpace {
            a: l.a.clone(),
            b: l.b.clone(),
            c: l.c.clone(),
            d: nalgebra::DVector::zeros(l.c.nrows()),
            order: 1.0,
            fractional_feedback: None,
            state_names: l.state_names.clone(),
            input_names: vec!["reference".into()],
            output_names: vec![],
        };
        let approx = ou::Approximation {
            system,
            filter: Some(filter.clone()),
        };
        (approx, Some((l, ctl)))
    } else {
        (ou::approximate(&plant, filter.clone()), None)
    };
    let frf = FastFrf::new(&approx.system);
    // the exact response the approximation is measured against: the arm's from the torque, or
    // the exact fractional loop's from the reference; and the hub angle's response to a hub
    // torque (the open arm's, or the loop's: its reference response over k_r + k_i / s with
    // k_r = 1) for the filter's own error
    let exact = |s| match &looped {
        None => arm.transfer(s),
        Some((_, ctl)) => arm.loop_response(ctl, s),
    };
    let torque_response = |s: num_complex::Complex64| match &looped {
        None => arm.transfer(s),
        Some((_, ctl)) => {
            let mut unit = ctl.clone();
            unit.reference_gain = 1.0;
            let k = 1.0 + ctl.integral_gain / s;
            arm.loop_response(&unit, s).map(|y| y.map(|v| v / k))
        }
    };
    let arm_lo = freqs
        .iter()
        .copied()
        .filter(|w| *w > 0.0 && w.is_finite())
        .fold(f64::INFINITY, f64::min);
    let arm_hi = freqs
        .iter()
        .copied()
        .filter(|w| w.is_finite())
        .fold(0.0, f64::max);
    let report = ApproximationReport {
        method: "oustaloup".into(),
        band_hz: Some([lo / tau, hi / tau]),
        filter_order: n,
        gain: Some(filter.gain),
        zeros_rad_s: filter.zeros.clone(),
        poles_rad_s: filter.poles.clone(),
        ripple: Some(ou::ripple(alpha, filter.log_step())),
        error_in_band: Some(ou::worst_error(&frf, &exact, lo, hi)),
        error_over_the_arm: (arm_hi > arm_lo)
            .then(|| ou::worst_error(&frf, &exact, arm_lo, arm_hi)),
        error_below_band: Some(ou::worst_error(&frf, &exact, lo / 10.0, lo)),
        error_above_band: Some(ou::worst_error(&frf, &exact, hi, hi * 10.0)),
        max_eigenvalue_real_part: max_real_eigenvalue(&approx.system.a),
        filter_error_over_the_arm: (arm_hi > arm_lo).then(|| {
            ou::filter_error(&filter, scn.joint.damping, &torque_response, arm_lo, arm_hi)
        }),
        max_abs_a: Some(approx.system.a.amax()),
    };
    // a band where the arm's response under- or overflows cannot be measured: say so
    let errors = [
        ("over the arm's frequencies", &report.error_over_the_arm),
        ("in the band", &report.error_in_band),
        ("in the decade below", &report.error_below_band),
        ("in the decade above", &report.error_above_band),
    ];
    if let Some((range, e)) = errors
        .iter()
        .find(|(_, e)| e.is_some_and(|e| !e.worst.is_finite()))
    {
        return usage(format!(
            "{WHAT} (--band {}:{} Hz): the FRF error {range} is {} (the response under- or \
             overflows there): give a --band around the arm's frequencies",
            lo / tau,
            hi / tau,
            e.map_or(f64::NAN, |e| e.worst)
        ));
    }
    let export = match &looped {
        Some((l, _)) => {
            StateSpaceExport::approximate_closed_loop(&scn.name, scn.model.name(), alpha, l, report)
        }
        None => StateSpaceExport::approximate(&scn.name, scn.model.name(), alpha, &approx, report),
    };
    for m in &export.matrices {
        for (r, row) in m.rows.iter().enumerate() {
            if let Some((c, v)) = row.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(RunError::from(flexlink::sanity::SanityError::NonFinite {
                    what: format!("{WHAT}: matrix {} (narrow --band or lower --order)", m.name),
                    column: (c + 1).to_string(),
                    row: r + 1,
                    value: *v,
                })
                .into());
            }
        }
    }
    Ok(export)
}

/// The approximation's band, order and worst errors on stderr (unless `--quiet`).
fn approximation_note(r: &flexlink::output::statespace::ApproximationReport) {
    if QUIET.load(std::sync::atomic::Ordering::Relaxed) {
        return;
    }
    let Some([lo, hi]) = r.band_hz else {
        eprintln!("statespace --approximate: the joint has no fractional damper (alpha = 1 or d = 0): the exact ODE");
        return;
    };
    let e = |x: &Option<flexlink::model::oustaloup::RangeError>| x.map_or(f64::NAN, |x| x.worst);
    eprintln!(
        "statespace --approximate: Oustaloup filter of order {} over [{lo:.4e}, {hi:.4e}] Hz; \
         worst relative FRF error {:.3e} over the arm's frequencies, {:.3e} in the band, {:.3e} \
         in the decade below, {:.3e} above",
        r.filter_order,
        e(&r.error_over_the_arm),
        e(&r.error_in_band),
        e(&r.error_below_band),
        e(&r.error_above_band),
    );
    // the measured errors pass through a dense resolvent of A: where they exceed the filter's
    // own error (the identity, no resolvent) by 10x, they measure that evaluation's rounding
    let (filter, measured) = (e(&r.filter_error_over_the_arm), e(&r.error_over_the_arm));
    if measured > 10.0 * filter {
        eprintln!(
            "statespace --approximate: the filter's own error over the arm's frequencies is \
             {filter:.3e} (identity Y_a/Y - 1 = -d (H - s^alpha) / (1/Y_theta + d (H - s^alpha))); \
             the larger measured error is the rounding of a dense resolvent of A in double \
             precision (max|A| = {:.3e}, u max|A| = {:.3e}): evaluate the exported model \
             with care (balance it, or use its modal form)",
            r.max_abs_a.unwrap_or(f64::NAN),
            f64::EPSILON * r.max_abs_a.unwrap_or(f64::NAN),
        );
    }
}

/// The largest real part of the eigenvalues of `a` (`None` if they do not converge).
fn max_real_eigenvalue(a: &nalgebra::DMatrix<f64>) -> Option<f64> {
    a.clone().try_schur(1e-14, 100 * a.nrows().max(1)).map(|s| {
        s.complex_eigenvalues()
            .iter()
            .map(|z| z.re)
            .fold(f64::NEG_INFINITY, f64::max)
    })
}

fn statespace(scn: &Scenario, format: MatrixFormat, out: Option<&Path>, form: Form) -> Result<()> {
    let set = solve_modes(scn, ModeMethodArg::Exact, 0.0)?;
    let export = match form {
        Form::ClosedLoop => closed_loop_export(scn, &set)?,
        Form::Open => state_space_export(scn, &set)?,
        Form::Approximate {
            band,
            order,
            closed_loop,
        } => approximate_export(scn, &set, band, order, closed_loop)?,
    };
    if let Some(r) = &export.approximation {
        approximation_note(r);
    }
    let out = out.filter(|p| *p != Path::new("-") || format == MatrixFormat::Csv);
    match (format, out) {
        (MatrixFormat::Json, None) => emit(None, &export.to_json()),
        (MatrixFormat::Json, Some(p)) => {
            export.save_json(p)?;
            wrote(&[p]);
            Ok(())
        }
        (MatrixFormat::Csv, Some(dir)) if dir == Path::new("-") => usage(
            "--format csv writes one file per matrix: -o - cannot be stdout, give a directory"
                .into(),
        ),
        (MatrixFormat::Csv, Some(dir)) => {
            export.save_csv(dir)?;
            wrote(&[dir]);
            Ok(())
        }
        (MatrixFormat::Csv, None) => {
            usage("--format csv writes one file per matrix: give the directory with -o DIR".into())
        }
    }
}
/// `flexlink simulate`: run, then write the set of files (with `plots.0`, the SVGs; with
/// `plots.1`, also the animated `link.svg`).
fn simulate(
    args: &ScenarioArgs,
    output: Option<PathBuf>,
    plots: (bool, bool),
    quiet: bool,
) -> Result<()> {
    let scn = load(args, &[])?;
    let dir = output.unwrap_or_else(|| scn.output.directory.clone());
    check_output_folder(args.scenario.as_deref(), &dir)?;
    // held until the set is in place: a second run into `dir` is refused meanwhile
    let _lock = output::lock_dir(&dir)?;
    output::set_interrupt_note(format!(
        "{} holds its previous complete set of files",
        dir.display()
    ));
    let mut progress = ProgressObserver::new("simulate", quiet);
    // the time series are streamed into the set as the run goes (bounded memory), the plots
    // drawn from a bounded copy built on the way
    let result = run::run_into_with(&scn, &mut progress, &dir, plots);
    progress.finish();
    let result = result?;
    if !quiet {
        for w in &result.warnings {
            eprintln!("warning: {w}");
        }
        eprintln!(
            "{}: {} steps of {} s with method {} in {:.3} s; wrote {}",
            scn.name,
            result.steps,
            scn.simulation.step,
            result.method,
            result.wall_s,
            dir.display()
        );
    }
    Ok(())
}

/// Refuse a `name` that is not a single plain path component: it names the default output
/// folder `flexlink-out/<name>`, and `..` or `a/b` would write elsewhere.
fn check_name(name: &str) -> Result<()> {
    let plain =
        !name.is_empty() && name != "." && name != ".." && !name.contains(['/', '\\', '\0']);
    if plain {
        Ok(())
    } else {
        usage(format!(
            "name = {name:?}: must be a single plain file name (no `/`, not `.` or `..`), since it names the default output folder flexlink-out/<name>"
        ))
    }
}

/// The checks of a folder target (`simulate`, `sweep`, `fit`) before anything runs:
/// [`refuse_stdout_folder`], [`refuse_input_in_output`].
fn check_output_folder(input: Option<&Path>, dir: &Path) -> Result<()> {
    refuse_stdout_folder(dir)?;
    refuse_input_in_output(input, dir)
}

/// Refuse `-o -` for a command whose output is a folder of files (`simulate`, `sweep`, `fit`):
/// for `modes`, `frf` and `statespace` `-` is stdout, but a set of files cannot go there, and
/// a folder named `-` is never what was meant (`-o ./-` still names one).
fn refuse_stdout_folder(dir: &Path) -> Result<()> {
    if dir.as_os_str() == "-" {
        return usage(
            "-o -: this command writes a folder of files (tip.csv, summary.json, ...), which stdout cannot hold; give a folder (-o ./- for a folder named -)"
                .to_owned(),
        );
    }
    Ok(())
}

/// Refuse an output folder whose set would replace or remove the user's input scenario
/// (`simulate scenario.toml -o .` would write its own `scenario.toml` over it).
fn refuse_input_in_output(input: Option<&Path>, dir: &Path) -> Result<()> {
    let Some(input) = input else { return Ok(()) };
    let (Ok(file), Ok(folder)) = (std::fs::canonicalize(input), std::fs::canonicalize(dir)) else {
        return Ok(());
    };
    let Ok(rest) = file.strip_prefix(&folder) else {
        return Ok(());
    };
    match rest.components().next() {
        Some(c) if output::is_own_name(c.as_os_str()) => usage(format!(
            "-o {}: the output would replace the input scenario {} (flexlink writes its own {} there); choose another output folder or move the scenario",
            dir.display(),
            input.display(),
            c.as_os_str().to_string_lossy()
        )),
        _ => Ok(()),
    }
}

/// `-j N` capped at [`JOBS_PER_CORE`] times the cores: more threads than that only cost memory
/// (each run holds its history) and start-up time; the cap is said on stderr.
fn cap_jobs(jobs: Option<usize>, quiet: bool) -> Option<usize> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let cap = JOBS_PER_CORE * cores;
    match jobs {
        Some(j) if j > cap => {
            if !quiet {
                eprintln!(
                    "warning: -j {j} is more than {JOBS_PER_CORE} x the {cores} cores; using -j {cap}"
                );
            }
            Some(cap)
        }
        j => j,
    }
}

/// The cap of `-j` per core.
const JOBS_PER_CORE: usize = 4;

/// The number of the 0-based combinations `0..total` in `shard`.
fn runs_in_shard(total: u128, shard: Option<flexlink::sweep::Shard>) -> u128 {
    match shard {
        None => total,
        Some(s) if total >= s.index as u128 => (total - s.index as u128) / s.count as u128 + 1,
        Some(_) => 0,
    }
}

/// The flags of one sweep.
pub struct SweepFlags<'a> {
    scenario: &'a Path,
    vary: &'a [String],
    set: &'a [String],
    output: Option<PathBuf>,
    jobs: Option<usize>,
    shard: Option<&'a str>,
    no_series: bool,
    plot: bool,
    metric: &'a str,
    max_runs: usize,
    resume: bool,
    quiet: bool,
}

/// `flexlink sweep` (README "Sweeps"): the run count is checked against `--max-runs` and said
/// before starting; each finished row is appended to `sweep.partial.csv` (or
/// `sweep-I-of-N.partial.csv`) as its run ends, after its series folder is in place; `--resume`
/// runs only the runs missing from it; at the end `sweep.csv` is written sorted by run and the
/// partial file removed. The sweep holds a lock file (`.flexlink-sweep[-I-of-N].lock`) in its
/// folder, so the same sweep cannot run twice at once; shards run side by side.
fn sweep(f: SweepFlags) -> Result<()> {
    use flexlink::sweep::{
        combinations, count_combinations, header_line, parse_vary, read_partial, row_line,
        run_sweep, Shard, MAX_COMBINATIONS,
    };
    let source = Source::read(f.scenario)?;
    let base = scenario::load(&source, f.set)?;
    check_name(&base.name)?;
    let varies = f
        .vary
        .iter()
        .map(|v| parse_vary(v))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    for (i, v) in varies.iter().enumerate() {
        if varies[..i].iter().any(|w| w.key == v.key) {
            return usage(format!("--vary {}: the key is varied twice", v.key));
        }
    }
    if f.jobs == Some(0) {
        return usage("-j 0: need at least one job".into());
    }
    let metric = sweep_metric(f.metric)?;
    let shard = f.shard.map(Shard::parse).transpose()?;
    let total = count_combinations(&varies);
    let runs = runs_in_shard(total, shard);
    if runs > f.max_runs as u128 {
        return usage(format!(
            "the sweep has {runs} runs{}, more than --max-runs {}: narrow the --vary lists, split it with --shard I/N, or raise --max-runs",
            shard.map_or(String::new(), |s| format!(" in shard {}/{}", s.index, s.count)),
            f.max_runs
        ));
    }
    if total > MAX_COMBINATIONS as u128 {
        return usage(format!(
            "the sweep has {total} combinations, more than the limit of {MAX_COMBINATIONS}"
        ));
    }
    let combos = combinations(&varies)?;
    let selected: Vec<usize> = (0..combos.len())
        .filter(|k| shard.is_none_or(|s| s.contains(*k)))
        .collect();
    // A key or value that no combination accepts is a bad command line, not a failed run.
    let first_err = selected
        .iter()
        .map(|&k| {
            // each varied value named by its --vary in errors
            let overrides: Vec<Override> = combos[k]
                .iter()
                .filter_map(|kv| kv.split_once('='))
                .map(|(key, v)| Override::with_origin(key, v, format!("--vary {key}={v}")))
                .collect();
            scenario::load_with(&source, f.set, &overrides).err()
        })
        .try_fold(None, |first: Option<ScenarioError>, e| match e {
            None => Err(()),
            Some(e) => Ok(first.or(Some(e))),
        });
    if let Ok(Some(e)) = first_err {
        return Err(CommandError::NoValidCombination(e));
    }
    let dir = f
        .output
        .unwrap_or_else(|| PathBuf::from(format!("{}-sweep", base.output.directory.display())));
    check_output_folder(Some(f.scenario), &dir)?;
    let jobs = cap_jobs(f.jobs, f.quiet);
    let stem = match shard {
        Some(s) => format!("sweep-{}-of-{}", s.index, s.count),
        None => "sweep".to_owned(),
    };
    let (final_path, partial_path, svg_path) = (
        dir.join(format!("{stem}.csv")),
        dir.join(format!("{stem}.partial.csv")),
        dir.join(format!("{stem}.svg")),
    );
    output::create_dir(&dir)?;
    let _lock = output::lock_file(&dir.join(format!(".flexlink-{stem}.lock")), &dir)?;
    // shared with the other shards, exclusive of a simulate or fit into the folder
    let _shared = output::files::share_dir(&dir)?;
    output::files::remove_stale(&dir);
    let keys: Vec<String> = varies.iter().map(|v| v.key.clone()).collect();
    let io = |p: &Path, e: std::io::Error| OutputError::Io {
        path: p.to_owned(),
        reason: e.to_string(),
    };

    // the rows finished by an earlier, interrupted invocation
    let mut done = std::collections::BTreeMap::new();
    let mut fresh = true;
    if f.resume {
        match std::fs::read_to_string(&partial_path) {
            Ok(text) => {
                let (rows, complete) = read_partial(&text, &keys, &combos).map_err(|why| {
                    CommandError::Usage(format!(
                        "--resume: {} is not of this sweep ({why}); run without --resume to start it anew",
                        partial_path.display()
                    ))
                })?;
                let file = open_append(&partial_path).map_err(|e| io(&partial_path, e))?;
                // a row cut by a kill is dropped
                file.set_len(complete as u64)
                    .map_err(|e| io(&partial_path, e))?;
                done = rows;
                fresh = false;
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && final_path.exists() => {
                if !f.quiet {
                    eprintln!(
                        "nothing to resume: {} is complete (no {})",
                        final_path.display(),
                        partial_path.display()
                    );
                }
                return Ok(());
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(io(&partial_path, e).into()),
        }
    }
    if fresh {
        // a sweep's folder holds a complete sweep (sweep.csv) or one in progress (the partial
        // file), never an old sweep.csv beside new rows
        for p in [&final_path, &svg_path] {
            match std::fs::remove_file(p) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io(p, e).into()),
                _ => {}
            }
        }
        let header = header_line(&keys);
        output::write_atomic(&partial_path, |w| w.write_all(header.as_bytes()))?;
    }
    let partial = open_append(&partial_path).map_err(|e| io(&partial_path, e))?;
    let todo: Vec<usize> = selected
        .iter()
        .copied()
        .filter(|k| !done.contains_key(&(k + 1)))
        .collect();
    if !f.quiet {
        let threads = jobs.unwrap_or_else(rayon::current_num_threads);
        eprintln!(
            "sweep: {} runs{}{}, on {} threads, into {}",
            todo.len(),
            shard.map_or(String::new(), |s| format!(
                " (shard {}/{} of {total} combinations)",
                s.index, s.count
            )),
            if done.is_empty() {
                String::new()
            } else {
                format!("; {} finished before", done.len())
            },
            threads.min(todo.len().max(1)),
            dir.display()
        );
    }
    output::set_interrupt_note(format!(
        "the rows of the finished runs are in {}; continue with the same command and --resume",
        partial_path.display()
    ));
    let bar = flexlink::progress::counter("sweep", "runs", todo.len() as u64, f.quiet);
    let appender = std::sync::Mutex::new((partial, None::<std::io::Error>));
    let on_row = |row: &flexlink::sweep::SweepRow| {
        bar.inc(1);
        let line = row_line(row);
        let mut a = appender.lock().unwrap_or_else(|e| e.into_inner());
        if a.1.is_none() {
            // one write of the whole line; no fsync (src/output/files.rs: durability)
            if let Err(e) = a.0.write_all(line.as_bytes()) {
                a.1 = Some(e);
            }
        }
    };
    let rows = run_sweep(
        &source,
        f.set,
        &combos,
        &todo,
        jobs,
        (!f.no_series).then_some(dir.as_path()),
        &on_row,
    )?;
    bar.finish_and_clear();
    let (_, append_error) = appender.into_inner().unwrap_or_else(|e| e.into_inner());
    if let Some(e) = append_error {
        return Err(io(&partial_path, e).into());
    }
    for r in &rows {
        if let Some(row) = flexlink::sweep::parse_line(&row_line(r)) {
            done.insert(r.run, row);
        }
    }
    let mut text = header_line(&keys);
    for row in done.values() {
        text.push_str(&row.line);
    }
    output::write_atomic(&final_path, |w| w.write_all(text.as_bytes()))?;
    std::fs::remove_file(&partial_path).map_err(|e| io(&partial_path, e))?;
    remove_stale_runs(&dir, &selected, shard, f.no_series);
    let finished: Vec<&flexlink::sweep::FinishedRow> = done.values().collect();
    let failed = finished.iter().filter(|r| r.failed()).count();
    if failed > 0 && failed == finished.len() {
        return Err(CommandError::AllRunsFailed {
            runs: failed,
            path: final_path,
            first: finished[0].fields.last().cloned().unwrap_or_default(),
        });
    }
    if f.plot {
        let svg = sweep_plot(&finished, &varies, &keys, metric, &base.name)?;
        output::write_atomic(&svg_path, |w| w.write_all(svg.as_bytes()))?;
    }
    if !f.quiet {
        let svg = if f.plot {
            format!(", {}", svg_path.display())
        } else {
            String::new()
        };
        eprintln!(
            "{} runs ({} failed); wrote {}{svg}",
            finished.len(),
            failed,
            final_path.display()
        );
    }
    if failed > 0 {
        let _ = writeln!(
            std::io::stderr(),
            "warning: {failed} of {} runs failed; their rows hold the error",
            finished.len()
        );
    }
    Ok(())
}

/// Open `path` for appending, never through a symlink (`O_NOFOLLOW`).
fn open_append(path: &Path) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .append(true)
        .custom_flags(libc::O_NOFOLLOW)
        .open(path)
}

/// Remove the series folders `run-NNNN` of this shard that this sweep did not produce (an
/// earlier, larger sweep's; all of them with `--no-series`); other shards' stay.
fn remove_stale_runs(
    dir: &Path,
    selected: &[usize],
    shard: Option<flexlink::sweep::Shard>,
    no_series: bool,
) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(n) = name.to_str().and_then(output::files::run_number) else {
            continue;
        };
        let Some(k) = n.checked_sub(1) else { continue };
        let mine = shard.is_none_or(|s| s.contains(k));
        if mine && (no_series || selected.binary_search(&k).is_err()) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// The `--metric` of `sweep --plot`: one of sweep.csv's metric columns
/// ([`flexlink::output::columns::SWEEP_METRICS`]), checked before any run.
fn sweep_metric(name: &str) -> Result<&'static flexlink::output::columns::Column> {
    use flexlink::output::columns::SWEEP_METRICS;
    if let Some(c) = SWEEP_METRICS.iter().find(|c| c.name == name) {
        return Ok(c);
    }
    let names: Vec<&str> = SWEEP_METRICS.iter().map(|c| c.name).collect();
    let hint = scenario::diagnostic::nearest(name, &names)
        .map_or(String::new(), |n| format!(" (did you mean `{n}`?)"));
    usage(format!(
        "--metric {name}: not a metric column of sweep.csv{hint}; one of {}",
        names.join(", ")
    ))
}

/// Axis label of a sweep.csv metric column: its name without the unit suffix, in words, and
/// its unit (`peak tip deflection (m)`); a dimensionless one says so.
fn metric_label(c: &flexlink::output::columns::Column) -> String {
    let unit = c.unit.split(',').next().unwrap_or("").trim();
    let mut words = c.name.to_owned();
    for suffix in ["_rad_s", "_hz", "_rad", "_m", "_s"] {
        if let Some(w) = words.strip_suffix(suffix) {
            words = w.to_owned();
            break;
        }
    }
    let words = words.replace('_', " ");
    match unit {
        "1" | "" => format!("{words} (dimensionless)"),
        u => format!("{words} ({u})"),
    }
}

/// `sweep --plot`: `metric` over the varied keys, numeric key values as they are, others
/// (method names) by their position in the `--vary` list; axes labelled with the keys' units
/// ([`scenario::template::key_unit`]).
fn sweep_plot(
    rows: &[&flexlink::sweep::FinishedRow],
    varies: &[flexlink::sweep::Vary],
    keys: &[String],
    metric: &flexlink::output::columns::Column,
    title: &str,
) -> Result<String> {
    let values: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| {
            r.fields[1..]
                .iter()
                .zip(varies)
                .map(|(v, var)| {
                    v.parse::<f64>().unwrap_or_else(|_| {
                        var.values.iter().position(|x| x == v).unwrap_or(0) as f64
                    })
                })
                .collect()
        })
        .collect();
    let column = flexlink::output::columns::sweep_header(keys)
        .iter()
        .position(|h| *h == metric.name);
    let metric_values: Vec<f64> = rows
        .iter()
        .map(|r| {
            column
                .and_then(|j| r.fields.get(j))
                .and_then(|v| v.parse().ok())
                .unwrap_or(f64::NAN)
        })
        .collect();
    let key_labels: Vec<String> = keys
        .iter()
        .zip(varies)
        .map(|(k, var)| {
            let numeric = var.values.iter().all(|v| v.parse::<f64>().is_ok());
            match scenario::template::key_unit(k) {
                _ if !numeric => format!("{k} ({})", var.values.join(", ")),
                Some(u) if u != "1" => format!("{k} ({u})"),
                _ => k.clone(),
            }
        })
        .collect();
    let label = metric_label(metric);
    Ok(flexlink::plot::sweep_svg(&flexlink::plot::Sweep {
        keys,
        key_labels: &key_labels,
        values: &values,
        metric: &label,
        metric_values: &metric_values,
        title,
    })?)
}

/// The arguments of `flexlink fit` that make the request.
struct FitFlags {
    scenario: PathBuf,
    data: PathBuf,
    free: Vec<String>,
    column: Vec<String>,
    sigma: Vec<String>,
    set: Vec<String>,
    max_iterations: usize,
}

/// `flexlink fit` (SPEC.md "Fitting"): parse the flags, fit, write `fit.json`, `fitted.toml`,
/// `fit.csv` (and `fit.svg`) as one set; exit 1 (files written) when not converged.
fn fit(f: FitFlags, output: Option<PathBuf>, plot: bool, quiet: bool) -> Result<()> {
    use flexlink::fit;
    let free = f
        .free
        .iter()
        .map(|a| fit::parse_free(a))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let columns = f
        .column
        .iter()
        .map(|a| fit::parse_pair("--column", a))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let sigmas = f
        .sigma
        .iter()
        .map(|a| fit::parse_sigma(a))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    if f.max_iterations == 0 {
        return usage("--max-iterations 0: need at least 1".into());
    }
    let source = Source::read(&f.scenario)?;
    // the scenario's own warnings and name check, as every command
    let scn = load(
        &ScenarioArgs {
            scenario: Some(f.scenario.clone()),
            set: f.set.clone(),
        },
        &[],
    )?;
    let dir =
        output.unwrap_or_else(|| PathBuf::from("flexlink-out").join(format!("{}-fit", scn.name)));
    check_output_folder(Some(&f.scenario), &dir)?;
    let req = fit::FitRequest {
        source,
        sets: f.set,
        data: f.data,
        free,
        columns,
        sigmas,
        max_iterations: f.max_iterations,
    };
    // held until the set is in place: a second run into `dir` is refused meanwhile
    let _lock = output::lock_dir(&dir)?;
    let outcome = fit::fit(&req)?;
    fit::report::write(&outcome, &dir, plot)?;
    if !quiet {
        for w in &outcome.warnings {
            eprintln!("warning: {w}");
        }
        for p in &outcome.parameters {
            eprintln!(
                "{} = {:.6e} +- {:.2e} (start {:?})",
                p.key, p.estimate, p.std_error, p.initial
            );
        }
        eprintln!(
            "{}: {} after {} iterations ({} model runs) in {:.3} s; wrote {}",
            scn.name,
            if outcome.converged {
                "converged"
            } else {
                "not converged"
            },
            outcome.iterations,
            outcome.evaluations,
            outcome.wall_s,
            dir.display()
        );
    }
    if outcome.converged {
        Ok(())
    } else {
        Err(CommandError::NotConverged {
            reason: outcome.reason,
            dir,
        })
    }
}
