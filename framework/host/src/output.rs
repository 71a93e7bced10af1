//! CSV output of trajectories and batch summaries.
//!
//! Trajectory columns: `t,x,y,z,vx,vy,vz,ax,ay,az`, then for 6-DoF trajectories
//! `rx,ry,rz,vrx,vry,vrz,arx,ary,arz` (orientation angles and their rates). SI units.
//! Numbers are written in Rust's shortest round-trip form, so a file read back gives the
//! exact same `f64`s and two writers of one trajectory produce identical bytes.

use std::io::{self, Write};

use humotion_sdk::Sample;

/// The header line (without newline) for a trajectory of `dof_count` DoFs.
pub fn trajectory_header(dof_count: usize) -> String {
    let mut columns = vec!["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"];
    if dof_count == 6 {
        columns.extend(["rx", "ry", "rz", "vrx", "vry", "vrz", "arx", "ary", "arz"]);
    }
    columns.join(",")
}

/// Writes one sample's fields (without newline).
pub fn write_sample(out: &mut impl Write, sample: &Sample, dof_count: usize) -> io::Result<()> {
    write!(out, "{}", sample.t)?;
    // Position group (x y z, their rates), then the orientation group when planned.
    for group in 0..dof_count / 3 {
        for values in [&sample.position, &sample.velocity, &sample.acceleration] {
            for v in &values[3 * group..3 * group + 3] {
                write!(out, ",{v}")?;
            }
        }
    }
    Ok(())
}

/// Writes a whole trajectory as CSV with its header.
pub fn write_trajectory(out: &mut impl Write, samples: &[Sample], dof_count: usize) -> io::Result<()> {
    writeln!(out, "{}", trajectory_header(dof_count))?;
    for s in samples {
        write_sample(out, s, dof_count)?;
        writeln!(out)?;
    }
    Ok(())
}

/// Quotes a CSV field when it needs it.
pub fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}
