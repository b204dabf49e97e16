//! Output files: time-series CSV (one column per time, state, input and output, with
//! units in the header, `z_s [m]`), and the atomic write every output file goes through.
//!
//! Invariant: an output file appears complete or not at all. Each is written to a
//! temporary file beside it and renamed into place when finished, so an interrupted or
//! failed run never leaves a truncated file that looks complete, and keeps the previous
//! one. A symlink is followed (its target is replaced, the link stays), and a path that
//! is not a regular file (`-o /dev/null`, a FIFO, `/dev/stdout`) is written directly:
//! renaming onto it would replace the device with a file.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

/// A temporary file beside `path` with the same extension (writers that choose a format
/// by extension, like plotters, see the right one).
fn temp_beside(path: &Path) -> io::Result<NamedTempFile> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(&ext);
    // A temporary file is private (0600) by default; the output is an ordinary file
    // (0666 less the umask, as `File::create` makes it).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
}

/// Where an output to `path` goes: the file itself (following symlinks) and whether it
/// is something other than a regular file, which is written in place.
fn resolve(path: &Path) -> (PathBuf, bool) {
    match std::fs::canonicalize(path) {
        Ok(real) => {
            let special = std::fs::metadata(&real).is_ok_and(|m| !m.is_file());
            (real, special)
        }
        // Not there yet: a new regular file.
        Err(_) => (path.to_path_buf(), false),
    }
}

/// Writes `contents` to `path` atomically (see the module docs).
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let (path, special) = resolve(path);
    if special {
        return std::fs::OpenOptions::new()
            .write(true)
            .open(&path)?
            .write_all(contents);
    }
    let path = path.as_path();
    let mut tmp = temp_beside(path)?;
    tmp.write_all(contents)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Lets `draw` write the file at a temporary path beside `path`, then renames it into
/// place; on an error the temporary file is removed and `path` is untouched. Messages
/// name `path`, not the temporary file.
pub fn draw_atomic(
    path: &Path,
    draw: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), String> {
    let shown = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", path.display());
    let (real, special) = resolve(path);
    if special {
        // A device or FIFO: the drawing goes to a temporary file, then its bytes here.
        let tmp = tempfile::Builder::new()
            .suffix(
                &path
                    .extension()
                    .map(|e| format!(".{}", e.to_string_lossy()))
                    .unwrap_or_default(),
            )
            .tempfile()
            .map_err(|e| shown(&e))?;
        draw(tmp.path())?;
        let bytes = std::fs::read(tmp.path()).map_err(|e| shown(&e))?;
        return write_atomic(&real, &bytes).map_err(|e| shown(&e));
    }
    let tmp = temp_beside(&real).map_err(|e| shown(&e))?;
    let tmp_path = tmp.path().to_path_buf();
    draw(&tmp_path)
        .map_err(|e| e.replace(&tmp_path.display().to_string(), &path.display().to_string()))?;
    tmp.persist(&real).map_err(|e| shown(&e.error))?;
    Ok(())
}

/// A CSV writer of rows of named, unit-annotated columns, renamed into place by
/// [`SeriesWriter::finish`] (dropped unfinished, it leaves nothing).
pub struct SeriesWriter {
    w: csv::Writer<NamedTempFile>,
    path: PathBuf,
    /// The target is a device or FIFO: copied there at the end, not renamed.
    special: bool,
    width: usize,
}

/// A column header: `name [unit]`, or `name` when the unit is empty.
pub fn header(name: &str, unit: &str) -> String {
    if unit.is_empty() {
        name.to_string()
    } else {
        format!("{name} [{unit}]")
    }
}

/// The columns of a time series of `info`'s model: time, every state, input and
/// output, each with its unit.
pub fn columns(info: &symdyn_models::ModelInfo) -> Vec<String> {
    let mut cols = vec![header("t", "s")];
    for (names, units) in [
        (info.state_names, info.state_units),
        (info.input_names, info.input_units),
        (info.output_names, info.output_units),
    ] {
        cols.extend(names.iter().zip(units).map(|(n, u)| header(n, u)));
    }
    cols
}

impl SeriesWriter {
    /// Starts `path` (creating its directory) and writes the header; the file appears
    /// at [`SeriesWriter::finish`].
    pub fn create(path: &Path, columns: &[String]) -> io::Result<Self> {
        let (real, special) = resolve(path);
        let tmp = if special {
            NamedTempFile::new()?
        } else {
            temp_beside(&real)?
        };
        let mut w = csv::Writer::from_writer(tmp);
        w.write_record(columns).map_err(io::Error::other)?;
        Ok(SeriesWriter {
            w,
            path: real,
            special,
            width: columns.len(),
        })
    }

    /// Writes one row; its length must match the header.
    pub fn row(&mut self, values: &[f64]) -> io::Result<()> {
        if values.len() != self.width {
            return Err(io::Error::other(format!(
                "row has {} values, header has {}",
                values.len(),
                self.width
            )));
        }
        // Shortest round-trip form: the CSV loses no precision.
        self.w
            .write_record(values.iter().map(|v| format!("{v:?}")))
            .map_err(io::Error::other)
    }

    /// Flushes the file and moves it into place.
    pub fn finish(self) -> io::Result<()> {
        let tmp = self
            .w
            .into_inner()
            .map_err(|e| io::Error::other(e.to_string()))?;
        tmp.as_file().sync_all()?;
        if self.special {
            let bytes = std::fs::read(tmp.path())?;
            return write_atomic(&self.path, &bytes);
        }
        tmp.persist(&self.path).map_err(|e| e.error)?;
        Ok(())
    }
}

/// Writes a table of numbers with a header (atomically, shortest round-trip numbers).
pub fn write_table(path: &Path, columns: &[&str], rows: &[Vec<f64>]) -> io::Result<()> {
    let cols: Vec<String> = columns.iter().map(|c| c.to_string()).collect();
    let mut w = SeriesWriter::create(path, &cols)?;
    for r in rows {
        w.row(r)?;
    }
    w.finish()
}
