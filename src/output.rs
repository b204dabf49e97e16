//! Output files: time-series CSV (one column per time, state, input and output, with
//! units in the header, `z_s [m]`), and the atomic write every output file goes through.
//!
//! Invariant: an output file appears complete or not at all. Each is written to a
//! temporary file beside it and renamed into place when finished, so an interrupted or
//! failed run never leaves a truncated file that looks complete, and keeps the previous
//! one.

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

/// Writes `contents` to `path` atomically (see the module docs).
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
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
    let tmp = temp_beside(path).map_err(|e| shown(&e))?;
    let tmp_path = tmp.path().to_path_buf();
    draw(&tmp_path)
        .map_err(|e| e.replace(&tmp_path.display().to_string(), &path.display().to_string()))?;
    tmp.persist(path).map_err(|e| shown(&e.error))?;
    Ok(())
}

/// A CSV writer of rows of named, unit-annotated columns, renamed into place by
/// [`SeriesWriter::finish`] (dropped unfinished, it leaves nothing).
pub struct SeriesWriter {
    w: csv::Writer<NamedTempFile>,
    path: PathBuf,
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
        let mut w = csv::Writer::from_writer(temp_beside(path)?);
        w.write_record(columns).map_err(io::Error::other)?;
        Ok(SeriesWriter {
            w,
            path: path.to_path_buf(),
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
        tmp.persist(&self.path).map_err(|e| e.error)?;
        Ok(())
    }
}
