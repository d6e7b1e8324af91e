//! Writing a command's outputs as **one set, or nothing**.
//!
//! A command that writes several files (`saltation run`: `summary.json`, `hops.csv`,
//! `collisions.csv`, `trajectories.csv`) writes them through an [`OutputSet`]:
//!
//! 1. [`OutputSet::replace`] checks the output directory *before* any work is done and creates a
//!    fresh, hidden staging directory beside it (same parent, so the final renames stay on one
//!    file system): `.<DIR>.saltation-staging.<pid>.<n>`.
//! 2. The command writes every file into [`OutputSet::dir`], the staging directory.
//! 3. [`OutputSet::commit`] fsyncs every file and the staging directory, then swaps the set in:
//!    the previous `DIR` (if any) is renamed aside to `.<DIR>.saltation-old.<pid>.<n>`, the
//!    staging directory is renamed to `DIR`, and the old one is removed. A reader therefore sees
//!    the complete old set, then (for the instant between the two renames) no `DIR`, then the
//!    complete new set; never a mix. A process killed in that instant leaves no `DIR` and the
//!    old set aside: the next set made for `DIR` renames it back first, so no work is lost.
//! 4. Dropping an uncommitted set removes its staging directory, so an error, or a cancelled
//!    run, leaves `DIR` exactly as it was.
//!
//! ## What may be replaced
//! `DIR` may be missing (it is created, with any missing parents), or an empty directory, or a
//! directory holding nothing but regular files with the names the command writes (a previous
//! set of the same command, whole or partial, from this version or an earlier one). Anything
//! else, a file of another name, a subdirectory, a symbolic link, refuses the set *before* the
//! work starts, naming the entry: the user's unrelated files are never deleted. A `DIR` that is
//! itself a regular file is refused; a `DIR` that is a symbolic link to a directory is resolved
//! and the directory it points to is the one replaced. Replacing `DIR` replaces the directory
//! itself; the new one gets the old one's group and permissions (a read-only `DIR`, `chmod 555`, stays
//! read-only and is still replaced: it is the parent's permissions that allow the swap).
//!
//! ## A directory in a parent the user cannot write
//! A swap needs the parent's write permission. Where creating the staging directory beside
//! `DIR` is refused (`--out /scratch/$USER` under a root-owned `/scratch`) and `DIR` is a
//! directory, the set is made *in place* (`Mode::InPlace`): staged in
//! `DIR/.saltation-staging.<pid>.<n>`, and on commit `DIR`'s files of the command are removed
//! and the new ones renamed in, the first-named file (a run's `summary.json`) last. A reader
//! may see no complete set for the instant of the renames, and a process killed during them
//! leaves a set without its first file, which the next set replaces (until 18 Dec such a
//! `DIR` was refused: trial 17).
//!
//! ## Merging into a shared directory
//! `saltation reproduce` writes into `figures/`, which also holds other commands' files. Its
//! set is made with [`OutputSet::merge`]: staged in `DIR/.saltation-staging.<pid>.<n>`, and on
//! commit each of its files is renamed over the same-named file in `DIR`, one atomic rename per
//! file, only once all of them were produced. Other entries of `DIR` are left alone. A
//! same-named entry that is not a regular file refuses the set up front.
//!
//! ## Leftovers
//! Staging and old directories are hidden and carry `saltation-staging.` or `saltation-old.`
//! in their name; a replace set's are beside `DIR`, never inside it, and a merge set's staging
//! directory is a hidden entry of `DIR` that no command counts as an output. They are removed
//! on any error and, by the CLI, on SIGINT/SIGTERM. A process killed outright (SIGKILL, power loss) can leave one
//! behind; the next set made for the same `DIR` removes those whose process is gone (Linux).
//!
//! Files are created like any `File::create`: mode 0666 less the umask (0644 under the usual
//! umask 022), directories 0777 less the umask.

use std::ffi::OsStr;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

const STAGING: &str = "saltation-staging.";
const OLD: &str = "saltation-old.";

