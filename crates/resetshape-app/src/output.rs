//! Writing results. One writer for every command: an [`OutputSet`] collects every output
//! of a run (files, folders, standard output) and commits them together, so that a run
//! that fails writes nothing, and a run that succeeds writes everything.
//!
//! The rules, for every destination:
//! - a file is written to a temporary file beside it (synced), renamed over the
//!   destination only at [`OutputSet::commit`]; an uncommitted set removes its
//!   temporaries when dropped (a failure anywhere in the run);
//! - an existing destination must be a regular file: a symlink, FIFO, device node or
//!   folder is never replaced; nor is any of the run's inputs ([`OutputSet::input`]),
//!   nor the same path twice in one run;
//! - a folder (`--report`, `--csv`) is written into a fresh temporary folder beside it.
//!   A new folder is renamed into place; an existing one must be empty or carry the
//!   [`MARKER`] file of an earlier resetshape run. The marker lists each file resetshape
//!   wrote with the hash of its bytes, and only a listed file that still holds those bytes
//!   is believed to be resetshape's: it is replaced, or removed when the new run no longer
//!   writes it. Any other file is the user's: kept, and never replaced (a run that would
//!   write a file of that name is refused). A non-empty folder without the marker is
//!   refused;
//! - `-` is standard output, written first at commit: if it fails (a full disk), nothing
//!   is put in place.

use std::io::Write;
use std::path::{Path, PathBuf};

use resetshape::error::{invalid, Error, Result};

/// Where a job's text for a person (tables, summaries) goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Text {
    /// Returned to the caller only (Python, tests): nothing goes to standard output.
    #[default]
    Returned,
    /// Also staged in the run's [`OutputSet`]: written to standard output first at commit,
    /// so that a failed write (a full disk, a closed pipe) leaves none of the run's files
    /// (the command line).
    Printed,
}

/// Name of the marker file that identifies a folder written by resetshape; it lists the
/// files resetshape wrote there, one per line after its first line.
pub const MARKER: &str = ".resetshape-report";

const MARKER_HEADER: &str =
    "written by resetshape (files it may replace follow, each with the hash of what it wrote)";

/// FNV-1a (64 bit) of `bytes`: how resetshape recognises a file of its own in a folder it
/// wrote before. Not a cryptographic hash: it tells a file resetshape wrote from one
/// somebody else put or changed there, which is all the marker is for.
fn content_hash(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The folder `dest` goes in: its nearest existing ancestor is a folder (not a file, as
/// in `plain/out` where `plain` is a file), and it exists unless `create` (folders are
/// created for a folder output, not for a file).
fn check_parent(field: &str, dest: &Path, create: bool) -> Result<()> {
    let parent = parent_of(dest);
    let Some(existing) = parent
        .ancestors()
        .find(|a| a.as_os_str().is_empty() || a.exists())
    else {
        return Ok(());
    };
    if !existing.as_os_str().is_empty() && !existing.is_dir() {
        return Err(invalid(
            field,
            format!(
                "`{}` cannot be written: `{}` is a file, not a folder",
                dest.display(),
                existing.display()
            ),
        ));
    }
    if !create && existing != parent.as_path() {
        return Err(invalid(
            field,
            format!(
                "`{}` cannot be written: the folder `{}` does not exist",
                dest.display(),
                parent.display()
            ),
        ));
    }
    Ok(())
}

fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Two paths name the same existing file (same device and inode on Unix).
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
        false
    }
    #[cfg(not(unix))]
    {
        match (a.canonicalize(), b.canonicalize()) {
            (Ok(x), Ok(y)) => x == y,
            _ => false,
        }
    }
}

/// A staged folder: its contents are written into `tmp`, moved to `dest` at commit.
#[derive(Debug)]
struct StagedDir {
    tmp: PathBuf,
    dest: PathBuf,
    /// Files written into `tmp` (names relative to the folder) with the hash of their bytes.
    files: Vec<(String, u64)>,
    /// The files of an existing `dest` that resetshape wrote and nobody changed since
    /// ([`own_files`]): the only ones it may remove, and may replace.
    own: Vec<String>,
    /// The files an older marker (without hashes) lists: they may be replaced by a file of
    /// the same name, never removed.
    legacy: Vec<String>,
}

