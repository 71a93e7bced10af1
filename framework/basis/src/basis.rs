//! The [`Basis`] type and its two file formats: the published MAT-file and humotion's text format.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::spline::CubicSpline;

/// Names of the six hand DoFs in basis order.
pub const DOF_NAMES: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];

/// The orientation DoFs' names in text bases written before the rename (`dof a`), still read.
const LEGACY_DOF_NAMES: [&str; 6] = ["x", "y", "z", "a", "b", "c"];

/// The gist of a parser's multi-line, colour-coded report on one line: escape codes,
/// decoration and source locations dropped (`failed to fill whole buffer; While parsing
/// field 'x' in MatFileHeader`).
fn one_line(report: &str) -> String {
    let mut plain = String::with_capacity(report.len());
    let mut chars = report.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            // CSI sequence: ESC [ parameters final-byte
            for c in chars.by_ref() {
                if c.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            plain.push(c);
        }
    }
    let parts: Vec<&str> = plain
        .lines()
        .map(|l| l.trim().trim_start_matches(|c: char| c.is_ascii_digit()).trim_start_matches(':').trim())
        .map(|l| l.strip_prefix("Error:").map_or(l, str::trim))
        .filter(|l| !l.is_empty() && !l.starts_with("at ") && l.chars().any(char::is_alphanumeric))
        .filter(|l| !l.contains("Backtrace") && !l.ends_with('(') && *l != ")")
        .collect();
    if parts.is_empty() { plain.trim().to_owned() } else { parts.join("; ") }
}

/// Why a basis could not be read or built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BasisError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A MAT-file that is not the published basis layout.
    #[error("{path}: not a valid fPC basis MAT-file: {reason}")]
    MatFile {
        /// File.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A text basis file with a syntax or shape error.
    #[error("{path}:{line}: {reason}")]
    Text {
        /// File (or `<embedded>`).
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The numbers are unusable (NaN, too few samples, inconsistent sizes).
    #[error("invalid basis: {0}")]
    Invalid(String),
}

/// The basis of one DoF: the mean trajectory S0 and components S1..Sk on a uniform grid.
#[derive(Debug, Clone, PartialEq)]
pub struct DofBasis {
    /// `functions[0]` is S0 (the mean trajectory), `functions[i]` is Si. SI units.
    pub functions: Vec<Vec<f64>>,
    /// Fraction of variance each component explains, when known (from fPCA).
    pub explained_variance: Option<Vec<f64>>,
}

/// Per-DoF functional bases on a common normalised-time grid of `samples` points over [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct Basis {
    samples: usize,
    dofs: Vec<DofBasis>,
    source: String,
}

/// The text of the embedded default basis (synthetic; see the crate documentation).
pub const DEFAULT_BASIS_TEXT: &str = include_str!("../data/default_basis.txt");

impl Basis {
    /// Builds a basis, checking that every DoF has S0 plus the same number of components,
    /// every function `samples` finite values, and that there are 3 or 6 DoFs.
    pub fn new(dofs: Vec<DofBasis>, source: impl Into<String>) -> Result<Self, BasisError> {
        if dofs.len() != 3 && dofs.len() != 6 {
            return Err(BasisError::Invalid(format!("a basis has 3 or 6 DoFs, got {}", dofs.len())));
        }
        let functions = dofs[0].functions.len();
        if functions < 2 {
            return Err(BasisError::Invalid("a DoF needs S0 and at least one component".into()));
        }
        let samples = dofs[0].functions[0].len();
        if samples < 4 {
            return Err(BasisError::Invalid(format!("at least 4 samples per function, got {samples}")));
        }
        for (d, dof) in dofs.iter().enumerate() {
            if dof.functions.len() != functions {
                return Err(BasisError::Invalid(format!(
                    "DoF {} has {} functions, DoF x has {functions}",
                    DOF_NAMES[d],
                    dof.functions.len()
                )));
            }
            for (i, f) in dof.functions.iter().enumerate() {
                if f.len() != samples {
                    return Err(BasisError::Invalid(format!(
                        "DoF {} S{i} has {} samples, expected {samples}",
                        DOF_NAMES[d],
                        f.len()
                    )));
                }
                if let Some(k) = f.iter().position(|v| !v.is_finite()) {
                    return Err(BasisError::Invalid(format!(
                        "DoF {} S{i} sample {k} is {}, not finite",
                        DOF_NAMES[d], f[k]
                    )));
                }
            }
        }
        Ok(Self { samples, dofs, source: source.into() })
    }

    /// The embedded default basis (synthetic human-like reaches; not the published human basis).
    pub fn embedded_default() -> Result<Self, BasisError> {
        Self::from_text(DEFAULT_BASIS_TEXT, Path::new("<embedded default basis>"))
    }

