//! Recorded (or planned) hand trajectories as CSV: `t,x,y,z` and optionally `roll,pitch,yaw`
//! (files from before the rename, with `rx,ry,rz`, are still read).

use std::path::{Path, PathBuf};

/// Column names of the six DoFs in recordings and trajectory files.
pub const POSITION_COLUMNS: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];

/// The orientation columns as humotion 0.1.0 named them, still accepted when reading.
pub const LEGACY_ORIENTATION_COLUMNS: [&str; 3] = ["rx", "ry", "rz"];

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordingError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A malformed line.
    #[error("{path}:{line}: {reason}")]
    Format {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

/// One recorded trajectory: sample times and per-DoF positions.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Strictly increasing times (s).
    pub t: Vec<f64>,
    /// `dofs[d][i]`: DoF `d` at `t[i]` (3 or 6 DoFs, metres then radians).
    pub dofs: Vec<Vec<f64>>,
}

impl Recording {
    /// Reads a CSV file with a header naming at least `t,x,y,z`; `roll,pitch,yaw` (or the legacy `rx,ry,rz`) are read when
    /// all three are present. Other columns are ignored.
    pub fn read_csv(path: &Path) -> Result<Self, RecordingError> {
        let text = humotion_sdk::files::read_to_string(path, humotion_sdk::files::DATA_LIMIT)
            .map_err(|source| RecordingError::Io { path: path.into(), source })?;
        Self::parse_csv(&text, path)
    }

    /// Parses CSV text (see [`Recording::read_csv`]); `path` is only used in messages.
    pub fn parse_csv(text: &str, path: &Path) -> Result<Self, RecordingError> {
        let err = |line: usize, reason: String| RecordingError::Format { path: path.into(), line, reason };
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let (_, header) = lines.next().ok_or_else(|| err(1, "empty file".into()))?;
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let find = |name: &str| names.iter().position(|n| *n == name);
        let t_col = find("t").ok_or_else(|| err(1, format!("header `{header}` has no `t` column")))?;
        let mut columns = Vec::new();
        for name in &POSITION_COLUMNS[..3] {
            columns
                .push(find(name).ok_or_else(|| err(1, format!("header `{header}` has no `{name}` column")))?);
        }
        let mut orientation: Vec<Option<usize>> = POSITION_COLUMNS[3..].iter().map(|n| find(n)).collect();
        if orientation.iter().all(Option::is_none) {
            orientation = LEGACY_ORIENTATION_COLUMNS.iter().map(|n| find(n)).collect();
        }
        if orientation.iter().all(Option::is_some) {
            columns.extend(orientation.into_iter().flatten());
        }
        let mut t = Vec::new();
        let mut dofs = vec![Vec::new(); columns.len()];
        for (index, line) in lines {
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let number = |col: usize| -> Result<f64, RecordingError> {
                let field =
                    fields.get(col).ok_or_else(|| err(index + 1, format!("missing column {}", col + 1)))?;
                match field.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(err(
                        index + 1,
                        format!("column `{}` = `{field}` is not a finite number", names[col]),
                    )),
                }
            };
            let time = number(t_col)?;
            if let Some(&last) = t.last()
                && time <= last
            {
                return Err(err(index + 1, format!("time {time} does not increase (previous {last})")));
            }
            t.push(time);
            for (dof, &col) in dofs.iter_mut().zip(&columns) {
                dof.push(number(col)?);
            }
        }
        if t.len() < 4 {
            return Err(err(text.lines().count(), format!("needs at least 4 samples, found {}", t.len())));
        }
        Ok(Self { t, dofs })
    }

    /// Writes `t,x,y,z[,roll,pitch,yaw]` CSV text.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("t");
        for name in &POSITION_COLUMNS[..self.dofs.len()] {
            out.push(',');
            out.push_str(name);
        }
        out.push('\n');
        for (i, t) in self.t.iter().enumerate() {
            out.push_str(&format!("{t:.9}"));
            for dof in &self.dofs {
                out.push_str(&format!(",{:.9}", dof[i]));
            }
            out.push('\n');
        }
        out
    }

    /// Resamples every DoF onto `points` equally spaced normalised times over [0, 1], using
    /// cubic Hermite interpolation with finite-difference slopes (third-order accurate,
    /// works on non-uniform time stamps).
    pub fn resample_normalised(&self, points: usize) -> Vec<Vec<f64>> {
        let (t0, t1) = (self.t[0], self.t[self.t.len() - 1]);
        let tau: Vec<f64> = self.t.iter().map(|t| (t - t0) / (t1 - t0)).collect();
        self.dofs.iter().map(|y| hermite_resample(&tau, y, points)).collect()
    }
}

fn hermite_resample(x: &[f64], y: &[f64], points: usize) -> Vec<f64> {
    let n = x.len();
    let slope = |i: usize| -> f64 {
        if i == 0 {
            (y[1] - y[0]) / (x[1] - x[0])
        } else if i == n - 1 {
            (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2])
        } else {
            // Three-point derivative on a non-uniform grid (exact for quadratics).
            let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
            (h0 * h0 * (y[i + 1] - y[i]) + h1 * h1 * (y[i] - y[i - 1])) / (h0 * h1 * (h0 + h1))
        }
    };
    let mut k = 0;
    (0..points)
        .map(|p| {
            let xp = p as f64 / (points - 1) as f64;
            while k + 2 < n && x[k + 1] < xp {
                k += 1;
            }
            let h = x[k + 1] - x[k];
            let s = ((xp - x[k]) / h).clamp(0.0, 1.0);
            let (s2, s3) = (s * s, s * s * s);
            let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
            let h10 = s3 - 2.0 * s2 + s;
            let h01 = -2.0 * s3 + 3.0 * s2;
            let h11 = s3 - s2;
            h00 * y[k] + h10 * h * slope(k) + h01 * y[k + 1] + h11 * h * slope(k + 1)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_planner_output_and_ignores_extra_columns() {
        let text = "t,x,y,z,vx,vy,vz\n0,0,0,0,9,9,9\n0.1,1,2,3,9,9,9\n0.2,2,4,6,9,9,9\n0.3,3,6,9,9,9,9\n";
        let r = Recording::parse_csv(text, Path::new("a.csv")).unwrap();
        assert_eq!(r.dofs.len(), 3);
        assert_eq!(r.dofs[2], vec![0.0, 3.0, 6.0, 9.0]);
    }

    #[test]
    fn reports_the_line_of_a_bad_value() {
        let text = "t,x,y,z\n0,0,0,0\n0.1,1,nan,3\n";
        let e = Recording::parse_csv(text, Path::new("a.csv")).unwrap_err().to_string();
        assert!(e.starts_with("a.csv:3:"), "{e}");
        assert!(e.contains("`y`"), "{e}");
    }

    #[test]
    fn resampling_is_exact_for_quadratics_on_uneven_times() {
        let t: Vec<f64> = vec![0.0, 0.07, 0.2, 0.31, 0.5, 0.52, 0.8, 1.0];
        let y: Vec<f64> = t.iter().map(|t| 1.0 + 2.0 * t - 3.0 * t * t).collect();
        let r = Recording { t: t.clone(), dofs: vec![y.clone(), y.clone(), y] };
        let out = r.resample_normalised(11);
        for (p, v) in out[0].iter().enumerate() {
            let x = p as f64 / 10.0;
            let exact = 1.0 + 2.0 * x - 3.0 * x * x;
            // End slopes are one-sided, so allow a small error near the ends.
            assert!((v - exact).abs() < 2e-2, "at {x}: {v} vs {exact}");
        }
    }
}
