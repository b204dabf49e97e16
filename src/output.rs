//! Time-series CSV output: one column per time, state, input and output, with units in
//! the header (`z_s [m]`).

use std::fs::File;
use std::io;
use std::path::Path;

/// A CSV writer of rows of named, unit-annotated columns.
pub struct SeriesWriter {
    w: csv::Writer<File>,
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
    /// Creates `path` (and its directory) and writes the header.
    pub fn create(path: &Path, columns: &[String]) -> io::Result<Self> {
        if let Some(dir) = path.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir)?;
            }
        }
        let mut w = csv::Writer::from_path(path).map_err(io::Error::other)?;
        w.write_record(columns).map_err(io::Error::other)?;
        Ok(SeriesWriter {
            w,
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

    /// Flushes the file.
    pub fn finish(mut self) -> io::Result<()> {
        self.w.flush()
    }
}
