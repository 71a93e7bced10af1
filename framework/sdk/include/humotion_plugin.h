/* humotion's plugin ABI for C and C++: planner ABI v1 and controller ABI v1.
 *
 * The same definitions as framework/sdk/src/abi.rs; tests/plugin_header.rs compiles this
 * header as C11 and C++17 and compares every size, offset and constant with the Rust types.
 * The guide is docs/plugins.md; examples/c_planner/min_jerk.c is a complete planner.
 *
 * Rules of the ABI:
 * - A planner library exports `humotion_planner_v1` (returning its static table) and
 *   `humotion_plugin_abi_version` (returning HUMOTION_PLANNER_ABI_VERSION); a controller
 *   library `humotion_controller_v1` and `humotion_controller_abi_version`.
 * - Every struct and table starts with `struct_size`. Fields are only appended; a reader
 *   accepts any struct_size at least as large as the version it was built for.
 * - Strings cross as pointer + length (HmStr), UTF-8, never NUL-terminated.
 * - The host owns all output memory: samples and via points through the callbacks in
 *   HmPlanOutput, texts in the inline HmMessage buffers.
 * - No entry point may unwind or longjmp into the host, and none may keep a pointer the host
 *   passed in beyond the call, except the instance it returns.
 * - One instance is used by one thread at a time, but not always the same thread.
 * - Units are SI: metres, radians, seconds, newtons.
 */
#ifndef HUMOTION_PLUGIN_H
#define HUMOTION_PLUGIN_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define HUMOTION_PLANNER_ABI_VERSION 1u
#define HUMOTION_CONTROLLER_ABI_VERSION 1u
#define HUMOTION_PLANNER_ENTRY_SYMBOL "humotion_planner_v1"
#define HUMOTION_PLANNER_ABI_VERSION_SYMBOL "humotion_plugin_abi_version"
#define HUMOTION_CONTROLLER_ENTRY_SYMBOL "humotion_controller_v1"
#define HUMOTION_CONTROLLER_ABI_VERSION_SYMBOL "humotion_controller_abi_version"

/* Most degrees of freedom: x, y, z (m), then roll, pitch, yaw (rad). */
#define HUMOTION_MAX_DOFS 6
/* Bytes of an HmMessage. */
#define HUMOTION_MESSAGE_CAPACITY 2048
/* Longest plugin name (lowercase ASCII letters, digits, '_', starting with a letter). */
#define HUMOTION_MAX_NAME_LEN 64

/* Status codes every entry point returns. */
#define HUMOTION_STATUS_OK 0
#define HUMOTION_STATUS_NO_SOLUTION 1     /* valid request, no acceptable trajectory */
#define HUMOTION_STATUS_INVALID_REQUEST 2 /* the request was rejected */
#define HUMOTION_STATUS_INVALID_CONFIG 3  /* the parameters were rejected */
#define HUMOTION_STATUS_ALLOCATION 4      /* a host buffer could not be obtained */
#define HUMOTION_STATUS_PANIC 5           /* the plugin caught its own crash */
#define HUMOTION_STATUS_INTERNAL 6        /* any other failure */
#define HUMOTION_STATUS_ABI 7             /* a struct passed in was too small */

/* Capability bits of HmPlannerInfo.capabilities: what a planner promises. */
#define HUMOTION_CAP_ORIENTATION (1ull << 0)    /* plans 6 DoFs */
#define HUMOTION_CAP_OBSTACLES (1ull << 1)      /* takes obstacles into account */
#define HUMOTION_CAP_VIA_POINTS (1ull << 2)     /* passes forced via points */
#define HUMOTION_CAP_EXACT_GOAL (1ull << 3)     /* ends exactly (1e-9) at the goal state */
#define HUMOTION_CAP_MOVING_START (1ull << 4)   /* honours start velocity and acceleration */
#define HUMOTION_CAP_COLLISION_FREE (1ull << 5) /* guarantees the configured clearance */
#define HUMOTION_CAP_ARM (1ull << 6)            /* keeps the request's arm's links clear too */
#define HUMOTION_CAP_MOVING_OBSTACLES (1ull << 8) /* keeps clear of obstacles that move */
/* Not a promise about the motion but an output form: plan_pieces returns the trajectory as
 * exact cubic pieces (set only with a plan_pieces entry). */