/// An output failure, naming the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// Creating the directory, writing or renaming failed.
    #[error("cannot write {path}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// Encoding failed.
    #[error("cannot encode {path}")]
    Encode {
        /// The file being encoded.
        path: PathBuf,
        /// What the encoder said.
        #[source]
        source: EncodeError,
    },
    /// The output directory exists and is not a directory.
    #[error("output directory {path} exists and is not a directory")]
    NotADirectory {
        /// The output directory as given.
        path: PathBuf,
    },
    /// The output path has no final name (`/`, a path ending in `..`).
    #[error("{path} cannot be an output directory: give a directory name")]
    NoName {
        /// The output path as given.
        path: PathBuf,
    },
    /// A set that replaces its directory was pointed at the working directory or one that
    /// holds it: the swap would leave the shell in a deleted directory.
    #[error(
        "{path} is the working directory or contains it: a run replaces its output directory \
         as a whole, which would leave you in a deleted directory; give a subdirectory, e.g. out/run1"
    )]
    WorkingDirectory {
        /// The output directory as given.
        path: PathBuf,
    },
    /// The output directory holds something the command does not write: it is not replaced.
    #[error(
        "output directory {dir} holds {entry}, and this command writes only the files \
         {allowed}; refusing to replace it: choose another directory, or empty this one"
    )]
    Foreign {
        /// The output directory as given.
        dir: PathBuf,
        /// The first foreign entry, quoted, with what it is if it has the name of one of the
        /// files (`hops.csv`, a directory), and how many more there are.
        entry: String,
        /// The files the command writes, comma-separated.
        allowed: String,
    },
    /// An entry of a merge set's directory that has the name of one of the set's files is not
    /// a regular file: it is not replaced.
    #[error("{}: `{name}` is {what}, not a regular file; refusing to replace it", .dir.display())]
    NotAFile {
        /// The directory.
        dir: PathBuf,
        /// The entry's name.
        name: String,
        /// What it is ([`entry_kind`]).
        what: &'static str,
    },
    /// An entry a command writes into (a sweep's `runs/`) is not a directory of its own (a
    /// symbolic link would have the runs written outside the output directory: trial 16).
    #[error("{}: `{name}` is {what}, not a directory; refusing to write through it: remove it or choose another --out", .dir.display())]
    NotARealDirectory {
        /// The directory.
        dir: PathBuf,
        /// The entry's name.
        name: String,
        /// What it is ([`entry_kind`]).
        what: &'static str,
    },
    /// The parent of the output directory cannot take the staging directory.
    #[error("cannot prepare output directory {target}: cannot create a directory in {parent}")]
    Staging {
        /// The output directory as given.
        target: PathBuf,
        /// Where the staging directory was to be made.
        parent: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// A writer put a file into the set that the set does not declare (a bug, reported rather
    /// than letting the next run refuse the directory).
    #[error("internal: {entry} was written into the set for {dir} but is not one of its files")]
    Undeclared {
        /// The output directory as given.
        dir: PathBuf,
        /// The undeclared entry.
        entry: String,
    },
    /// A figure of the set could not be drawn or written.
    #[error(transparent)]
    Figure(#[from] crate::analysis::figures::FigureError),
}

/// Why a file's contents could not be encoded (the source of [`OutputError::Encode`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EncodeError {
    /// The CSV encoder failed.
    #[error(transparent)]
    Csv(#[from] csv::Error),
    /// The JSON encoder failed.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// Flushing the encoder's buffer failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

impl OutputError {
    /// An encoding failure of the file `path`.
    pub fn encode(path: &Path, source: impl Into<EncodeError>) -> Self {
        Self::Encode {
            path: path.to_path_buf(),
            source: source.into(),
        }
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A name unique to this process and call: `<pid>.<n>`.
fn unique() -> String {
    format!(
        "{}.{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

/// Writes `bytes` to `path` atomically: a temporary file beside it (created like
/// `File::create`, so with the usual permissions), fsynced, then renamed over `path`.
/// The parent directory is created if missing.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let io = io_err(path);
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io)?;
    let name = path.file_name().unwrap_or(OsStr::new("file"));
    loop {
        let mut tmp_name = std::ffi::OsString::from(".");
        tmp_name.push(name);
        tmp_name.push(format!(".tmp.{}", unique()));
        let tmp = dir.join(tmp_name);
        let mut f = match File::options().write(true).create_new(true).open(&tmp) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(io_err(path)(e)),
        };
        let r = f
            .write_all(bytes)
            .and_then(|()| f.sync_all())
            .and_then(|()| std::fs::rename(&tmp, path));
        if let Err(e) = r {
            let _ = std::fs::remove_file(&tmp);
            return Err(io_err(path)(e));
        }
        return Ok(());
    }
}

/// How a set lands in its directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// The set replaces the whole directory.
    Replace,
    /// The set replaces the directory's files, file by file: a directory whose parent the
    /// user cannot write (`/scratch/$USER` under a root-owned `/scratch`), so no directory can
    /// be swapped in beside it; the staging directory is inside it.
    InPlace,
    /// The set's files replace same-named files; the rest of the directory stays.
    Merge,
}

/// A set of output files written into a staging directory and put in place as a whole by
/// [`OutputSet::commit`] (see the module documentation for the rules). Dropping it without a
/// commit removes the staging directory and leaves the output directory as it was.
#[derive(Debug)]
pub struct OutputSet {
    /// The output directory as given (for messages).
    shown: PathBuf,
    /// The output directory, absolute, symbolic links resolved.
    target: PathBuf,
    staging: PathBuf,
    files: &'static [&'static str],
    mode: Mode,
    committed: bool,
    /// The highest directory of `target`'s path that the set created (`target` itself or
    /// one of its parents for [`OutputSet::merge`], a parent of `target` for
    /// [`OutputSet::replace`], whose staging directory goes beside `target`), removed again,
    /// if still empty, when the set is dropped without a commit (trial 10: an interrupted
    /// `reproduce --out NEW/DIR` left `NEW/DIR` behind, empty, while saying the directory was
    /// left as it was; trial 12: a failed `run` or an interrupted `accuracy` or `study` left
    /// the parents they had made).
    created: Option<PathBuf>,
}

impl OutputSet {
    /// A set that will replace the directory `dir` as a whole, whose files are among `files`.
    /// Checks now that `dir` may be replaced (module documentation) and creates the staging
    /// directory beside it, so an unusable `dir` fails before any work is done.
    pub fn replace(dir: &Path, files: &'static [&'static str]) -> Result<Self, OutputError> {
        let target = resolve(dir)?;
        if std::env::current_dir()
            .and_then(std::fs::canonicalize)
            .is_ok_and(|cwd| cwd.starts_with(&target))
        {
            return Err(OutputError::WorkingDirectory {
                path: dir.to_path_buf(),
            });
        }
        let parent = target.parent().expect("a resolved path has a parent");
        restore_interrupted_swap(parent, &hidden_prefix(&target), &target);
        check_replaceable(dir, &target, files)?;
        let staging_err = |source| OutputError::Staging {
            target: dir.to_path_buf(),
            parent: parent.to_path_buf(),
            source,
        };
        let created = missing_top(parent);
        std::fs::create_dir_all(parent).map_err(staging_err)?;
        let prefix = hidden_prefix(&target);
        remove_stale(parent, &prefix);
        let (staging, mode) = match make_unique_dir(parent, &format!("{prefix}{STAGING}")) {
            Ok(staging) => (staging, Mode::Replace),
            // A directory the user may write inside a parent they may not (trial 17: refused
            // until 18 Dec): the set is staged inside it and replaces its files one by one.
            Err(e)
                if e.kind() == std::io::ErrorKind::PermissionDenied
                    && std::fs::metadata(&target).is_ok_and(|m| m.is_dir()) =>
            {
                remove_stale(&target, ".");
                let inside = make_unique_dir(&target, &format!(".{STAGING}")).map_err(|_| {
                    OutputError::Staging {
                        target: dir.to_path_buf(),
                        parent: parent.to_path_buf(),
                        source: e,
                    }
                })?;
                (inside, Mode::InPlace)
            }
            Err(e) => return Err(staging_err(e)),
        };
        Ok(Self {
            shown: dir.to_path_buf(),
            target,
            staging,
            files,
            mode,
            committed: false,
            created,
        })
    }

    /// A set whose files will be renamed into `dir` one by one once all were written, leaving
    /// the other entries of `dir` alone. Checks now that `dir` is (or can be) a directory and
    /// that no entry named like one of `files` is anything but a regular file; creates `dir`
    /// and the staging directory inside it.
    pub fn merge(dir: &Path, files: &'static [&'static str]) -> Result<Self, OutputError> {
        let target = resolve(dir)?;
        check_mergeable(dir, &target, files)?;
        let staging_err = |source| OutputError::Staging {
            target: dir.to_path_buf(),
            parent: dir.to_path_buf(),
            source,
        };
        let created = missing_top(&target);
        std::fs::create_dir_all(&target).map_err(staging_err)?;
        remove_stale(&target, ".");
        let staging = make_unique_dir(&target, &format!(".{STAGING}")).map_err(staging_err)?;
        Ok(Self {
            shown: dir.to_path_buf(),
            target,
            staging,
            files,
            mode: Mode::Merge,
            committed: false,
            created,
        })
    }

    /// The staging directory: write the set's files here.
    pub fn dir(&self) -> &Path {
        &self.staging
    }

    /// The output directory the set is for (absolute, symbolic links resolved).
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Writes one file of the set (created like `File::create`; fsynced at the commit).
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<(), OutputError> {
        if !self.files.contains(&name) {
            return Err(OutputError::Undeclared {
                dir: self.shown.clone(),
                entry: name.to_string(),
            });
        }
        let p = self.staging.join(name);
        File::create(&p)
            .and_then(|mut f| f.write_all(bytes))
            .map_err(io_err(&p))
    }

    /// Fails with [`OutputError::Undeclared`] unless `name` is one of the set's files.
    pub fn check_declared(&self, name: &str) -> Result<(), OutputError> {
        if self.files.contains(&name) {
            Ok(())
        } else {
            Err(OutputError::Undeclared {
                dir: self.shown.clone(),
                entry: name.to_string(),
            })
        }
    }

    /// Creates one file of the set for writing as it is produced (a streamed file; created
    /// like `File::create`, fsynced at the commit).
    pub fn create(&self, name: &str) -> Result<File, OutputError> {
        self.check_declared(name)?;
        let p = self.staging.join(name);
        File::create(&p).map_err(io_err(&p))
    }

    /// Writes one file of the set as pretty JSON with a trailing newline ([`super::to_json`]).
    pub fn write_json<T: serde::Serialize + ?Sized>(
        &self,
        name: &str,
        value: &T,
    ) -> Result<(), OutputError> {
        let json = super::to_json(&self.staging.join(name), value)?;
        self.write(name, &json)
    }

    /// Puts the set in place: fsyncs every staged file and the staging directory, checks the
    /// output directory again, then swaps (replace) or renames the files in (merge).
    pub fn commit(mut self) -> Result<(), OutputError> {
        let mut staged = Vec::new();
        for entry in std::fs::read_dir(&self.staging).map_err(io_err(&self.staging))? {
            let entry = entry.map_err(io_err(&self.staging))?;
            let name = entry.file_name();
            let declared = name.to_str().is_some_and(|n| self.files.contains(&n));
            if !declared || !entry.file_type().is_ok_and(|t| t.is_file()) {
                return Err(OutputError::Undeclared {
                    dir: self.shown.clone(),
                    entry: name.to_string_lossy().into_owned(),
                });
            }
            let p = entry.path();
            File::open(&p)
                .and_then(|f| f.sync_all())
                .map_err(io_err(&p))?;
            staged.push(name);
        }
        sync_dir(&self.staging)?;
        match self.mode {
            Mode::Replace => {
                check_replaceable(&self.shown, &self.target, self.files)?;
                let parent = self.target.parent().expect("resolved").to_path_buf();
                // The new set keeps the directory's group and permissions (until 18 Dec it came
                // back with the default ones: a `chmod 555` directory became 755, trial 16; a
                // `chgrp users` one the user's primary group, trial 17). The group first (a
                // change of group may clear a set-group-ID bit), and only as far as the user
                // may set it: a group they are not in stays the default.
                if let Ok(m) = std::fs::metadata(&self.target) {
                    #[cfg(unix)]
                    {
                        use std::os::unix::fs::MetadataExt;
                        let _ = std::os::unix::fs::chown(&self.staging, None, Some(m.gid()));
                    }
                    std::fs::set_permissions(&self.staging, m.permissions())
                        .map_err(io_err(&self.staging))?;
                }
                let old = if std::fs::symlink_metadata(&self.target).is_ok() {
                    let old = loop {
                        let p = parent.join(format!(
                            "{}{OLD}{}",
                            hidden_prefix(&self.target),
                            unique()
                        ));
                        if std::fs::symlink_metadata(&p).is_err() {
                            break p;
                        }
                    };
                    std::fs::rename(&self.target, &old).map_err(io_err(&self.target))?;
                    Some(old)
                } else {
                    None
                };
                if let Err(e) = std::fs::rename(&self.staging, &self.target) {
                    if let Some(old) = &old {
                        let _ = std::fs::rename(old, &self.target);
                    }
                    return Err(io_err(&self.target)(e));
                }
                self.committed = true;
                let synced = sync_dir(&parent);
                if let Some(old) = old {
                    remove_aside(&old);
                }
                synced
            }
            Mode::InPlace => {
                check_replaceable(&self.shown, &self.target, self.files)?;
                // The old set goes first, then the new files come in, the first-named one
                // (`summary.json` of a run) last: a set without it is visibly incomplete. A
                // reader may see no complete set for the instant of the renames, and a process
                // killed during them leaves a set without its first file, which the next set
                // replaces (the guarantee a swap of directories gives needs a writable parent).
                for name in self.files {
                    let old = self.target.join(name);
                    if std::fs::symlink_metadata(&old).is_ok_and(|m| m.is_file()) {
                        std::fs::remove_file(&old).map_err(io_err(&old))?;
                    }
                }
                for name in self.files.iter().rev() {
                    let from = self.staging.join(name);
                    if staged.iter().any(|s| s == std::ffi::OsStr::new(name)) {
                        let dest = self.target.join(name);
                        std::fs::rename(&from, &dest).map_err(io_err(&dest))?;
                    }
                }
                self.committed = true;
                let _ = std::fs::remove_dir(&self.staging);
                sync_dir(&self.target)
            }
            Mode::Merge => {
                staged.sort();
                for name in &staged {
                    let dest = self.target.join(name);
                    std::fs::rename(self.staging.join(name), &dest).map_err(io_err(&dest))?;
                }
                self.committed = true;
                let _ = std::fs::remove_dir(&self.staging);
                sync_dir(&self.target)
            }
        }
    }
}