/// Every output of one run, committed together ([`OutputSet::commit`]) or not at all.
#[derive(Debug, Default)]
pub struct OutputSet {
    inputs: Vec<PathBuf>,
    /// (temporary, destination) of each file.
    files: Vec<(PathBuf, PathBuf)>,
    dirs: Vec<StagedDir>,
    stdout: Vec<String>,
    counter: usize,
    /// Folders this set created for its outputs (deepest first): removed again, when
    /// empty, if the run fails.
    created: Vec<PathBuf>,
}

impl OutputSet {
    pub fn new() -> Self {
        Self::default()
    }

    /// Declares `path` an input of the run: no output may replace it.
    pub fn input(&mut self, path: &Path) -> &mut Self {
        self.inputs.push(path.to_path_buf());
        self
    }

    fn temp_name(&mut self, dest: &Path, kind: &str) -> Result<PathBuf> {
        let name = dest.file_name().ok_or_else(|| {
            invalid(
                "output path",
                format!("`{}` is not a file path", dest.display()),
            )
        })?;
        self.counter += 1;
        Ok(parent_of(dest).join(format!(
            ".{}.{kind}-resetshape-{}-{}",
            name.to_string_lossy(),
            std::process::id(),
            self.counter
        )))
    }

    /// Refuses a destination that is an input, already an output of this run, or an
    /// existing non-regular file.
    fn check_file_destination(&self, field: &str, dest: &Path) -> Result<()> {
        check_parent(field, dest, false)?;
        let shown = dest.display();
        if let Some(i) = self
            .inputs
            .iter()
            .find(|i| same_file(i, dest) || *i == dest)
        {
            return Err(invalid(
                field,
                format!(
                    "`{shown}` is an input of this run (`{}`); refusing to overwrite it",
                    i.display()
                ),
            ));
        }
        if self
            .files
            .iter()
            .any(|(_, d)| d == dest || same_file(d, dest))
            || self.dirs.iter().any(|d| d.dest == dest)
        {
            return Err(invalid(
                field,
                format!("`{shown}` is given for two outputs of this run"),
            ));
        }
        match std::fs::symlink_metadata(dest) {
            Ok(m) if !m.file_type().is_file() => Err(invalid(
                field,
                format!(
                    "`{shown}` exists and is not a regular file (a {}); refusing to replace it",
                    if m.file_type().is_symlink() {
                        "symbolic link"
                    } else if m.is_dir() {
                        "folder"
                    } else {
                        "FIFO, socket or device node"
                    }
                ),
            )),
            _ => Ok(()),
        }
    }

    /// Stages `text` for `dest`: standard output for `-` (with a newline), else the file
    /// `dest`, exactly as given. The file is written to its temporary now, renamed at
    /// commit.
    ///
    /// # Errors
    /// A refused destination (see the module doc) or the temporary file's I/O.
    pub fn text(&mut self, field: &str, dest: &str, text: &str) -> Result<()> {
        if dest == "-" {
            self.stdout.push(format!("{text}\n"));
            return Ok(());
        }
        self.file(field, Path::new(dest), text.as_bytes())
    }

    /// Stages `text` for standard output, exactly as given (written first at commit).
    pub fn print(&mut self, text: &str) {
        self.stdout.push(text.to_string());
    }

    /// Stages the file `dest` with `bytes` (see [`OutputSet::text`]); `field` names the
    /// option that asked for it (`--json`) in errors.
    ///
    /// # Errors
    /// As [`OutputSet::text`].
    pub fn file(&mut self, field: &str, dest: &Path, bytes: &[u8]) -> Result<()> {
        self.check_file_destination(field, dest)?;
        let tmp = self.temp_name(dest, "tmp")?;
        // Registered first, so that a failed write is removed with the set.
        self.files.push((tmp.clone(), dest.to_path_buf()));
        write_synced(&tmp, bytes).map_err(io_err(dest))
    }

