//! Make the synthetic "measured" log of `scenarios/fit-seed-arm.toml` (README "Fitting"):
//! that scenario with the true joint `c = 2`, `d = 0.5`, `alpha = 0.5`, its hub angle and tip
//! deflection every 1 ms over 2 s, with seeded Gaussian noise of 1 % of each column's RMS.
//!
//! `cargo run --release --example fit_log` rewrites `scenarios/fit-seed-arm-log.csv`.

use std::path::Path;

use flexlink::fit::synthetic::time_log;
use flexlink::output::format::csv::write_table;
use flexlink::output::write_atomic;
use flexlink::scenario::{load, Source};

/// The seed of the noise.
const SEED: u64 = 13;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let source = Source::read(&dir.join("fit-seed-arm.toml"))?;
    let truth = [
        "joint.stiffness=2.0".to_owned(),
        "joint.damping=0.5".to_owned(),
        "joint.order=0.5".to_owned(),
    ];
    let scn = load(&source, &truth)?;
    let log = time_log(&scn, &["hub_angle_rad", "tip_deflection_m"], 0.01, SEED)?;
    let path = dir.join("fit-seed-arm-log.csv");
    write_atomic(&path, |w| {
        writeln!(
            w,
            "# synthetic: flexlink's seed arm, c = 2, d = 0.5, alpha = 0.5, 1 % noise (seed {SEED}); examples/fit_log.rs"
        )?;
        write_table(w, &log)
    })?;
    println!("wrote {} ({} rows)", path.display(), log.rows.len());
    Ok(())
}
