//! framework/sdk/include/humotion_plugin.h against humotion_sdk::abi: compiled as C11 (and
//! checked as C++17) by the system compilers, every size, field offset, constant and symbol
//! name it gives is the Rust definition's.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::HashMap;
use std::mem::{offset_of, size_of};

use humotion_sdk::abi::*;
use humotion_sdk::{BoundaryState, Capabilities, PlanStage, Sample, ViaPoint};
use humotion_tests::workspace_root;

/// `name value` lines of the C program's output.
fn c_layout() -> HashMap<String, String> {
    let root = workspace_root();
    let include = root.join("framework/sdk/include");
    let source = root.join("tests/c/plugin_layout.c");
    let out = humotion_tests::scratch_dir("plugin-header").join("plugin_layout");
    let status = std::process::Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I"])
        .arg(&include)
        .arg("-o")
        .arg(&out)
        .arg(&source)
        .status()
        .expect("a C compiler (cc) builds the header's test");
    assert!(status.success(), "the header compiles as C11 without warnings");
    let cxx = std::process::Command::new("c++")
        .args(["-x", "c++", "-std=c++17", "-fsyntax-only", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(&include)
        .arg(&source)
        .status()
        .expect("a C++ compiler (c++) checks the header");
    assert!(cxx.success(), "the header compiles as C++17 without warnings");
    let output = std::process::Command::new(&out).output().unwrap();
    assert!(output.status.success());
    String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_once(' ').map(|(k, v)| (k.to_owned(), v.to_owned())))
        .collect()
}

macro_rules! same_layout {
    ($c:expr, $type:ty, $name:literal, [$($field:ident),+ $(,)?]) => {{
        let value = |key: String| -> usize {
            $c.get(&key).unwrap_or_else(|| panic!("{key} not printed")).parse().unwrap()
        };
        assert_eq!(value($name.to_owned()), size_of::<$type>(), "sizeof({})", $name);
        let mut fields = 0;
        $(
            assert_eq!(
                value(format!("{}.{}", $name, stringify!($field))),
                offset_of!($type, $field),
                "offsetof({}, {})", $name, stringify!($field)
            );
            fields += 1;
        )+
        // Every field of the C struct was compared: none is missing from the list above.
        let printed = $c.keys().filter(|k| k.starts_with(&format!("{}.", $name))).count();
        assert_eq!(printed, fields, "{}: the C struct has {printed} fields", $name);
    }};
}

#[test]
fn every_struct_has_the_rust_layout() {
    let c = c_layout();
    same_layout!(c, HmStr, "HmStr", [ptr, len]);
    same_layout!(c, HmMessage, "HmMessage", [len, bytes]);
    same_layout!(c, BoundaryState, "HmBoundaryState", [position, velocity, acceleration]);
    same_layout!(c, Sample, "HmSample", [t, position, velocity, acceleration]);
    same_layout!(c, humotion_sdk::Piece, "HmPiece", [start, coefficients]);
    same_layout!(c, ViaPoint, "HmViaPoint", [position, time]);
    same_layout!(
        c,
        HmObstacle,
        "HmObstacle",
        [kind, center, half_extents, rotation_rpy, a, b, radius, points, point_count]
    );
    same_layout!(
        c,
        HmPlanRequest,
        "HmPlanRequest",
        [
            struct_size,
            dof_count,
            start,
            goal,
            duration,
            rate_hz,
            via_points,
            via_point_count,
            obstacles,
            obstacle_count,
            arm,
            obstacle_motions
        ]
    );
    same_layout!(c, humotion_sdk::MotionKnot, "HmMotionKnot", [time, offset]);
    same_layout!(c, HmObstacleMotion, "HmObstacleMotion", [kind, velocity, knots, knot_count]);
    same_layout!(c, HmLinkCapsule, "HmLinkCapsule", [name, from, to, radius]);
    same_layout!(
        c,
        HmArm,
        "HmArm",
        [
            struct_size,
            urdf,
            base_link,
            tip_link,
            joint_count,
            start_posture,
            rest_posture,
            capsules,
            capsule_count,
            link_clearance
        ]
    );
    same_layout!(
        c,
        HmPlanOutput,
        "HmPlanOutput",
        [
            struct_size,
            ctx,
            allocate_samples,
            allocate_via_points,
            dof_count,
            stage,
            candidates_evaluated,
            message,
            allocate_pieces
        ]
    );
    same_layout!(c, HmPlannerInfo, "HmPlannerInfo", [struct_size, capabilities, description]);
    same_layout!(c, HmCreateArgs, "HmCreateArgs", [struct_size, params_toml, base_dir, error_key]);
    same_layout!(
        c,
        HmPlannerVTable,
        "HmPlannerVTable",
        [struct_size, abi_version, name, version, create, destroy, describe, can_service, plan, plan_pieces]
    );
    same_layout!(
        c,
        HmControllerSetup,
        "HmControllerSetup",
        [
            struct_size,
            params_toml,
            base_dir,
            urdf,
            base_link,
            tip_link,
            rest_posture,
            rest_posture_count,
            obstacles,
            obstacle_count,
            error_key
        ]
    );
    same_layout!(c, HmJointState, "HmJointState", [dof_count, position, velocity]);
    same_layout!(
        c,
        HmControlInput,
        "HmControlInput",
        [
            struct_size,
            time,
            period,
            state,
            reference,
            reference_dofs,
            posture_reference,
            obstacle_states,
            obstacle_state_count
        ]
    );
    same_layout!(c, humotion_sdk::ObstacleState, "HmObstacleState", [offset, velocity]);
    same_layout!(c, HmControllerInfo, "HmControllerInfo", [struct_size, description, capabilities]);
    same_layout!(
        c,
        HmControllerVTable,
        "HmControllerVTable",
        [struct_size, abi_version, name, version, configure, destroy, describe, activate, update, deactivate]
    );
}

#[test]
fn constants_and_symbols_are_the_rust_ones() {
    let c = c_layout();
    let constant =
        |name: &str| -> i64 { c.get(name).unwrap_or_else(|| panic!("{name} not printed")).parse().unwrap() };
    let symbol = |s: &[u8]| String::from_utf8(s[..s.len() - 1].to_vec()).unwrap();
    assert_eq!(
        c["symbols"],
        [PLANNER_ENTRY_SYMBOL, ABI_VERSION_SYMBOL, CONTROLLER_ENTRY_SYMBOL, CONTROLLER_ABI_VERSION_SYMBOL]
            .map(symbol)
            .join(" ")
    );
    let expected: &[(&str, i64)] = &[
        ("HUMOTION_PLANNER_ABI_VERSION", PLANNER_ABI_VERSION.into()),
        ("HUMOTION_CONTROLLER_ABI_VERSION", CONTROLLER_ABI_VERSION.into()),
        ("HUMOTION_MAX_DOFS", humotion_sdk::MAX_DOFS as i64),
        ("HUMOTION_MESSAGE_CAPACITY", MESSAGE_CAPACITY as i64),
        ("HUMOTION_MAX_NAME_LEN", humotion_sdk::naming::MAX_NAME_LEN as i64),
        ("HUMOTION_STATUS_OK", STATUS_OK.into()),
        ("HUMOTION_STATUS_NO_SOLUTION", STATUS_NO_SOLUTION.into()),
        ("HUMOTION_STATUS_INVALID_REQUEST", STATUS_INVALID_REQUEST.into()),
        ("HUMOTION_STATUS_INVALID_CONFIG", STATUS_INVALID_CONFIG.into()),
        ("HUMOTION_STATUS_ALLOCATION", STATUS_ALLOCATION.into()),
        ("HUMOTION_STATUS_PANIC", STATUS_PANIC.into()),
        ("HUMOTION_STATUS_INTERNAL", STATUS_INTERNAL.into()),
        ("HUMOTION_STATUS_ABI", STATUS_ABI.into()),
        ("HUMOTION_OBSTACLE_SPHERE", obstacle_kind::SPHERE.into()),
        ("HUMOTION_OBSTACLE_BOX", obstacle_kind::BOX.into()),
        ("HUMOTION_OBSTACLE_CAPSULE", obstacle_kind::CAPSULE.into()),
        ("HUMOTION_OBSTACLE_CONVEX_HULL", obstacle_kind::CONVEX_HULL.into()),
        ("HUMOTION_STAGE_DIRECT", PlanStage::Direct as i64),
        ("HUMOTION_STAGE_ONE_VIA_POINT", PlanStage::OneViaPoint as i64),
        ("HUMOTION_STAGE_TWO_VIA_POINTS", PlanStage::TwoViaPoints as i64),
        ("HUMOTION_STAGE_NOT_APPLICABLE", PlanStage::NotApplicable as i64),
        ("HUMOTION_PLAN_REQUEST_V1_SIZE", PLAN_REQUEST_V1_SIZE as i64),
        ("HUMOTION_PLAN_REQUEST_ARM_SIZE", PLAN_REQUEST_ARM_SIZE as i64),
        ("HUMOTION_MOTION_FIXED", motion_kind::FIXED.into()),
        ("HUMOTION_MOTION_VELOCITY", motion_kind::VELOCITY.into()),
        ("HUMOTION_MOTION_PATH", motion_kind::PATH.into()),
        ("HUMOTION_CONTROL_INPUT_V1_SIZE", CONTROL_INPUT_V1_SIZE as i64),
        ("HUMOTION_CONTROL_INPUT_V2_SIZE", CONTROL_INPUT_V2_SIZE as i64),
        ("HUMOTION_CONTROLLER_INFO_V1_SIZE", CONTROLLER_INFO_V1_SIZE as i64),
        ("HUMOTION_CONTROLLER_CAPABILITY_MOVING_OBSTACLES", CONTROLLER_CAPABILITY_MOVING_OBSTACLES as i64),
        ("HUMOTION_PLAN_OUTPUT_V1_SIZE", PLAN_OUTPUT_V1_SIZE as i64),
        ("HUMOTION_PLANNER_VTABLE_V1_SIZE", PLANNER_VTABLE_V1_SIZE as i64),
        ("HUMOTION_CAPABILITY_PIECES", CAPABILITY_PIECES as i64),
    ];
    for (name, value) in expected {
        assert_eq!(constant(name), *value, "{name}");
    }
    // Each capability bit is the one Capabilities::to_bits sets for that flag alone.
    let flags: [(&str, Capabilities); 8] = [
        ("HUMOTION_CAP_ORIENTATION", Capabilities { orientation: true, ..Default::default() }),
        ("HUMOTION_CAP_OBSTACLES", Capabilities { obstacles: true, ..Default::default() }),
        ("HUMOTION_CAP_VIA_POINTS", Capabilities { via_points: true, ..Default::default() }),
        ("HUMOTION_CAP_EXACT_GOAL", Capabilities { exact_goal: true, ..Default::default() }),
        ("HUMOTION_CAP_MOVING_START", Capabilities { moving_start: true, ..Default::default() }),
        ("HUMOTION_CAP_COLLISION_FREE", Capabilities { collision_free: true, ..Default::default() }),
        ("HUMOTION_CAP_ARM", Capabilities { arm: true, ..Default::default() }),
        ("HUMOTION_CAP_MOVING_OBSTACLES", Capabilities { moving_obstacles: true, ..Default::default() }),
    ];
    for (name, flag) in flags {
        assert_eq!(constant(name) as u64, flag.to_bits(), "{name}");
    }
}
