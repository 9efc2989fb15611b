//! Simulate a scenario through the library and print its tip deflection and closed-loop poles.
//!
//! `cargo run --release --example tip_deflection [SCENARIO.toml] [KEY=VALUE...]`
//! (without a file: the built-in seed arm; each KEY=VALUE is a `--set`).

use flexlink::arm::Output;
use flexlink::integrate::NoObserver;
use flexlink::scenario::{load, Source};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let source = match args.first() {
        Some(a) if a.ends_with(".toml") => Source::read(std::path::Path::new(&args.remove(0)))?,
        _ => Source::builtin(),
    };
    let scn = load(&source, &args)?;
    let sim = flexlink::build::simulation(&scn)?;
    let series = sim.run(&mut NoObserver)?;
    let time = series.time();
    let deflection = series.output(Output::TipDeflection);
    let (k, peak) = deflection
        .iter()
        .enumerate()
        .fold((0, 0.0_f64), |(k, p), (i, w)| {
            if w.abs() > p {
                (i, w.abs())
            } else {
                (k, p)
            }
        });
    println!(
        "{} ({}, {}): {} samples, peak |tip deflection| {peak:.6e} m at t = {:.4} s",
        scn.name,
        scn.model.name(),
        sim.options.method.name(),
        time.len(),
        time[k]
    );
    match sim.arm.poles() {
        Some(poles) => {
            for p in poles {
                println!(
                    "pole {:+.6e} {:+.6e}i  ({:.4} Hz, damping ratio {:.4})",
                    p.s.re,
                    p.s.im,
                    p.frequency_hz(),
                    p.damping_ratio()
                );
            }
        }
        None => println!("no poles: the arm is not linear time-invariant"),
    }
    Ok(())
}
