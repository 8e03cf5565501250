//! How rone reads and writes files so that neither a crash, nor a second process, nor
//! a hostile or mistaken argument can cost a user their work. Every file rone reads or
//! writes goes through this module.
//!
//! - **Reading** ([`read_text`], [`read_bytes`]): the path is looked at before it is
//!   opened, so a folder, a FIFO or a device is refused without being opened (a FIFO
//!   would block the reader forever); a file larger than the limit for its kind (given
//!   here, generous for any real file) is refused before it is read.
//! - **Writing** ([`write_atomically`]): to a temporary beside the file, synced, renamed
//!   over it, the folder synced, so after a crash at any instant the file is either the
//!   old one or the new one, whole. The file is written only if it is absent or is one
//!   that rone wrote: each kind of file rone writes carries a mark it can check
//!   ([`FileKind`]: its format line, its header), so a user's file of the same name is
//!   refused, never overwritten. Nothing is written through or over a symbolic link, a
//!   folder or a special file.
//! - **Signals** ([`exit_after_writes`]): a process asked to end at once while it writes
//!   ends when the writes under way are done, so no stop leaves a temporary behind.
//! - **Locks** ([`FolderLock`]): an advisory lock on a folder's `rone.lock`, released by
//!   the kernel when its process ends however it ends, so that two processes never work
//!   in one run folder at the same time and a killed one never leaves a stale lock.
//! - **Publishing once** ([`publish_once`]): a file that many processes may try to write
//!   at the same time (a sweep's manifest) is written exactly once, whole.

use std::io::{Read, Write};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};

/// The most an experiment or sweep file (hand-written TOML) may hold: 1 MiB.
pub const CONFIG_LIMIT: u64 = 1 << 20;
/// The most a small result file (`summary.json`, `study.json`, `table3.json`) may hold:
/// 1 MiB.
pub const RESULT_LIMIT: u64 = 1 << 20;
/// The most a controller file may hold: 64 MiB (a network of about three million
/// parameters).
pub const CONTROLLER_LIMIT: u64 = 64 << 20;
/// The most a `generations.csv` may hold: 256 MiB (millions of generations).
pub const TABLE_LIMIT: u64 = 256 << 20;
/// The most a sweep's `sweep.json` may hold: 64 MiB (hundreds of thousands of runs).
pub const MANIFEST_LIMIT: u64 = 64 << 20;
/// The most a checkpoint may hold: 1 GiB (a CMA-ES covariance of 10,000 parameters).
pub const CHECKPOINT_LIMIT: u64 = 1 << 30;

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is larger than its kind may be.
    #[error(
        "{path}: {size} bytes is more than {kind} may hold ({limit} bytes); is it the right file?"
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// What kind of file it should be, with its article ("an experiment file").
        kind: &'static str,
        /// Its size in bytes.
        size: u64,
        /// The limit for its kind.
        limit: u64,
    },
    /// The path is not a regular file (a folder, a device, a pipe).
    #[error("{path}: not a regular file (it is {what}), so not {kind}")]
    NotFile {
        /// The path.
        path: PathBuf,
        /// What it is instead.
        what: &'static str,
        /// What kind of file it should be.
        kind: &'static str,
    },
    /// The file is not UTF-8 text.
    #[error("{path}: not a text file (the byte at offset {offset} is not UTF-8)")]
    NotText {
        /// The file.
        path: PathBuf,
        /// The offset of the first byte that is not UTF-8.
        offset: usize,
    },
}

/// What the entry of type `kind` is, in words.
fn describe(kind: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if kind.is_dir() {
        "a folder"
    } else if kind.is_symlink() {
        "a symbolic link"
    } else if kind.is_fifo() {
        "a FIFO"
    } else if kind.is_socket() {
        "a socket"
    } else if kind.is_block_device() || kind.is_char_device() {
        "a device"
    } else {
        "a regular file"
    }
}

