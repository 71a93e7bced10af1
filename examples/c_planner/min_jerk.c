/* A humotion planner plugin in C: minimum-jerk motion (Flash & Hogan 1985) for 3 or 6 DoFs,
 * through forced via points.
 *
 * Each DoF is planned on its own. Without via points it is the quintic that meets the start
 * and goal position, velocity and acceleration. With via points (positions only, so for the
 * x, y, z DoFs) it is the piecewise quintic through them that minimises the integral of the
 * squared jerk: Flash and Hogan's via-point solution, whose velocity and acceleration at each
 * via point are free and whose jerk and snap are continuous there (C4). Those conditions are
 * a block-tridiagonal system in the via points' (velocity, acceleration), solved here in O(m).
 *
 * Build:  cc -std=c11 -O2 -fPIC -shared -I framework/sdk/include \
 *            -o libhumotion_min_jerk.so examples/c_planner/min_jerk.c -lm
 * Use:    plugin = "min_jerk" with the library in HUMOTION_PLUGIN_PATH, or
 *         plugin = "./libhumotion_min_jerk.so"; check: humotion check-plugin LIBRARY.
 * It takes no parameters and rejects any, naming the key. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "humotion_plugin.h"

/* The most samples a request may ask for (humotion_sdk::PlanRequest::MAX_SAMPLES). */
#define MAX_SAMPLES 50000000.0

typedef struct {
    int unused; /* no parameters: an instance only marks a successful create */
} MinJerk;

/* ---- parameters ------------------------------------------------------------------------ */

static int32_t create(const HmCreateArgs *args, void **instance, HmMessage *error) {
    if (!args || !instance) {
        hm_message_set(error, "create called with a null pointer");
        return HUMOTION_STATUS_INTERNAL;
    }
    if (args->struct_size < offsetof(HmCreateArgs, error_key)) {
        hm_message_set(error, "create arguments are smaller than planner ABI v1 requires");
        return HUMOTION_STATUS_ABI;
    }
    HmMessage *key_slot =
        args->struct_size >= offsetof(HmCreateArgs, error_key) + sizeof(HmMessage *) ? args->error_key : NULL;
    /* The parameters are TOML; this planner has none, so any key (or table) is an error.
     * Blank lines and comments are fine. */
    const uint8_t *text = args->params_toml.ptr;
    size_t len = args->params_toml.len, i = 0;
    while (i < len) {
        size_t end = i;
        while (end < len && text[end] != '\n') end++;
        size_t a = i, b = end;
        while (a < b && (text[a] == ' ' || text[a] == '\t' || text[a] == '\r')) a++;
        if (a < b && text[a] != '#') {
            /* The key: up to '=' (or the table name inside brackets), without blanks/quotes. */
            size_t k = a;
            while (k < b && (text[k] == '[' || text[k] == '"' || text[k] == ' ')) k++;
            size_t k_end = k;
            while (k_end < b && text[k_end] != '=' && text[k_end] != ']' && text[k_end] != '"' &&
                   text[k_end] != ' ' && text[k_end] != '\t')
                k_end++;
            if (key_slot) {
                size_t n = k_end - k < HUMOTION_MESSAGE_CAPACITY ? k_end - k : HUMOTION_MESSAGE_CAPACITY;
                memcpy(key_slot->bytes, text + k, n);
                key_slot->len = n;
            }
            hm_message_set(error, "unknown parameter: min_jerk takes no parameters");
            return HUMOTION_STATUS_INVALID_CONFIG;
        }
        i = end + 1;
    }
    MinJerk *planner = (MinJerk *)calloc(1, sizeof *planner);
    if (!planner) {
        hm_message_set(error, "out of memory");
        return HUMOTION_STATUS_ALLOCATION;
    }
    *instance = planner;
    return HUMOTION_STATUS_OK;
}

static void destroy(void *instance) { free(instance); }

static int32_t describe(void *instance, HmPlannerInfo *info) {
    if (!instance || !info || info->struct_size < sizeof(HmPlannerInfo)) return HUMOTION_STATUS_ABI;
    info->capabilities =
        HUMOTION_CAP_ORIENTATION | HUMOTION_CAP_VIA_POINTS | HUMOTION_CAP_EXACT_GOAL | HUMOTION_CAP_MOVING_START;
    hm_message_set(&info->description,
                   "minimum-jerk quintics (Flash & Hogan 1985) through via points, written in C");
    return HUMOTION_STATUS_OK;
}

/* ---- requests -------------------------------------------------------------------------- */

