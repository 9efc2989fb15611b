//! How flexlink puts files on disk (README "Guarantees"):
//!
//! - **One file** ([`write_atomic`]): written into a fresh temporary file beside the target
//!   (`tempfile`: a random name opened with `O_EXCL`, so a symlink planted at a predictable name
//!   is never followed) and renamed over the target. A target that is a symlink is replaced
//!   itself (the file it points to is never written), except where it leads to something that
//!   is not a regular file. A target that is not a regular file (a character device, a FIFO, a
//!   socket, `/dev/stdout`, `-` for stdout) is written into directly, never renamed over.
//! - **A set of files** ([`write_set`]): the whole set is written into a fresh temporary folder
//!   beside the target folder, then swapped in: with `renameat2(RENAME_EXCHANGE)` when the
//!   target holds only files of flexlink's own names ([`is_own_name`]), so the folder holds the
//!   complete old set or the complete new set at every instant, even under SIGKILL; when it also
//!   holds files of other names (which are never touched) the new files are renamed in one by
//!   one while the SIGINT/SIGTERM handler is held off, and only a SIGKILL or a power loss inside
//!   those few renames could mix the sets. Own names the new run did not produce are removed.
//! - **Locks** ([`lock_dir`], [`lock_file`]): an advisory `flock` held for the whole command, so
//!   a second run into the same folder is refused; the kernel drops it when the process dies.
//! - **Stale temporaries** ([`remove_stale`]): every temporary name is
//!   `.<target>.flexlink-<pid>-<random>`; one whose process is gone is removed by the next write
//!   into that folder.
//! - **Interruption** ([`interrupt_and_exit`]): the SIGINT/SIGTERM handler removes every
//!   temporary file and folder being written, under the same lock as the swap, and exits 1.
//!
//! # Durability: no fsync
//! No file is fsynced. Every promise above is about the namespace as other processes see it,
//! which the kernel keeps consistent across the death of this process however it dies (signal,
//! `SIGKILL`, disk full, `ulimit -f`): the page cache survives the process, and `rename` is
//! atomic in it. fsync only adds durability against a power loss or a kernel crash, where a
//! renamed file could come back empty; it cost a 100-run sweep 1.8x on disk against tmpfs
//! (issue 14), so flexlink trades it away: results are recomputable, and a power loss during a
//! run is an event the user sees.