/// Removes a directory set aside, first making it writable: the files of a read-only
/// directory (`chmod 555`) cannot be unlinked, and it was left behind as a hidden
/// `.DIR.saltation-old.*` directory with the previous set in it.
fn remove_aside(dir: &Path) {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        if let Ok(m) = std::fs::symlink_metadata(dir) {
            if m.is_dir() {
                let mode = m.permissions().mode() | 0o700;
                let _ = std::fs::set_permissions(dir, std::fs::Permissions::from_mode(mode));
            }
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
            self.abandon().remove_created();
        }
    }
}

/// What leaving an uncommitted set undone takes, for a signal handler that exits without
/// dropping the set ([`OutputSet::abandon`]): its staging directory, and the directories
/// [`OutputSet::merge`] created for it.
#[derive(Debug, Clone)]
pub struct Abandon {
    staging: PathBuf,
    target: PathBuf,
    created: Option<PathBuf>,
}

impl Abandon {
    /// The staging directory (remove it first).
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// Removes the directories made for the set, innermost first, each only if nothing else
    /// was put in it meanwhile (`remove_dir` fails on a non-empty one).
    pub fn remove_created(&self) {
        if let Some(top) = &self.created {
            for d in self.target.ancestors() {
                // (`target` itself is missing for a set that replaces it.)
                let gone = std::fs::symlink_metadata(d).is_err();
                if !gone && std::fs::remove_dir(d).is_err() || d == top.as_path() {
                    break;
                }
            }
        }
    }
}

