//! The run folder: the files a run writes, the mark by which rone knows each as its own,
//! the lock that keeps every other process out while a run works in it, and how a
//! folder is made, opened to resume, and cleared for `--force`.
//!
//! A run folder holds only [`RUN_FILES`] (and, for a moment, their temporary files
//! `NAME.tmp`). rone takes a folder for a run folder, to remove its files or to resume
//! it, only if every entry is one of them and every file carries its kind's mark:
//! `config.toml` starts (below any comments) with the `[problem]` table and name a
//! resolved experiment starts with,
//! `generations.csv` with its header, `best.json` and `summary.json` with their format
//! tags, `checkpoint.cbor` with its format line, `rone.lock` with its own. Anything else
//! (a file of the user's, a subfolder, a link) makes rone refuse, naming it, and leave
//! every file as it was.
//!
//! A [`RunFolder`] is a folder locked for this process ([`FolderLock`]): while it lives,
//! no other rone process can run, resume or clear the run, and a second `rone run
//! --resume` of the folder is refused with the name of the process that holds it.

use crate::checkpoint::CHECKPOINT_KIND;
use crate::controller::CONTROLLER_KIND;
use crate::files::{
    FileKind, FolderLock, LOCK_FILE, LOCK_KIND, LockError, MARK_BYTES, RESULT_LIMIT, ReadError,
    WriteError, create_folder, read_head, read_text, same_file, sync_folder,
};
use std::path::{Path, PathBuf};

/// The header of `generations.csv`.
pub const CSV_HEADER: &str =
    "generation,evaluations,best_fitness,mean_fitness,performance,best_performance,step_size\n";

/// The format tag of `summary.json`.
pub const SUMMARY_FORMAT: &str = "rone-summary/1";

/// A run's `config.toml`: its resolved experiment, which starts with the problem's
/// table and its name (below any comments and blank lines a user added).
pub const CONFIG_KIND: FileKind =
    FileKind::recognised_by("a run's config.toml", is_resolved_experiment);

/// Whether `head` starts, below its comments and blank lines, as a resolved experiment
/// does: `[problem]` and then its `name`.
fn is_resolved_experiment(head: &[u8]) -> bool {
    let text = String::from_utf8_lossy(head);
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    lines.next() == Some("[problem]") && lines.next().is_some_and(|l| l.starts_with("name = "))
}

/// A run's `generations.csv` (empty for the moment between its creation and its header).
pub const RECORDS_KIND: FileKind =
    FileKind::starting_with("a generations.csv", CSV_HEADER).or_empty();

/// A run's `summary.json`.
pub const SUMMARY_KIND: FileKind =
    FileKind::starting_with("a summary", "{\n  \"format\": \"rone-summary/");

/// The files a run writes into its folder, with their kinds.
pub const RUN_FILES: [(&str, &FileKind); 6] = [
    ("config.toml", &CONFIG_KIND),
    ("generations.csv", &RECORDS_KIND),
    ("best.json", &CONTROLLER_KIND),
    ("summary.json", &SUMMARY_KIND),
    ("checkpoint.cbor", &CHECKPOINT_KIND),
    (LOCK_FILE, &LOCK_KIND),
];

/// Why a run folder could not be made, opened or cleared.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FolderError {
    /// The folder could not be listed, made, or an entry removed.
    #[error("{path}: {source}")]
    Io {
        /// The folder or file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The folder exists and replacing it was not asked for.
    #[error(
        "{path}: the run folder already exists (choose another --out, --resume it, or --force to replace it)"
    )]
    Exists {
        /// The folder.
        path: PathBuf,
    },
    /// The folder to resume holds no run.
    #[error("{path}: not a run folder to resume (it has no config.toml)")]
    NotRunFolder {
        /// The folder.
        path: PathBuf,
    },
    /// The folder holds something rone did not write (`entry` says what, and why).
    #[error(
        "{folder}: left as it is, because it is not a rone run folder: it holds {entry} (a run \
         folder holds only {files}, as rone wrote them); choose another folder, or move it away \
         yourself"
    )]
    NotRone {
        /// The folder.
        folder: PathBuf,
        /// The first entry that is not rone's, described.
        entry: String,
        /// The files a run folder may hold.
        files: String,
    },
    /// Clearing the folder would remove a file this command reads.
    #[error(
        "{folder}: not replaced, because it holds {input}, which this command reads; copy \
         the file elsewhere first"
    )]
    Input {
        /// The folder.
        folder: PathBuf,
        /// The file read.
        input: PathBuf,
    },
    /// Another process holds the folder, or it could not be locked.
    #[error(transparent)]
    Lock(#[from] LockError),
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// The kind of the run file named `name`, if it is one (or a temporary of one: `None`
/// inside).
fn run_file(name: &str) -> Option<Option<&'static FileKind>> {
    let find = |wanted: &str| RUN_FILES.iter().find(|(n, _)| *n == wanted);
    if let Some((_, kind)) = find(name) {
        return Some(Some(kind));
    }
    name.strip_suffix(".tmp").and_then(find).map(|_| None)
}