/// Opens the regular file at `path` for reading without blocking on it: the path is
/// looked at first (following links, as a reader does), and anything but a regular
/// file is refused unopened.
fn open_regular(path: &Path, kind: &'static str) -> Result<std::fs::File, ReadError> {
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(ReadError::NotFile {
            path: path.to_path_buf(),
            what: describe(meta.file_type()),
            kind,
        });
    }
    // Non-blocking, in case the path was swapped for a FIFO meanwhile.
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if !meta.is_file() {
        return Err(ReadError::NotFile {
            path: path.to_path_buf(),
            what: describe(meta.file_type()),
            kind,
        });
    }
    Ok(file)
}

/// The bytes of the file at `path`, `kind` of file (with its article, for the error),
/// if it holds at most `limit` bytes.
pub fn read_bytes(path: &Path, kind: &'static str, limit: u64) -> Result<Vec<u8>, ReadError> {
    let file = open_regular(path, kind)?;
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let too_large = |size| ReadError::TooLarge {
        path: path.to_path_buf(),
        kind,
        size,
        limit,
    };
    let size = file.metadata().map_err(io)?.len();
    if size > limit {
        return Err(too_large(size));
    }
    // The size may grow while reading: read one byte past the limit at most.
    let mut bytes = Vec::with_capacity(size as usize);
    file.take(limit + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// The first `n` bytes (or fewer, of a shorter file) of the regular file at `path`, and
/// its size.
pub fn read_head(path: &Path, kind: &'static str, n: u64) -> Result<(Vec<u8>, u64), ReadError> {
    let file = open_regular(path, kind)?;
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let size = file.metadata().map_err(io)?.len();
    let mut head = Vec::with_capacity(n.min(size) as usize);
    file.take(n).read_to_end(&mut head).map_err(io)?;
    Ok((head, size))
}

/// The last `n` bytes (or all, of a shorter file) of the regular file at `path`.
pub fn read_tail(path: &Path, kind: &'static str, n: u64) -> Result<Vec<u8>, ReadError> {
    use std::io::Seek;
    let mut file = open_regular(path, kind)?;
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let size = file.metadata().map_err(io)?.len();
    file.seek(std::io::SeekFrom::Start(size.saturating_sub(n)))
        .map_err(io)?;
    let mut tail = Vec::with_capacity(n.min(size) as usize);
    file.take(n).read_to_end(&mut tail).map_err(io)?;
    Ok(tail)
}

/// The text of the `kind` of file at `path`, if it holds at most `limit` bytes of UTF-8.
pub fn read_text(path: &Path, kind: &'static str, limit: u64) -> Result<String, ReadError> {
    let bytes = read_bytes(path, kind, limit)?;
    String::from_utf8(bytes).map_err(|e| ReadError::NotText {
        path: path.to_path_buf(),
        offset: e.utf8_error().valid_up_to(),
    })
}

/// How many bytes of an existing file [`FileKind::is_ours`] looks at.
pub const MARK_BYTES: u64 = 4096;

/// A kind of file rone writes, and the mark by which rone recognises a file of that kind
/// as one it wrote (so that it may replace it): a prefix, or a check of the file's first
/// [`MARK_BYTES`] bytes.
#[derive(Clone, Copy, Debug)]
pub struct FileKind {
    /// What the file is, with its article ("a controller file"), for messages.
    pub what: &'static str,
    mark: Mark,
    /// Whether an empty file is one of this kind: one rone creates and then fills,
    /// which another process may see empty for a moment.
    may_be_empty: bool,
}

/// How a [`FileKind`] is recognised.
#[derive(Clone, Copy, Debug)]
enum Mark {
    /// The file starts with these bytes.
    Prefix(&'static str),
    /// The check says so of the file's first bytes.
    Check(fn(&[u8]) -> bool),
    /// Never: a file only ever created, never replaced.
    None,
}

impl FileKind {
    /// A kind whose files start with `prefix`.
    pub const fn starting_with(what: &'static str, prefix: &'static str) -> Self {
        FileKind {
            what,
            mark: Mark::Prefix(prefix),
            may_be_empty: false,
        }
    }

    /// This kind, an empty file counting as one of it (a file rone creates and then
    /// fills: another process may see it empty for a moment).
    pub const fn or_empty(self) -> Self {
        FileKind {
            may_be_empty: true,
            ..self
        }
    }

    /// A kind whose files `check` recognises from their first [`MARK_BYTES`] bytes.
    pub const fn recognised_by(what: &'static str, check: fn(&[u8]) -> bool) -> Self {
        FileKind {
            what,
            mark: Mark::Check(check),
            may_be_empty: false,
        }
    }

    /// A kind of file rone only ever creates: an existing file is never replaced.
    pub const fn created_once(what: &'static str) -> Self {
        FileKind {
            what,
            mark: Mark::None,
            may_be_empty: false,
        }
    }

    /// Whether a file whose first bytes are `head` is one of this kind that rone wrote.
    pub fn is_ours(&self, head: &[u8]) -> bool {
        if head.is_empty() && self.may_be_empty {
            return true;
        }
        match self.mark {
            Mark::Prefix(prefix) => head.starts_with(prefix.as_bytes()),
            Mark::Check(check) => check(head),
            Mark::None => false,
        }
    }
}

/// Why a file was not written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// The file could not be written.
    #[error("{path}: cannot write: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file is there that rone did not write (or one that was changed since).
    #[error(
        "{path}: exists and is not {what} written by rone, so rone does not replace it; move it \
         away or choose another name"
    )]
    NotOurs {
        /// The file.
        path: PathBuf,
        /// What rone would have written there.
        what: &'static str,
    },
    /// A file is there that rone creates new, and never replaces.
    #[error("{path}: already exists; rone makes this file new and does not replace it")]
    Exists {
        /// The file.
        path: PathBuf,
    },
    /// Something other than a file is there: a link, a folder, a device.
    #[error(
        "{path}: is {found}, not a file; rone writes nothing through or over it (it would \
         have written {what}); choose another name"
    )]
    NotFile {
        /// The path.
        path: PathBuf,
        /// What is there.
        found: &'static str,
        /// What rone would have written there.
        what: &'static str,
    },
}