impl OutputSet {
    /// What removing this set, uncommitted, takes ([`Abandon`]).
    pub fn abandon(&self) -> Abandon {
        Abandon {
            staging: self.staging.clone(),
            target: self.target.clone(),
            created: self.created.clone(),
        }
    }
}

/// The highest missing directory of `dir`'s path (`dir` itself or one of its parents), which
/// `create_dir_all(dir)` would create; `None` if `dir` exists.
fn missing_top(dir: &Path) -> Option<PathBuf> {
    dir.ancestors()
        .take_while(|a| std::fs::symlink_metadata(a).is_err())
        .last()
        .map(Path::to_path_buf)
}

/// `dir` made absolute, symbolic links resolved when it exists; it must have a final name.
fn resolve(dir: &Path) -> Result<PathBuf, OutputError> {
    let p = if std::fs::symlink_metadata(dir).is_ok() {
        std::fs::canonicalize(dir).map_err(io_err(dir))?
    } else {
        std::path::absolute(dir).map_err(io_err(dir))?
    };
    match (p.file_name(), p.parent()) {
        (Some(n), Some(_)) if n != ".." => Ok(p),
        _ => Err(OutputError::NoName {
            path: dir.to_path_buf(),
        }),
    }
}

fn allowed(files: &[&str]) -> String {
    files.join(", ")
}