/// The names of the files a run folder may hold, for messages.
fn run_file_names() -> String {
    RUN_FILES.map(|(name, _)| name).join(", ")
}

/// Checks that every entry of `folder` is one of a run's own files ([`RUN_FILES`], each
/// with its kind's mark, or a temporary of one) and returns them; anything else is a
/// [`FolderError::NotRone`]. Reads only.
pub fn run_folder_files(folder: &Path) -> Result<Vec<PathBuf>, FolderError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| FolderError::Io { path, source }
    };
    let not_rone = |entry: String| FolderError::NotRone {
        folder: folder.to_path_buf(),
        entry,
        files: run_file_names(),
    };
    let meta = std::fs::metadata(folder).map_err(io(folder))?;
    if !meta.is_dir() {
        return Err(not_rone("no entries: it is a file, not a folder".into()));
    }
    let mut files = Vec::new();
    for entry in std::fs::read_dir(folder).map_err(io(folder))? {
        let entry = entry.map_err(io(folder))?;
        let name = entry.file_name();
        let kind = entry.file_type().map_err(io(&entry.path()))?;
        let shown = name.to_string_lossy();
        if kind.is_dir() {
            return Err(not_rone(format!("the folder {shown:?}")));
        }
        if !kind.is_file() {
            return Err(not_rone(format!("{shown:?}, a link or special file")));
        }
        let Some(file_kind) = name.to_str().and_then(run_file) else {
            return Err(not_rone(format!(
                "the file {shown:?}, which rone did not write"
            )));
        };
        if let Some(file_kind) = file_kind {
            let head = match read_head(&entry.path(), file_kind.what, MARK_BYTES) {
                Ok((head, _)) => head,
                // Removed meanwhile, by the process that works in the folder.
                Err(ReadError::Io { source, .. })
                    if source.kind() == std::io::ErrorKind::NotFound =>
                {
                    continue;
                }
                Err(_) => {
                    return Err(not_rone(format!(
                        "the file {shown:?}, which cannot be read"
                    )));
                }
            };
            if !file_kind.is_ours(&head) {
                return Err(not_rone(format!(
                    "the file {shown:?}, which is not {} rone wrote",
                    file_kind.what
                )));
            }
        }
        files.push(entry.path());
    }
    files.sort();
    Ok(files)
}

/// Whether the run folder `dir` holds a finished run: a `summary.json` that reads back
/// and a `best.json`.
pub fn is_finished(dir: &Path) -> bool {
    read_text(&dir.join("summary.json"), "a summary", RESULT_LIMIT)
        .ok()
        .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
        .is_some_and(|v| {
            let performance = &v["best_performance"];
            v["format"] == SUMMARY_FORMAT && (performance.is_number() || performance.is_null())
        })
        && std::fs::symlink_metadata(dir.join("best.json")).is_ok_and(|m| m.is_file())
}

/// A run folder locked for this process: no other process can run, resume or clear
/// the run in it while this lives.
#[derive(Debug)]
pub struct RunFolder {
    path: PathBuf,
    _lock: FolderLock,
}