/// Checks that `path` may receive a file of `kind`: it is absent, or a regular file (not
/// a link) that carries `kind`'s mark.
pub fn check_writable(path: &Path, kind: &FileKind) -> Result<(), WriteError> {
    let meta = match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(source) => {
            return Err(WriteError::Io {
                path: path.to_path_buf(),
                source,
            });
        }
        Ok(meta) => meta,
    };
    if !meta.is_file() {
        return Err(WriteError::NotFile {
            path: path.to_path_buf(),
            found: describe(meta.file_type()),
            what: kind.what,
        });
    }
    let not_ours = || WriteError::NotOurs {
        path: path.to_path_buf(),
        what: kind.what,
    };
    match read_head(path, kind.what, MARK_BYTES) {
        Ok((head, _)) if kind.is_ours(&head) => Ok(()),
        Ok(_) => Err(not_ours()),
        Err(ReadError::Io { source, .. }) => Err(WriteError::Io {
            path: path.to_path_buf(),
            source,
        }),
        Err(_) => Err(not_ours()),
    }
}

/// The temporary file `path` is written to before it is renamed into place.
pub fn temporary(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Writes `bytes`, a file of `kind`, to `path` so that after a crash at any instant
/// `path` holds either its old contents or `bytes`, whole: through [`temporary`],
/// synced, renamed, the folder synced. Refused ([`check_writable`]) if `path` is a link,
/// a folder or a special file, or a file without `kind`'s mark. The tests' crash hook
/// ([`CRASH_HOOK`]) may abort it between the steps.
pub fn write_atomically(path: &Path, bytes: &[u8], kind: &FileKind) -> Result<(), WriteError> {
    check_writable(path, kind)?;
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| WriteError::Io { path, source }
    };
    let _writing = Writing::start();
    let crash = crash_stage(path);
    let crash_point = |stage: &str| match crash.as_deref() {
        Some(hook) if hook == stage => std::process::abort(),
        Some(hook) if hook.strip_prefix("pause-") == Some(stage) => {
            std::thread::sleep(std::time::Duration::from_secs(3));
        }
        _ => {}
    };
    let tmp = temporary(path);
    remove_stale_temporary(&tmp, kind)?;
    let mut file = std::fs::File::create_new(&tmp).map_err(io(path))?;
    let written = (|| {
        file.write_all(bytes)?;
        crash_point("written");
        file.sync_all()?;
        drop(file);
        crash_point("synced");
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = written {
        // A full disk, a file size limit: the old file stands, and nothing of the new
        // one is left.
        let _ = std::fs::remove_file(&tmp);
        return Err(io(path)(e));
    }
    crash_point("renamed");
    sync_folder(parent(path)).map_err(io(parent(path)))
}

/// Removes the temporary `tmp` of a write that a killed process left behind (a regular
/// file: rone's own); anything else of that name is refused.
fn remove_stale_temporary(tmp: &Path, kind: &FileKind) -> Result<(), WriteError> {
    match std::fs::symlink_metadata(tmp) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(WriteError::Io {
            path: tmp.to_path_buf(),
            source,
        }),
        Ok(meta) if meta.is_file() => std::fs::remove_file(tmp).map_err(|source| WriteError::Io {
            path: tmp.to_path_buf(),
            source,
        }),
        Ok(meta) => Err(WriteError::NotFile {
            path: tmp.to_path_buf(),
            found: describe(meta.file_type()),
            what: kind.what,
        }),
    }
}

/// Creates the file `path`, which must not exist (nor be a link), for appending to.
pub fn create_new(path: &Path) -> Result<std::fs::File, WriteError> {
    std::fs::File::create_new(path).map_err(|source| match source.kind() {
        std::io::ErrorKind::AlreadyExists => WriteError::Exists {
            path: path.to_path_buf(),
        },
        _ => WriteError::Io {
            path: path.to_path_buf(),
            source,
        },
    })
}

/// The folder `path` is in.
fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Creates the folder `path` and the folders above it that are missing, and syncs the
/// folder it was made in.
pub fn create_folder(path: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(path)?;
    sync_folder(parent(path))
}

/// Publishes `bytes` as `path` exactly once, however many processes try at the same
/// time (the shards of a sweep on a shared file system): each writes and syncs a file of
/// its own beside `path` ([`is_publish_temporary`]), then hard-links it to `path`, which
/// fails for all but the first. `Ok(true)`: this call published `path`; `Ok(false)`:
/// `path` existed, and is left as it was. `path` never holds a partial file.
pub fn publish_once(path: &Path, bytes: &[u8]) -> std::io::Result<bool> {
    static CALLS: AtomicUsize = AtomicUsize::new(0);
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let own = path.with_file_name(format!(
        ".{name}.{}.{}.tmp",
        std::process::id(),
        CALLS.fetch_add(1, Ordering::Relaxed)
    ));
    let _writing = Writing::start();
    let written = (|| {
        let mut file = std::fs::File::create_new(&own)?;
        file.write_all(bytes)?;
        file.sync_all()
    })();
    let linked = written.and_then(|()| match std::fs::hard_link(&own, path) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
        Err(e) => Err(e),
    });
    let removed = std::fs::remove_file(&own);
    let published = linked?;
    removed?;
    sync_folder(parent(path))?;
    Ok(published)
}