#define HUMOTION_CAPABILITY_PIECES (1ull << 7)

/* Obstacle shapes of HmObstacle.kind. */
#define HUMOTION_OBSTACLE_SPHERE 1u      /* center, radius */
#define HUMOTION_OBSTACLE_BOX 2u         /* center, half_extents, rotation_rpy */
#define HUMOTION_OBSTACLE_CAPSULE 3u     /* a, b, radius */
#define HUMOTION_OBSTACLE_CONVEX_HULL 4u /* points, point_count */

/* Plan stages of HmPlanOutput.stage. */
#define HUMOTION_STAGE_DIRECT 0u         /* start to goal through forced via points only */
#define HUMOTION_STAGE_ONE_VIA_POINT 1u  /* one sampled via point per colliding leg */
#define HUMOTION_STAGE_TWO_VIA_POINTS 2u /* two sampled via points in a leg */
#define HUMOTION_STAGE_NOT_APPLICABLE 3u /* the planner does not use via points */

/* A borrowed UTF-8 string (not NUL-terminated). */
typedef struct HmStr {
    const uint8_t *ptr;
    size_t len;
} HmStr;

/* A message the plugin writes: `len` bytes of UTF-8 in `bytes`. */
typedef struct HmMessage {
    size_t len;
    uint8_t bytes[HUMOTION_MESSAGE_CAPACITY];
} HmMessage;

/* Position, velocity and acceleration of every DoF at one instant. */
typedef struct HmBoundaryState {
    double position[HUMOTION_MAX_DOFS];
    double velocity[HUMOTION_MAX_DOFS];
    double acceleration[HUMOTION_MAX_DOFS];
} HmBoundaryState;

/* One output sample; entries past the request's dof_count must be 0. */
typedef struct HmSample {
    double t; /* s since the start */
    double position[HUMOTION_MAX_DOFS];
    double velocity[HUMOTION_MAX_DOFS];
    double acceleration[HUMOTION_MAX_DOFS];
} HmSample;

/* One cubic piece of a trajectory: from `start` to the next piece's start (the last piece to
 * the request's duration), DoF d is c[0][d] + c[1][d] s + c[2][d] s^2 + c[3][d] s^3 with
 * s = t - start (s) and c = coefficients; DoFs past dof_count are 0. SI units. */
typedef struct HmPiece {
    double start;
    double coefficients[4][HUMOTION_MAX_DOFS];
} HmPiece;

/* A point the hand passes through at `time` (strictly inside (0, duration)). */
typedef struct HmViaPoint {
    double position[3];
    double time;
} HmViaPoint;

/* One obstacle; which fields matter depends on `kind`. */
typedef struct HmObstacle {
    uint32_t kind;
    double center[3];
    double half_extents[3];
    double rotation_rpy[3]; /* roll, pitch, yaw about fixed x, y, z, in that order */
    double a[3];
    double b[3];
    double radius;
    const double (*points)[3];
    size_t point_count;
} HmObstacle;

/* A link of the executing arm: every point within `radius` of the segment between the
 * origins of links `from` and `to`. */
typedef struct HmLinkCapsule {
    HmStr name;
    HmStr from;
    HmStr to;
    double radius; /* m */
} HmLinkCapsule;

/* The arm that will execute the plan (humotion_sdk::ArmDescription). */
typedef struct HmArm {
    size_t struct_size;
    HmStr urdf; /* URDF text */
    HmStr base_link;
    HmStr tip_link;
    size_t joint_count;           /* entries of start_posture and rest_posture */
    const double *start_posture;  /* joint positions when the motion starts */
    const double *rest_posture;   /* the posture the redundancy is pulled towards */
    const HmLinkCapsule *capsules;
    size_t capsule_count;
    double link_clearance; /* m every capsule keeps from every obstacle surface */
} HmArm;

