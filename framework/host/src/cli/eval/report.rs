//! Gathering the units' outputs into the raw CSVs, the statistics, the figures and
//! `report.md`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use humotion_host::eval::stats::{self, KruskalWallis, SignedRank};
use humotion_scenes::SceneClass;
use humotion_sdk::PlanRequest;

mod figures;

use super::{CLEARANCE, Design, Done, Unit};
use crate::cli::Failure;

/// `seconds` as "1 h 2 min", "3 min 4 s" or "5.6 s".
pub(super) fn duration(seconds: f64) -> String {
    let s = seconds.max(0.0);
    if s >= 3600.0 {
        format!("{} h {} min", (s / 3600.0).floor(), ((s % 3600.0) / 60.0).round())
    } else if s >= 60.0 {
        format!("{} min {} s", (s / 60.0).floor(), (s % 60.0).round())
    } else {
        format!("{s:.1} s")
    }
}

/// One planned scene.
#[derive(Debug, Clone)]
struct PlanRow {
    class: SceneClass,
    planner: &'static str,
    samples: usize,
    id: String,
    ok: bool,
    status: String,
    plan_us: f64,
    final_error: f64,
    path_length: f64,
    clearance: f64,
    jerk: f64,
    peak_time: f64,
    peak_ratio: f64,
}

/// One arm run.
#[derive(Debug, Clone)]
struct ArmRow {
    task: String,
    planner: &'static str,
    values: toml::Table,
}

impl ArmRow {
    fn number(&self, key: &str) -> f64 {
        self.values.get(key).and_then(toml::Value::as_float).unwrap_or(f64::NAN)
    }
    fn text(&self, key: &str) -> String {
        match self.values.get(key) {
            Some(toml::Value::String(s)) => s.clone(),
            Some(other) => other.to_string(),
            None => String::new(),
        }
    }
}

fn read_csv(path: &Path) -> Result<Vec<BTreeMap<String, String>>, Failure> {
    let mut reader =
        csv::Reader::from_path(path).map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
    let headers = reader.headers().map_err(|e| Failure::input(format!("{}: {e}", path.display())))?.clone();
    reader
        .records()
        .map(|r| {
            r.map(|record| {
                headers.iter().zip(record.iter()).map(|(h, v)| (h.to_owned(), v.to_owned())).collect()
            })
            .map_err(|e| Failure::input(format!("{}: {e}", path.display())))
        })
        .collect()
}

fn float(row: &BTreeMap<String, String>, key: &str) -> f64 {
    row.get(key).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)
}

fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    humotion_plot::eval::quantile(&v, 0.5)
}

fn quartiles(values: &[f64]) -> (f64, f64) {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    (humotion_plot::eval::quantile(&v, 0.25), humotion_plot::eval::quantile(&v, 0.75))
}

/// A trajectory's speed over its peak at 101 points of normalised time, from its times and
/// speeds.
fn speed_profile(t: &[f64], speed: &[f64]) -> Option<Vec<f64>> {
    let peak = speed.iter().copied().fold(0.0, f64::max);
    let (t0, t1) = (*t.first()?, *t.last()?);
    if !(peak > 0.0 && t1 > t0 && t.len() >= 2) {
        return None;
    }
    let mut k = 0;
    Some(
        (0..=100)
            .map(|i| {
                let at = t0 + (t1 - t0) * i as f64 / 100.0;
                while k + 2 < t.len() && t[k + 1] < at {
                    k += 1;
                }
                let w = ((at - t[k]) / (t[k + 1] - t[k]).max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
                (speed[k] + w * (speed[k + 1] - speed[k])) / peak
            })
            .collect(),
    )
}

/// One trajectory of a batch's trajectories.csv: times, speeds and the x–y path.
#[derive(Debug, Default)]
struct Track {
    t: Vec<f64>,
    speed: Vec<f64>,
    path: Vec<(f64, f64)>,
}

/// The trajectories of a batch's trajectories.csv by id, read by column position (a
/// million rows in the full evaluation).
fn read_tracks(path: &Path) -> Result<Vec<(String, Track)>, Failure> {
    let failed = |e: csv::Error| Failure::input(format!("{}: {e}", path.display()));
    let mut reader = csv::Reader::from_path(path).map_err(failed)?;
    let headers = reader.headers().map_err(failed)?.clone();
    let column = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| Failure::input(format!("{}: no column `{name}`", path.display())))
    };
    let [id, t, x, y, vx, vy, vz] = [
        column("id")?,
        column("t")?,
        column("x")?,
        column("y")?,
        column("vx")?,
        column("vy")?,
        column("vz")?,
    ];
    let mut tracks: Vec<(String, Track)> = Vec::new();
    let mut record = csv::StringRecord::new();
    while reader.read_record(&mut record).map_err(failed)? {
        let value = |c: usize| record.get(c).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
        let name = record.get(id).unwrap_or("");
        if tracks.last().is_none_or(|(last, _)| last != name) {
            tracks.push((name.to_owned(), Track::default()));
        }
        if let Some((_, track)) = tracks.last_mut() {
            track.t.push(value(t));
            track.speed.push((value(vx).powi(2) + value(vy).powi(2) + value(vz).powi(2)).sqrt());
            track.path.push((value(x), value(y)));
        }
    }
    Ok(tracks)
}

