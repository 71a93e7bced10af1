//! Configuration text → plan, batch and simulation configurations → requests: every
//! outcome is a value or a `ConfigError`, never a panic.
#![no_main]

use std::path::Path;

use humotion_host::config::{BatchConfig, PlanConfig, SimConfig, Source};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let file = Path::new("fuzz.toml");
    if let Ok(config) = PlanConfig::parse(Source::new(file, text.to_owned())) {
        // What the host accepts is a valid request, by the SDK's one definition.
        assert!(config.request.validate().is_ok(), "{:?}", config.request.validate());
    }
    let _ = BatchConfig::parse(Source::new(file, text.to_owned()));
    let _ = SimConfig::parse(Source::new(file, text.to_owned()));
});
