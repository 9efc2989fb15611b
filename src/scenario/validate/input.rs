//! `[input]`: the motor torque (pinned hub) or hub angle (clamped hub) signal.

use std::path::Path;

use super::{choice, finite, non_negative, positive, Checked, Ctx};
use crate::beam::RootBoundary;
use crate::input::Input;
use crate::scenario::diagnostic::{Problem, TableError};
use crate::scenario::raw::RawInput;
use crate::scenario::{InputKind, InputSpec};

/// `[input]`: `kind` (default none) and the keys it needs: `amplitude` (step, pulse, bang-bang,
/// sine), `duration` (pulse, bang-bang), `frequency` (sine), `rate` + `ramp_time` (spin-up, a
/// clamped hub only: `boundary`, `None` when `[hub]` is in error, skips that check), `file`
/// (table, relative to the scenario's folder). A key given that the kind does not use is a
/// warning.
pub(super) fn input(
    ctx: &Ctx,
    raw: Option<RawInput>,
    boundary: Option<RootBoundary>,
    scenario_path: Option<&Path>,
) -> Checked<InputSpec> {
    signal(ctx, "input", raw, boundary, scenario_path)
}

/// A signal table `[section]` (`[input]`, or `[reference]`: the same kinds and keys, errors
/// naming `section.key`): as [`input`]. `boundary`: the hub's, for the spin-up's refusal on a
/// pinned hub (`None`: not checked; a hub-angle reference may take the spin-up's profile).
pub(super) fn signal(
    ctx: &Ctx,
    section: &str,
    raw: Option<RawInput>,
    boundary: Option<RootBoundary>,
    scenario_path: Option<&Path>,
) -> Checked<InputSpec> {
    let key = |k: &str| format!("{section}.{k}");
    let Some(ri) = raw else {
        return Ok(InputSpec {
            kind: InputKind::None,
            amplitude: None,
            start: 0.0,
            duration: None,
            frequency: None,
            rate: None,
            ramp_time: None,
            file: None,
            columns: None,
            signal: Input::None,
        });
    };
    let kind = choice(
        ctx,
        &key("kind"),
        ri.kind.as_deref(),
        &InputKind::ALL,
        InputKind::None,
    );
    let start = non_negative(ctx, &key("start"), ri.start, 0.0);
    let amplitude = ri
        .amplitude
        .map(|a| finite(ctx, &key("amplitude"), a))
        .transpose();
    let duration = positive(ctx, &key("duration"), ri.duration);
    let frequency = positive(ctx, &key("frequency"), ri.frequency);
    let rate = ri.rate.map(|r| finite(ctx, &key("rate"), r)).transpose();
    let ramp_time = positive(ctx, &key("ramp_time"), ri.ramp_time);
    let kind = kind?;
    for (key, given) in [
        ("amplitude", ri.amplitude.is_some()),
        ("start", ri.start.is_some()),
        ("duration", ri.duration.is_some()),
        ("frequency", ri.frequency.is_some()),
        ("rate", ri.rate.is_some()),
        ("ramp_time", ri.ramp_time.is_some()),
        ("file", ri.file.is_some()),
        ("columns", ri.columns.is_some()),
    ] {
        if given && !kind.uses(key) {
            ctx.warn(
                &format!("{section}.{key}"),
                format!(
                    "does not apply to {section}.kind = \"{}\" and is ignored",
                    kind.name()
                ),
            );
        }
    }
    let (start, amplitude, duration, frequency, rate, ramp_time) =
        (start?, amplitude?, duration?, frequency?, rate?, ramp_time?);
    let need_amp = || {
        amplitude.ok_or_else(|| {
            ctx.err_because(
                &key("amplitude"),
                &key("kind"),
                format!("is required for {section}.kind = \"{}\"", kind.name()),
            )
        })
    };
    let need = |name: &str, v: Option<f64>, what: &str| {
        v.ok_or_else(|| {
            ctx.err_because(
                name,
                &key("kind"),
                format!(
                    "is required for {section}.kind = \"{}\" ({what})",
                    kind.name()
                ),
            )
        })
    };
    let signal = match kind {
        InputKind::None => Input::None,
        InputKind::Step => Input::Step {
            amplitude: need_amp()?,
            start,
        },
        InputKind::Pulse => {
            let (amplitude, duration) = (
                need_amp(),
                need(&key("duration"), duration, "pulse length in s"),
            );
            Input::Pulse {
                amplitude: amplitude?,
                start,
                duration: duration?,
            }
        }
        InputKind::BangBang => {
            let (amplitude, duration) = (
                need_amp(),
                need(&key("duration"), duration, "total length in s"),
            );
            Input::BangBang {
                amplitude: amplitude?,
                start,
                duration: duration?,
            }
        }
        InputKind::Sine => {
            let (amplitude, frequency) = (need_amp(), need(&key("frequency"), frequency, "Hz"));
            Input::Sine {
                amplitude: amplitude?,
                start,
                frequency: frequency?,
            }
        }
        InputKind::SpinUp => {
            if boundary.is_some_and(|b| b != RootBoundary::Clamped) {
                return Err(ctx.err(&key("kind"), "\"spin-up\" prescribes the hub angle: it needs hub.boundary = \"clamped\" (model timoshenko-kv)"));
            }
            let (rate, ramp_time) = (
                need(&key("rate"), rate, "final spin rate in rad/s"),
                need(&key("ramp_time"), ramp_time, "s"),
            );
            Input::SpinUp {
                rate: rate?,
                ramp_time: ramp_time?,
                start,
            }
        }
        InputKind::Table => {
            let file = ri.file.as_deref().ok_or_else(|| {
                ctx.err_because(
                    &key("file"),
                    &key("kind"),
                    format!("is required for {section}.kind = \"table\" (a CSV with columns time_s,value)"),
                )
            })?;
            let base = scenario_path
                .and_then(Path::parent)
                .unwrap_or_else(|| Path::new("."));
            let path = base.join(file);
            let names = match ri.columns.as_deref() {
                None => [TIME_COLUMN.to_owned(), VALUE_COLUMN.to_owned()],
                Some([t, v]) if t != v => [t.clone(), v.clone()],
                Some(_) => {
                    return Err(ctx.err(
                        &key("columns"),
                        "must name two different columns of the table: [time, value] (default [\"time_s\", \"value\"])",
                    ))
                }
            };
            let (times, values) = read_table(&path, &names).map_err(|source| {
                ctx.report(
                    &key("file"),
                    super::Part::Entry,
                    Problem::Table { path, source },
                )
            })?;
            Input::Table { times, values }
        }
    };
    Ok(InputSpec {
        kind,
        amplitude,
        start,
        duration,
        frequency,
        rate,
        ramp_time,
        file: ri.file,
        columns: ri.columns,
        signal,
    })
}

