//! Measured time series: a CSV (plain or gzip) read into named columns, and channels of
//! it (a column with a scale and an offset) sampled by linear interpolation, which is how
//! a replay or a fit takes a model's inputs and initial states from a measurement.
//!
//! Invariants: the time column is finite and strictly increasing; a column a run reads
//! is finite at every row it reads; errors name the file, the column and the CSV line.

use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};

/// A measurement read from a CSV file: its columns by header name.
#[derive(Clone, Debug)]
pub struct Data {
    /// The file it came from.
    pub path: PathBuf,
    /// The header names, in file order.
    pub names: Vec<String>,
    /// One vector per column, each one value per row (NaN where a cell is empty or not a
    /// number: [`Data::column`] checks the rows a run reads).
    cols: Vec<Vec<f64>>,
    /// Which column is time.
    time: usize,
}

/// What went wrong with a measurement.
#[derive(Clone, Debug, PartialEq)]
pub enum DataError {
    /// The file could not be read or is not CSV.
    Read(String),
    /// A column that is not in the header.
    NoColumn {
        /// The file.
        file: String,
        /// The name asked for.
        name: String,
        /// The closest header name, if any is close.
        suggestion: Option<String>,
    },
    /// A value that a run needs is missing, not a number or not finite.
    Bad {
        /// The file.
        file: String,
        /// The column.
        column: String,
        /// The CSV line (1 = the header).
        line: usize,
        /// What is wrong.
        what: String,
    },
    /// A time window outside the data.
    Window {
        /// The window as given.
        window: String,
        /// What is wrong.
        what: String,
    },
}

impl fmt::Display for DataError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DataError::Read(m) => write!(f, "{m}"),
            DataError::NoColumn {
                file,
                name,
                suggestion,
            } => {
                write!(f, "{file}: no column `{name}`")?;
                if let Some(s) = suggestion {
                    write!(f, " (did you mean `{s}`?)")?;
                }
                Ok(())
            }
            DataError::Bad {
                file,
                column,
                line,
                what,
            } => write!(f, "{file}:{line}: column `{column}`: {what}"),
            DataError::Window { window, what } => write!(f, "window `{window}`: {what}"),
        }
    }
}

impl std::error::Error for DataError {}

/// A time window `[start, end]` in seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    /// Start (s).
    pub start: f64,
    /// End (s).
    pub end: f64,
}

impl std::str::FromStr for Window {
    type Err = DataError;

    /// `A:B` with `A < B`.
    fn from_str(s: &str) -> Result<Self, DataError> {
        let bad = |what: &str| DataError::Window {
            window: s.to_string(),
            what: what.to_string(),
        };
        let (a, b) = s
            .split_once(':')
            .ok_or_else(|| bad("expected START:END in seconds"))?;
        let num = |v: &str| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("`{}` is not a number of seconds", v.trim())))
        };
        let (start, end) = (num(a)?, num(b)?);
        if start >= end {
            return Err(bad("the start must come before the end"));
        }
        Ok(Window { start, end })
    }
}

impl fmt::Display for Window {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.start, self.end)
    }
}

