//! `humotion fpca` and `humotion synth-reaches`: making a basis offline.

use std::path::{Path, PathBuf};

use humotion_basis::{DOF_NAMES, Recording};
use humotion_fpca::fpca;
use humotion_fpca::synthetic::{DEFAULT_COUNT, DEFAULT_SEED, ReachModel};

use super::{Failure, say};

/// Extract a functional basis (S0 and k components per DoF) from recorded trajectories.
///
/// Recordings are CSV files with t,x,y,z and optionally roll,pitch,yaw (all recordings must
/// have the same columns); a directory stands for all *.csv files in it. Each is
/// time-normalised onto a common grid, offset by its mean pose; S0 is the mean of the
/// centred curves, S1..Sk the leading eigenfunctions of their covariance.
#[derive(Debug, clap::Args)]
pub struct FpcaArgs {
    /// Recording files or directories.
    #[arg(required = true)]
    recordings: Vec<PathBuf>,
    /// Output basis file (humotion text format).
    #[arg(long)]
    out: PathBuf,
    /// Number of components per DoF.
    #[arg(long, default_value_t = 5)]
    components: usize,
    /// Grid points over normalised time.
    #[arg(long, default_value_t = 256)]
    samples: usize,
    /// Roughness penalty μ of smoothed fPCA (0 = plain fPCA).
    #[arg(long, default_value_t = 0.0)]
    smoothing: f64,
}

/// Generate the seeded synthetic human-reach recordings behind the embedded default basis.
///
/// Rebuild the default with:
///   humotion synth-reaches --out /tmp/reaches &&
///   humotion fpca /tmp/reaches --out framework/basis/data/default_basis.txt
#[derive(Debug, clap::Args)]
pub struct SynthReachesArgs {
    /// Output directory (created if missing); files reach_0000.csv, reach_0001.csv, ...
    #[arg(long)]
    out: PathBuf,
    /// Number of reaches.
    #[arg(long, default_value_t = DEFAULT_COUNT)]
    count: usize,
    /// Random seed.
    #[arg(long, default_value_t = DEFAULT_SEED)]
    seed: u64,
}

fn collect_recordings(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, Failure> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(input)
                .map_err(|e| Failure::io(input, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "csv"))
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(Failure::input(format!(
                    "{}: no .csv recordings in this directory",
                    input.display()
                )));
            }
            files.extend(found);
        } else {
            files.push(input.clone());
        }
    }
    Ok(files)
}

/// Runs `humotion fpca`.
pub fn fpca(args: &FpcaArgs) -> Result<(), Failure> {
    // The smoothed fPCA works on dense grid × grid matrices (penalty, covariance, its
    // eigenvectors and their products): about eight of them.
    let grid = args.samples as f64;
    super::budget()
        .check(format_args!("an fPCA grid of {} points", args.samples), 8.0 * grid * grid * 8.0)?;
    let files = collect_recordings(&args.recordings)?;
    let recordings = files
        .iter()
        .map(|f| {
            humotion_host::output::protect(f);
            Recording::read_csv(f)
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(Failure::input)?;
    let (components, samples, smoothing) = (args.components, args.samples, args.smoothing);
    let extraction = fpca::extract(&recordings, components, samples, smoothing).map_err(Failure::input)?;
    let comment = format!(
        "fPCA of {} recordings: {components} components on {samples} points, smoothing {smoothing}\nproduced by: humotion fpca (humotion {})",
        recordings.len(),
        env!("CARGO_PKG_VERSION")
    );
    super::write_file(&args.out, extraction.basis.to_text(&comment).as_bytes())?;
    say!(
        "extracted {components} components per DoF from {} recordings into {}",
        recordings.len(),
        args.out.display()
    )?;
    say!("explained variance per component (fraction of each DoF's total):")?;
    for (d, fractions) in extraction.explained.iter().enumerate() {
        let listed: Vec<String> = fractions.iter().map(|f| format!("{f:.4}")).collect();
        let total: f64 = fractions.iter().sum();
        say!("  {:>5}: {}  (total {total:.4})", DOF_NAMES[d], listed.join(" "))?;
    }
    Ok(())
}

/// Runs `humotion synth-reaches`.
pub fn synth_reaches(args: &SynthReachesArgs) -> Result<(), Failure> {
    let out: &Path = &args.out;
    // One synthetic reach and its CSV text take well under 64 KiB.
    super::budget().check(format_args!("{} synthetic reaches", args.count), args.count as f64 * 65536.0)?;
    std::fs::create_dir_all(out).map_err(|e| Failure::io(out, e))?;
    let reaches = ReachModel::default().generate(args.count, args.seed);
    for (i, reach) in reaches.iter().enumerate() {
        let path = out.join(format!("reach_{i:04}.csv"));
        super::write_file(&path, reach.to_csv().as_bytes())?;
    }
    say!("wrote {} synthetic reaches (seed {}) to {}", args.count, args.seed, out.display())
}
