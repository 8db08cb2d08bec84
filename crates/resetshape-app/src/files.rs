//! The user's input files, read in one place: a configuration, an FRF, a reference table,
//! measured loops, a saved model. Anything that is not a regular file, or is larger than
//! [`MAX_INPUT_FILE_BYTES`], is refused before a byte is read; the method crate parses the
//! text and never touches the file system.

use std::io::Read;
use std::path::Path;

use resetshape::error::{invalid, Error, Result};
use resetshape::hysteresis::{parse_loops, FittedModel, MeasuredLoop};
use resetshape::limits::MAX_INPUT_FILE_BYTES;
use resetshape::lti::frf::Frf;
use resetshape::simulation::Reference;

/// The text of the file `path`; errors name it.
///
/// # Errors
/// [`Error::Io`] when it cannot be opened or read or is not UTF-8; [`Error::Data`] when it
/// is not a regular file or is larger than [`MAX_INPUT_FILE_BYTES`].
pub fn read_text(path: &Path) -> Result<String> {
    let name = path.display().to_string();
    let io = |source: std::io::Error| Error::Io {
        path: name.clone(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(Error::Data {
            path: name,
            reason: "is not a regular file (resetshape reads files, not devices, pipes or folders)"
                .into(),
        });
    }
    if meta.len() > MAX_INPUT_FILE_BYTES {
        return Err(Error::Data {
            path: name,
            reason: format!(
                "is {} bytes, more than the {} bytes an input file may have",
                meta.len(),
                MAX_INPUT_FILE_BYTES
            ),
        });
    }
    let mut text = String::new();
    // The size may change after the check: never read more than the bound (and one byte).
    std::fs::File::open(path)
        .map_err(io)?
        .take(MAX_INPUT_FILE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(io)?;
    if text.len() as u64 > MAX_INPUT_FILE_BYTES {
        return Err(Error::Data {
            path: name,
            reason: format!("grew past {MAX_INPUT_FILE_BYTES} bytes while it was read"),
        });
    }
    Ok(text)
}

/// [`read_text`] of a path a configuration gives under `key`: a file that is refused
/// before reading (a device, a pipe, a folder, too large) is the key's error, named with
/// the key and its line like any other (`` `uncertainty.loops_csv` (c.toml line 15):
/// /dev/zero: is not a regular file ``). An I/O error stays [`Error::Io`], naming the
/// file (the Python package raises `FileNotFoundError` for it); what is wrong inside the
/// file its parser names with the file.
///
/// # Errors
/// Those of [`read_text`]; its [`Error::Data`] as [`Error::InvalidParameter`] of `key`.
pub fn read_keyed(path: &Path, key: &str) -> Result<String> {
    read_text(path).map_err(|e| match e {
        Error::Data { path, reason } => invalid(key, format!("{path}: {reason}")),
        e => e,
    })
}

/// Measured hysteresis loops (`t_s,u_v,y_um[,range]` CSV, [`parse_loops`]).
///
/// # Errors
/// Those of [`read_text`] and [`parse_loops`].
pub fn load_loops(path: impl AsRef<Path>) -> Result<Vec<MeasuredLoop>> {
    let path = path.as_ref();
    parse_loops(&read_text(path)?, &path.display().to_string())
}

/// A measured FRF (`f_hz,re,im` CSV, [`Frf::from_csv_str`]).
///
/// # Errors
/// Those of [`read_text`] and [`Frf::from_csv_str`].
pub fn load_frf(path: &Path) -> Result<Frf> {
    Frf::from_csv_str(&read_text(path)?, &path.display().to_string())
}

/// A table reference (`t_s, r` CSV, [`Reference::table_from_csv_str`]).
///
/// # Errors
/// Those of [`read_text`] and [`Reference::table_from_csv_str`].
pub fn load_reference_table(path: impl AsRef<Path>) -> Result<Reference> {
    let path = path.as_ref();
    Reference::table_from_csv_str(&read_text(path)?, &path.display().to_string())
}

/// A saved hysteresis model ([`FittedModel::from_json`]).
///
/// # Errors
/// Those of [`read_text`] and [`FittedModel::from_json`].
pub fn load_model(path: &Path) -> Result<FittedModel> {
    FittedModel::from_json(&read_text(path)?, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_from_a_file_and_what_is_refused() {
        // Reference: a file written here; a missing file is an I/O error naming the path; a
        // folder and a FIFO are refused before reading (a FIFO with no writer would block).
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.csv");
        std::fs::write(&p, "# demo\n0,0\n0.001,1\n").unwrap();
        assert_eq!(
            load_reference_table(&p).unwrap(),
            Reference::Table {
                t_s: vec![0.0, 0.001],
                r: vec![0.0, 1.0]
            }
        );
        let e = load_reference_table(dir.path().join("none.csv")).unwrap_err();
        assert!(e.to_string().contains("none.csv"), "{e}");
        let e = read_text(dir.path()).unwrap_err().to_string();
        assert!(e.contains("is not a regular file"), "{e}");
        let fifo = dir.path().join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let e = load_frf(&fifo).unwrap_err().to_string();
            assert!(e.contains("is not a regular file"), "{e}");
        }
        let e = read_text(Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(e.contains("is not a regular file"), "{e}");
    }
}