/* A knot of a moving obstacle's piecewise-linear path: the whole shape's displacement (m)
 * from where it is written, at `time` (s since the start of the motion). */
typedef struct HmMotionKnot {
    double time;
    double offset[3];
} HmMotionKnot;

/* Where an obstacle is now: its displacement (m) from where it was described and its
   velocity (m/s), base frame. */
typedef struct HmObstacleState {
    double offset[3];
    double velocity[3];
} HmObstacleState;

/* HmObstacleMotion.kind */
#define HUMOTION_MOTION_FIXED 0u
#define HUMOTION_MOTION_VELOCITY 1u /* `velocity` (m/s) from t = 0, for all time */
#define HUMOTION_MOTION_PATH 2u     /* `knots`: linear between them, held before and after */

/* How one obstacle moves; which fields matter depends on `kind`. */
typedef struct HmObstacleMotion {
    uint32_t kind;
    double velocity[3];
    const HmMotionKnot *knots; /* times strictly increasing, >= 0 */
    size_t knot_count;
} HmObstacleMotion;

/* A planning request. The host has validated it (finite, within humotion_sdk::limits,
 * times and via points in order) before a plugin sees it. */
typedef struct HmPlanRequest {
    size_t struct_size;
    uint32_t dof_count; /* 3 or 6 */
    HmBoundaryState start;
    HmBoundaryState goal;
    double duration; /* s */
    double rate_hz;  /* samples: round(duration * rate_hz) + 1, the last at t = duration */
    const HmViaPoint *via_points;
    size_t via_point_count;
    const HmObstacle *obstacles;
    size_t obstacle_count;
    /* Appended in 0.1: read only when struct_size covers it (older hosts send
     * HUMOTION_PLAN_REQUEST_V1_SIZE bytes). NULL when the request describes no arm; set only
     * for planners that claim HUMOTION_CAP_ARM. */
    const HmArm *arm;
    /* Appended after `arm`: read only when struct_size covers it. obstacle_count motions,
     * one per obstacle in order, or NULL when no obstacle moves; non-NULL only for planners
     * that claim HUMOTION_CAP_MOVING_OBSTACLES. */
    const HmObstacleMotion *obstacle_motions;
} HmPlanRequest;

/* Bytes of HmPlanRequest before `arm` was appended. */
#define HUMOTION_PLAN_REQUEST_V1_SIZE offsetof(HmPlanRequest, arm)
/* Bytes of HmPlanRequest up to and including `arm`. */
#define HUMOTION_PLAN_REQUEST_ARM_SIZE offsetof(HmPlanRequest, obstacle_motions)

/* Host callbacks: a buffer of exactly `count` elements, or NULL (then return
 * HUMOTION_STATUS_ALLOCATION). A buffer stays valid until the plan call returns or the same
 * callback is called again; call each at most once per plan. */
typedef HmSample *(*HmAllocateSamples)(void *ctx, size_t count);
typedef HmViaPoint *(*HmAllocateViaPoints)(void *ctx, size_t count);
typedef HmPiece *(*HmAllocatePieces)(void *ctx, size_t count);

/* What a plan call writes besides the samples. */
typedef struct HmPlanOutput {
    size_t struct_size;
    void *ctx; /* pass to the callbacks */
    HmAllocateSamples allocate_samples;
    HmAllocateViaPoints allocate_via_points;
    uint32_t dof_count; /* out: the request's dof_count */
    uint32_t stage;     /* out: HUMOTION_STAGE_* */
    uint64_t candidates_evaluated;
    HmMessage message; /* out: why, when the status is not OK */
    /* Appended (read only when struct_size covers it): the pieces buffer of plan_pieces;
     * NULL in a plan call. */
    HmAllocatePieces allocate_pieces;
} HmPlanOutput;

/* Bytes of HmPlanOutput before `allocate_pieces` was appended: what older hosts send. */
#define HUMOTION_PLAN_OUTPUT_V1_SIZE offsetof(HmPlanOutput, allocate_pieces)

/* A planner's self-description. */
typedef struct HmPlannerInfo {
    size_t struct_size;
    uint64_t capabilities; /* HUMOTION_CAP_* */
    HmMessage description; /* one line for humans */
} HmPlannerInfo;