impl RunFolder {
    /// The new run folder `path`, made and locked. An existing one is refused
    /// ([`FolderError::Exists`]) unless `force`; then, if it is a run folder
    /// ([`run_folder_files`]) holding none of `inputs` (the files the command reads),
    /// its files are removed and returned (the folder itself, however it was named,
    /// stays: `--force --out .` works in the current folder).
    pub fn create(
        path: &Path,
        force: bool,
        inputs: &[&Path],
    ) -> Result<(RunFolder, Vec<PathBuf>), FolderError> {
        let io = |source| FolderError::Io {
            path: path.to_path_buf(),
            source,
        };
        if std::fs::symlink_metadata(path).is_err() {
            if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
                create_folder(parent).map_err(|source| FolderError::Io {
                    path: parent.to_path_buf(),
                    source,
                })?;
            }
            match std::fs::create_dir(path) {
                Ok(()) => {
                    let folder = RunFolder::lock(path)?;
                    sync_folder(path.parent().unwrap_or(Path::new("."))).map_err(io)?;
                    return Ok((folder, Vec::new()));
                }
                // Made meanwhile by another process: an existing folder.
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(io(e)),
            }
        }
        if !force {
            return Err(FolderError::Exists {
                path: path.to_path_buf(),
            });
        }
        // Checked before anything is locked or removed.
        Self::check_clearable(path, inputs)?;
        let folder = RunFolder::lock(path)?;
        Self::check_clearable(path, inputs)?;
        let removed = folder.clear()?;
        Ok((folder, removed))
    }

    /// Checks that `path` is a run folder whose files may be removed: none of them is
    /// one of `inputs`.
    fn check_clearable(path: &Path, inputs: &[&Path]) -> Result<(), FolderError> {
        for file in run_folder_files(path)? {
            if let Some(input) = inputs.iter().find(|i| same_file(i, &file)) {
                return Err(FolderError::Input {
                    folder: path.to_path_buf(),
                    input: input.to_path_buf(),
                });
            }
        }
        Ok(())
    }

    /// The existing run folder `path` to resume, locked: it holds a `config.toml` and
    /// nothing but a run's files (checked before and after it is locked).
    pub fn open(path: &Path) -> Result<RunFolder, FolderError> {
        let check = || {
            if !std::fs::metadata(path.join("config.toml")).is_ok_and(|m| m.is_file()) {
                return Err(FolderError::NotRunFolder {
                    path: path.to_path_buf(),
                });
            }
            run_folder_files(path).map(drop)
        };
        check()?;
        let folder = RunFolder::lock(path)?;
        check()?;
        Ok(folder)
    }

    /// The run folder `path`, locked: made if it is not there, or, if it is, a run
    /// folder (or empty). `Ok((folder, true))`: it was there.
    pub fn open_or_create(path: &Path) -> Result<(RunFolder, bool), FolderError> {
        match Self::create(path, false, &[]) {
            Ok((folder, _)) => Ok((folder, false)),
            Err(FolderError::Exists { .. }) => {
                run_folder_files(path)?;
                let folder = RunFolder::lock(path)?;
                run_folder_files(path)?;
                Ok((folder, true))
            }
            Err(e) => Err(e),
        }
    }

    /// A run folder at `path` that holds nothing yet: made if it is not there, or an
    /// empty folder (as a test's temporary folder is); anything in it is refused.
    pub fn empty(path: &Path) -> Result<RunFolder, FolderError> {
        let (folder, existed) = Self::open_or_create(path)?;
        if existed {
            let lock = path.join(LOCK_FILE);
            if run_folder_files(path)?.iter().any(|f| *f != lock) {
                return Err(FolderError::Exists {
                    path: path.to_path_buf(),
                });
            }
        }
        Ok(folder)
    }

    /// The folder of a run at `path`: with `resume` the run there ([`RunFolder::open`]),
    /// otherwise an empty or new folder ([`RunFolder::empty`]).
    pub fn for_run(path: &Path, resume: bool) -> Result<RunFolder, FolderError> {
        if resume {
            Self::open(path)
        } else {
            Self::empty(path)
        }
    }

    /// Locks the existing folder `path`.
    fn lock(path: &Path) -> Result<RunFolder, FolderError> {
        Ok(RunFolder {
            path: path.to_path_buf(),
            _lock: FolderLock::acquire(path)?,
        })
    }

    /// The folder's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The path of the folder's lock file.
    pub fn lock_path(&self) -> PathBuf {
        self.path.join(LOCK_FILE)
    }

    /// Removes the run's files (checked to be a run's, [`run_folder_files`]), all but the
    /// lock, and returns them; the folder stays.
    pub fn clear(&self) -> Result<Vec<PathBuf>, FolderError> {
        let lock = self.lock_path();
        let mut removed = Vec::new();
        for file in run_folder_files(&self.path)? {
            if file == lock {
                continue;
            }
            std::fs::remove_file(&file).map_err(|source| FolderError::Io {
                path: file.clone(),
                source,
            })?;
            removed.push(file);
        }
        sync_folder(&self.path).map_err(|source| FolderError::Io {
            path: self.path.clone(),
            source,
        })?;
        Ok(removed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) {
        std::fs::write(dir.join(name), text).unwrap();
    }

    /// A run folder with the marks of its files.
    fn run_folder(dir: &Path) {
        write(dir, "config.toml", "[problem]\nname = \"double-pole\"\n");
        write(dir, "generations.csv", CSV_HEADER);
        write(
            dir,
            "best.json",
            "{\n  \"format\": \"rone-controller/1\",\n}",
        );
        write(dir, "checkpoint.cbor.tmp", "half");
    }

    #[test]
    fn a_run_folder_with_a_file_of_the_users_is_not_cleared() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        std::fs::create_dir(&run).unwrap();
        run_folder(&run);
        write(&run, "notes.txt", "mine");
        let error = RunFolder::create(&run, true, &[]).unwrap_err().to_string();
        assert!(error.contains("\"notes.txt\""), "{error}");
        assert_eq!(
            std::fs::read_to_string(run.join("notes.txt")).unwrap(),
            "mine"
        );
        assert!(run.join("config.toml").exists());
        assert!(!run.join(LOCK_FILE).exists(), "a refusal made a lock file");
        std::fs::remove_file(run.join("notes.txt")).unwrap();
        let (_folder, removed) = RunFolder::create(&run, true, &[]).unwrap();
        assert_eq!(removed.len(), 4);
        let left: Vec<_> = std::fs::read_dir(&run).unwrap().collect();
        assert_eq!(left.len(), 1, "only the lock is left");
    }

    #[test]
    fn a_file_of_a_run_name_without_its_mark_is_not_rones() {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "config.toml", "# my own experiment\n[method]\n");
        let error = run_folder_files(dir.path()).unwrap_err().to_string();
        assert!(
            error.contains("not a run's config.toml rone wrote"),
            "{error}"
        );
        std::fs::remove_file(dir.path().join("config.toml")).unwrap();
        write(dir.path(), "best.json", "{\"format\": \"my-format\"}");
        let error = run_folder_files(dir.path()).unwrap_err().to_string();
        assert!(
            error.contains("not a controller file rone wrote"),
            "{error}"
        );
    }

    #[test]
    fn subfolders_links_and_files_are_not_run_folders() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let error = RunFolder::create(dir.path(), true, &[])
            .unwrap_err()
            .to_string();
        assert!(error.contains("the folder \"sub\""), "{error}");
        std::fs::remove_dir(dir.path().join("sub")).unwrap();
        std::os::unix::fs::symlink("/", dir.path().join("best.json")).unwrap();
        let error = RunFolder::create(dir.path(), true, &[])
            .unwrap_err()
            .to_string();
        assert!(error.contains("a link"), "{error}");
        let file = dir.path().join("config.toml");
        std::fs::write(&file, "").unwrap();
        let error = RunFolder::create(&file, true, &[]).unwrap_err().to_string();
        assert!(error.contains("not a folder"), "{error}");
        assert!(file.exists());
    }

    #[test]
    fn a_folder_is_cleared_only_of_what_the_command_does_not_read() {
        let dir = tempfile::tempdir().unwrap();
        run_folder(dir.path());
        let input = dir.path().join("config.toml");
        let error = RunFolder::create(dir.path(), true, &[&input])
            .unwrap_err()
            .to_string();
        assert!(error.contains("which this command reads"), "{error}");
        assert!(input.exists());
    }

    #[test]
    fn a_locked_folder_is_refused_to_a_second_holder() {
        let dir = tempfile::tempdir().unwrap();
        run_folder(dir.path());
        let held = RunFolder::open(dir.path()).unwrap();
        let error = RunFolder::open(dir.path()).unwrap_err().to_string();
        assert!(error.contains("in use by process"), "{error}");
        let error = RunFolder::create(dir.path(), true, &[])
            .unwrap_err()
            .to_string();
        assert!(error.contains("in use by process"), "{error}");
        assert!(dir.path().join("best.json").exists());
        drop(held);
        RunFolder::open(dir.path()).unwrap();
    }
}