impl Data {
    /// Reads `path` (gzip when it ends in `.gz`) with `time` as its time column, which
    /// must be finite and strictly increasing.
    pub fn read(path: &Path, time: &str) -> Result<Data, DataError> {
        let file = path.display().to_string();
        let raw = std::fs::read(path).map_err(|e| DataError::Read(format!("{file}: {e}")))?;
        let text = if path.extension().is_some_and(|e| e == "gz") {
            let mut s = String::new();
            flate2::read::GzDecoder::new(raw.as_slice())
                .read_to_string(&mut s)
                .map_err(|e| DataError::Read(format!("{file}: not a gzip CSV file: {e}")))?;
            s
        } else {
            String::from_utf8(raw)
                .map_err(|e| DataError::Read(format!("{file}: not UTF-8 text: {e}")))?
        };
        let mut rd = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let names: Vec<String> = rd
            .headers()
            .map_err(|e| DataError::Read(format!("{file}: {e}")))?
            .iter()
            .map(str::to_string)
            .collect();
        let mut cols = vec![Vec::new(); names.len()];
        for rec in rd.records() {
            let rec = rec.map_err(|e| DataError::Read(format!("{file}: {e}")))?;
            for (k, c) in cols.iter_mut().enumerate() {
                c.push(rec.get(k).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN));
            }
        }
        let mut d = Data {
            path: path.to_path_buf(),
            names,
            cols,
            time: 0,
        };
        d.time = d.index(time)?;
        let t = &d.cols[d.time];
        if t.is_empty() {
            return Err(DataError::Read(format!("{file}: no rows")));
        }
        for (i, &v) in t.iter().enumerate() {
            if !v.is_finite() {
                return Err(d.bad(d.time, i, "not a finite number".into()));
            }
            if i > 0 && v <= t[i - 1] {
                return Err(d.bad(
                    d.time,
                    i,
                    format!(
                        "time {v} does not increase (the row before has {})",
                        t[i - 1]
                    ),
                ));
            }
        }
        Ok(d)
    }

    /// Reads a whitespace-separated file without a header (the UW-SBEL models' driver
    /// inputs): the columns are `names`, the first of them time. Blank lines are
    /// skipped; a line with fewer numbers, or one that is not a number, is an error at
    /// its line (CSV lines of such a file count from 1).
    pub fn read_whitespace(path: &Path, names: &[&str]) -> Result<Data, DataError> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| DataError::Read(format!("{file}: {e}")))?;
        let mut cols = vec![Vec::new(); names.len()];
        let mut lines = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let vals: Vec<&str> = line.split_whitespace().collect();
            if vals.is_empty() {
                continue;
            }
            lines.push(n + 1);
            if vals.len() < names.len() {
                return Err(DataError::Bad {
                    file,
                    column: names[vals.len()].to_string(),
                    line: n + 1,
                    what: format!("{} values, expected {}", vals.len(), names.len()),
                });
            }
            for (k, c) in cols.iter_mut().enumerate() {
                let v: f64 = vals[k].parse().map_err(|_| DataError::Bad {
                    file: file.clone(),
                    column: names[k].to_string(),
                    line: n + 1,
                    what: format!("`{}` is not a number", vals[k]),
                })?;
                c.push(v);
            }
        }
        let d = Data {
            path: path.to_path_buf(),
            names: names.iter().map(|s| s.to_string()).collect(),
            cols,
            time: 0,
        };
        let t = &d.cols[0];
        if t.is_empty() {
            return Err(DataError::Read(format!("{file}: no rows")));
        }
        for (i, &v) in t.iter().enumerate() {
            if !v.is_finite() || (i > 0 && v <= t[i - 1]) {
                return Err(DataError::Bad {
                    file,
                    column: names[0].to_string(),
                    line: lines[i],
                    what: format!("time {v} is not finite or does not increase"),
                });
            }
        }
        Ok(d)
    }

    fn bad(&self, col: usize, row: usize, what: String) -> DataError {
        DataError::Bad {
            file: self.path.display().to_string(),
            column: self.names[col].clone(),
            line: row + 2,
            what,
        }
    }

    /// The index of column `name`.
    pub fn index(&self, name: &str) -> Result<usize, DataError> {
        self.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| DataError::NoColumn {
                file: self.path.display().to_string(),
                name: name.to_string(),
                suggestion: crate::scenario::did_you_mean(
                    name,
                    self.names.iter().map(String::as_str),
                )
                .map(str::to_string),
            })
    }

    /// The time column.
    pub fn time(&self) -> &[f64] {
        &self.cols[self.time]
    }

    /// The time column's name.
    pub fn time_name(&self) -> &str {
        &self.names[self.time]
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.time().len()
    }

    /// Whether there are no rows (never, for a read file).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// First and last time.
    pub fn span(&self) -> (f64, f64) {
        let t = self.time();
        (t[0], t[t.len() - 1])
    }

    /// The rows `[lo, hi)` whose times lie in `w`, after checking that `w` lies inside
    /// the data.
    pub fn rows(&self, w: Window) -> Result<(usize, usize), DataError> {
        let (a, b) = self.span();
        if w.start < a || w.end > b {
            return Err(DataError::Window {
                window: w.to_string(),
                what: format!("outside the data of {} ({a} to {b} s)", self.path.display()),
            });
        }
        let t = self.time();
        let lo = t.partition_point(|&v| v < w.start);
        let hi = t.partition_point(|&v| v <= w.end);
        if hi < lo + 2 {
            return Err(DataError::Window {
                window: w.to_string(),
                what: "holds fewer than two samples".into(),
            });
        }
        Ok((lo, hi))
    }

    /// The rows [`Data::at`] reads for times in `w`: the rows inside it and the samples
    /// just before its start and just after its end, which the interpolation takes when
    /// `w` does not begin or end on a sample.
    pub fn support(&self, w: Window) -> (usize, usize) {
        let t = self.time();
        let lo = t.partition_point(|&v| v <= w.start).saturating_sub(1);
        let hi = (t.partition_point(|&v| v < w.end) + 1).min(t.len());
        (lo, hi.max(lo + 1))
    }

    /// Column `name` as a channel `scale · value + offset`, checked finite over rows
    /// `[lo, hi)`.
    pub fn channel(
        &self,
        name: &str,
        scale: f64,
        offset: f64,
        (lo, hi): (usize, usize),
    ) -> Result<Channel, DataError> {
        let k = self.index(name)?;
        let col = &self.cols[k];
        for (i, v) in col.iter().enumerate().take(hi).skip(lo) {
            if !v.is_finite() {
                return Err(self.bad(k, i, "missing or not a finite number".into()));
            }
        }
        Ok(Channel {
            column: k,
            scale,
            offset,
        })
    }

    /// The value of `ch` at row `i`.
    pub fn value(&self, ch: &Channel, i: usize) -> f64 {
        ch.scale * self.cols[ch.column][i] + ch.offset
    }

    /// The value of `ch` at time `t`, linear between the rows around it (the first or
    /// last row outside the data). `hint` is a row at or before `t`, updated, so a run
    /// forward in time finds each row in constant time (and any other `t` by bisection).
    pub fn at(&self, ch: &Channel, t: f64, hint: &mut usize) -> f64 {
        let time = self.time();
        let n = time.len();
        let mut i = (*hint).min(n - 1);
        if time[i] > t || (i + 2 < n && time[i + 2] <= t) {
            // Not at or one row before `t`: search.
            i = time.partition_point(|&v| v <= t).saturating_sub(1);
        } else if i + 1 < n && time[i + 1] <= t {
            i += 1;
        }
        *hint = i;
        if i + 1 >= n || t <= time[i] {
            return self.value(ch, i);
        }
        let s = (t - time[i]) / (time[i + 1] - time[i]);
        let (a, b) = (self.value(ch, i), self.value(ch, i + 1));
        a + s * (b - a)
    }
}

