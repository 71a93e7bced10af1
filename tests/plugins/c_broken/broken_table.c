/* A planner plugin written in C whose function table is broken on purpose, one way per
 * build (-DBROKEN_NAME, -DBROKEN_PLAN, -DBROKEN_SIZE, -DBROKEN_UTF8,
 * -DBROKEN_RULE: a name against humotion_sdk::naming; -DCRASH_IN_PLAN: a valid
 * table whose plan crashes, for check-plugin). The host must refuse
 * each with a message, never call through it. Built by tests/hostile.rs with the system C
 * compiler. Layout: HmPlannerVTable of humotion's planner ABI v1 (framework/sdk/src/abi.rs). */
#include <stddef.h>
#include <stdint.h>

typedef struct { const uint8_t *ptr; size_t len; } HmStr;

static int32_t create(const void *args, void **instance, void *error) {
    (void)args; (void)error;
    *instance = (void *)1;
    return 0;
}
static void destroy(void *instance) { (void)instance; }
static int32_t describe(void *instance, void *info) { (void)instance; (void)info; return 0; }
static int32_t can_service(void *instance, const void *request, void *error) {
    (void)instance; (void)request; (void)error;
    return 0;
}
__attribute__((unused)) static int32_t plan(void *instance, const void *request, void *output) {
    (void)instance; (void)request; (void)output;
#ifdef CRASH_IN_PLAN
    *(volatile int *)(uintptr_t)instance = 0; /* instance is (void *)1: a segmentation fault */
#endif
    return 0;
}

typedef struct {
    size_t struct_size;
    uint32_t abi_version;
    HmStr name;
    HmStr version;
    int32_t (*create)(const void *, void **, void *);
    void (*destroy)(void *);
    int32_t (*describe)(void *, void *);
    int32_t (*can_service)(void *, const void *, void *);
    int32_t (*plan)(void *, const void *, void *);
} HmPlannerVTable;

static const HmPlannerVTable TABLE = {
#ifdef BROKEN_SIZE
    .struct_size = 16,
#else
    .struct_size = sizeof(HmPlannerVTable),
#endif
    .abi_version = 1,
#ifdef BROKEN_NAME
    .name = { NULL, 6 },
#elif defined(BROKEN_UTF8)
    .name = { (const uint8_t *)"bad\xff", 4 },
#elif defined(BROKEN_RULE)
    .name = { (const uint8_t *)"Broken-1", 8 },
#else
    .name = { (const uint8_t *)"broken", 6 },
#endif
    .version = { (const uint8_t *)"0.0.1", 5 },
    .create = create,
    .destroy = destroy,
    .describe = describe,
    .can_service = can_service,
#ifdef BROKEN_PLAN
    .plan = NULL,
#else
    .plan = plan,
#endif
};

const HmPlannerVTable *humotion_planner_v1(void) { return &TABLE; }
uint32_t humotion_plugin_abi_version(void) { return 1; }