/// Whether the file named `name` is one that [`publish_once`] writes on its way to the
/// file named `target` (left behind only by a process killed in between).
pub fn is_publish_temporary(name: &str, target: &str) -> bool {
    let number = |part: &str| !part.is_empty() && part.bytes().all(|b| b.is_ascii_digit());
    // `.TARGET.PID.CALL.tmp`
    name.strip_prefix('.')
        .and_then(|rest| rest.strip_prefix(target))
        .and_then(|rest| rest.strip_prefix('.'))
        .and_then(|rest| rest.strip_suffix(".tmp"))
        .and_then(|numbers| numbers.split_once('.'))
        .is_some_and(|(pid, call)| number(pid) && number(call))
}

/// Syncs a folder's entries (a rename into it, a file created in it) to disk.
pub fn sync_folder(folder: &Path) -> std::io::Result<()> {
    let folder = if folder.as_os_str().is_empty() {
        Path::new(".")
    } else {
        folder
    };
    std::fs::File::open(folder)?.sync_all()
}

/// Whether `a` and `b` name the same file (the same inode of the same device).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Writes under way in this process ([`Writing`]).
static WRITING: AtomicUsize = AtomicUsize::new(0);
/// The exit status asked for by [`exit_after_writes`], or −1.
static EXIT_STATUS: AtomicI32 = AtomicI32::new(-1);

