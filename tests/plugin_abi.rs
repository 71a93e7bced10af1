//! The plugin boundary: real `cdylib`s opened with libloading, their distinct load errors,
//! and a misbehaving plugin that must not take the host down.

// Test helpers outside #[test] functions fail loudly too.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use humotion_host::plan_once;
use humotion_host::plugin::{LoadError, PlannerLibrary, load_planner};
use humotion_host::verify::Safety;
use humotion_sdk::abi::STATUS_PANIC;
use humotion_sdk::{PlanError, PlanRequest, Planner};
use humotion_tests::{artifacts, scratch_dir};

fn request() -> PlanRequest {
    PlanRequest::point_to_point([0.0, 0.2, 0.0], [0.3, -0.1, 0.1], 1.0, 50.0)
}

#[test]
fn the_fpc_plugin_loads_and_describes_itself() {
    let library = PlannerLibrary::open(&artifacts().plugin("fpc")).unwrap();
    assert_eq!(library.name(), "fpc");
    assert_eq!(library.version(), env!("CARGO_PKG_VERSION"));
    let planner = library.configure("samples = 50", ".".as_ref()).unwrap();
    let info = planner.describe();
    assert!(
        info.capabilities.exact_goal && info.capabilities.collision_free && info.capabilities.orientation
    );
    assert!(info.description.contains("50 samples"), "{}", info.description);
}

#[test]
fn opening_the_same_library_twice_reuses_it() {
    let a = PlannerLibrary::open(&artifacts().plugin("fpc")).unwrap();
    let b = PlannerLibrary::open(&artifacts().plugin("fpc")).unwrap();
    assert!(std::ptr::eq(a.path(), b.path()), "the second open must come from the cache");
}

#[test]
fn a_missing_library_names_the_file_and_the_searched_directories() {
    let error = load_planner("does_not_exist", "", ".".as_ref()).unwrap_err();
    let LoadError::NotFound { file_name, searched, .. } = &error else { panic!("{error}") };
    assert_eq!(file_name, &humotion_host::plugin::library_file_name("does_not_exist"));
    assert!(!searched.is_empty());
    assert!(error.to_string().contains("libhumotion_does_not_exist"), "{error}");
}

#[test]
fn a_library_without_the_entry_symbol_is_refused_naming_the_symbol() {
    let path = artifacts().plugin("no_entry");
    let error = PlannerLibrary::open(&path).unwrap_err();
    assert!(
        matches!(&error, LoadError::MissingEntry { symbol, .. } if symbol == "humotion_planner_v1"),
        "{error}"
    );
    assert!(error.to_string().contains(&path.display().to_string()), "{error}");
}

#[test]
fn a_plugin_built_for_another_abi_version_is_refused_as_a_version_mismatch() {
    let path = artifacts().plugin("wrong_abi");
    let error = PlannerLibrary::open(&path).unwrap_err();
    assert!(matches!(error, LoadError::AbiMismatch { found: 999, expected: 1, .. }), "{error}");
    assert!(error.to_string().contains("ABI version 999"), "{error}");
}

#[test]
fn a_file_that_is_not_a_library_is_an_open_error() {
    let dir = scratch_dir("not_a_library");
    let path = dir.join(humotion_host::plugin::library_file_name("fake"));
    std::fs::write(&path, "this is not an ELF file").unwrap();
    let error = PlannerLibrary::open(&path).unwrap_err();
    assert!(matches!(error, LoadError::Open { .. }), "{error}");
    assert!(error.to_string().contains(&path.display().to_string()));
}

#[test]
fn parameters_are_validated_by_the_plugin_with_the_key_named() {
    let library = PlannerLibrary::open(&artifacts().plugin("fpc")).unwrap();
    for (params, key, fragment) in [
        ("sampels = 10", "sampels", "unknown field `sampels`"),
        ("clearance = -1.0", "clearance", "-1 is not accepted"),
        ("samples = 100000000000", "samples", "expected a count between 1 and 10000000"),
        ("[workspace]\nmin = [0, 0, 0]\nmax = [1, \"x\", 1]", "workspace.max[1]", "invalid type: string"),
        ("basis = \"/nonexistent/basis.mat\"", "basis", "/nonexistent/basis.mat"),
    ] {
        // The key crosses the ABI in its own slot, not inside the message.
        let error = library.configure(params, ".".as_ref()).unwrap_err();
        let LoadError::InvalidParams { key: Some(named), message, .. } = &error else {
            panic!("{params}: not a keyed parameter error: {error}");
        };
        assert_eq!(named, key, "{params}: {error}");
        assert!(message.contains(fragment) && !message.starts_with(key), "{params}: {error}");
    }
}

fn misbehaving(mode: &str) -> Result<humotion_host::plugin::PluginPlanner, LoadError> {
    PlannerLibrary::open(&artifacts().plugin("misbehaving"))?
        .configure(&format!("mode = \"{mode}\""), ".".as_ref())
}