/// `target` is missing, or a directory of nothing but regular files named like `files`.
fn check_replaceable(shown: &Path, target: &Path, files: &[&str]) -> Result<(), OutputError> {
    let meta = match std::fs::metadata(target) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io_err(shown)(e)),
        Ok(m) => m,
    };
    if !meta.is_dir() {
        return Err(OutputError::NotADirectory {
            path: shown.to_path_buf(),
        });
    }
    let mut foreign = Vec::new();
    for entry in std::fs::read_dir(target).map_err(io_err(shown))? {
        let entry = entry.map_err(io_err(shown))?;
        let name = entry.file_name();
        let named = name.to_str().is_some_and(|n| files.contains(&n));
        let kind = entry.file_type().ok();
        // The staging directory of a set made in place ([`Mode::InPlace`]).
        let staging_inside = name
            .to_str()
            .is_some_and(|n| n.starts_with(&format!(".{STAGING}")))
            && kind.is_some_and(|t| t.is_dir());
        if staging_inside {
            continue;
        }
        if !(named && kind.is_some_and(|t| t.is_file())) {
            // An entry with one of the files' names that is not a regular file says what it
            // is (trial 15: a directory `hops.csv` was refused as "not one of the files this
            // command writes (…, hops.csv, …)").
            let what = match kind {
                Some(t) if named => format!(", {}", entry_kind(&t)),
                None if named => ", not a regular file".to_string(),
                _ => String::new(),
            };
            foreign.push(format!("`{}`{what}", name.to_string_lossy()));
        }
    }
    foreign.sort();
    match foreign.len() {
        0 => Ok(()),
        n => Err(OutputError::Foreign {
            dir: shown.to_path_buf(),
            entry: if n == 1 {
                foreign[0].clone()
            } else {
                format!("{} (and {} more)", foreign[0], n - 1)
            },
            allowed: allowed(files),
        }),
    }
}