use std::ffi::{CString, OsStr, OsString};
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::{FileTypeExt, MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::OutputError;

/// Temporary files and folders being written right now, removed by [`interrupt_and_exit`].
/// The swap of a set holds this lock, so the handler never removes a folder mid-swap.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// What the interrupt message says about the output (set by the command).
static INTERRUPT_NOTE: Mutex<String> = Mutex::new(String::new());

fn pending() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Set what the interrupt message says about the output folder.
pub fn set_interrupt_note(note: String) {
    *INTERRUPT_NOTE.lock().unwrap_or_else(|e| e.into_inner()) = note;
}

/// The SIGINT/SIGTERM handler: remove every temporary being written (waiting for a swap in
/// progress to finish), print the message and exit 1. The lock is held until the process
/// exits, so no new swap starts.
pub fn interrupt_and_exit() -> ! {
    let mut p = pending();
    for f in p.drain(..) {
        remove_any(&f);
    }
    let note = INTERRUPT_NOTE.lock().map(|n| n.clone()).unwrap_or_default();
    let note = if note.is_empty() {
        "no temporary file was left behind; every output holds its previous complete content"
            .to_owned()
    } else {
        note
    };
    let _ = writeln!(io::stderr(), "error: interrupted (SIGINT/SIGTERM); {note}");
    std::process::exit(1);
}

fn track(p: &Path) {
    pending().push(p.to_owned());
}

fn untrack(list: &mut Vec<PathBuf>, p: &Path) {
    list.retain(|x| x != p);
}

fn remove_any(p: &Path) {
    match fs::symlink_metadata(p) {
        Ok(m) if m.is_dir() => {
            let _ = fs::remove_dir_all(p);
        }
        Ok(_) => {
            let _ = fs::remove_file(p);
        }
        Err(_) => {}
    }
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::Io {
        path: path.to_owned(),
        reason: e.to_string(),
    }
}

/// Whether `name` is one of the files flexlink writes into a run or sweep folder: the run's
/// set (`tip.csv modal.csv control.csv modes.csv poles.csv scenario.toml summary.json tip.svg
/// modes.svg link.svg`), a fit's (`fit.json fitted.toml fit.csv fit.svg`),
/// a sweep's (`sweep.csv`, `sweep.svg`, `sweep.partial.csv`, the shard forms
/// `sweep-I-of-N.csv/.svg/.partial.csv`) and the series folders `run-NNNN`. A new output file
/// is added here, so that an old one does not survive beside new results.
pub fn is_own_name(name: &OsStr) -> bool {
    const RUN: [&str; 14] = [
        "tip.csv",
        "modal.csv",
        "control.csv",
        "modes.csv",
        "poles.csv",
        "scenario.toml",
        "summary.json",
        "tip.svg",
        "modes.svg",
        "link.svg",
        "fit.json",
        "fitted.toml",
        "fit.csv",
        "fit.svg",
    ];
    let Some(s) = name.to_str() else {
        return false;
    };
    if RUN.contains(&s) || run_number(s).is_some() {
        return true;
    }
    let stem = s
        .strip_suffix(".partial.csv")
        .or_else(|| s.strip_suffix(".csv"))
        .or_else(|| s.strip_suffix(".svg"));
    match stem {
        Some("sweep") => true,
        Some(st) => st.strip_prefix("sweep-").is_some_and(|r| {
            r.split_once("-of-").is_some_and(|(i, n)| {
                !i.is_empty()
                    && !n.is_empty()
                    && i.bytes().all(|b| b.is_ascii_digit())
                    && n.bytes().all(|b| b.is_ascii_digit())
            })
        }),
        None => false,
    }
}

/// `N` of a series folder name `run-NNNN` (at least four digits).
pub fn run_number(name: &str) -> Option<usize> {
    let d = name.strip_prefix("run-")?;
    (d.len() >= 4 && d.bytes().all(|b| b.is_ascii_digit()))
        .then(|| d.parse().ok())
        .flatten()
}

/// The prefix of every temporary name for `target`: `.<target>.flexlink-<pid>-`.
fn temp_prefix(target: &OsStr) -> OsString {
    let mut p = OsString::from(".");
    p.push(target);
    p.push(format!(".flexlink-{}-", std::process::id()));
    p
}

fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    // SAFETY: kill with signal 0 only checks whether the process exists.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// Remove the temporaries in `dir` (`.<name>.flexlink-<pid>-<random>`) whose process is gone:
/// what a run killed by SIGKILL or a power loss left.
pub fn remove_stale(dir: &Path) {
    // once per folder and process: a sweep writes thousands of run folders into one
    static CLEANED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
    {
        let mut cleaned = CLEANED.lock().unwrap_or_else(|e| e.into_inner());
        if cleaned.iter().any(|d| d == dir) {
            return;
        }
        cleaned.push(dir.to_owned());
    }
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(s) = name.to_str() else { continue };
        if !s.starts_with('.') {
            continue;
        }
        let Some((_, rest)) = s.rsplit_once(".flexlink-") else {
            continue;
        };
        let Some((pid, random)) = rest.split_once('-') else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        if random.is_empty() || pid == std::process::id() || process_alive(pid) {
            continue;
        }
        remove_any(&e.path());
    }
}

/// Fault injection for the tests (debug builds only, README "Guarantees"):
/// `FLEXLINK_FAIL_WRITE_AT=N` makes the N-th file written by this process (1-based) fail with
/// ENOSPC after its first bytes; `FLEXLINK_PAUSE_WRITE_AT=N` pauses 3 s inside the N-th file,
/// so that a test can signal the process while it writes; `FLEXLINK_FAIL_WRITE_CALL=K` makes
/// the K-th write call (1-based, over every file of this process: a header or a row of a
/// streamed table is one) fail with ENOSPC, a disk that fills in the middle of a run.
mod inject {
    use std::sync::atomic::{AtomicUsize, Ordering};

    static FILES: AtomicUsize = AtomicUsize::new(0);
    static WRITES: AtomicUsize = AtomicUsize::new(0);

    /// Whether this write call is the one to fail (`FLEXLINK_FAIL_WRITE_CALL`).
    pub fn write_fails() -> bool {
        static AT: std::sync::OnceLock<Option<usize>> = std::sync::OnceLock::new();
        match *AT.get_or_init(|| env("FLEXLINK_FAIL_WRITE_CALL")) {
            Some(k) => WRITES.fetch_add(1, Ordering::SeqCst) + 1 == k,
            None => false,
        }
    }