static int finite_all(const double *v, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* Samples of a request: one per 1/rate_hz and one at exactly the duration
 * (humotion_sdk::PlanRequest::sample_count). */
static double sample_steps(const HmPlanRequest *r) {
    double steps = r->duration * r->rate_hz;
    double rounded = round(steps);
    return fabs(steps - rounded) < 1e-9 * (steps > 1.0 ? steps : 1.0) ? rounded : ceil(steps);
}

/* Why the request cannot be planned, or NULL. The host validates requests before a plugin
 * sees them; a plugin checks again because other callers may not. */
static const char *request_problem(const HmPlanRequest *r) {
    if (r->struct_size < sizeof(HmPlanRequest)) return "request struct smaller than planner ABI v1 requires";
    if (r->dof_count != 3 && r->dof_count != 6) return "dof_count must be 3 or 6";
    if (!finite_all(r->start.position, 18) || !finite_all(r->goal.position, 18))
        return "start and goal must be finite numbers";
    if (!(isfinite(r->duration) && r->duration > 0.0)) return "duration must be a finite number of seconds > 0";
    if (!(isfinite(r->rate_hz) && r->rate_hz > 0.0)) return "rate_hz must be a finite number > 0";
    double steps = sample_steps(r);
    if (!(steps >= 1.0 && steps + 1.0 <= MAX_SAMPLES)) return "the request asks for too few or too many samples";
    if (r->obstacle_count > 0) return "min_jerk does not avoid obstacles";
    if (r->via_point_count > 0 && !r->via_points) return "via_points is null";
    double previous = 0.0;
    for (size_t i = 0; i < r->via_point_count; i++) {
        const HmViaPoint *v = &r->via_points[i];
        if (!finite_all(v->position, 3) || !isfinite(v->time)) return "via points must be finite";
        if (!(v->time > previous && v->time < r->duration))
            return "via point times must increase strictly inside (0, duration)";
        previous = v->time;
    }
    return NULL;
}

static int32_t can_service(void *instance, const HmPlanRequest *request, HmMessage *error) {
    if (!instance || !request) {
        hm_message_set(error, "can_service called with a null pointer");
        return HUMOTION_STATUS_INTERNAL;
    }
    const char *problem = request_problem(request);
    if (problem) {
        hm_message_set(error, problem);
        return HUMOTION_STATUS_INVALID_REQUEST;
    }
    return HUMOTION_STATUS_OK;
}

/* ---- minimum jerk ---------------------------------------------------------------------- */

/* The state of one DoF at a knot (start, via points, goal). */
typedef struct {
    double t, p, v, a;
} Knot;

/* Solves the 2x2 system m x = rhs (m row-major). */
static void solve2(const double m[4], const double rhs[2], double out[2]) {
    double det = m[0] * m[3] - m[1] * m[2];
    out[0] = (m[3] * rhs[0] - m[1] * rhs[1]) / det;
    out[1] = (m[0] * rhs[1] - m[2] * rhs[0]) / det;
}

static void solve2x2(const double m[4], const double rhs[4], double out[4]) {
    /* M X = R for 2x2 X (row-major), column by column. */
    double c0[2] = {rhs[0], rhs[2]}, c1[2] = {rhs[1], rhs[3]}, x0[2], x1[2];
    solve2(m, c0, x0);
    solve2(m, c1, x1);
    out[0] = x0[0];
    out[1] = x1[0];
    out[2] = x0[1];
    out[3] = x1[1];
}

/* Chooses (v, a) at the interior knots 1..n-2 so that jerk and snap are continuous: the
 * minimum-jerk path through the knots' positions. A quintic segment of length h with end
 * states (p0, v0, a0), (p1, v1, a1) and D = p1 - p0 has
 *   jerk at 0: 60D/h^3 - (36 v0 + 24 v1)/h^2 - (9 a0 - 3 a1)/h
 *   jerk at h: 60D/h^3 - (24 v0 + 36 v1)/h^2 + (9 a1 - 3 a0)/h
 *   snap at 0: -360D/h^4 + (192 v0 + 168 v1)/h^3 + (36 a0 - 24 a1)/h^2
 *   snap at h: 360D/h^4 - (168 v0 + 192 v1)/h^3 + (36 a1 - 24 a0)/h^2
 * and equating them across knot k, between segments L (length hl) and R (length hr), gives
 * with u = (v, a):
 *   A_k u_{k-1} + B_k u_k + C_k u_{k+1} = d_k
 * solved by block Thomas elimination (2x2 blocks). `work` holds 6 doubles per knot. */
static void min_jerk_knots(Knot *knot, size_t n, double *work) {
    if (n < 3) return;
    size_t m = n - 2;
    double *cp = work;         /* C'_k, 4 per knot */
    double *dp = work + 4 * m; /* d'_k, 2 per knot */
    for (size_t j = 0; j < m; j++) {
        size_t k = j + 1;
        double hl = knot[k].t - knot[k - 1].t, hr = knot[k + 1].t - knot[k].t;
        double dl = knot[k].p - knot[k - 1].p, dr = knot[k + 1].p - knot[k].p;
        double hl2 = hl * hl, hl3 = hl2 * hl, hl4 = hl3 * hl, hr2 = hr * hr, hr3 = hr2 * hr, hr4 = hr3 * hr;
        /* Row 0: jerk continuity; row 1: snap continuity. */
        double a_blk[4] = {-24.0 / hl2, -3.0 / hl, -168.0 / hl3, -24.0 / hl2};
        double b_blk[4] = {-36.0 / hl2 + 36.0 / hr2, 9.0 / hl + 9.0 / hr, -192.0 / hl3 - 192.0 / hr3,
                           36.0 / hl2 - 36.0 / hr2};
        double c_blk[4] = {24.0 / hr2, -3.0 / hr, -168.0 / hr3, 24.0 / hr2};
        double d[2] = {-60.0 * dl / hl3 + 60.0 * dr / hr3, -360.0 * dl / hl4 - 360.0 * dr / hr4};
        if (j == 0) { /* the start state is known */
            d[0] -= a_blk[0] * knot[0].v + a_blk[1] * knot[0].a;
            d[1] -= a_blk[2] * knot[0].v + a_blk[3] * knot[0].a;
        } else { /* eliminate u_{k-1}: B -= A C'_{k-1}, d -= A d'_{k-1} */
            const double *c = cp + 4 * (j - 1), *e = dp + 2 * (j - 1);
            double b2[4] = {b_blk[0] - (a_blk[0] * c[0] + a_blk[1] * c[2]),
                            b_blk[1] - (a_blk[0] * c[1] + a_blk[1] * c[3]),
                            b_blk[2] - (a_blk[2] * c[0] + a_blk[3] * c[2]),
                            b_blk[3] - (a_blk[2] * c[1] + a_blk[3] * c[3])};
            memcpy(b_blk, b2, sizeof b2);
            d[0] -= a_blk[0] * e[0] + a_blk[1] * e[1];
            d[1] -= a_blk[2] * e[0] + a_blk[3] * e[1];
        }
        if (j == m - 1) { /* the goal state is known */
            d[0] -= c_blk[0] * knot[n - 1].v + c_blk[1] * knot[n - 1].a;
            d[1] -= c_blk[2] * knot[n - 1].v + c_blk[3] * knot[n - 1].a;
            memset(c_blk, 0, sizeof c_blk);
        }
        solve2x2(b_blk, c_blk, cp + 4 * j);
        solve2(b_blk, d, dp + 2 * j);
    }
    for (size_t j = m; j-- > 0;) {
        size_t k = j + 1;
        const double *c = cp + 4 * j, *e = dp + 2 * j;
        double vn = j + 1 < m ? knot[k + 1].v : 0.0, an = j + 1 < m ? knot[k + 1].a : 0.0;
        knot[k].v = e[0] - (c[0] * vn + c[1] * an);
        knot[k].a = e[1] - (c[2] * vn + c[3] * an);
    }
}

/* Position, velocity and acceleration at t of the quintic between knots k0 and k1, from the
 * quintic Hermite basis in s = (t - t0) / h: exact at s = 0 and s = 1. */
static void quintic(const Knot *k0, const Knot *k1, double t, double out[3]) {
    double h = k1->t - k0->t, s = (t - k0->t) / h;
    double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
    double h0 = 1 - 10 * s3 + 15 * s4 - 6 * s5, h1 = 10 * s3 - 15 * s4 + 6 * s5;
    double h2 = s - 6 * s3 + 8 * s4 - 3 * s5, h3 = -4 * s3 + 7 * s4 - 3 * s5;
    double h4 = (s2 - 3 * s3 + 3 * s4 - s5) / 2, h5 = (s3 - 2 * s4 + s5) / 2;
    double d0 = -30 * s2 + 60 * s3 - 30 * s4;
    double d2 = 1 - 18 * s2 + 32 * s3 - 15 * s4, d3 = -12 * s2 + 28 * s3 - 15 * s4;
    double d4 = (2 * s - 9 * s2 + 12 * s3 - 5 * s4) / 2, d5 = (3 * s2 - 8 * s3 + 5 * s4) / 2;
    double e0 = -60 * s + 180 * s2 - 120 * s3;
    double e2 = -36 * s + 96 * s2 - 60 * s3, e3 = -24 * s + 84 * s2 - 60 * s3;
    double e4 = (2 - 18 * s + 36 * s2 - 20 * s3) / 2, e5 = (6 * s - 24 * s2 + 20 * s3) / 2;
    out[0] = k0->p * h0 + k1->p * h1 + h * (k0->v * h2 + k1->v * h3) + h * h * (k0->a * h4 + k1->a * h5);
    out[1] = (k1->p - k0->p) * -d0 / h + k0->v * d2 + k1->v * d3 + h * (k0->a * d4 + k1->a * d5);
    out[2] = (k1->p - k0->p) * -e0 / (h * h) + (k0->v * e2 + k1->v * e3) / h + k0->a * e4 + k1->a * e5;
}

static int32_t plan(void *instance, const HmPlanRequest *r, HmPlanOutput *out) {
    if (!out || out->struct_size < sizeof(HmPlanOutput)) return HUMOTION_STATUS_ABI;
    if (!instance || !r) {
        hm_message_set(&out->message, "plan called with a null pointer");
        return HUMOTION_STATUS_INTERNAL;
    }
    const char *problem = request_problem(r);
    if (problem) {
        hm_message_set(&out->message, problem);
        return HUMOTION_STATUS_INVALID_REQUEST;
    }
    size_t vias = r->via_point_count, knots = vias + 2;
    size_t count = (size_t)sample_steps(r) + 1;
    /* Per position DoF: its knots; then the elimination's workspace. */
    Knot *knot = (Knot *)malloc(3 * knots * sizeof(Knot));
    double *work = (double *)malloc(6 * knots * sizeof(double));
    HmSample *samples = out->allocate_samples(out->ctx, count);
    if (!knot || !work || !samples) {
        free(knot);
        free(work);
        hm_message_set(&out->message, samples ? "out of memory" : "the host could not provide the sample buffer");
        return HUMOTION_STATUS_ALLOCATION;
    }
    for (size_t d = 0; d < 3; d++) {
        Knot *k = knot + d * knots;
        k[0] = (Knot){0.0, r->start.position[d], r->start.velocity[d], r->start.acceleration[d]};
        for (size_t i = 0; i < vias; i++) k[i + 1] = (Knot){r->via_points[i].time, r->via_points[i].position[d], 0, 0};
        k[knots - 1] = (Knot){r->duration, r->goal.position[d], r->goal.velocity[d], r->goal.acceleration[d]};
        min_jerk_knots(k, knots, work);
    }
    size_t segment = 0; /* the position DoFs' segment of the current sample */
    for (size_t i = 0; i < count; i++) {
        HmSample *s = &samples[i];
        double t = i + 1 >= count ? r->duration : (double)i / r->rate_hz;
        memset(s, 0, sizeof *s);
        s->t = t;
        while (segment + 2 < knots && t > knot[segment + 1].t) segment++;
        for (size_t d = 0; d < r->dof_count; d++) {
            double state[3];
            if (d < 3) {
                const Knot *k = knot + d * knots + segment;
                quintic(k, k + 1, t, state);
            } else { /* orientation: one quintic from start to goal */
                Knot k0 = {0.0, r->start.position[d], r->start.velocity[d], r->start.acceleration[d]};
                Knot k1 = {r->duration, r->goal.position[d], r->goal.velocity[d], r->goal.acceleration[d]};
                quintic(&k0, &k1, t, state);
            }
            s->position[d] = state[0];
            s->velocity[d] = state[1];
            s->acceleration[d] = state[2];
        }
    }
    free(knot);
    free(work);
    /* The trajectory's via points, for the host's report. */
    if (vias > 0) {
        HmViaPoint *report = out->allocate_via_points(out->ctx, vias);
        if (!report) {
            hm_message_set(&out->message, "the host could not provide the via-point buffer");
            return HUMOTION_STATUS_ALLOCATION;
        }
        memcpy(report, r->via_points, vias * sizeof *report);
    }
    out->dof_count = r->dof_count;
    out->stage = HUMOTION_STAGE_DIRECT;
    out->candidates_evaluated = 1;
    return HUMOTION_STATUS_OK;
}

/* ---- the table ------------------------------------------------------------------------- */

static const HmPlannerVTable TABLE = {
    sizeof(HmPlannerVTable),
    HUMOTION_PLANNER_ABI_VERSION,
    HM_STR("min_jerk"),
    HM_STR("0.1.0"),
    create,
    destroy,
    describe,
    can_service,
    plan,
    /* A minimum-jerk motion is a quintic, not a cubic: no exact pieces to offer. */
    NULL,
};

const HmPlannerVTable *humotion_planner_v1(void) { return &TABLE; }
uint32_t humotion_plugin_abi_version(void) { return HUMOTION_PLANNER_ABI_VERSION; }