/// Largest input table read, bytes (64 MiB, about 2.5 million rows of `time_s,value`): a
/// larger file is refused before it is read, so `input.file` cannot exhaust memory.
pub const MAX_TABLE_BYTES: u64 = 64 * 1024 * 1024;

/// Longest excerpt of a table line an error message shows, characters.
const EXCERPT_CHARS: usize = 40;

/// Whether a line looks like a CSV row of the table (`time_s,value`): printable ASCII with
/// exactly one comma. Only such a line is ever quoted in an error message, and only as a short
/// escaped excerpt ([`excerpt`]): a file that is not a table (`/etc/passwd`, a binary) is never
/// echoed.
fn looks_like_csv(line: &str) -> bool {
    line.bytes()
        .all(|b| (0x20..0x7f).contains(&b) || b == b'\t')
        && line.bytes().filter(|&b| b == b',').count() == 1
}

/// At most [`EXCERPT_CHARS`] characters of `text`, escaped (`escape_default`), with `...` when
/// cut; `None` unless the text [`looks_like_csv`] (or is a single cell of such a row: `cell`).
fn excerpt(text: &str, cell: bool) -> Option<String> {
    let ok = if cell {
        looks_like_csv(&format!("{text},"))
    } else {
        looks_like_csv(text)
    };
    ok.then(|| {
        let cut: String = text.chars().take(EXCERPT_CHARS).collect();
        let more = if text.chars().count() > EXCERPT_CHARS {
            "..."
        } else {
            ""
        };
        format!("{}{more}", cut.escape_default())
    })
}