/// A write under way: while one lives, [`exit_after_writes`] waits for it.
struct Writing;

impl Writing {
    fn start() -> Self {
        WRITING.fetch_add(1, Ordering::SeqCst);
        Writing
    }
}

impl Drop for Writing {
    fn drop(&mut self) {
        if WRITING.fetch_sub(1, Ordering::SeqCst) == 1 {
            let status = EXIT_STATUS.load(Ordering::SeqCst);
            if status >= 0 {
                // SAFETY: `_exit` ends the process; every file written is whole.
                unsafe { libc::_exit(status) }
            }
        }
    }
}

/// Ends the process with `status` at once if it is writing no file through this
/// module, or else as soon as the writes under way are done (so that an exit asked for
/// by a signal never leaves a half-written temporary). Safe to call from a signal
/// handler: it only touches atomics and calls `_exit`.
pub fn exit_after_writes(status: i32) {
    EXIT_STATUS.store(status, Ordering::SeqCst);
    if WRITING.load(Ordering::SeqCst) == 0 {
        // SAFETY: async-signal-safe; no write of this module is under way.
        unsafe { libc::_exit(status) }
    }
}

/// The environment variable of the crash hook: `NAME:N:STAGE` makes the process abort at
/// `STAGE` (`written`, `synced` or `renamed`) of the `N`-th atomic write (from 1) of the
/// file named `NAME`, as a kill at that instant would; `NAME:N:pause-STAGE` makes it wait
/// there for 3 s instead, for a signal to arrive mid-write. Only the tests set it.
pub const CRASH_HOOK: &str = "RONE_TEST_CRASH";

/// The stage at which the crash hook ([`CRASH_HOOK`]) aborts this write of `path`, if it
/// names this write.
fn crash_stage(path: &Path) -> Option<String> {
    static WRITES: AtomicUsize = AtomicUsize::new(0);
    let hook = std::env::var(CRASH_HOOK).ok()?;
    let mut parts = hook.splitn(3, ':');
    let (name, n, stage) = (parts.next()?, parts.next()?, parts.next()?);
    if path.file_name()?.to_str()? != name {
        return None;
    }
    let this = WRITES.fetch_add(1, Ordering::SeqCst) + 1;
    (n.parse() == Ok(this)).then(|| stage.to_string())
}

/// The lock file of a run or sweep folder.
pub const LOCK_FILE: &str = "rone.lock";

/// The first line of a lock file.
const LOCK_MARK: &str = "rone-lock/1\n";

/// What a lock file is (empty while the process that made it has yet to write its
/// first line).
pub const LOCK_KIND: FileKind = FileKind::starting_with("a lock file", LOCK_MARK).or_empty();

/// Why a folder could not be locked.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LockError {
    /// Another process holds the lock.
    #[error("{folder}: in use by {holder}; wait until it ends, or stop it first")]
    Held {
        /// The folder.
        folder: PathBuf,
        /// Who holds it, as its lock file says.
        holder: String,
    },
    /// The lock file could not be made or locked.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// An exclusive advisory lock (`flock`) on a folder's [`LOCK_FILE`], held until it is
/// dropped or its process ends, however it ends (the kernel releases it: a killed
/// process leaves no stale lock). While held, the file names its holder (process,
/// program, host, time); released, it holds only its first line.
///
/// On NFS, Linux turns `flock` into a lock the server keeps, so it holds across the
/// nodes of a cluster (NFSv4, or NFSv3 with its lock daemon); a file system mounted with
/// `nolock` or `local_lock=flock` keeps locks on each node only (see the guide).
#[derive(Debug)]
pub struct FolderLock {
    file: std::fs::File,
}

