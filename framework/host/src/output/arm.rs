//! The simulation's `arm.csv` (one row per control step) and `summary.toml`.

use std::io::{self, Write};

use humotion_sim::{ArmRow, SimSummary};

use super::Numbers;

/// Writer of `arm.csv`: `t`, then `q_J`, `qd_J`, `tau_J` per joint J, the hand and reference
/// pose (`hand_x … hand_yaw`, `ref_x … ref_yaw`), and `d_CAPSULE_O`, the distance of each link
/// capsule from each obstacle O (m).
#[derive(Debug)]
pub struct ArmCsv<W: Write> {
    csv: csv::Writer<W>,
    numbers: Numbers,
}

/// The column names of `arm.csv`.
pub fn arm_columns<'a>(
    joints: impl IntoIterator<Item = &'a str> + Clone,
    capsules: impl IntoIterator<Item = &'a str>,
    obstacles: usize,
) -> Vec<String> {
    let mut columns = vec!["t".to_owned()];
    for prefix in ["q", "qd", "tau"] {
        columns.extend(joints.clone().into_iter().map(|j| format!("{prefix}_{j}")));
    }
    let pose = ["x", "y", "z"].into_iter().chain(super::ORIENTATION_NAMES);
    for prefix in ["hand", "ref"] {
        columns.extend(pose.clone().map(|c| format!("{prefix}_{c}")));
    }
    for capsule in capsules {
        columns.extend((0..obstacles).map(|o| format!("d_{capsule}_{o}")));
    }
    columns
}

impl<W: Write> ArmCsv<W> {
    /// Starts the file with the header for these joints, capsules and obstacle count.
    pub fn new(out: W, columns: &[String]) -> io::Result<Self> {
        let mut csv = csv::Writer::from_writer(out);
        csv.write_record(columns)?;
        Ok(Self { csv, numbers: Numbers::default() })
    }

    /// Writes one control step.
    pub fn row(&mut self, row: &ArmRow<'_>) -> io::Result<()> {
        self.csv.write_field(self.numbers.format(row.t))?;
        for value in row
            .q
            .iter()
            .chain(row.qd)
            .chain(row.tau)
            .chain(&row.hand)
            .chain(&row.reference)
            .chain(row.distances)
        {
            self.csv.write_field(self.numbers.format(*value))?;
        }
        self.csv.write_record(None::<&[u8]>)?;
        Ok(())
    }

    /// Flushes and returns the writer.
    pub fn finish(self) -> io::Result<W> {
        self.csv.into_inner().map_err(|e| io::Error::other(e.to_string()))
    }
}

/// `summary.toml` of a simulation: `extra` key-value pairs (values already TOML) first, then
/// every field of `summary` with its unit in its name.
pub fn sim_summary_toml(summary: &SimSummary, extra: &[(&str, toml::Value)]) -> String {
    let mut table = toml::Table::new();
    for (key, value) in extra {
        table.insert((*key).to_owned(), value.clone());
    }
    let fields = [
        ("final_position_error_m", summary.final_position_error),
        ("final_orientation_error_rad", summary.final_orientation_error),
        ("settled_position_error_m", summary.settled_position_error),
        ("tracking_rms_position_m", summary.tracking_rms_position),
        ("tracking_rms_orientation_rad", summary.tracking_rms_orientation),
        ("max_position_error_m", summary.max_position_error),
        ("mean_jerk_translation_m_s3", summary.mean_jerk_translation),
        ("mean_jerk_orientation_rad_s3", summary.mean_jerk_orientation),
        ("mean_jerk_joints_rad_s3", summary.mean_jerk_joints),
        ("reference_jerk_translation_m_s3", summary.reference_jerk_translation),
        ("reference_jerk_orientation_rad_s3", summary.reference_jerk_orientation),
        ("min_clearance_m", summary.min_clearance),
        ("min_clearance_time_s", summary.min_clearance_time),
        ("max_limit_excursion_rad", summary.max_limit_excursion),
    ];
    for (key, value) in fields {
        table.insert(key.to_owned(), toml::Value::Float(value));
    }
    let count = |n: usize| toml::Value::Integer(i64::try_from(n).unwrap_or(i64::MAX));
    table.insert("steps".into(), count(summary.steps));
    table.insert("saturated_steps".into(), count(summary.saturated_steps));
    table.insert("collided".into(), toml::Value::Boolean(summary.first_collision.is_some()));
    if let Some((capsule, obstacle)) = &summary.closest {
        table.insert("closest_link".into(), toml::Value::String(capsule.clone()));
        table.insert("closest_obstacle".into(), count(*obstacle));
    }
    if let Some((t, capsule, obstacle)) = &summary.first_collision {
        let mut collision = toml::Table::new();
        collision.insert("t".into(), toml::Value::Float(*t));
        collision.insert("link".into(), toml::Value::String(capsule.clone()));
        collision.insert("obstacle".into(), count(*obstacle));
        table.insert("first_collision".into(), toml::Value::Table(collision));
    }
    toml::to_string(&table).unwrap_or_else(|e| format!("# summary could not be written: {e}\n"))
}