    /// Stages the folder `dest` and returns its handle; files go in with
    /// [`OutputSet::dir_file`].
    ///
    /// # Errors
    /// `dest` is `.`/`..`, not a folder, or a non-empty folder without [`MARKER`]; I/O.
    pub fn dir(&mut self, dest: &Path, field: &str) -> Result<DirHandle> {
        dest.file_name()
            .filter(|n| *n != "." && *n != "..")
            .ok_or_else(|| {
                invalid(
                    field,
                    format!(
                        "`{}` must name a directory (not `.` or `..`)",
                        dest.display()
                    ),
                )
            })?;
        if self.inputs.iter().any(|i| same_file(i, dest)) {
            return Err(invalid(
                field,
                format!("`{}` is an input of this run", dest.display()),
            ));
        }
        if self.dirs.iter().any(|d| d.dest == dest) || self.files.iter().any(|(_, f)| f == dest) {
            return Err(invalid(
                field,
                format!("`{}` is given for two outputs of this run", dest.display()),
            ));
        }
        if std::fs::symlink_metadata(dest).is_ok() {
            let is_dir = dest.is_dir();
            let ours = dest.join(MARKER).is_file();
            let empty = is_dir
                && std::fs::read_dir(dest)
                    .map_err(io_err(dest))?
                    .next()
                    .is_none();
            if !(is_dir && (ours || empty)) {
                return Err(invalid(
                    field,
                    format!(
                        "`{}` exists and is not a resetshape report or output folder (no \
                         {MARKER} file); refusing to write into it — choose a new or empty \
                         directory",
                        dest.display()
                    ),
                ));
            }
        }
        check_parent(field, dest, true)?;
        let parent = parent_of(dest);
        let mut missing: Vec<PathBuf> = parent
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .map(Path::to_path_buf)
            .collect();
        std::fs::create_dir_all(&parent).map_err(io_err(&parent))?;
        self.created.append(&mut missing);
        let tmp = self.temp_name(dest, "tmpdir")?;
        std::fs::create_dir(&tmp).map_err(io_err(&tmp))?;
        self.dirs.push(StagedDir {
            tmp: tmp.clone(),
            dest: dest.to_path_buf(),
            files: Vec::new(),
            own: own_files(dest),
            legacy: legacy_files(dest),
        });
        Ok(DirHandle {
            index: self.dirs.len() - 1,
            tmp,
        })
    }

    /// Writes the file `name` of the staged folder `dir`.
    ///
    /// # Errors
    /// `name` is not a plain file name, or given twice; I/O.
    pub fn dir_file(&mut self, dir: &DirHandle, name: &str, bytes: &[u8]) -> Result<()> {
        let staged = &mut self.dirs[dir.index];
        if name.is_empty() || name.contains(['/', '\\']) || name == MARKER || name == ".." {
            return Err(invalid(
                "output path",
                format!("`{name}` is not a plain file name"),
            ));
        }
        if staged.files.iter().any(|(f, _)| f == name) {
            return Err(invalid(
                "output path",
                format!("`{name}` is written twice into `{}`", staged.dest.display()),
            ));
        }
        let dest = staged.dest.join(name);
        let replaceable = staged.own.iter().chain(&staged.legacy).any(|f| f == name);
        if std::fs::symlink_metadata(&dest).is_ok() && !replaceable {
            return Err(invalid(
                "output path",
                format!(
                    "`{}` is not a file resetshape wrote there (or it was changed since); \
                     refusing to replace it — move it, or choose a new directory",
                    dest.display()
                ),
            ));
        }
        staged.files.push((name.to_string(), content_hash(bytes)));
        let p = staged.tmp.join(name);
        write_synced(&p, bytes).map_err(io_err(&staged.dest.join(name)))
    }

