//! A batch's `summary.csv` (one row per scenario) and `trajectories.csv` (every sample of every
//! plan that passed the host's check, with its scenario id).

use std::io::{self, Write};

use humotion_sdk::Sample;

use super::{Numbers, trajectory_columns, write_sample_fields};
use crate::PlanResult;
use crate::verify::Verdict;

/// The columns of `summary.csv`.
pub const SUMMARY_COLUMNS: [&str; 15] = [
    "id",
    "status",
    "plan_us",
    "final_error_m",
    "path_length_m",
    "min_clearance_m",
    "mean_jerk_m_s3",
    "peak_speed_time",
    "peak_to_mean_speed",
    "stage",
    "via_points",
    "candidates",
    "pieces",
    "sample_us",
    "message",
];

/// One scenario's row of `summary.csv`.
#[derive(Debug, Clone, Copy)]
pub enum SummaryRow<'a> {
    /// Planned: its measurements, with status `ok` or (the host's check found it entering an
    /// obstacle or its clearance) `unsafe` and the violation as the message.
    Planned(&'a PlanResult),
    /// Not planned: `failed` (no acceptable trajectory) or `error` (bad request, plugin
    /// error), the planning time when the planner ran, and why.
    NotPlanned {
        /// `failed` or `error`.
        status: &'static str,
        /// Microseconds spent in the planner, if it was called.
        plan_us: Option<f64>,
        /// The reason.
        message: &'a str,
    },
}

/// Writer of `summary.csv`.
#[derive(Debug)]
pub struct BatchSummaryCsv<W: Write> {
    csv: csv::Writer<W>,
    numbers: Numbers,
}

impl<W: Write> BatchSummaryCsv<W> {
    /// Starts the file with its header.
    pub fn new(out: W) -> io::Result<Self> {
        let mut csv = csv::Writer::from_writer(out);
        csv.write_record(SUMMARY_COLUMNS)?;
        Ok(Self { csv, numbers: Numbers::default() })
    }

    /// Writes scenario `id`'s row.
    pub fn row(&mut self, id: &str, row: SummaryRow<'_>) -> io::Result<()> {
        let csv = &mut self.csv;
        csv.write_field(id)?;
        match row {
            SummaryRow::Planned(outcome) => {
                let m = &outcome.metrics;
                csv.write_field(outcome.verdict.status())?;
                csv.write_field(format!("{:.3}", outcome.planning_time.as_secs_f64() * 1e6))?;
                csv.write_field(format!("{:e}", m.final_error_m))?;
                for value in [
                    m.path_length_m,
                    m.min_clearance_m,
                    m.mean_jerk_m_s3,
                    m.peak_speed_time_fraction,
                    m.peak_to_mean_speed_ratio,
                ] {
                    csv.write_field(self.numbers.format(value))?;
                }
                csv.write_field(outcome.report.stage.name())?;
                csv.write_field(outcome.report.via_points.len().to_string())?;
                csv.write_field(outcome.report.candidates_evaluated.to_string())?;
                // The pieces the planner returned and the host's time to write the samples
                // from them; empty when the planner wrote samples itself.
                if outcome.pieces > 0 {
                    csv.write_field(outcome.pieces.to_string())?;
                    csv.write_field(format!("{:.3}", outcome.sampling_time.as_secs_f64() * 1e6))?;
                } else {
                    csv.write_field("")?;
                    csv.write_field("")?;
                }
                match outcome.verdict {
                    Verdict::Ok => csv.write_field("")?,
                    Verdict::Unsafe(violation) => csv.write_field(violation.to_string())?,
                }
            }
            SummaryRow::NotPlanned { status, plan_us, message } => {
                csv.write_field(status)?;
                csv.write_field(plan_us.map_or(String::new(), |t| format!("{t:.3}")))?;
                for _ in 0..11 {
                    csv.write_field("")?;
                }
                csv.write_field(message)?;
            }
        }
        csv.write_record(None::<&[u8]>)?;
        Ok(())
    }

    /// Flushes the file and returns the writer.
    pub fn finish(self) -> io::Result<W> {
        self.csv.into_inner().map_err(|e| io::Error::other(e.to_string()))
    }
}

/// Writer of `trajectories.csv`: `id` then the 6-DoF trajectory columns; position-only
/// scenarios leave the orientation columns empty.
#[derive(Debug)]
pub struct BatchTrajectoriesCsv<W: Write> {
    csv: csv::Writer<W>,
    numbers: Numbers,
}

impl<W: Write> BatchTrajectoriesCsv<W> {
    /// Starts the file with its header.
    pub fn new(out: W) -> io::Result<Self> {
        let mut csv = csv::Writer::from_writer(out);
        csv.write_field("id")?;
        csv.write_record(trajectory_columns(6))?;
        Ok(Self { csv, numbers: Numbers::default() })
    }

    /// Writes every sample of scenario `id`.
    pub fn trajectory(&mut self, id: &str, samples: &[Sample], dof_count: usize) -> io::Result<()> {
        for sample in samples {
            self.csv.write_field(id)?;
            write_sample_fields(&mut self.csv, &mut self.numbers, sample, dof_count)?;
            if dof_count == 3 {
                for _ in 0..9 {
                    self.csv.write_field("")?;
                }
            }
            self.csv.write_record(None::<&[u8]>)?;
        }
        Ok(())
    }

    /// Flushes the file and returns the writer.
    pub fn finish(self) -> io::Result<W> {
        self.csv.into_inner().map_err(|e| io::Error::other(e.to_string()))
    }
}