#[test]
fn a_panic_while_creating_is_caught_and_reported() {
    let error = misbehaving("panic_on_create").unwrap_err();
    let LoadError::CreateFailed { status, message, .. } = &error else { panic!("{error}") };
    assert_eq!(*status, STATUS_PANIC);
    assert!(message.contains("deliberate panic inside from_config"), "{message}");
}

#[test]
fn a_panic_while_planning_is_caught_and_the_host_goes_on() {
    let mut planner = misbehaving("panic_on_plan").unwrap();
    let error = planner.plan(&request(), &mut Vec::new()).unwrap_err();
    assert!(
        matches!(&error, PlanError::Panicked(m) if m.contains("deliberate panic inside plan")),
        "{error}"
    );
    // The host is unharmed: the same library still plans with another instance.
    let mut healthy = misbehaving("linear").unwrap();
    let outcome = plan_once(&mut healthy, &request(), Safety::default()).unwrap();
    assert_eq!(outcome.samples.len(), 51);
}

#[test]
fn non_finite_or_unordered_output_is_refused_by_the_host() {
    for (mode, expected) in
        [("nan_samples", "non-finite value in sample 25"), ("backwards_time", "not after sample 24")]
    {
        let mut planner = misbehaving(mode).unwrap();
        let (error, _) = plan_once(&mut planner, &request(), Safety::default()).unwrap_err();
        assert!(matches!(&error, PlanError::Internal(m) if m.contains(expected)), "{mode}: {error}");
    }
}

#[test]
fn the_host_checks_what_a_plugin_claims_and_never_passes_a_path_through_an_obstacle() {
    use humotion_host::verify::Verdict;
    use humotion_sdk::Obstacle;
    for (mode, expected) in [
        ("short_output", "returned 50 samples; 1 s at 50 Hz is 51"),
        ("miss_goal", "claims an exact goal but its last sample misses it by 1.000e-3 in DoF 0"),
    ] {
        let mut planner = misbehaving(mode).unwrap();
        let (error, _) = plan_once(&mut planner, &request(), Safety::default()).unwrap_err();
        assert!(matches!(&error, PlanError::Internal(m) if m.contains(expected)), "{mode}: {error}");
    }
    let mut through = request();
    through.obstacles = vec![Obstacle::Sphere { center: [0.15, 0.05, 0.05], radius: 0.1 }];
    let mut liar = misbehaving("ignore_obstacles").unwrap();
    let outcome = plan_once(&mut liar, &through, Safety { clearance_m: 0.02 }).unwrap();
    let Verdict::Unsafe(violation) = outcome.verdict else { panic!("a path through a sphere was judged ok") };
    assert!((violation.distance_m + 0.1).abs() < 1e-9, "{violation}");
    assert_eq!(
        outcome.metrics.min_clearance_m, violation.distance_m,
        "the measurement is not clamped either"
    );
    // A planner that does not claim obstacle handling is not given obstacles at all.
    let mut blind = misbehaving("linear").unwrap();
    let (error, _) = plan_once(&mut blind, &through, Safety::default()).unwrap_err();
    assert!(
        matches!(&error, PlanError::InvalidRequest(m) if m.contains("does not take obstacles")),
        "{error}"
    );
}

#[test]
fn a_request_crosses_the_boundary_intact() {
    // The same request planned in-process and through the plugin gives bit-identical samples.
    use humotion_sdk::{Obstacle, PlannerPlugin, ViaPoint};
    let mut request = request();
    request.dof_count = 6;
    request.start.position[3..].copy_from_slice(&[0.1, 0.2, 0.3]);
    request.start.velocity[..3].copy_from_slice(&[0.05, 0.0, -0.02]);
    request.via_points = vec![ViaPoint { position: [0.1, 0.1, 0.05], time: 0.4 }];
    request.obstacles = vec![
        Obstacle::Capsule { a: [1.0, 1.0, 1.0], b: [1.2, 1.0, 1.0], radius: 0.05 },
        Obstacle::ConvexHull {
            points: vec![[2.0, 2.0, 2.0], [2.1, 2.0, 2.0], [2.0, 2.1, 2.0], [2.0, 2.0, 2.1]],
        },
    ];
    let mut in_process = humotion_fpc::FpcPlanner::from_config("clearance = 0.05", ".".as_ref()).unwrap();
    let mut plugin =
        load_planner(&artifacts().plugin("fpc").display().to_string(), "clearance = 0.05", ".".as_ref())
            .unwrap();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let report_a = in_process.plan(&request, &mut a).unwrap();
    let report_b = plugin.plan(&request, &mut b).unwrap();
    assert_eq!(a, b);
    assert_eq!(report_a, report_b);
    assert_eq!(report_b.via_points, request.via_points);
}
