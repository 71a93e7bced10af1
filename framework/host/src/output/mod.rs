//! Every file the host writes: trajectory CSV (`plan --out`, `listen --out`), the batch's
//! `summary.csv` and `trajectories.csv`, the simulation's `arm.csv` and `summary.toml`. Each
//! is written through [`OutputFile`]: complete or not at all, never over an input, a loaded
//! library or through a symbolic link.
//!
//! CSV goes through the `csv` crate, so text fields (scenario ids, messages) are quoted per
//! RFC 4180. Numbers are written in Rust's shortest round-trip form, so a file read back gives
//! the exact same `f64`s and two writers of one trajectory produce identical bytes. SI units.
//!
//! Trajectory columns: `t,x,y,z,vx,vy,vz,ax,ay,az`, then for 6-DoF trajectories
//! `roll,pitch,yaw,vroll,vpitch,vyaw,aroll,apitch,ayaw` (the orientation angles, in the
//! basis's roll-pitch-yaw convention, and their rates).

mod arm;
mod batch;
mod file;
pub mod mcap;

use std::fmt::Write as _;
use std::io::{self, Write};

use humotion_sdk::Sample;

pub use arm::{ArmCsv, arm_columns, sim_summary_toml};
pub use batch::{BatchSummaryCsv, BatchTrajectoriesCsv, SummaryRow};
pub use file::{OutputFile, protect};

/// The orientation coordinates, in DoF order (3, 4, 5), as in every file humotion writes.
pub const ORIENTATION_NAMES: [&str; 3] = ["roll", "pitch", "yaw"];

/// The column names of a trajectory of `dof_count` DoFs.
pub fn trajectory_columns(dof_count: usize) -> Vec<String> {
    let mut columns = vec!["t".to_owned()];
    let groups: [[&str; 3]; 2] = [["x", "y", "z"], ORIENTATION_NAMES];
    for names in &groups[..dof_count / 3] {
        for prefix in ["", "v", "a"] {
            columns.extend(names.iter().map(|n| format!("{prefix}{n}")));
        }
    }
    columns
}

/// Formats numbers into one reused buffer (shortest round-trip form, no allocation per value).
#[derive(Debug, Default)]
pub(crate) struct Numbers {
    text: String,
}

impl Numbers {
    /// The text of `x`, valid until the next call.
    pub(crate) fn format(&mut self, x: f64) -> &str {
        self.text.clear();
        let _ = write!(self.text, "{x}");
        &self.text
    }
}

/// Writes the fields of one sample (time, then position, velocity, acceleration per group).
pub(crate) fn write_sample_fields<W: Write>(
    csv: &mut csv::Writer<W>,
    numbers: &mut Numbers,
    sample: &Sample,
    dof_count: usize,
) -> csv::Result<()> {
    csv.write_field(numbers.format(sample.t))?;
    for group in 0..dof_count / 3 {
        for values in [&sample.position, &sample.velocity, &sample.acceleration] {
            for v in &values[3 * group..3 * group + 3] {
                csv.write_field(numbers.format(*v))?;
            }
        }
    }
    Ok(())
}

/// Writes a whole trajectory as CSV with its header.
pub fn write_trajectory(out: impl Write, samples: &[Sample], dof_count: usize) -> io::Result<()> {
    let mut csv = csv::Writer::from_writer(out);
    let mut numbers = Numbers::default();
    csv.write_record(trajectory_columns(dof_count))?;
    for sample in samples {
        write_sample_fields(&mut csv, &mut numbers, sample, dof_count)?;
        csv.write_record(None::<&[u8]>)?;
    }
    csv.flush()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn trajectory_columns_name_every_dof_once() {
        assert_eq!(trajectory_columns(3).join(","), "t,x,y,z,vx,vy,vz,ax,ay,az");
        assert_eq!(
            trajectory_columns(6).join(","),
            "t,x,y,z,vx,vy,vz,ax,ay,az,roll,pitch,yaw,vroll,vpitch,vyaw,aroll,apitch,ayaw"
        );
    }

    #[test]
    fn numbers_round_trip() {
        let mut out = Vec::new();
        let mut sample = Sample { t: 0.1, ..Sample::default() };
        sample.position[0] = 1.0 / 3.0;
        sample.acceleration[2] = -2.5e-17;
        write_trajectory(&mut out, &[sample], 3).unwrap();
        let text = String::from_utf8(out).unwrap();
        let row: Vec<f64> = text.lines().nth(1).unwrap().split(',').map(|f| f.parse().unwrap()).collect();
        assert_eq!(row[0], 0.1);
        assert_eq!(row[1], 1.0 / 3.0);
        assert_eq!(row[9], -2.5e-17);
    }
}
