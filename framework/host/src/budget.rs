//! The memory a command may use, estimated before anything large is allocated.
//!
//! Every size a user controls (samples, simulation steps, scenes, the fPCA grid, published
//! bytes) is turned into an estimate of the bytes it needs and refused, with exit 2, when
//! the estimate exceeds the budget: an allocation that fails aborts the process, and one
//! that succeeds on an overcommitting kernel can take the machine down with it. The budget
//! is 2 GiB unless `--memory-budget` or `HUMOTION_MEMORY_BUDGET` says otherwise.

use std::fmt;

use humotion_sdk::{PlanRequest, Sample};

/// A memory budget in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryBudget(u64);

/// An estimate over the budget.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{what} would need about {} of memory, more than the budget of {}; ask for less, or raise the budget with --memory-budget (or HUMOTION_MEMORY_BUDGET)",
    Bytes(*.needed),
    Bytes(*.budget)
)]
pub struct OverBudget {
    /// What needs the memory.
    pub what: String,
    /// Bytes estimated.
    pub needed: f64,
    /// Bytes allowed.
    pub budget: f64,
}

/// A byte count for people: `7.6 GiB`.
struct Bytes(f64);

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut value = self.0;
        for unit in ["B", "KiB", "MiB", "GiB", "TiB"] {
            if value < 1024.0 || unit == "TiB" {
                return if unit == "B" { write!(f, "{value:.0} B") } else { write!(f, "{value:.1} {unit}") };
            }
            value /= 1024.0;
        }
        write!(f, "{value:.1e} TiB")
    }
}

impl Default for MemoryBudget {
    fn default() -> Self {
        Self(Self::DEFAULT_BYTES)
    }
}

impl MemoryBudget {
    /// The default budget: 2 GiB.
    pub const DEFAULT_BYTES: u64 = 2 << 30;

    /// A budget of `bytes`.
    pub fn new(bytes: u64) -> Self {
        Self(bytes)
    }

    /// The budget in bytes.
    pub fn bytes(self) -> u64 {
        self.0
    }

    /// Parses `512MiB`, `2GiB`, `1.5GB`, `100000000` (bytes); units KiB, MiB, GiB, TiB (powers
    /// of 1024) and kB, MB, GB, TB (powers of 1000).
    pub fn parse(text: &str) -> Result<Self, String> {
        let text = text.trim();
        let split = text.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(text.len());
        let (number, unit) = text.split_at(split);
        let scale: f64 = match unit.trim() {
            "" | "B" => 1.0,
            "kB" | "KB" => 1e3,
            "MB" => 1e6,
            "GB" => 1e9,
            "TB" => 1e12,
            "KiB" => 1024.0,
            "MiB" => 1024.0 * 1024.0,
            "GiB" => 1024.0 * 1024.0 * 1024.0,
            "TiB" => 1024.0 * 1024.0 * 1024.0 * 1024.0,
            other => return Err(format!("unknown unit `{other}` in `{text}`; use e.g. 512MiB or 4GiB")),
        };
        let value: f64 =
            number.trim().parse().map_err(|_| format!("`{text}` is not a size such as 512MiB or 4GiB"))?;
        let bytes = value * scale;
        if !(1.0..1e18).contains(&bytes) {
            return Err(format!("`{text}` is not a size from 1 B to 1 EB"));
        }
        Ok(Self(bytes as u64))
    }

    /// Refuses `needed` bytes for `what` above the budget.
    pub fn check(self, what: impl fmt::Display, needed: f64) -> Result<(), OverBudget> {
        if needed <= self.0 as f64 {
            Ok(())
        } else {
            Err(OverBudget { what: what.to_string(), needed, budget: self.0 as f64 })
        }
    }

    /// Refuses a plan of `request` whose samples would not fit: the planner's output and
    /// the host's copy for writing or publishing.
    pub fn check_plan(self, request: &PlanRequest) -> Result<(), OverBudget> {
        let samples = (request.duration * request.rate_hz).ceil() + 1.0;
        self.check(
            format_args!("a plan of {samples:.0} samples ({} s at {} Hz)", request.duration, request.rate_hz),
            plan_bytes(samples),
        )
    }
}

/// Bytes a plan of `samples` samples needs: its samples twice (output and a copy).
pub fn plan_bytes(samples: f64) -> f64 {
    2.0 * samples * std::mem::size_of::<Sample>() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_units_and_the_message_says_what_and_how_much() {
        assert_eq!(MemoryBudget::parse("512MiB").unwrap().bytes(), 512 << 20);
        assert_eq!(MemoryBudget::parse("1.5 GB").unwrap().bytes(), 1_500_000_000);
        assert_eq!(MemoryBudget::parse("4096").unwrap().bytes(), 4096);
        assert!(MemoryBudget::parse("lots").is_err() && MemoryBudget::parse("2 parsecs").is_err());
        assert!(MemoryBudget::parse("-1GiB").is_err() && MemoryBudget::parse("inf").is_err());
        let request = PlanRequest::point_to_point([0.0; 3], [1.0; 3], 1000.0, 50_000.0);
        let e = MemoryBudget::default().check_plan(&request).unwrap_err().to_string();
        assert!(
            e.starts_with("a plan of 50000001 samples (1000 s at 50000 Hz) would need about 14.2 GiB"),
            "{e}"
        );
        assert!(e.contains("budget of 2.0 GiB"), "{e}");
        assert!(
            MemoryBudget::default()
                .check_plan(&PlanRequest::point_to_point([0.0; 3], [1.0; 3], 5.0, 1000.0))
                .is_ok()
        );
    }
}