/// `f` of the successful plans of `planner` on `class` (the fPC planner's at the compared
/// number of samples).
fn successful(
    plans: &[PlanRow],
    design: &Design,
    class: SceneClass,
    planner: &str,
    f: &dyn Fn(&PlanRow) -> f64,
) -> Vec<f64> {
    plans
        .iter()
        .filter(|p| {
            p.class == class
                && p.planner == planner
                && p.ok
                && (planner == "dmp" || p.samples == design.compare_samples)
        })
        .map(f)
        .collect()
}

fn kw_text(test: Option<KruskalWallis>) -> String {
    match test {
        Some(t) => format!(
            "H = {:.2}, df = {}, p = {}, ε² = {:.3} (n = {})",
            t.h,
            t.df,
            p_text(t.p),
            t.epsilon_squared,
            t.n
        ),
        None => "not computable (too few values or all equal)".into(),
    }
}

fn p_text(p: f64) -> String {
    if p == 0.0 {
        "< 1e-300".into()
    } else if p < 1e-4 {
        format!("{p:.1e}")
    } else {
        format!("{p:.4}")
    }
}

fn signed_rank_cells(test: Option<SignedRank>) -> String {
    match test {
        Some(t) => format!(
            "{} | {} | {}{} | {:+.3}",
            t.n,
            t.w_plus,
            p_text(t.p),
            if t.exact { " (exact)" } else { "" },
            t.rank_biserial
        ),
        None => "0 | – | – | –".into(),
    }
}

