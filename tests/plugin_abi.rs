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
fn a_path_into_a_moving_obstacle_is_unsafe_and_a_planner_that_ignores_motion_gets_none() {
    use humotion_host::verify::Verdict;
    use humotion_sdk::{Obstacle, ObstacleMotion};
    // The straight path of `request` passes (0.15, 0.05, 0.05) at 0.5 s; a ball written 0.4 m
    // away along y is there then.
    let mut crossing = request();
    crossing.obstacles = vec![Obstacle::Sphere { center: [0.15, -0.35, 0.05], radius: 0.05 }];
    crossing.obstacle_motions = vec![ObstacleMotion::Velocity([0.0, 0.8, 0.0])];
    let mut liar = misbehaving("ignore_motion").unwrap();
    let outcome = plan_once(&mut liar, &crossing, Safety { clearance_m: 0.02 }).unwrap();
    let Verdict::Unsafe(violation) = outcome.verdict else {
        panic!("a path into a moving ball was judged ok")
    };
    assert!(violation.distance_m < -0.04 && (violation.time_s - 0.5).abs() < 0.02, "{violation}");
    // Frozen where it is written, the ball is about 0.25 m clear of the same path.
    let mut frozen = crossing.clone();
    frozen.obstacle_motions.clear();
    let outcome = plan_once(&mut liar, &frozen, Safety { clearance_m: 0.02 }).unwrap();
    assert!(outcome.verdict.is_ok(), "{:?}", outcome.verdict);
    // A planner that avoids obstacles but does not claim motion is refused the moving scene.
    let mut still_only = misbehaving("ignore_obstacles").unwrap();
    let (error, _) = plan_once(&mut still_only, &crossing, Safety::default()).unwrap_err();
    assert!(
        matches!(&error, PlanError::InvalidRequest(m) if m.contains("moving obstacles") && m.contains("obstacles[0] moves")),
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

/// The compact form crosses the boundary intact: the plugin's pieces are bit-identical to
/// the in-process planner's, and `describe` says it offers them.
#[test]
fn pieces_cross_the_boundary_bit_identical_to_the_in_process_plan() {
    use humotion_sdk::{Obstacle, Piece, PlannerPlugin};
    let mut request = request();
    request.dof_count = 6;
    request.goal.position[3..].copy_from_slice(&[0.3, -0.2, 0.1]);
    request.obstacles = vec![Obstacle::Sphere { center: [0.15, 0.05, 0.05], radius: 0.05 }];
    let mut in_process = humotion_fpc::FpcPlanner::from_config("clearance = 0.02", ".".as_ref()).unwrap();
    let mut plugin =
        load_planner(&artifacts().plugin("fpc").display().to_string(), "clearance = 0.02", ".".as_ref())
            .unwrap();
    assert!(plugin.offers_pieces());
    let (mut a, mut b): (Vec<Piece>, Vec<Piece>) = (Vec::new(), Vec::new());
    let report_a = in_process.plan_pieces(&request, &mut a).unwrap();
    let report_b = plugin.plan_pieces(&request, &mut b).unwrap();
    assert!(!report_b.via_points.is_empty(), "the sphere is in the way");
    assert_eq!(report_a, report_b);
    assert!(a.len() > 255 && a == b, "{} pieces in process, {} through the ABI", a.len(), b.len());
}

/// Planners that return samples only: the DMP (built with this SDK: its `plan_pieces` is the
/// default refusal) and a plugin whose table has the first release's layout (no
/// `plan_pieces` entry at all). Both still plan samples.
#[test]
fn planners_without_pieces_say_so_and_still_plan_samples() {
    use humotion_sdk::Piece;
    for (plugin, expected) in [("dmp", "samples only"), ("old_style", "no plan_pieces entry")] {
        let mut planner =
            load_planner(&artifacts().plugin(plugin).display().to_string(), "", ".".as_ref()).unwrap();
        assert!(!planner.offers_pieces(), "{plugin}");
        let error = planner.plan_pieces(&request(), &mut Vec::<Piece>::new()).unwrap_err();
        assert!(matches!(&error, PlanError::InvalidRequest(m) if m.contains(expected)), "{plugin}: {error}");
        let outcome = plan_once(&mut planner, &request(), Safety::default()).unwrap();
        assert!(outcome.verdict.is_ok() && outcome.samples.len() == 51, "{plugin}: {:?}", outcome.verdict);
    }
}

/// `plan_pieces` and an older host: the raw table of the real cdylib has the entry, and
/// refuses with the ABI status an output struct that ends before `allocate_pieces`, while
/// `plan` accepts that size (what hosts built before the field send).
#[test]
fn an_older_hosts_output_struct_still_plans_samples_and_cannot_ask_for_pieces() {
    use humotion_sdk::abi::*;
    use humotion_sdk::{Sample, ViaPoint};
    let path = artifacts().plugin("fpc");
    // SAFETY: our own plugin, built for this ABI.
    let library = unsafe { libloading::Library::new(&path) }.unwrap();
    // SAFETY: the entry symbol's type is fixed by the planner ABI.
    let entry = unsafe { library.get::<HmPlannerEntry>(PLANNER_ENTRY_SYMBOL) }.unwrap();
    // SAFETY: the plugin returns a static table of this build's layout.
    let table = unsafe { &*entry() };
    assert_eq!(table.struct_size, size_of::<HmPlannerVTable>());
    let plan_pieces = table.plan_pieces.expect("the SDK's shim fills plan_pieces");
    let mut message = HmMessage::default();
    let args = HmCreateArgs {
        struct_size: size_of::<HmCreateArgs>(),
        params_toml: HmStr::new(""),
        base_dir: HmStr::new("."),
        error_key: std::ptr::null_mut(),
    };
    let mut instance: *mut std::ffi::c_void = std::ptr::null_mut();
    // SAFETY: valid arguments for the call.
    assert_eq!(
        unsafe { (table.create)(&args, &mut instance, &mut message) },
        STATUS_OK,
        "{}",
        message.text()
    );
    struct Buffers {
        samples: Vec<Sample>,
        via: Vec<ViaPoint>,
    }
    unsafe extern "C" fn samples(ctx: *mut std::ffi::c_void, count: usize) -> *mut Sample {
        // SAFETY: `ctx` is the test's `Buffers`.
        let buffers = unsafe { &mut *ctx.cast::<Buffers>() };
        buffers.samples.resize(count, Sample::default());
        buffers.samples.as_mut_ptr()
    }
    unsafe extern "C" fn via(ctx: *mut std::ffi::c_void, count: usize) -> *mut ViaPoint {
        // SAFETY: `ctx` is the test's `Buffers`.
        let buffers = unsafe { &mut *ctx.cast::<Buffers>() };
        buffers.via.resize(count, ViaPoint { position: [0.0; 3], time: 0.0 });
        buffers.via.as_mut_ptr()
    }
    let mut buffers = Buffers { samples: Vec::new(), via: Vec::new() };
    let mut output = Box::new(HmPlanOutput {
        struct_size: PLAN_OUTPUT_V1_SIZE,
        ctx: (&raw mut buffers).cast(),
        allocate_samples: samples,
        allocate_via_points: via,
        dof_count: 0,
        stage: 0,
        candidates_evaluated: 0,
        message: HmMessage::default(),
        // Bytes an older host's struct does not have: they must not be read.
        allocate_pieces: None,
    });
    let request = request();
    let encoded = EncodedRequest::new(&request);
    let raw = encoded.raw();
    // SAFETY: a live instance, a valid request and output.
    let status = unsafe { (table.plan)(instance, &raw, &mut *output) };
    assert_eq!(status, STATUS_OK, "{}", output.message.text());
    assert_eq!(buffers.samples.len(), 51);
    // SAFETY: as above; the struct is too short for `plan_pieces`.
    assert_eq!(unsafe { plan_pieces(instance, &raw, &mut *output) }, STATUS_ABI);
    // SAFETY: the instance is not used again.
    unsafe { (table.destroy)(instance) };
}

/// Pieces that do not form the trajectory are a plugin error naming what is wrong, through
/// the real ABI, and a plugin asking for absurdly many is refused before anything is
/// allocated; well-formed pieces give the samples the plugin's `plan` writes.
#[test]
fn malformed_pieces_from_a_plugin_are_refused_by_name() {
    use humotion_sdk::Piece;
    let plan = |mode: &str| {
        let mut planner = misbehaving(mode).unwrap();
        assert!(planner.offers_pieces());
        let (mut pieces, mut samples) = (Vec::<Piece>::new(), Vec::new());
        humotion_host::plan_pieces_into(
            &mut planner,
            &request(),
            Safety::default(),
            &mut pieces,
            &mut samples,
        )
        .map(|result| (result, samples))
        .map_err(|(e, _)| e.to_string())
    };
    let (result, samples) = plan("linear").unwrap();
    assert!(result.verdict.is_ok() && result.pieces == 2, "{:?}", result.verdict);
    let dense = plan_once(&mut misbehaving("linear").unwrap(), &request(), Safety::default()).unwrap();
    for (a, b) in samples.iter().zip(&dense.samples) {
        assert!((a.t - b.t).abs() < 1e-15 && (a.position[0] - b.position[0]).abs() < 1e-15, "{a:?} {b:?}");
    }
    for (mode, expected) in [
        ("pieces_gap", "position jumps by up to 1.000e-3"),
        ("pieces_kink", "velocity by up to 1.000e-2"),
        ("pieces_unordered", "piece 0 starts at 0 s and the next piece's start is -1 s"),
        ("pieces_late_start", "the first piece starts at 0.1 s, not at 0"),
        ("pieces_nan", "piece 1: coefficient 2 of DoF 1 is not finite"),
        ("pieces_huge", "asked for 1099511627776 pieces, more than the host hands out"),
        ("panic_on_plan", "deliberate panic inside plan_pieces()"),
    ] {
        let error = plan(mode).unwrap_err();
        assert!(error.contains(expected), "{mode}: {error}");
    }
}