    fn env(name: &str) -> Option<usize> {
        if !cfg!(debug_assertions) {
            return None;
        }
        std::env::var(name).ok()?.parse().ok()
    }

    /// The number of this file, and whether it is to fail, counted once per file.
    pub fn next() -> (bool, bool) {
        let k = FILES.fetch_add(1, Ordering::SeqCst) + 1;
        (
            env("FLEXLINK_FAIL_WRITE_AT") == Some(k),
            env("FLEXLINK_PAUSE_WRITE_AT") == Some(k),
        )
    }

    /// The hook of the sweep tests: `FLEXLINK_SLOW_RUN_MS` milliseconds of sleep per run.
    pub fn slow_run() {
        if let Some(ms) = env("FLEXLINK_SLOW_RUN_MS") {
            std::thread::sleep(std::time::Duration::from_millis(ms as u64));
        }
    }
}

pub use inject::slow_run as test_slow_run;

/// A writer that fails or pauses where [`inject`] says.
struct Injected<W> {
    inner: W,
    fail: bool,
    pause: bool,
}

impl<W: Write> Injected<W> {
    fn new(inner: W) -> Self {
        let (fail, pause) = inject::next();
        Injected { inner, fail, pause }
    }
}

impl<W: Write> Write for Injected<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.fail || inject::write_fails() {
            // a partial write, then the disk is full
            let _ = self.inner.write(&buf[..buf.len().min(8)]);
            let _ = self.inner.flush();
            return Err(io::Error::from_raw_os_error(libc::ENOSPC));
        }
        let n = self.inner.write(buf)?;
        if self.pause {
            self.pause = false;
            let _ = self.inner.flush();
            std::thread::sleep(std::time::Duration::from_secs(3));
        }
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// Write `bytes` to stdout. A closed stdout (`| head -1`) ends the process quietly with exit
/// 0, as a pipe reader that has seen enough expects; another error (a full disk behind `>`) is
/// an [`OutputError::Io`] naming stdout (exit 1).
pub fn write_stdout(
    fill: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), OutputError> {
    let stdout = io::stdout();
    let mut lock = stdout.lock();
    let mut w = Injected::new(&mut lock);
    let r = fill(&mut w).and_then(|()| w.flush());
    match r {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => std::process::exit(0),
        Err(e) => Err(io_err(Path::new("stdout"), e)),
    }
}

/// Where a single-file target leads.
enum Target {
    /// Standard output (`-`, `/dev/stdout`).
    Stdout,
    /// Not a regular file (device, FIFO, socket, a descriptor under /proc or /dev): written
    /// into directly.
    Stream,
    /// A regular file, a symlink (replaced itself), or nothing yet: temporary file + rename.
    Replace,
}

fn classify(path: &Path) -> Result<Target, OutputError> {
    if path == Path::new("-") || path == Path::new("/dev/stdout") {
        return Ok(Target::Stdout);
    }
    match fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(io_err(path, "is a directory; give a file name")),
        Ok(m) if !m.is_file() => Ok(Target::Stream),
        Ok(_) => {
            // a symlink into /proc or /dev (/dev/fd/1, /proc/self/fd/3) is an open stream
            let link = fs::symlink_metadata(path).map(|m| m.file_type().is_symlink());
            if link.unwrap_or(false) {
                if let Ok(real) = fs::canonicalize(path) {
                    if real.starts_with("/proc") || real.starts_with("/dev") {
                        return Ok(Target::Stream);
                    }
                }
            }
            Ok(Target::Replace)
        }
        Err(_) => Ok(Target::Replace),
    }
}

/// Write `path` atomically (module docs): `fill` writes into a fresh temporary file beside it,
/// which is renamed over `path`; on any error the temporary file is removed and `path` keeps
/// its old content. `-`, `/dev/stdout` and targets that are not regular files are written into
/// directly.
///
/// # Errors
/// [`OutputError::Io`] naming `path` and the OS error.
pub fn write_atomic<F>(path: &Path, fill: F) -> Result<(), OutputError>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    match classify(path)? {
        Target::Stdout => return write_stdout(fill),
        Target::Stream => {
            let file = OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(|e| io_err(path, e))?;
            let mut w = Injected::new(BufWriter::new(file));
            return fill(&mut w)
                .and_then(|()| w.flush())
                .map_err(|e| io_err(path, e));
        }
        Target::Replace => {}
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| io_err(path, "not a file name"))?;
    remove_stale(dir);
    let tmp = tempfile::Builder::new()
        .prefix(&temp_prefix(name))
        .tempfile_in(dir)
        .map_err(|e| io_err(path, e))?;
    track(tmp.path());
    let tmp_path = tmp.path().to_owned();
    let result = (|| -> io::Result<()> {
        let mut w = Injected::new(BufWriter::new(tmp.as_file()));
        fill(&mut w)?;
        w.flush()
    })();
    let mut list = pending();
    untrack(&mut list, &tmp_path);
    match result {
        Ok(()) => tmp
            .persist(path)
            .map(|_| ())
            .map_err(|e| io_err(path, e.error)),
        Err(e) => {
            drop(tmp);
            Err(io_err(path, e))
        }
    }
}

