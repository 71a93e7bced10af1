/* Prints every size, offset and constant of humotion_plugin.h; tests/plugin_header.rs
 * compares the output with the Rust definitions in humotion_sdk::abi. */
#include <stdio.h>

#include "humotion_plugin.h"

#define SIZE(type) printf("%s %zu\n", #type, sizeof(type))
#define FIELD(type, field) printf("%s.%s %zu\n", #type, #field, offsetof(type, field))
#define CONSTANT(name) printf("%s %lld\n", #name, (long long)(name))

int main(void) {
    SIZE(HmStr); FIELD(HmStr, ptr); FIELD(HmStr, len);
    SIZE(HmMessage); FIELD(HmMessage, len); FIELD(HmMessage, bytes);
    SIZE(HmBoundaryState); FIELD(HmBoundaryState, position); FIELD(HmBoundaryState, velocity);
    FIELD(HmBoundaryState, acceleration);
    SIZE(HmSample); FIELD(HmSample, t); FIELD(HmSample, position); FIELD(HmSample, velocity);
    FIELD(HmSample, acceleration);
    SIZE(HmPiece); FIELD(HmPiece, start); FIELD(HmPiece, coefficients);
    SIZE(HmViaPoint); FIELD(HmViaPoint, position); FIELD(HmViaPoint, time);
    SIZE(HmObstacle); FIELD(HmObstacle, kind); FIELD(HmObstacle, center); FIELD(HmObstacle, half_extents);
    FIELD(HmObstacle, rotation_rpy); FIELD(HmObstacle, a); FIELD(HmObstacle, b); FIELD(HmObstacle, radius);
    FIELD(HmObstacle, points); FIELD(HmObstacle, point_count);
    SIZE(HmPlanRequest); FIELD(HmPlanRequest, struct_size); FIELD(HmPlanRequest, dof_count);
    FIELD(HmPlanRequest, start); FIELD(HmPlanRequest, goal); FIELD(HmPlanRequest, duration);
    FIELD(HmPlanRequest, rate_hz); FIELD(HmPlanRequest, via_points); FIELD(HmPlanRequest, via_point_count);
    FIELD(HmPlanRequest, obstacles); FIELD(HmPlanRequest, obstacle_count); FIELD(HmPlanRequest, arm);
    FIELD(HmPlanRequest, obstacle_motions);
    SIZE(HmMotionKnot); FIELD(HmMotionKnot, time); FIELD(HmMotionKnot, offset);
    SIZE(HmObstacleMotion); FIELD(HmObstacleMotion, kind); FIELD(HmObstacleMotion, velocity);
    FIELD(HmObstacleMotion, knots); FIELD(HmObstacleMotion, knot_count);
    SIZE(HmLinkCapsule); FIELD(HmLinkCapsule, name); FIELD(HmLinkCapsule, from); FIELD(HmLinkCapsule, to);
    FIELD(HmLinkCapsule, radius);
    SIZE(HmArm); FIELD(HmArm, struct_size); FIELD(HmArm, urdf); FIELD(HmArm, base_link); FIELD(HmArm, tip_link);
    FIELD(HmArm, joint_count); FIELD(HmArm, start_posture); FIELD(HmArm, rest_posture);
    FIELD(HmArm, capsules); FIELD(HmArm, capsule_count); FIELD(HmArm, link_clearance);
    SIZE(HmPlanOutput); FIELD(HmPlanOutput, struct_size); FIELD(HmPlanOutput, ctx);
    FIELD(HmPlanOutput, allocate_samples); FIELD(HmPlanOutput, allocate_via_points);
    FIELD(HmPlanOutput, dof_count); FIELD(HmPlanOutput, stage); FIELD(HmPlanOutput, candidates_evaluated);
    FIELD(HmPlanOutput, message); FIELD(HmPlanOutput, allocate_pieces);
    SIZE(HmPlannerInfo); FIELD(HmPlannerInfo, struct_size); FIELD(HmPlannerInfo, capabilities);
    FIELD(HmPlannerInfo, description);
    SIZE(HmCreateArgs); FIELD(HmCreateArgs, struct_size); FIELD(HmCreateArgs, params_toml);
    FIELD(HmCreateArgs, base_dir); FIELD(HmCreateArgs, error_key);
    SIZE(HmPlannerVTable); FIELD(HmPlannerVTable, struct_size); FIELD(HmPlannerVTable, abi_version);
    FIELD(HmPlannerVTable, name); FIELD(HmPlannerVTable, version); FIELD(HmPlannerVTable, create);
    FIELD(HmPlannerVTable, destroy); FIELD(HmPlannerVTable, describe); FIELD(HmPlannerVTable, can_service);
    FIELD(HmPlannerVTable, plan); FIELD(HmPlannerVTable, plan_pieces);
    SIZE(HmControllerSetup); FIELD(HmControllerSetup, struct_size); FIELD(HmControllerSetup, params_toml);
    FIELD(HmControllerSetup, base_dir); FIELD(HmControllerSetup, urdf); FIELD(HmControllerSetup, base_link);
    FIELD(HmControllerSetup, tip_link); FIELD(HmControllerSetup, rest_posture);
    FIELD(HmControllerSetup, rest_posture_count); FIELD(HmControllerSetup, obstacles);
    FIELD(HmControllerSetup, obstacle_count); FIELD(HmControllerSetup, error_key);
    SIZE(HmJointState); FIELD(HmJointState, dof_count); FIELD(HmJointState, position);
    FIELD(HmJointState, velocity);
    SIZE(HmControlInput); FIELD(HmControlInput, struct_size); FIELD(HmControlInput, time);
    FIELD(HmControlInput, period); FIELD(HmControlInput, state); FIELD(HmControlInput, reference);
    FIELD(HmControlInput, reference_dofs);
    FIELD(HmControlInput, posture_reference); FIELD(HmControlInput, obstacle_states);
    FIELD(HmControlInput, obstacle_state_count);
    SIZE(HmObstacleState); FIELD(HmObstacleState, offset); FIELD(HmObstacleState, velocity);
    SIZE(HmControllerInfo); FIELD(HmControllerInfo, struct_size); FIELD(HmControllerInfo, description);
    FIELD(HmControllerInfo, capabilities);
    SIZE(HmControllerVTable); FIELD(HmControllerVTable, struct_size); FIELD(HmControllerVTable, abi_version);
    FIELD(HmControllerVTable, name); FIELD(HmControllerVTable, version); FIELD(HmControllerVTable, configure);
    FIELD(HmControllerVTable, destroy); FIELD(HmControllerVTable, describe); FIELD(HmControllerVTable, activate);
    FIELD(HmControllerVTable, update); FIELD(HmControllerVTable, deactivate);
    CONSTANT(HUMOTION_PLANNER_ABI_VERSION); CONSTANT(HUMOTION_CONTROLLER_ABI_VERSION);
    CONSTANT(HUMOTION_MAX_DOFS); CONSTANT(HUMOTION_MESSAGE_CAPACITY); CONSTANT(HUMOTION_MAX_NAME_LEN);
    CONSTANT(HUMOTION_STATUS_OK); CONSTANT(HUMOTION_STATUS_NO_SOLUTION); CONSTANT(HUMOTION_STATUS_INVALID_REQUEST);
    CONSTANT(HUMOTION_STATUS_INVALID_CONFIG); CONSTANT(HUMOTION_STATUS_ALLOCATION); CONSTANT(HUMOTION_STATUS_PANIC);
    CONSTANT(HUMOTION_STATUS_INTERNAL); CONSTANT(HUMOTION_STATUS_ABI);
    CONSTANT(HUMOTION_CAP_ORIENTATION); CONSTANT(HUMOTION_CAP_OBSTACLES); CONSTANT(HUMOTION_CAP_VIA_POINTS);
    CONSTANT(HUMOTION_CAP_EXACT_GOAL); CONSTANT(HUMOTION_CAP_MOVING_START); CONSTANT(HUMOTION_CAP_COLLISION_FREE);
    CONSTANT(HUMOTION_CAP_ARM); CONSTANT(HUMOTION_CAP_MOVING_OBSTACLES); CONSTANT(HUMOTION_PLAN_REQUEST_V1_SIZE);
    CONSTANT(HUMOTION_PLAN_REQUEST_ARM_SIZE); CONSTANT(HUMOTION_MOTION_FIXED); CONSTANT(HUMOTION_MOTION_VELOCITY);
    CONSTANT(HUMOTION_MOTION_PATH);
    CONSTANT(HUMOTION_CONTROL_INPUT_V1_SIZE); CONSTANT(HUMOTION_CONTROL_INPUT_V2_SIZE);
    CONSTANT(HUMOTION_CONTROLLER_INFO_V1_SIZE); CONSTANT(HUMOTION_CONTROLLER_CAPABILITY_MOVING_OBSTACLES);
    CONSTANT(HUMOTION_PLAN_OUTPUT_V1_SIZE);
    CONSTANT(HUMOTION_PLANNER_VTABLE_V1_SIZE); CONSTANT(HUMOTION_CAPABILITY_PIECES);
    CONSTANT(HUMOTION_OBSTACLE_SPHERE); CONSTANT(HUMOTION_OBSTACLE_BOX); CONSTANT(HUMOTION_OBSTACLE_CAPSULE);
    CONSTANT(HUMOTION_OBSTACLE_CONVEX_HULL);
    CONSTANT(HUMOTION_STAGE_DIRECT); CONSTANT(HUMOTION_STAGE_ONE_VIA_POINT); CONSTANT(HUMOTION_STAGE_TWO_VIA_POINTS);
    CONSTANT(HUMOTION_STAGE_NOT_APPLICABLE);
    printf("symbols %s %s %s %s\n", HUMOTION_PLANNER_ENTRY_SYMBOL, HUMOTION_PLANNER_ABI_VERSION_SYMBOL,
           HUMOTION_CONTROLLER_ENTRY_SYMBOL, HUMOTION_CONTROLLER_ABI_VERSION_SYMBOL);
    return 0;
}
