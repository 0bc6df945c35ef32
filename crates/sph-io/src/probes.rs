//! The probe time series: one CSV file (`probes.csv`), a header `t_s,NAME_unit,…` and one row per
//! sample, appended as a run goes.
//!
//! Each row is written with one `write` call on an unbuffered file, so that after a kill the file
//! holds whole rows (and at worst a last partial one, which [`ProbeWriter::resume`] drops).
//! Numbers are written with 7 significant digits (10 for the time), in plain notation.

use crate::IoError;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The file name of the probe series in an output directory.
pub const PROBES_FILE_NAME: &str = "probes.csv";

/// Appends probe samples to a CSV file.
#[derive(Debug)]
pub struct ProbeWriter {
    file: File,
    path: PathBuf,
    columns: usize,
    rows: usize,
}

/// `x` rounded to `digits` significant digits, in Rust's shortest plain form (`11234.57`,
/// `0.0012`).
fn significant(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return x.to_string();
    }
    let rounded: f64 = format!("{:.*e}", digits - 1, x).parse().unwrap_or(x);
    if rounded.abs() < 1e-30 {
        "0".to_owned()
    } else {
        rounded.to_string()
    }
}

impl ProbeWriter {
    /// Creates (or replaces) `path` with the header `t_s` followed by `columns`.
    pub fn create(path: impl AsRef<Path>, columns: &[String]) -> Result<Self, IoError> {
        let path = path.as_ref().to_path_buf();
        let header = format!("t_s,{}\n", columns.join(","));
        crate::write_bytes_atomic(&path, header.as_bytes())?;
        Self::append(path, columns.len(), 0)
    }

    /// Continues the series in `path` from simulated time `time`: checks that its header is
    /// `t_s` and `columns`, drops the rows after `time` (written after the checkpoint a run
    /// resumes from) and a partial last line, and appends from there.
    pub fn resume(path: impl AsRef<Path>, columns: &[String], time: f64) -> Result<Self, IoError> {
        let path = path.as_ref().to_path_buf();
        let text = std::fs::read_to_string(&path).map_err(|source| IoError::Read {
            path: path.clone(),
            source,
        })?;
        let header = format!("t_s,{}", columns.join(","));
        let mut lines = text.split_inclusive('\n');
        if lines.next().map(str::trim_end) != Some(header.as_str()) {
            return Err(IoError::Parse {
                path,
                message: format!(
                    "line 1 is not the header the scene's probes have ({header}): the scene's probes changed"
                ),
            });
        }
        let until: f64 = significant(time, 10).parse().unwrap_or(time);
        let mut kept = format!("{header}\n");
        let mut rows = 0;
        for line in lines {
            if !line.ends_with('\n') {
                break; // a row cut by a kill
            }
            let t: Option<f64> = line.split(',').next().and_then(|t| t.trim().parse().ok());
            match t {
                Some(t) if t <= until => {
                    kept.push_str(line);
                    rows += 1;
                }
                _ => break,
            }
        }
        crate::write_bytes_atomic(&path, kept.as_bytes())?;
        Self::append(path, columns.len(), rows)
    }

    fn append(path: PathBuf, columns: usize, rows: usize) -> Result<Self, IoError> {
        let file = OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|source| IoError::Write {
                path: path.clone(),
                source,
            })?;
        Ok(Self {
            file,
            path,
            columns,
            rows,
        })
    }

    /// Appends the row `time, values…` (as many values as columns).
    pub fn write(&mut self, time: f64, values: &[f64]) -> Result<(), IoError> {
        if values.len() != self.columns {
            return Err(IoError::Encode {
                path: self.path.clone(),
                message: format!("{} probe values for {} columns", values.len(), self.columns),
            });
        }
        let mut line = significant(time, 10);
        for v in values {
            line.push(',');
            line.push_str(&significant(*v, 7));
        }
        line.push('\n');
        self.file
            .write_all(line.as_bytes())
            .map_err(|source| IoError::Write {
                path: self.path.clone(),
                source,
            })?;
        self.rows += 1;
        Ok(())
    }

    /// Rows in the file (without the header).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// A probe series read back: the column names (after `t_s`) and the rows.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeSeries {
    /// Column names after `t_s`.
    pub columns: Vec<String>,
    /// Sample times (s).
    pub times: Vec<f64>,
    /// `values[row][column]`.
    pub values: Vec<Vec<f64>>,
}

impl ProbeSeries {
    /// The values of the column `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.values.iter().map(|row| row[k]).collect())
    }
}

/// Reads a probe series written by [`ProbeWriter`].
pub fn read_probes(path: impl AsRef<Path>) -> Result<ProbeSeries, IoError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| IoError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let parse_error = |line: usize, message: String| IoError::Parse {
        path: path.to_path_buf(),
        message: format!("line {line}: {message}"),
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    if header.first() != Some(&"t_s") {
        return Err(parse_error(
            1,
            "the header does not start with `t_s`".into(),
        ));
    }
    let columns: Vec<String> = header[1..].iter().map(|c| c.to_string()).collect();
    let (mut times, mut values) = (Vec::new(), Vec::new());
    for (k, line) in lines.enumerate() {
        let fields: Result<Vec<f64>, _> = line.split(',').map(|f| f.trim().parse()).collect();
        let fields = fields.map_err(|e| parse_error(k + 2, format!("{e}")))?;
        if fields.len() != columns.len() + 1 {
            return Err(parse_error(
                k + 2,
                format!(
                    "{} fields, the header has {}",
                    fields.len(),
                    columns.len() + 1
                ),
            ));
        }
        times.push(fields[0]);
        values.push(fields[1..].to_vec());
    }
    Ok(ProbeSeries {
        columns,
        times,
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("sph-io-probes-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn rows_round_trip_and_resume_drops_what_came_after_the_checkpoint() {
        let path = dir("resume").join(PROBES_FILE_NAME);
        let columns = vec!["P1_Pa".to_owned(), "H1_m".to_owned()];
        let mut w = ProbeWriter::create(&path, &columns).unwrap();
        for k in 0..5 {
            w.write(k as f64 * 0.001, &[1000.0 + k as f64, 0.5])
                .unwrap();
        }
        drop(w);
        // A kill mid-row leaves a partial line.
        OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap()
            .write_all(b"0.005,10")
            .unwrap();
        let mut w = ProbeWriter::resume(&path, &columns, 0.002).unwrap();
        assert_eq!(w.rows(), 3);
        w.write(0.003, &[7.0, 0.25]).unwrap();
        let series = read_probes(&path).unwrap();
        assert_eq!(series.times, vec![0.0, 0.001, 0.002, 0.003]);
        assert_eq!(
            series.column("P1_Pa").unwrap(),
            vec![1000.0, 1001.0, 1002.0, 7.0]
        );
        let other = vec!["P2_Pa".to_owned()];
        assert!(ProbeWriter::resume(&path, &other, 0.0).is_err());
        assert!(w.write(0.004, &[1.0]).is_err(), "one value for two columns");
    }

    #[test]
    fn numbers_keep_seven_significant_digits() {
        assert_eq!(significant(11240.123456, 7), "11240.12");
        assert_eq!(significant(0.000123456789, 7), "0.0001234568");
        assert_eq!(significant(0.0, 7), "0");
        assert_eq!(significant(-2.5, 7), "-2.5");
    }
}