/// Write a new file `name` into the fresh folder `dir` of a set (never an existing file, never
/// through a symlink: `O_EXCL`).
///
/// # Errors
/// [`OutputError::Io`] naming the file.
pub fn write_new<F>(dir: &Path, name: &str, fill: F) -> Result<(), OutputError>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let mut file = NewFile::create(dir, name)?;
    let filled = fill(&mut file);
    file.finish(filled)
}

/// A new file `name` in the fresh folder of a set, written as the run goes ([`write_new`] in
/// pieces: a streamed `tip.csv`): created with `O_EXCL`, buffered, subject to the fault
/// injection of the tests like every file of a set.
pub struct NewFile {
    path: PathBuf,
    w: Injected<BufWriter<File>>,
}

impl NewFile {
    /// Create `dir/name` (never an existing file, never through a symlink).
    ///
    /// # Errors
    /// [`OutputError::Io`] naming the file.
    pub fn create(dir: &Path, name: &str) -> Result<Self, OutputError> {
        let path = dir.join(name);
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|e| io_err(&path, e))?;
        Ok(NewFile {
            w: Injected::new(BufWriter::new(file)),
            path,
        })
    }

    /// The error of writing this file, naming it.
    pub fn error(&self, e: io::Error) -> OutputError {
        io_err(&self.path, e)
    }

    /// Flush it, after `written` (the outcome of the writes into it).
    ///
    /// # Errors
    /// [`OutputError::Io`] naming the file: the first write error, or the flush's.
    pub fn finish(mut self, written: io::Result<()>) -> Result<(), OutputError> {
        written
            .and_then(|()| self.w.flush())
            .map_err(|e| io_err(&self.path, e))
    }
}

impl Write for NewFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.w.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.w.flush()
    }
}

/// An absolute, resolved form of the folder `dir`, its parent created if needed.
fn resolve_dir(dir: &Path) -> Result<PathBuf, OutputError> {
    if dir.exists() {
        return fs::canonicalize(dir).map_err(|e| io_err(dir, e));
    }
    let name = dir
        .file_name()
        .ok_or_else(|| io_err(dir, "not a folder name"))?;
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(parent).map_err(|e| io_err(parent, e))?;
    Ok(fs::canonicalize(parent)
        .map_err(|e| io_err(parent, e))?
        .join(name))
}

fn c_path(p: &Path) -> io::Result<CString> {
    CString::new(p.as_os_str().as_bytes()).map_err(|_| io::Error::other("path holds a NUL byte"))
}

/// `renameat2(a, b, RENAME_EXCHANGE)`: swap two paths atomically.
fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    let (ca, cb) = (c_path(a)?, c_path(b)?);
    // SAFETY: two valid NUL-terminated paths, relative to the current directory.
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Write a set of files into the folder `dir` (module docs): `fill` writes the whole set into a
/// fresh temporary folder beside `dir` (with [`write_new`]), which is then swapped in. Files of
/// flexlink's own names that the new set lacks are removed; files of other names stay. On any
/// error nothing in `dir` changes and the temporary folder is removed.
///
/// # Errors
/// [`OutputError::Io`] for the file or folder that could not be written.
pub fn write_set<F>(dir: &Path, fill: F) -> Result<(), OutputError>
where
    F: FnOnce(&Path) -> Result<(), OutputError>,
{
    let dir = resolve_dir(dir)?;
    let parent = dir
        .parent()
        .ok_or_else(|| io_err(&dir, "no parent folder"))?;
    let name = dir
        .file_name()
        .ok_or_else(|| io_err(&dir, "not a folder name"))?;
    remove_stale(parent);
    let staging = tempfile::Builder::new()
        .prefix(&temp_prefix(name))
        .tempdir_in(parent)
        .map_err(|e| io_err(&dir, e))?;
    track(staging.path());
    // an error names the file of the target folder, not of the temporary one
    let result = fill(staging.path()).map_err(|e| match e {
        OutputError::Io { path, reason } => OutputError::Io {
            path: path
                .strip_prefix(staging.path())
                .map_or(path.clone(), |rest| dir.join(rest)),
            reason,
        },
        e => e,
    });
    let mut list = pending();
    untrack(&mut list, staging.path());
    result?;
    let staging = staging.keep();
    let installed = install(&staging, &dir);
    remove_any(&staging);
    drop(list);
    installed.map_err(|e| io_err(&dir, e))
}