impl FolderLock {
    /// Locks `folder` (which exists) for this process, or says who holds it.
    pub fn acquire(folder: &Path) -> Result<FolderLock, LockError> {
        let path = folder.join(LOCK_FILE);
        check_writable(&path, &LOCK_KIND)?;
        let io = |source| {
            LockError::Write(WriteError::Io {
                path: path.clone(),
                source,
            })
        };
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
            .open(&path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = (&file).take(1024).read_to_string(&mut text);
                let holder = text
                    .strip_prefix(LOCK_MARK)
                    .map(str::trim)
                    .filter(|h| !h.is_empty())
                    .unwrap_or("another process")
                    .to_string();
                return Err(LockError::Held {
                    folder: folder.to_path_buf(),
                    holder,
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
        }
        let holder = format!("{LOCK_MARK}{}\n", holder());
        file.set_len(0).map_err(io)?;
        file.write_all(holder.as_bytes()).map_err(io)?;
        sync_folder(folder).map_err(io)?;
        Ok(FolderLock { file })
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // The holder's line goes; the lock goes with the file's last descriptor.
        let _ = self.file.set_len(LOCK_MARK.len() as u64);
    }
}

/// This process, as a lock file names its holder: "process 4711 (rone) on node7, since
/// 2026-12-21 19:45:25 UTC".
fn holder() -> String {
    let program = std::env::current_exe()
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "rone".into());
    let mut host = [0u8; 256];
    // SAFETY: the buffer is valid for its length; gethostname writes at most that.
    let named = unsafe { libc::gethostname(host.as_mut_ptr().cast(), host.len()) } == 0;
    let host = if named {
        let end = host.iter().position(|&b| b == 0).unwrap_or(host.len());
        String::from_utf8_lossy(&host[..end]).into_owned()
    } else {
        "this host".into()
    };
    let since = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!(
        "process {} ({program}) on {host}, since {}",
        std::process::id(),
        utc(since)
    )
}

/// The Unix time `seconds` as `YYYY-MM-DD hh:mm:ss UTC` (the proleptic Gregorian
/// calendar; Howard Hinnant's days-to-civil algorithm).
fn utc(seconds: u64) -> String {
    let (days, rest) = ((seconds / 86_400) as i64, seconds % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02} UTC",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const SUMMARY: FileKind = FileKind::starting_with("a summary", "{\"format\"");

    #[test]
    fn a_file_published_by_many_at_once_is_written_once_and_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sweep.json");
        let contents: Vec<Vec<u8>> = (0..8u8).map(|i| vec![b'a' + i; 100_000]).collect();
        let published: Vec<bool> = std::thread::scope(|scope| {
            let handles: Vec<_> = contents
                .iter()
                .map(|bytes| scope.spawn(|| publish_once(&path, bytes).unwrap()))
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert_eq!(published.iter().filter(|p| **p).count(), 1);
        let winner = published.iter().position(|p| *p).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), contents[winner]);
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["sweep.json"]);
        // An existing file is left as it is.
        assert!(!publish_once(&path, b"other").unwrap());
        assert_eq!(std::fs::read(&path).unwrap(), contents[winner]);
    }

    #[test]
    fn publish_temporaries_are_told_from_other_files() {
        assert!(is_publish_temporary(".sweep.json.4711.0.tmp", "sweep.json"));
        for other in [
            "sweep.json",
            "sweep.json.tmp",
            ".sweep.json.tmp",
            ".sweep.json.4711.tmp",
            ".sweep.json.a.0.tmp",
            ".other.json.1.0.tmp",
            ".sweep.json.1.0.tmp.mine",
        ] {
            assert!(!is_publish_temporary(other, "sweep.json"), "{other}");
        }
    }

    #[test]
    fn an_oversized_file_is_refused_before_it_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.toml");
        let file = std::fs::File::create(&path).unwrap();
        file.set_len(100 << 20).unwrap();
        let error = read_text(&path, "an experiment file", CONFIG_LIMIT)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("104857600 bytes is more than an experiment file may hold"),
            "{error}"
        );
        std::fs::write(&path, [b'a', 0xFF]).unwrap();
        let error = read_text(&path, "an experiment file", CONFIG_LIMIT)
            .unwrap_err()
            .to_string();
        assert!(error.contains("offset 1 is not UTF-8"), "{error}");
    }

    #[test]
    fn a_fifo_is_refused_without_being_opened() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("exp.toml");
        let name = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: a valid C string.
        assert_eq!(unsafe { libc::mkfifo(name.as_ptr(), 0o600) }, 0);
        // Opening a FIFO for reading with no writer would block this test forever.
        let error = read_text(&fifo, "an experiment file", CONFIG_LIMIT)
            .unwrap_err()
            .to_string();
        assert!(error.contains("it is a FIFO"), "{error}");
        let error = write_atomically(&fifo, b"x", &SUMMARY)
            .unwrap_err()
            .to_string();
        assert!(error.contains("is a FIFO, not a file"), "{error}");
    }

    #[test]
    fn an_atomic_write_replaces_only_a_file_of_its_kind() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        write_atomically(&path, b"{\"format\": 1}", &SUMMARY).unwrap();
        write_atomically(&path, b"{\"format\": 2}", &SUMMARY).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"{\"format\": 2}");
        assert!(!temporary(&path).exists());
        assert_eq!(temporary(&path).file_name().unwrap(), "summary.json.tmp");
        // A file of the user's of that name, a link, a folder: refused, left as they are.
        std::fs::write(&path, "my notes").unwrap();
        let error = write_atomically(&path, b"{\"format\": 3}", &SUMMARY)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("is not a summary written by rone"),
            "{error}"
        );
        assert_eq!(std::fs::read(&path).unwrap(), b"my notes");
        let target = dir.path().join("elsewhere.txt");
        std::fs::write(&target, "{\"format\" of mine").unwrap();
        let link = dir.path().join("link.json");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let error = write_atomically(&link, b"{\"format\": 3}", &SUMMARY)
            .unwrap_err()
            .to_string();
        assert!(error.contains("is a symbolic link"), "{error}");
        assert_eq!(std::fs::read(&target).unwrap(), b"{\"format\" of mine");
        assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
        let error = write_atomically(dir.path(), b"x", &SUMMARY)
            .unwrap_err()
            .to_string();
        assert!(error.contains("is a folder"), "{error}");
        // A kind only ever created is never replaced.
        let once = FileKind::created_once("a table");
        let table = dir.path().join("table.csv");
        write_atomically(&table, b"a", &once).unwrap();
        assert!(write_atomically(&table, b"b", &once).is_err());
        assert_eq!(std::fs::read(&table).unwrap(), b"a");
    }

    #[test]
    fn a_stale_temporary_is_replaced_but_a_link_in_its_place_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        std::fs::write(temporary(&path), "half a summ").unwrap();
        write_atomically(&path, b"{\"format\": 1}", &SUMMARY).unwrap();
        assert!(!temporary(&path).exists());
        let target = dir.path().join("target");
        std::fs::write(&target, "mine").unwrap();
        std::os::unix::fs::symlink(&target, temporary(&path)).unwrap();
        assert!(write_atomically(&path, b"{\"format\": 2}", &SUMMARY).is_err());
        assert_eq!(std::fs::read(&target).unwrap(), b"mine");
        assert_eq!(std::fs::read(&path).unwrap(), b"{\"format\": 1}");
    }

    #[test]
    fn a_lock_is_held_once_names_its_holder_and_goes_with_its_holder() {
        let dir = tempfile::tempdir().unwrap();
        let lock = FolderLock::acquire(dir.path()).unwrap();
        let error = FolderLock::acquire(dir.path()).unwrap_err().to_string();
        let pid = format!("process {} (", std::process::id());
        assert!(error.contains(&pid) && error.contains(" UTC"), "{error}");
        drop(lock);
        assert_eq!(
            std::fs::read_to_string(dir.path().join(LOCK_FILE)).unwrap(),
            LOCK_MARK
        );
        let _again = FolderLock::acquire(dir.path()).unwrap();
        // A file of the user's named rone.lock is not written to.
        let other = tempfile::tempdir().unwrap();
        std::fs::write(other.path().join(LOCK_FILE), "my lock").unwrap();
        assert!(FolderLock::acquire(other.path()).is_err());
        assert_eq!(
            std::fs::read_to_string(other.path().join(LOCK_FILE)).unwrap(),
            "my lock"
        );
    }

    #[test]
    fn dates_are_told_in_utc() {
        assert_eq!(utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00 UTC");
        assert_eq!(utc(1_797_882_325), "2026-12-21 19:45:25 UTC");
    }
}