/* Arguments of `create`. */
typedef struct HmCreateArgs {
    size_t struct_size;
    HmStr params_toml; /* the plugin's parameter table as TOML text */
    HmStr base_dir;    /* directory for relative paths in the parameters */
    /* Where to write the key of a rejected parameter (may be NULL; read only when
     * struct_size covers it): the host then points at the line the user wrote it on. */
    HmMessage *error_key;
} HmCreateArgs;

/* The table a planner library exports through humotion_planner_v1. */
typedef struct HmPlannerVTable {
    size_t struct_size; /* sizeof(HmPlannerVTable) */
    uint32_t abi_version; /* HUMOTION_PLANNER_ABI_VERSION */
    HmStr name;    /* static; the library is libhumotion_<name>.so */
    HmStr version; /* static; shown by the host */
    /* Builds an instance from its parameters; on failure writes `error` and returns
     * HUMOTION_STATUS_INVALID_CONFIG (or another status). */
    int32_t (*create)(const HmCreateArgs *args, void **instance, HmMessage *error);
    void (*destroy)(void *instance);
    int32_t (*describe)(void *instance, HmPlannerInfo *info);
    /* Whether `request` can be planned, without planning it. */
    int32_t (*can_service)(void *instance, const HmPlanRequest *request, HmMessage *error);
    /* Plans `request`: allocate_samples once, fill every sample, set dof_count and stage. */
    int32_t (*plan)(void *instance, const HmPlanRequest *request, HmPlanOutput *output);
    /* Appended (may be NULL; a host reads it only when struct_size covers it and calls it
     * only when describe sets HUMOTION_CAPABILITY_PIECES): plans `request` as cubic pieces
     * through output->allocate_pieces instead of samples: the first piece starts at 0, starts
     * increase, the last ends at request->duration. Return HUMOTION_STATUS_ABI when
     * output->struct_size does not cover allocate_pieces. */
    int32_t (*plan_pieces)(void *instance, const HmPlanRequest *request, HmPlanOutput *output);
} HmPlannerVTable;

/* Bytes of HmPlannerVTable before `plan_pieces` was appended: what older plugins export. */
#define HUMOTION_PLANNER_VTABLE_V1_SIZE offsetof(HmPlannerVTable, plan_pieces)

/* ---- Controllers ---------------------------------------------------------------------- */

/* Arguments of `configure`: the robot, the scene and the parameters. */
typedef struct HmControllerSetup {
    size_t struct_size;
    HmStr params_toml;
    HmStr base_dir;
    HmStr urdf; /* robot model, URDF text */
    HmStr base_link;
    HmStr tip_link;
    const double *rest_posture; /* one value per joint */
    size_t rest_posture_count;
    const HmObstacle *obstacles; /* in the base frame */
    size_t obstacle_count;
    HmMessage *error_key; /* as HmCreateArgs.error_key */
} HmControllerSetup;

/* Joint positions and velocities of `dof_count` joints. */
typedef struct HmJointState {
    size_t dof_count;
    const double *position;
    const double *velocity;
} HmJointState;

/* One control period's input. */
typedef struct HmControlInput {
    size_t struct_size;
    double time;   /* s since activation */
    double period; /* s */
    HmJointState state;
    HmSample reference; /* the reference hand state at `time` */
    uint32_t reference_dofs; /* 3: hold the orientation from activation; 6: track it */
    /* Appended: `state.dof_count` joint positions for the redundancy to follow, or NULL.
       Hosts that send HUMOTION_CONTROL_INPUT_V1_SIZE bytes do not have it. */
    const double *posture_reference;
    /* Appended: `obstacle_state_count` states of the configured obstacles (their displacement
       from where they were configured and their velocity, base frame), or NULL while they
       stand where they were configured. Sent only to a controller whose describe sets
       HUMOTION_CONTROLLER_CAPABILITY_MOVING_OBSTACLES; hosts that send
       HUMOTION_CONTROL_INPUT_V2_SIZE bytes do not have it. */
    const HmObstacleState *obstacle_states;
    size_t obstacle_state_count;
} HmControlInput;