/// Swap the complete set in `staging` into `dir` (called with [`PENDING`] held); afterwards
/// `staging` holds what is to be removed.
fn install(staging: &Path, dir: &Path) -> io::Result<()> {
    let produced: Vec<OsString> = fs::read_dir(staging)?
        .map(|e| e.map(|e| e.file_name()))
        .collect::<io::Result<_>>()?;
    let old = match fs::symlink_metadata(dir) {
        Ok(m) if m.is_dir() => fs::read_dir(dir)?
            .map(|e| e.map(|e| e.file_name()))
            .collect::<io::Result<Vec<_>>>()?,
        Ok(_) => return Err(io::Error::other("exists and is not a folder")),
        Err(_) => return fs::rename(staging, dir),
    };
    let own = |n: &OsStr| is_own_name(n) || produced.iter().any(|p| p == n);
    let is_cwd = std::env::current_dir()
        .ok()
        .and_then(|c| fs::canonicalize(c).ok())
        .is_some_and(|c| c == dir);
    if !is_cwd && old.iter().all(|n| own(n)) && exchange(staging, dir).is_ok() {
        return Ok(());
    }
    // Files of other names stay: move the new files in one by one, then the stale own ones out.
    let trash = staging.join(".flexlink-old");
    fs::create_dir(&trash)?;
    for n in &produced {
        let dst = dir.join(n);
        if fs::symlink_metadata(&dst).is_ok_and(|m| m.is_dir()) {
            fs::rename(&dst, trash.join(n))?;
        }
        fs::rename(staging.join(n), &dst)?;
    }
    for n in old.iter().filter(|n| own(n) && !produced.contains(n)) {
        fs::rename(dir.join(n), trash.join(n))?;
    }
    Ok(())
}

/// An advisory lock held for the life of the value (the kernel drops it when the process
/// dies, however it dies). Dropped, it removes what it created: the lock file, or the output
/// folder if it made it and the folder is still empty (a run that failed leaves nothing).
#[derive(Debug)]
pub struct Lock {
    file: Option<File>,
    /// The lock file to remove, or the folder to remove if empty.
    remove: Option<(PathBuf, bool)>,
}

impl Drop for Lock {
    fn drop(&mut self) {
        // removed while still locked, so that a waiter sees the unlinked inode and retries
        if let Some((path, is_dir)) = self.remove.take() {
            if is_dir {
                let _ = fs::remove_dir(path);
            } else {
                let _ = fs::remove_file(path);
            }
        }
        drop(self.file.take());
    }
}

fn flock(file: &File) -> io::Result<bool> {
    use std::os::fd::AsRawFd;
    // SAFETY: flock on a descriptor this process owns.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r == 0 {
        return Ok(true);
    }
    let e = io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
        Ok(false)
    } else {
        Err(e)
    }
}

/// Whether the open `file` is still what `path` names (not unlinked or swapped meanwhile).
fn still_at(file: &File, path: &Path) -> bool {
    match (file.metadata(), fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// A shared lock on the existing folder `dir` for the life of the file: a sweep's shards share
/// it, and a run's [`lock_dir`] (exclusive) is refused while it is held, and the other way round
/// (a run's set swap would otherwise remove the sweep's `sweep.csv` and `run-NNNN/`).
///
/// # Errors
/// [`OutputError::Busy`] if a run holds the folder, [`OutputError::Io`] if it cannot be opened.
pub fn share_dir(dir: &Path) -> Result<File, OutputError> {
    use std::os::fd::AsRawFd;
    let file = File::open(dir).map_err(|e| io_err(dir, e))?;
    // SAFETY: flock on a descriptor this process owns.
    if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_SH | libc::LOCK_NB) } != 0 {
        let e = io::Error::last_os_error();
        return Err(match e.raw_os_error() {
            Some(libc::EWOULDBLOCK) => OutputError::Busy {
                path: dir.to_owned(),
            },
            _ => io_err(dir, e),
        });
    }
    Ok(file)
}