    /// Loads a basis file, choosing the format from its content (MAT-file or text).
    pub fn load(path: &Path) -> Result<Self, BasisError> {
        let bytes = humotion_sdk::files::read(path, humotion_sdk::files::DATA_LIMIT)
            .map_err(|source| BasisError::Io { path: path.into(), source })?;
        if bytes.starts_with(b"MATLAB 5.0 MAT-file") {
            Self::from_mat_bytes(&bytes, path)
        } else {
            let text = String::from_utf8(bytes).map_err(|_| BasisError::Text {
                path: path.into(),
                line: 1,
                reason: "neither a MATLAB 5.0 MAT-file nor UTF-8 text".into(),
            })?;
            Self::from_text(&text, path)
        }
    }

    /// Parses the published layout: variable `dof`, a 6×1 cell of 256×6 double matrices
    /// (column 1 S0, columns 2..6 S1..S5); cells 1-3 in millimetres, converted to metres.
    pub fn from_mat_bytes(bytes: &[u8], path: &Path) -> Result<Self, BasisError> {
        let err = |reason: String| BasisError::MatFile { path: path.into(), reason };
        // Compressed elements are inflated under a cap first (matrw would inflate without one).
        let inflated = crate::mat::inflate_bounded(bytes, crate::mat::INFLATED_LIMIT).map_err(err)?;
        // matrw may panic on malformed input; a corrupt file must be an error, not a crash
        // or a backtrace on the user's terminal.
        let parsed = humotion_sdk::panics::catch_quietly(|| matrw::load_matfile_from_u8(&inflated))
            .map_err(|_| err("the MAT-file parser failed on corrupt data".into()))?
            .map_err(|e| err(one_line(&format!("{e:?}"))))?;
        if !parsed.contains("dof") {
            return Err(err("no variable named `dof`".into()));
        }
        let cell = &parsed["dof"];
        let matrw::MatVariable::CellArray(_) = cell else {
            return Err(err("variable `dof` is not a cell array".into()));
        };
        let cell_dims = cell.dim();
        let count: usize = cell_dims.iter().product();
        if count != 6 && count != 3 {
            return Err(err(format!("`dof` has {count} cells, expected 6 (or 3)")));
        }
        let mut dofs = Vec::with_capacity(count);
        for d in 0..count {
            let entry = &cell[d];
            let matrw::MatVariable::NumericArray(_) = entry else {
                return Err(err(format!("cell {} is not a numeric matrix", d + 1)));
            };
            let dims = entry.dim();
            if dims.len() != 2 || dims[1] < 2 || dims[0] < 4 {
                return Err(err(format!(
                    "cell {} has shape {dims:?}, expected samples × (1 + components)",
                    d + 1
                )));
            }
            let data: Vec<f64> =
                entry.to_vec().ok_or_else(|| err(format!("cell {} is not a double matrix", d + 1)))?;
            let (rows, cols) = (dims[0], dims[1]);
            if data.len() != rows * cols {
                return Err(err(format!(
                    "cell {} holds {} values for shape {rows}×{cols}",
                    d + 1,
                    data.len()
                )));
            }
            let scale = if d < 3 { 1e-3 } else { 1.0 }; // mm → m; angles stay in radians
            let functions = (0..cols)
                .map(|c| data[c * rows..(c + 1) * rows].iter().map(|v| v * scale).collect())
                .collect();
            dofs.push(DofBasis { functions, explained_variance: None });
        }
        Self::new(dofs, path.display().to_string()).map_err(|e| err(e.to_string()))
    }