/// `target` is missing or a directory, and every entry named like `files` is a regular file.
fn check_mergeable(shown: &Path, target: &Path, files: &[&str]) -> Result<(), OutputError> {
    match std::fs::metadata(target) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io_err(shown)(e)),
        Ok(m) if !m.is_dir() => {
            return Err(OutputError::NotADirectory {
                path: shown.to_path_buf(),
            })
        }
        Ok(_) => {}
    }
    for f in files {
        if let Ok(m) = std::fs::symlink_metadata(target.join(f)) {
            if !m.is_file() {
                return Err(OutputError::NotAFile {
                    dir: shown.to_path_buf(),
                    name: f.to_string(),
                    what: entry_kind(&m.file_type()),
                });
            }
        }
    }
    Ok(())
}

/// What a directory entry that is not where a file or directory is expected is, in words: "a
/// directory", "a symbolic link", "a named pipe (FIFO)", … (trial 16: a FIFO was "not a
/// regular file", a merge's directory "exists and is not a regular file").
pub fn entry_kind(t: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a named pipe (FIFO)";
        }
        if t.is_socket() {
            return "a socket";
        }
        if t.is_block_device() || t.is_char_device() {
            return "a device";
        }
    }
    if t.is_dir() {
        "a directory"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}

/// `.<name>.`, the start of the hidden names beside `target` (the name cut to 100 bytes).
fn hidden_prefix(target: &Path) -> String {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut cut = name.len().min(100);
    while !name.is_char_boundary(cut) {
        cut -= 1;
    }
    format!(".{}.", &name[..cut])
}