/// A column of a [`Data`] scaled and offset into a model quantity's unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Channel {
    /// The column's index.
    pub column: usize,
    /// Factor from the column's unit to the model's.
    pub scale: f64,
    /// Added after scaling.
    pub offset: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(text: &str) -> Result<Data, DataError> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.csv");
        std::fs::write(&p, text).unwrap();
        Data::read(&p, "t")
    }

    #[test]
    fn interpolates_linearly_and_holds_outside() {
        let d = data("t,a\n0,0\n1,10\n3,30\n").unwrap();
        let ch = d.channel("a", 2.0, 1.0, (0, 3)).unwrap();
        let mut h = 0;
        assert_eq!(d.at(&ch, 0.5, &mut h), 11.0);
        assert_eq!(d.at(&ch, 2.0, &mut h), 41.0);
        assert_eq!(d.at(&ch, 5.0, &mut h), 61.0);
        // Backwards after forwards.
        assert_eq!(d.at(&ch, 0.25, &mut h), 6.0);
        assert_eq!(d.at(&ch, -1.0, &mut h), 1.0);
    }

    #[test]
    fn errors_name_the_column_and_the_line() {
        let e = data("t,a\n0,0\n0,1\n").unwrap_err().to_string();
        assert!(
            e.ends_with("d.csv:3: column `t`: time 0 does not increase (the row before has 0)"),
            "{e}"
        );
        let d = data("t,a\n0,0\n1,x\n2,1\n").unwrap();
        let e = d.channel("a", 1.0, 0.0, (0, 3)).unwrap_err().to_string();
        assert!(
            e.ends_with("d.csv:3: column `a`: missing or not a finite number"),
            "{e}"
        );
        // A bad cell outside the rows read is no error.
        assert!(d.channel("a", 1.0, 0.0, (2, 3)).is_ok());
        let e = d.channel("b", 1.0, 0.0, (0, 3)).unwrap_err().to_string();
        assert!(e.contains("no column `b`"), "{e}");
        let e = data("s,a\n0,0\n").unwrap_err().to_string();
        assert!(e.contains("no column `t`"), "{e}");
    }

    #[test]
    fn windows_are_checked_against_the_data() {
        let d = data("t,a\n0,0\n1,1\n2,2\n3,3\n").unwrap();
        assert_eq!(d.rows("0.5:2".parse().unwrap()).unwrap(), (1, 3));
        let e = d.rows("1:4".parse().unwrap()).unwrap_err().to_string();
        assert!(e.starts_with("window `1:4`: outside the data"), "{e}");
        // What an interpolation over a window reads: one sample beyond each side that does
        // not fall on a sample.
        assert_eq!(d.support("0.5:2".parse().unwrap()), (0, 3));
        assert_eq!(d.support("1:2".parse().unwrap()), (1, 3));
        assert_eq!(d.support("1:2.5".parse().unwrap()), (1, 4));
        assert_eq!(d.support("0:3".parse().unwrap()), (0, 4));
        assert_eq!(d.support("2.5:9".parse().unwrap()), (2, 4));
        assert!("2:1".parse::<Window>().is_err());
        assert!("x:1".parse::<Window>().is_err());
        assert!("12".parse::<Window>().is_err());
    }
}