    /// Parses humotion's text format (see [`Basis::to_text`]).
    pub fn from_text(text: &str, path: &Path) -> Result<Self, BasisError> {
        let err = |line: usize, reason: String| BasisError::Text { path: path.into(), line, reason };
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
            .filter(|(_, l)| !l.is_empty());
        let mut next = |what: &str| {
            lines.next().ok_or_else(|| err(text.lines().count(), format!("file ends before {what}")))
        };
        let header = |line: usize, content: &str, key: &str| -> Result<usize, BasisError> {
            let mut parts = content.split_whitespace();
            match (parts.next(), parts.next().map(str::parse::<usize>), parts.next()) {
                (Some(k), Some(Ok(v)), None) if k == key => Ok(v),
                _ => Err(err(line, format!("expected `{key} <integer>`, found `{content}`"))),
            }
        };
        let (line, magic) = next("the header")?;
        if magic != "humotion-basis 1" {
            return Err(err(line, format!("expected the header `humotion-basis 1`, found `{magic}`")));
        }
        let (line, content) = next("`samples`")?;
        let samples = header(line, content, "samples")?;
        let (line, content) = next("`components`")?;
        let components = header(line, content, "components")?;
        // Bounds before allocating: a corrupt header must be an error, not an abort.
        if !(4..=1_000_000).contains(&samples) {
            return Err(err(1, format!("samples must be in 4..=1000000, got {samples}")));
        }
        if !(1..=256).contains(&components) {
            return Err(err(1, format!("components must be in 1..=256, got {components}")));
        }
        let (line, content) = next("`dofs`")?;
        let dof_count = header(line, content, "dofs")?;
        if dof_count != 3 && dof_count != 6 {
            return Err(err(line, format!("dofs must be 3 or 6, got {dof_count}")));
        }
        let mut dofs = Vec::with_capacity(dof_count);
        for d in 0..dof_count {
            let (line, content) = next("a `dof` section")?;
            let mut parts = content.split_whitespace();
            let (keyword, name) = (parts.next(), parts.next());
            if keyword != Some("dof") || !(name == Some(DOF_NAMES[d]) || name == Some(LEGACY_DOF_NAMES[d])) {
                return Err(err(line, format!("expected `dof {}`, found `{content}`", DOF_NAMES[d])));
            }
            let variance = match parts.next() {
                None => None,
                Some("variance") => {
                    let v: Result<Vec<f64>, _> = parts.map(str::parse::<f64>).collect();
                    match v {
                        Ok(v) if v.len() == components => Some(v),
                        _ => return Err(err(line, format!("`variance` needs {components} numbers"))),
                    }
                }
                Some(other) => return Err(err(line, format!("unexpected `{other}` after the DoF name"))),
            };
            let mut functions: Vec<Vec<f64>> =
                (0..=components).map(|_| Vec::with_capacity(samples)).collect();
            for _ in 0..samples {
                let (line, content) = next("all samples of a DoF")?;
                let row: Result<Vec<f64>, _> = content.split_whitespace().map(str::parse::<f64>).collect();
                let row = row.map_err(|e| err(line, format!("not a number: {e}")))?;
                if row.len() != components + 1 {
                    return Err(err(
                        line,
                        format!(
                            "expected {} numbers (S0..S{components}), found {}",
                            components + 1,
                            row.len()
                        ),
                    ));
                }
                if let Some(k) = row.iter().position(|v| !v.is_finite()) {
                    return Err(err(line, format!("column {} is {}, not finite", k + 1, row[k])));
                }
                for (f, v) in functions.iter_mut().zip(row) {
                    f.push(v);
                }
            }
            dofs.push(DofBasis { functions, explained_variance: variance });
        }
        if let Some((line, content)) = lines.next() {
            return Err(err(line, format!("unexpected content after the last DoF: `{content}`")));
        }
        Self::new(dofs, path.display().to_string())
    }

    /// Writes humotion's text format:
    ///
    /// ```text
    /// humotion-basis 1            # magic and format version
    /// samples 256                 # grid points over normalised time [0, 1]
    /// components 5                # k: S1..Sk after S0
    /// dofs 6                      # 3 (x y z) or 6 (x y z a b c)
    /// dof x variance 0.61 ...     # per DoF; `variance` (optional) = k explained-variance fractions
    /// <samples rows of 1 + k numbers: S0 S1 .. Sk>   # metres for x y z, radians for a b c
    /// ```
    /// `#` starts a comment. Numbers are written with 17 significant digits (lossless).
    pub fn to_text(&self, comment: &str) -> String {
        let mut out = String::from("humotion-basis 1\n");
        for line in comment.lines() {
            let _ = writeln!(out, "# {line}");
        }
        let _ = writeln!(
            out,
            "samples {}\ncomponents {}\ndofs {}",
            self.samples,
            self.components(),
            self.dofs.len()
        );
        for (d, dof) in self.dofs.iter().enumerate() {
            let _ = write!(out, "dof {}", DOF_NAMES[d]);
            if let Some(v) = &dof.explained_variance {
                out.push_str(" variance");
                for x in v {
                    let _ = write!(out, " {x:.6}");
                }
            }
            out.push('\n');
            for k in 0..self.samples {
                let row: Vec<String> = dof.functions.iter().map(|f| format!("{:.16e}", f[k])).collect();
                let _ = writeln!(out, "{}", row.join(" "));
            }
        }
        out
    }

    /// Writes the text format to `path`.
    pub fn save(&self, path: &Path, comment: &str) -> Result<(), BasisError> {
        std::fs::write(path, self.to_text(comment))
            .map_err(|source| BasisError::Io { path: path.into(), source })
    }

    /// Grid points per function.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Components per DoF (excluding S0).
    pub fn components(&self) -> usize {
        self.dofs[0].functions.len() - 1
    }

    /// Number of DoFs (3 or 6).
    pub fn dof_count(&self) -> usize {
        self.dofs.len()
    }

    /// The basis of DoF `d`.
    pub fn dof(&self, d: usize) -> &DofBasis {
        &self.dofs[d]
    }

    /// Where the basis came from (a path or `<embedded default basis>`).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Not-a-knot splines of S0..Sk for DoF `d`.
    pub fn splines(&self, d: usize) -> Result<Vec<CubicSpline>, BasisError> {
        self.dofs[d]
            .functions
            .iter()
            .map(|f| CubicSpline::not_a_knot(f).map_err(BasisError::Invalid))
            .collect()
    }
}