    /// Writes standard output, then puts every staged output in place.
    ///
    /// # Errors
    /// The standard output failed (nothing is put in place), or a rename failed (outputs
    /// renamed before stay in place).
    pub fn commit(mut self) -> Result<()> {
        // Standard output first: when it fails (a full disk, say), the staged files and
        // folders are still temporaries, and dropping the set removes them — nothing is left behind.
        let text: String = std::mem::take(&mut self.stdout).concat();
        if !text.is_empty() {
            let mut out = std::io::stdout().lock();
            out.write_all(text.as_bytes())
                .and_then(|()| out.flush())
                .map_err(|source| Error::Io {
                    path: "stdout".into(),
                    source,
                })?;
        }
        let dirs = std::mem::take(&mut self.dirs);
        for (i, d) in dirs.iter().enumerate() {
            if let Err(e) = commit_dir(d) {
                for rest in &dirs[i..] {
                    let _ = std::fs::remove_dir_all(&rest.tmp);
                }
                return Err(e);
            }
        }
        let files = std::mem::take(&mut self.files);
        for (i, (tmp, dest)) in files.iter().enumerate() {
            if let Err(e) = std::fs::rename(tmp, dest) {
                for (t, _) in &files[i..] {
                    let _ = std::fs::remove_file(t);
                }
                return Err(io_err(dest)(e));
            }
        }
        // The folders now hold the outputs: they stay.
        self.created.clear();
        Ok(())
    }
}