/// Lock the output folder `dir` of a run (created if needed) against a second flexlink run.
///
/// # Errors
/// [`OutputError::Busy`] if another run holds it, [`OutputError::Io`] if it cannot be created.
pub fn lock_dir(dir: &Path) -> Result<Lock, OutputError> {
    let created = !dir.exists();
    // a FIFO, device, file or dangling symlink at the folder's name: say so (not EEXIST)
    if let Some(m) = fs::symlink_metadata(dir).ok().filter(|_| !dir.is_dir()) {
        let what = match m.file_type() {
            t if t.is_symlink() => "a symlink to nothing",
            t if t.is_fifo() => "a FIFO",
            t if t.is_char_device() || t.is_block_device() => "a device",
            _ => "a file",
        };
        return Err(io_err(
            dir,
            format!("exists and is {what}, not a folder: -o names the folder of the run's files"),
        ));
    }
    fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    for _ in 0..10 {
        let file = File::open(dir).map_err(|e| io_err(dir, e))?;
        if !flock(&file).map_err(|e| io_err(dir, e))? {
            return Err(OutputError::Busy {
                path: dir.to_owned(),
            });
        }
        // a set swapped in meanwhile is a new folder: lock that one
        if still_at(&file, dir) {
            return Ok(Lock {
                file: Some(file),
                remove: created.then(|| (dir.to_owned(), true)),
            });
        }
    }
    Err(OutputError::Busy {
        path: dir.to_owned(),
    })
}

/// Lock with the lock file `path` (created if needed, removed when the lock is dropped; a
/// process killed holding it leaves it, harmless, and the next one reuses it). `what` is the
/// folder the message names.
///
/// # Errors
/// As [`lock_dir`].
pub fn lock_file(path: &Path, what: &Path) -> Result<Lock, OutputError> {
    for _ in 0..10 {
        // a symlink planted at its name is removed, never followed
        if fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
            fs::remove_file(path).map_err(|e| io_err(path, e))?;
        }
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .custom_flags(libc::O_NOFOLLOW)
            .open(path)
            .map_err(|e| io_err(path, e))?;
        if !flock(&file).map_err(|e| io_err(path, e))? {
            return Err(OutputError::Busy {
                path: what.to_owned(),
            });
        }
        // the previous holder removed it as we opened it: lock the new one
        if still_at(&file, path) {
            return Ok(Lock {
                file: Some(file),
                remove: Some((path.to_owned(), false)),
            });
        }
    }
    Err(OutputError::Busy {
        path: what.to_owned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_names() {
        for n in [
            "tip.csv",
            "run-0001",
            "run-12345",
            "sweep.csv",
            "sweep.partial.csv",
            "sweep-2-of-8.csv",
            "sweep-2-of-8.partial.csv",
            "sweep.svg",
        ] {
            assert!(is_own_name(OsStr::new(n)), "{n}");
        }
        for n in [
            "notes.txt",
            "run-1",
            "run-abcd",
            "sweep-x.csv",
            "tip.csv.bak",
        ] {
            assert!(!is_own_name(OsStr::new(n)), "{n}");
        }
    }

    #[test]
    fn a_set_replaces_the_old_one_and_keeps_other_names() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path().join("out");
        fs::create_dir(&d).unwrap();
        fs::write(d.join("tip.svg"), "old").unwrap();
        fs::write(d.join("tip.csv"), "old").unwrap();
        write_set(&d, |s| write_new(s, "tip.csv", |w| w.write_all(b"new"))).unwrap();
        assert_eq!(fs::read_to_string(d.join("tip.csv")).unwrap(), "new");
        assert!(!d.join("tip.svg").exists());
        fs::write(d.join("notes.txt"), "mine").unwrap();
        write_set(&d, |s| write_new(s, "modes.csv", |w| w.write_all(b"m"))).unwrap();
        assert_eq!(fs::read_to_string(d.join("notes.txt")).unwrap(), "mine");
        assert!(!d.join("tip.csv").exists());
        let names: Vec<_> = fs::read_dir(tmp.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "no temporary beside the folder");
    }
}