/// Creates `dir/<prefix><pid>.<n>` with a fresh `n`.
fn make_unique_dir(dir: &Path, prefix: &str) -> std::io::Result<PathBuf> {
    loop {
        let p = dir.join(format!("{prefix}{}", unique()));
        match std::fs::create_dir(&p) {
            Ok(()) => return Ok(p),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

/// A process killed between the two renames of a commit left no `target` and its previous
/// set aside as `parent/<prefix>saltation-old.<pid>.<n>`: that set is renamed back to
/// `target` (the newest such, if a process is gone), so the kill loses no work and the next
/// set replaces it as usual. Nothing is done while `target` exists or the process lives.
fn restore_interrupted_swap(parent: &Path, prefix: &str, target: &Path) {
    if target.symlink_metadata().is_ok() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    let mut olds: Vec<(std::time::SystemTime, PathBuf)> = entries
        .flatten()
        .filter(|e| {
            let name = e.file_name();
            let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(prefix)) else {
                return false;
            };
            let Some(rest) = rest.strip_prefix(OLD) else {
                return false;
            };
            rest.split('.')
                .next()
                .and_then(|p| p.parse::<u32>().ok())
                .is_some_and(|pid| pid != std::process::id() && !process_alive(pid))
                && e.file_type().is_ok_and(|t| t.is_dir())
        })
        .filter_map(|e| Some((e.metadata().ok()?.modified().ok()?, e.path())))
        .collect();
    olds.sort();
    if let Some((_, newest)) = olds.pop() {
        let _ = std::fs::rename(newest, target);
    }
}

/// Removes the staging and old directories `dir/<prefix>saltation-{staging,old}.<pid>.<n>`
/// left by processes that are gone (Linux: no `/proc/<pid>`; elsewhere none is removed).
fn remove_stale(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(rest) = name.strip_prefix(prefix) else {
            continue;
        };
        let Some(rest) = rest
            .strip_prefix(STAGING)
            .or_else(|| rest.strip_prefix(OLD))
        else {
            continue;
        };
        let Some(Ok(pid)) = rest.split('.').next().map(str::parse::<u32>) else {
            continue;
        };
        if pid != std::process::id()
            && !process_alive(pid)
            && entry.file_type().is_ok_and(|t| t.is_dir())
        {
            remove_aside(&entry.path());
        }
    }
}

fn process_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        // A killed process not yet reaped (a zombie, state `Z` in /proc/<pid>/stat) writes
        // nothing more: its leftovers are stale too.
        match std::fs::read_to_string(Path::new("/proc").join(pid.to_string()).join("stat")) {
            Ok(stat) => stat
                .rsplit_once(')')
                .and_then(|(_, rest)| rest.split_whitespace().next())
                .is_none_or(|state| state != "Z" && state != "X"),
            Err(_) => false,
        }
    } else {
        true
    }
}

/// Fsyncs a directory (its entries), where the platform allows it.
fn sync_dir(dir: &Path) -> Result<(), OutputError> {
    if cfg!(unix) {
        File::open(dir)
            .and_then(|f| f.sync_all())
            .map_err(io_err(dir))?;
    }
    Ok(())
}