/// Writes everything; returns what was written, for the closing line.
pub(super) fn write(
    out: &Path,
    design: &Design,
    scenes: &[Vec<PlanRequest>],
    done: &[Done],
    basis: Option<&Path>,
    jobs: usize,
    elapsed: f64,
) -> Result<String, Failure> {
    let mut plans: Vec<PlanRow> = Vec::new();
    let mut profiles: BTreeMap<&'static str, Vec<Vec<f64>>> = BTreeMap::new();
    // (class, planner) → the path of the class's first scene.
    let mut example_paths: BTreeMap<(u32, &'static str), Vec<(f64, f64)>> = BTreeMap::new();
    let mut arm: Vec<ArmRow> = Vec::new();
    let mut arm_joints: BTreeMap<&'static str, Vec<BTreeMap<String, String>>> = BTreeMap::new();
    for d in done {
        match &d.unit {
            Unit::Batch { class, planner, samples, first, .. } => {
                for row in read_csv(&d.dir.join("summary.csv"))? {
                    let status = row.get("status").cloned().unwrap_or_default();
                    plans.push(PlanRow {
                        class: *class,
                        planner,
                        samples: *samples,
                        id: row.get("id").cloned().unwrap_or_default(),
                        ok: status == "ok",
                        status,
                        plan_us: float(&row, "plan_us"),
                        final_error: float(&row, "final_error_m"),
                        path_length: float(&row, "path_length_m"),
                        clearance: float(&row, "min_clearance_m"),
                        jerk: float(&row, "mean_jerk_m_s3"),
                        peak_time: float(&row, "peak_speed_time"),
                        peak_ratio: float(&row, "peak_to_mean_speed"),
                    });
                }
                if *samples == design.compare_samples {
                    for (id, track) in read_tracks(&d.dir.join("trajectories.csv"))? {
                        if let Some(p) = speed_profile(&track.t, &track.speed) {
                            profiles.entry(planner).or_default().push(p);
                        }
                        if *first == 0 && id == format!("c{}-0000", *class as u32) {
                            example_paths.insert((*class as u32, planner), track.path);
                        }
                    }
                }
            }
            Unit::Sim { task, planner } => {
                let path = d.dir.join("summary.toml");
                let text = std::fs::read_to_string(&path).map_err(|e| Failure::io(&path, e))?;
                let values: toml::Table =
                    text.parse().map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
                let name = task.file_stem().map_or(String::new(), |s| s.to_string_lossy().into());
                if *task == design.tasks[0] {
                    arm_joints.insert(planner, read_csv(&d.dir.join("arm.csv"))?);
                }
                arm.push(ArmRow { task: name, planner, values });
            }
        }
    }
    plans.sort_by(|a, b| {
        (a.class as u32, a.planner, a.samples, &a.id).cmp(&(b.class as u32, b.planner, b.samples, &b.id))
    });
    arm.sort_by(|a, b| (&a.task, a.planner).cmp(&(&b.task, b.planner)));

    // The raw results.
    let mut density =
        String::from("class,samples,id,status,plan_us,final_error_m,min_clearance_m,mean_jerk_m_s3\n");
    let mut comparison = String::from(
        "class,planner,id,status,plan_us,final_error_m,path_length_m,min_clearance_m,mean_jerk_m_s3,peak_speed_time,peak_to_mean_speed\n",
    );
    for p in &plans {
        if p.planner == "fpc" {
            let _ = writeln!(
                density,
                "{},{},{},{},{},{},{},{}",
                p.class as u32, p.samples, p.id, p.status, p.plan_us, p.final_error, p.clearance, p.jerk
            );
        }
        if p.planner == "dmp" || p.samples == design.compare_samples {
            let _ = writeln!(
                comparison,
                "{},{},{},{},{},{},{},{},{},{},{}",
                p.class as u32,
                p.planner,
                p.id,
                p.status,
                p.plan_us,
                p.final_error,
                p.path_length,
                p.clearance,
                p.jerk,
                p.peak_time,
                p.peak_ratio
            );
        }
    }
    let arm_keys = [
        "status",
        "plan_final_error_m",
        "final_position_error_m",
        "reference_jerk_translation_m_s3",
        "reference_jerk_orientation_rad_s3",
        "mean_jerk_translation_m_s3",
        "mean_jerk_orientation_rad_s3",
        "mean_jerk_joints_rad_s3",
        "min_clearance_m",
        "collided",
        "max_limit_excursion_rad",
    ];
    let mut arm_csv = format!("task,planner,{}\n", arm_keys.join(","));
    for a in &arm {
        let cells: Vec<String> = arm_keys.iter().map(|k| a.text(k).trim_matches('"').to_owned()).collect();
        let _ = writeln!(arm_csv, "{},{},{}", a.task, a.planner, cells.join(","));
    }
    for (name, text) in [("density.csv", &density), ("comparison.csv", &comparison), ("arm.csv", &arm_csv)] {
        super::super::write_file(&out.join(name), text.as_bytes())?;
    }

    let figures = out.join("figures");
    let figure_files =
        figures::write(&figures, design, scenes, &plans, &profiles, &example_paths, &arm_joints, basis)?;
    let ok_values = |class: SceneClass, planner: &str, f: &dyn Fn(&PlanRow) -> f64| {
        successful(&plans, design, class, planner, f)
    };

    // The report.
    let mut md = String::new();
    let setting = if design.scenes < 1000 { "the quick set (`--quick`)" } else { "the full set" };
    let _ = writeln!(md, "# humotion evaluation\n");
    let _ = writeln!(
        md,
        "Run of {setting}: {} scenes per obstacle class (seed 1, clearance {CLEARANCE} m, 5 s reaches at 100 Hz), fPC basis: {}; {} arm tasks. {jobs} job{} side by side on a machine with {} logical CPUs; {} in all. Planning times are the host's measurement of each plugin call.\n",
        design.scenes,
        basis.map_or("the embedded default (synthetic)".into(), |b| format!("`{}`", b.display())),
        design.tasks.len(),
        if jobs == 1 { "" } else { "s" },
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        duration(elapsed)
    );
    let _ = writeln!(
        md,
        "Raw results: [density.csv](density.csv), [comparison.csv](comparison.csv), [arm.csv](arm.csv).\n"
    );
    let _ = writeln!(md, "## (a) Sampling density\n");
    let _ = writeln!(md, "The fPC planner with N via-point samples on each class (paper Fig. 1).\n");
    let _ = writeln!(
        md,
        "| class | samples | plans | failed | failure rate | median planning time (µs) | IQR (µs) |\n|---|---|---|---|---|---|---|"
    );
    for class in SceneClass::ALL {
        for n in &design.samples {
            let rows: Vec<&PlanRow> =
                plans.iter().filter(|p| p.planner == "fpc" && p.class == class && p.samples == *n).collect();
            let failed = rows.iter().filter(|p| !p.ok).count();
            let times: Vec<f64> = rows.iter().filter(|p| p.ok).map(|p| p.plan_us).collect();
            let (q1, q3) = quartiles(&times);
            let _ = writeln!(
                md,
                "| {} | {n} | {} | {failed} | {:.1} % | {:.1} | {q1:.1}–{q3:.1} |",
                class as u32,
                rows.len(),
                100.0 * failed as f64 / rows.len().max(1) as f64,
                median(&times)
            );
        }
    }
    let _ = writeln!(
        md,
        "\nKruskal–Wallis tests of the planning time (successful plans) across the sampling densities, per class:\n"
    );
    for class in SceneClass::ALL {
        let groups: Vec<Vec<f64>> = design
            .samples
            .iter()
            .map(|n| {
                plans
                    .iter()
                    .filter(|p| p.planner == "fpc" && p.class == class && p.samples == *n && p.ok)
                    .map(|p| p.plan_us)
                    .collect()
            })
            .collect();
        let _ = writeln!(md, "- {}: {}", class.label(), kw_text(stats::kruskal_wallis(&groups)));
    }
    let _ = writeln!(
        md,
        "\nAcross the four classes at {} samples (fPC, successful plans):\n",
        design.compare_samples
    );
    for (name, f) in [
        ("planning time", &(|p: &PlanRow| p.plan_us) as &dyn Fn(&PlanRow) -> f64),
        ("mean jerk", &|p: &PlanRow| p.jerk),
    ] {
        let groups: Vec<Vec<f64>> = SceneClass::ALL.iter().map(|c| ok_values(*c, "fpc", f)).collect();
        let _ = writeln!(md, "- {name}: {}", kw_text(stats::kruskal_wallis(&groups)));
    }
    let _ = writeln!(md, "\n![sampling density](figures/density.svg) ([PNG](figures/density.png))\n");
    let _ = writeln!(md, "## (b) fPC ({} samples) against the DMP\n", design.compare_samples);
    let _ = writeln!(
        md,
        "The same scenes planned by both. Medians over each planner's successful plans; Wilcoxon signed-rank tests over the scenes both planned (fPC − DMP; r is the matched-pairs rank-biserial correlation, positive when fPC's value is larger).\n"
    );
    let _ = writeln!(
        md,
        "| class | metric | fPC median | DMP median | pairs | W+ | p | r |\n|---|---|---|---|---|---|---|---|"
    );
    type Metric = (&'static str, fn(&PlanRow) -> f64, fn(f64) -> String);
    let metrics: [Metric; 4] = [
        ("final error (m)", |p| p.final_error, |v| format!("{v:.2e}")),
        ("mean jerk (m/s³)", |p| p.jerk, |v| format!("{v:.3}")),
        ("min clearance (m)", |p| p.clearance, |v| format!("{v:.4}")),
        ("planning time (µs)", |p| p.plan_us, |v| format!("{v:.1}")),
    ];
    let mut failures = String::new();
    for class in SceneClass::ALL {
        let fpc: BTreeMap<&str, &PlanRow> = plans
            .iter()
            .filter(|p| p.class == class && p.planner == "fpc" && p.samples == design.compare_samples)
            .map(|p| (p.id.as_str(), p))
            .collect();
        let dmp: BTreeMap<&str, &PlanRow> = plans
            .iter()
            .filter(|p| p.class == class && p.planner == "dmp")
            .map(|p| (p.id.as_str(), p))
            .collect();
        let _ = writeln!(
            failures,
            "| {} | {} of {} | {} of {} |",
            class as u32,
            fpc.values().filter(|p| !p.ok).count(),
            fpc.len(),
            dmp.values().filter(|p| !p.ok).count(),
            dmp.len()
        );
        let both: Vec<(&PlanRow, &PlanRow)> =
            fpc.iter().filter_map(|(id, f)| dmp.get(id).filter(|d| f.ok && d.ok).map(|d| (*f, *d))).collect();
        for (name, f, show) in &metrics {
            let x: Vec<f64> = both.iter().map(|(a, _)| f(a)).collect();
            let y: Vec<f64> = both.iter().map(|(_, b)| f(b)).collect();
            let _ = writeln!(
                md,
                "| {} | {name} | {} | {} | {} |",
                class as u32,
                show(median(&ok_values(class, "fpc", f))),
                show(median(&ok_values(class, "dmp", f))),
                signed_rank_cells(stats::signed_rank(&x, &y))
            );
        }
    }
    let _ = writeln!(
        md,
        "\nPlans that failed or were unsafe:\n\n| class | fPC | DMP |\n|---|---|---|\n{failures}"
    );
    let _ =
        writeln!(md, "![speed profiles](figures/speed_profiles.svg) ([PNG](figures/speed_profiles.png))\n");
    let _ = writeln!(md, "![example paths](figures/paths.svg) ([PNG](figures/paths.png))\n");
    let _ = writeln!(md, "![jerk](figures/jerk.svg) ([PNG](figures/jerk.png))\n");
    let _ = writeln!(md, "## (c) The arm on the daily-living tasks (paper Tables 5 and 6)\n");
    let _ = writeln!(
        md,
        "Each task planned by each planner and executed by the simulated human arm (computed torque, 1 kHz). \"Reference\" jerk is the planned hand trajectory's, \"arm\" the simulated hand's.\n"
    );
    let _ = writeln!(
        md,
        "| task | planner | status | reference jerk (m/s³, rad/s³) | arm jerk (m/s³, rad/s³) | joint jerk (rad/s³) | min link clearance (m) | largest limit excursion (rad) |\n|---|---|---|---|---|---|---|---|"
    );
    for a in &arm {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.3}, {:.3} | {:.3}, {:.3} | {:.2} | {:.4} | {:.4} |",
            a.task,
            a.planner,
            a.text("status").trim_matches('"'),
            a.number("reference_jerk_translation_m_s3"),
            a.number("reference_jerk_orientation_rad_s3"),
            a.number("mean_jerk_translation_m_s3"),
            a.number("mean_jerk_orientation_rad_s3"),
            a.number("mean_jerk_joints_rad_s3"),
            a.number("min_clearance_m"),
            a.number("max_limit_excursion_rad")
        );
    }
    let _ = writeln!(
        md,
        "\n| quantity | fPC median | DMP median | pairs | W+ | p | r |\n|---|---|---|---|---|---|---|"
    );
    for (key, name) in [
        ("reference_jerk_translation_m_s3", "reference jerk, translation (m/s³)"),
        ("reference_jerk_orientation_rad_s3", "reference jerk, orientation (rad/s³)"),
        ("mean_jerk_translation_m_s3", "arm jerk, translation (m/s³)"),
        ("mean_jerk_orientation_rad_s3", "arm jerk, orientation (rad/s³)"),
        ("mean_jerk_joints_rad_s3", "joint jerk (rad/s³)"),
    ] {
        let of = |planner: &str| -> BTreeMap<&str, f64> {
            arm.iter().filter(|a| a.planner == planner).map(|a| (a.task.as_str(), a.number(key))).collect()
        };
        let (fpc, dmp) = (of("fpc"), of("dmp"));
        let x: Vec<f64> = fpc.iter().filter(|(t, _)| dmp.contains_key(*t)).map(|(_, v)| *v).collect();
        let y: Vec<f64> = fpc.keys().filter_map(|t| dmp.get(t).copied()).collect();
        let _ = writeln!(
            md,
            "| {name} | {:.3} | {:.3} | {} |",
            median(&fpc.values().copied().collect::<Vec<_>>()),
            median(&dmp.values().copied().collect::<Vec<_>>()),
            signed_rank_cells(stats::signed_rank(&x, &y))
        );
    }
    let ok_runs = |planner: &str| {
        arm.iter().filter(|a| a.planner == planner && a.text("status").contains("ok")).count()
    };
    let collided = |planner: &str| {
        arm.iter()
            .filter(|a| {
                a.planner == planner && a.values.get("collided").and_then(toml::Value::as_bool) == Some(true)
            })
            .count()
    };
    let _ = writeln!(
        md,
        "\nRuns ok: fPC {} of {}, DMP {} of {}; runs with a link collision: fPC {}, DMP {}.\n",
        ok_runs("fpc"),
        design.tasks.len(),
        ok_runs("dmp"),
        design.tasks.len(),
        collided("fpc"),
        collided("dmp")
    );
    let _ = writeln!(md, "![arm joints](figures/arm_joints.svg) ([PNG](figures/arm_joints.png))");
    super::super::write_file(&out.join("report.md"), md.as_bytes())?;
    Ok(format!(
        "{} with {} figures (SVG and PNG) in {} and density.csv, comparison.csv, arm.csv",
        out.join("report.md").display(),
        figure_files.len(),
        figures.display()
    ))
}