/* Bytes of HmControlInput before `posture_reference` was appended. */
#define HUMOTION_CONTROL_INPUT_V1_SIZE offsetof(HmControlInput, posture_reference)
/* Bytes of HmControlInput before `obstacle_states` was appended. */
#define HUMOTION_CONTROL_INPUT_V2_SIZE offsetof(HmControlInput, obstacle_states)

/* HmControllerInfo.capabilities: the controller reads HmControlInput.obstacle_states. */
#define HUMOTION_CONTROLLER_CAPABILITY_MOVING_OBSTACLES (1ull << 0)

/* A controller's self-description. */
typedef struct HmControllerInfo {
    size_t struct_size;
    HmMessage description;
    /* Appended: HUMOTION_CONTROLLER_CAPABILITY_* bits. The host sets it to 0; write it only
       when struct_size >= sizeof(HmControllerInfo). */
    uint64_t capabilities;
} HmControllerInfo;

/* Bytes of HmControllerInfo before `capabilities` was appended. */
#define HUMOTION_CONTROLLER_INFO_V1_SIZE offsetof(HmControllerInfo, capabilities)

/* The table a controller library exports through humotion_controller_v1. */
typedef struct HmControllerVTable {
    size_t struct_size;
    uint32_t abi_version; /* HUMOTION_CONTROLLER_ABI_VERSION */
    HmStr name;
    HmStr version;
    int32_t (*configure)(const HmControllerSetup *setup, void **instance, HmMessage *error);
    void (*destroy)(void *instance);
    int32_t (*describe)(void *instance, HmControllerInfo *info);
    int32_t (*activate)(void *instance, const HmJointState *state, HmMessage *error);
    /* Writes `torque_count` joint torques (N m or N) for one period. */
    int32_t (*update)(void *instance, const HmControlInput *input, double *torques, size_t torque_count,
                      HmMessage *error);
    void (*deactivate)(void *instance);
} HmControllerVTable;

/* Entry points a plugin library defines (one kind or both). */
typedef const HmPlannerVTable *(*HmPlannerEntry)(void);
typedef const HmControllerVTable *(*HmControllerEntry)(void);
typedef uint32_t (*HmAbiVersionFn)(void);

#ifdef __cplusplus
#define HUMOTION_PLUGIN_ASSERT(c, m) static_assert(c, m)
#else
#define HUMOTION_PLUGIN_ASSERT(c, m) _Static_assert(c, m)
#endif
/* The layouts of x86-64 and AArch64 Linux; tests/plugin_header.rs checks every field. */
HUMOTION_PLUGIN_ASSERT(sizeof(HmMessage) == 2056, "HmMessage is 2056 bytes");
HUMOTION_PLUGIN_ASSERT(sizeof(HmSample) == 152, "HmSample is 152 bytes");
HUMOTION_PLUGIN_ASSERT(sizeof(HmObstacle) == 152, "HmObstacle is 152 bytes");
HUMOTION_PLUGIN_ASSERT(sizeof(HmPiece) == 200, "HmPiece is 200 bytes");
HUMOTION_PLUGIN_ASSERT(sizeof(HmPlannerVTable) == 96, "HmPlannerVTable is 96 bytes");
HUMOTION_PLUGIN_ASSERT(sizeof(HmObstacleMotion) == 48, "HmObstacleMotion is 48 bytes");

/* Copies `text` (NUL-terminated) into `message`, truncated to its capacity. */
static inline void hm_message_set(HmMessage *message, const char *text) {
    size_t n = 0;
    if (!message) return;
    while (text[n] && n < HUMOTION_MESSAGE_CAPACITY) {
        message->bytes[n] = (uint8_t)text[n];
        n++;
    }
    message->len = n;
}

/* An HmStr over a string literal. */
#define HM_STR(literal) {(const uint8_t *)(literal), sizeof(literal) - 1}

#ifdef __cplusplus
}
#endif

#endif /* HUMOTION_PLUGIN_H */