/// Open `path` for reading only if it is a regular file of at most [`MAX_TABLE_BYTES`]: a FIFO,
/// a device, a socket or a folder is refused before it is opened (a FIFO would block, a device
/// such as `/dev/zero` never ends); the file is opened non-blocking (Linux) and checked again
/// after opening, so a path swapped for a FIFO in between does not block either. The contents
/// are read with the size cap, so a file that grows while read is cut and refused.
pub(super) fn read_capped(path: &Path) -> Result<Vec<u8>, TableError> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(TableError::Open)?;
    let regular = |m: &std::fs::Metadata| -> Result<(), TableError> {
        if !m.is_file() {
            return Err(TableError::NotRegular);
        }
        if m.len() > MAX_TABLE_BYTES {
            return Err(TableError::TooLarge { bytes: m.len() });
        }
        Ok(())
    };
    regular(&meta)?;
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // O_NONBLOCK on Linux: opening a FIFO returns at once instead of waiting for a writer.
        opts.custom_flags(0o4000);
    }
    let file = opts.open(path).map_err(TableError::Open)?;
    regular(&file.metadata().map_err(TableError::Open)?)?;
    let mut bytes = Vec::new();
    file.take(MAX_TABLE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(TableError::Open)?;
    if bytes.len() as u64 > MAX_TABLE_BYTES {
        return Err(TableError::TooLarge {
            bytes: bytes.len() as u64,
        });
    }
    Ok(bytes)
}

/// The default column names of an input table (`input.columns` changes them).
pub const TIME_COLUMN: &str = "time_s";
/// See [`TIME_COLUMN`].
pub const VALUE_COLUMN: &str = "value";

/// The field separator of a table, from its first line: a tab if there is one, else `;` if
/// there is one and no `,`, else `,`.
fn separator(bytes: &[u8]) -> u8 {
    let first = bytes.split(|b| *b == b'\n').next().unwrap_or(&[]);
    if first.contains(&b'\t') {
        b'\t'
    } else if first.contains(&b';') && !first.contains(&b',') {
        b';'
    } else {
        b','
    }
}

/// Read an input table: a regular file of at most [`MAX_TABLE_BYTES`] ([`read_capped`]),
/// fields separated by `,`, `;` or tabs ([`separator`]), a header naming the time and value
/// columns `names` (other columns are ignored), then rows of finite numbers with strictly
/// increasing times. Errors give the 1-based line of the file. Error messages quote the file
/// only through [`excerpt`].
pub fn read_table(path: &Path, names: &[String; 2]) -> Result<(Vec<f64>, Vec<f64>), TableError> {
    let bytes = read_capped(path)?;
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .delimiter(separator(&bytes))
        .from_reader(bytes.as_slice());
    let headers = rdr
        .headers()
        .map_err(|_| TableError::Header {
            expected: names.join(","),
            found: None,
        })?
        .clone();
    let find = |name: &str| headers.iter().position(|h| h == name);
    let (Some(jt), Some(jv)) = (find(&names[0]), find(&names[1])) else {
        let line = headers.iter().collect::<Vec<_>>().join(",");
        return Err(TableError::Header {
            expected: names.join(","),
            found: excerpt(&line, false),
        });
    };
    let (mut times, mut values) = (Vec::new(), Vec::new());
    for (i, rec) in rdr.records().enumerate() {
        let row = i + 2;
        let rec = rec?;
        let num = |j: usize| -> Result<f64, TableError> {
            let v: f64 = rec[j].parse().map_err(|_| TableError::NotANumber {
                row,
                text: excerpt(&rec[j], true).unwrap_or_else(|| "(not printable)".to_owned()),
            })?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(TableError::NotFinite { row, value: v })
            }
        };
        let (t, v) = (num(jt)?, num(jv)?);
        if let Some(&last) = times.last() {
            if t <= last {
                return Err(TableError::NotIncreasing { row, time: t, last });
            }
        }
        times.push(t);
        values.push(v);
    }
    if times.is_empty() {
        return Err(TableError::Empty);
    }
    Ok((times, values))
}