impl Drop for OutputSet {
    /// An uncommitted set (the run failed) removes what it staged.
    fn drop(&mut self) {
        for (tmp, _) in &self.files {
            let _ = std::fs::remove_file(tmp);
        }
        for d in &self.dirs {
            let _ = std::fs::remove_dir_all(&d.tmp);
        }
        // Deepest first; a folder something else was put into meanwhile stays.
        for dir in &self.created {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

/// A folder staged in an [`OutputSet`].
#[derive(Debug)]
pub struct DirHandle {
    index: usize,
    tmp: PathBuf,
}

impl DirHandle {
    /// The temporary folder the contents are written to (for writers that need a path).
    pub fn staging_path(&self) -> &Path {
        &self.tmp
    }
}

fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

fn marker_text(files: &[(String, u64)]) -> String {
    let mut s = format!("{MARKER_HEADER}\n");
    for (f, h) in files {
        s.push_str(&format!("{f}\t{h:016x}\n"));
    }
    s
}

/// The files an older marker of `dir` lists (its header is not [`MARKER_HEADER`]: bare
/// names, no hashes).
fn legacy_files(dir: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(dir.join(MARKER)) else {
        return Vec::new();
    };
    if text.lines().next() == Some(MARKER_HEADER) {
        return Vec::new();
    }
    text.lines()
        .skip(1)
        .filter(|l| !l.is_empty() && !l.contains(['/', '\\', '\t']) && *l != ".." && *l != MARKER)
        .map(str::to_string)
        .collect()
}

/// The files an earlier run listed in the marker of `dir` that still hold what it wrote
/// (their bytes hash to the recorded value): resetshape's own, which it may replace or
/// remove. A listed file without a hash (an older marker), with another content, or not
/// there is not believed to be resetshape's.
fn own_files(dir: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(dir.join(MARKER)) else {
        return Vec::new();
    };
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let (name, hash) = l.split_once('\t')?;
            let hash = u64::from_str_radix(hash, 16).ok()?;
            if name.is_empty() || name.contains(['/', '\\']) || name == ".." || name == MARKER {
                return None;
            }
            let bytes = std::fs::read(dir.join(name)).ok()?;
            (content_hash(&bytes) == hash).then(|| name.to_string())
        })
        .collect()
}

fn commit_dir(d: &StagedDir) -> Result<()> {
    write_synced(&d.tmp.join(MARKER), marker_text(&d.files).as_bytes())
        .map_err(io_err(&d.dest.join(MARKER)))?;
    if std::fs::symlink_metadata(&d.dest).is_err() {
        return std::fs::rename(&d.tmp, &d.dest).map_err(io_err(&d.dest));
    }
    // An existing folder of ours: replace our own files one by one (each was checked when
    // staged, OutputSet::dir_file), remove those no longer written, keep the user's.
    for name in &d.own {
        if !d.files.iter().any(|(f, _)| f == name) {
            let _ = std::fs::remove_file(d.dest.join(name));
        }
    }
    for name in d.files.iter().map(|(f, _)| f.as_str()).chain([MARKER]) {
        let dest = d.dest.join(name);
        if let Ok(m) = std::fs::symlink_metadata(&dest) {
            if !m.file_type().is_file() {
                let _ = std::fs::remove_dir_all(&d.tmp);
                return Err(invalid(
                    "output path",
                    format!(
                        "`{}` exists and is not a regular file; refusing to replace it",
                        dest.display()
                    ),
                ));
            }
        }
        std::fs::rename(d.tmp.join(name), &dest).map_err(io_err(&dest))?;
    }
    let _ = std::fs::remove_dir_all(&d.tmp);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_uncommitted_set_leaves_nothing_and_a_committed_one_everything() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.json");
        std::fs::write(&a, "previous").unwrap();
        {
            let mut set = OutputSet::new();
            set.file("--json", &a, b"new").unwrap();
            let d = set.dir(&dir.path().join("csv"), "csv").unwrap();
            set.dir_file(&d, "x.csv", b"1").unwrap();
        } // dropped: the run failed
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, vec!["a.json".to_string()], "stray files");
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "previous");
        let mut set = OutputSet::new();
        set.file("--json", &a, b"new").unwrap();
        let d = set.dir(&dir.path().join("csv"), "csv").unwrap();
        set.dir_file(&d, "x.csv", b"1").unwrap();
        set.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "new");
        assert_eq!(
            std::fs::read_to_string(dir.path().join("csv/x.csv")).unwrap(),
            "1"
        );
    }

    #[test]
    fn inputs_symlinks_and_foreign_folders_are_never_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = dir.path().join("c.toml");
        std::fs::write(&cfg, "x").unwrap();
        let mut set = OutputSet::new();
        set.input(&cfg);
        assert!(set
            .file("--json", &cfg, b"y")
            .unwrap_err()
            .to_string()
            .contains("input"));
        #[cfg(unix)]
        {
            let link = dir.path().join("l.json");
            std::os::unix::fs::symlink(&cfg, &link).unwrap();
            let e = OutputSet::new()
                .file("--json", &link, b"y")
                .unwrap_err()
                .to_string();
            assert!(e.contains("symbolic link"), "{e}");
        }
        let user = dir.path().join("mine");
        std::fs::create_dir(&user).unwrap();
        std::fs::write(user.join("notes.txt"), "keep").unwrap();
        assert!(OutputSet::new().dir(&user, "csv").is_err());
        assert_eq!(std::fs::read_to_string(&cfg).unwrap(), "x");
    }

    #[test]
    fn rewriting_a_folder_keeps_the_users_files_and_drops_our_stale_ones() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("rep");
        let mut set = OutputSet::new();
        let d = set.dir(&out, "report").unwrap();
        set.dir_file(&d, "a.csv", b"1").unwrap();
        set.dir_file(&d, "old.csv", b"1").unwrap();
        set.commit().unwrap();
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        let mut set = OutputSet::new();
        let d = set.dir(&out, "report").unwrap();
        set.dir_file(&d, "a.csv", b"2").unwrap();
        set.commit().unwrap();
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "2");
        assert_eq!(
            std::fs::read_to_string(out.join("notes.txt")).unwrap(),
            "mine"
        );
        assert!(!out.join("old.csv").exists());
        let stray = std::fs::read_dir(dir.path()).unwrap().count();
        assert_eq!(stray, 1, "temporary folders left beside the output");
    }
}
