//! Writing results: every output file is written atomically, and `-` means standard
//! output. One writer for every command.

use std::io::Write;
use std::path::Path;

use crate::error::{invalid, Error, Result};

/// Writes `text` to `path` atomically: a temporary file in the same directory, flushed and
/// synced, then renamed over `path`. On any failure the temporary file is removed and an
/// existing `path` is left untouched.
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let io = |source| Error::Io {
        path: path.display().to_string(),
        source,
    };
    let name = path.file_name().ok_or_else(|| {
        invalid(
            "output path",
            format!("`{}` is not a file path", path.display()),
        )
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}

/// Writes `text` to `dest`: standard output for `-` (with a newline), else the file
/// `dest`, atomically ([`write_atomic`]), exactly as given.
pub fn write_output(dest: &str, text: &str) -> Result<()> {
    if dest == "-" {
        let mut out = std::io::stdout().lock();
        return writeln!(out, "{text}")
            .and_then(|()| out.flush())
            .map_err(|source| Error::Io {
                path: "stdout".into(),
                source,
            });
    }
    write_atomic(Path::new(dest), text)
}
