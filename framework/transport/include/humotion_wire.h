/* humotion's wire format, for C and C++ readers (docs/wire-protocol.md): trajectories at
 * format version 1, arm states at version 2.
 *
 * The message types of the trajectory and arm-state services and the checksum, in C. Every
 * size and offset is asserted here at compile time and against the Rust types by
 * tests/wire_protocol.rs, which also runs humotion_wire_checksum on the protocol's test
 * vector. Receiving needs iceoryx2's C or C++ binding (0.10, built from the iceoryx2
 * repository; not on crates.io): open the service with the settings below and the type
 * names HUMOTION_*_TYPE_NAME, then read the user header and the payload slice in place. */
#ifndef HUMOTION_WIRE_H
#define HUMOTION_WIRE_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#ifdef __cplusplus
extern "C" {
#endif

#define HUMOTION_FORMAT_VERSION 1u
#define HUMOTION_TRAJECTORY_MAGIC 0x48544D48u /* bytes H, M, T, H */
#define HUMOTION_ARM_STATE_MAGIC 0x53414D48u  /* bytes H, M, A, S */
#define HUMOTION_PIECES_MAGIC 0x50544D48u     /* bytes H, M, T, P */
#define HUMOTION_PIECES_VERSION 1u
#define HUMOTION_ARM_STATE_VERSION 2u
#define HUMOTION_MAX_JOINTS 12
#define HUMOTION_MAX_DISTANCES 4096 /* capsules x obstacles per arm-state row */
#define HUMOTION_ARM_STATE_NAMES_LEN 1024

/* Event ids on the event service of the same name. */
#define HUMOTION_EVENT_TRAJECTORY 1u /* a publisher sent a message */
#define HUMOTION_EVENT_HELLO 2u      /* a subscriber joined (send it after subscribing) */

/* Service settings every process on a humotion service must use. */
#define HUMOTION_HISTORY_SIZE 1
#define HUMOTION_SUBSCRIBER_MAX_BUFFER_SIZE 4
#define HUMOTION_SUBSCRIBER_MAX_BORROWED_SAMPLES 2
#define HUMOTION_MAX_PUBLISHERS 4
#define HUMOTION_MAX_SUBSCRIBERS 8
#define HUMOTION_SAFE_OVERFLOW 1

#define HUMOTION_TRAJECTORY_HEADER_TYPE_NAME "humotion::TrajectoryHeader/v1"
#define HUMOTION_WIRE_SAMPLE_TYPE_NAME "humotion::WireSample/v1"
#define HUMOTION_ARM_STATE_HEADER_TYPE_NAME "humotion::ArmStateHeader/v2"
#define HUMOTION_ARM_STATE_VALUE_TYPE_NAME "humotion::ArmStateValue/v2"
#define HUMOTION_PIECES_HEADER_TYPE_NAME "humotion::PiecesHeader/v1"
#define HUMOTION_WIRE_PIECE_TYPE_NAME "humotion::WirePiece/v1"

typedef struct HumotionTrajectoryHeader {
    uint32_t magic;          /* HUMOTION_TRAJECTORY_MAGIC */
    uint32_t format_version; /* HUMOTION_FORMAT_VERSION */
    uint64_t publisher_id;   /* random per publisher */
    uint64_t sequence;       /* 1, 2, ... per publisher */
    uint8_t planner[32];     /* UTF-8, NUL-padded */
    uint32_t dof_count;      /* 3 or 6 */
    uint32_t dof_mask;       /* bit i: DoF i planned */
    uint64_t sample_count;   /* samples in the slice */
    double sample_period_s;
    double start_time_s;
    uint32_t status;   /* 0: planned */
    uint32_t reserved; /* 0 */
    uint64_t checksum; /* humotion_wire_checksum */
    uint64_t send_time_ns;
} HumotionTrajectoryHeader;

typedef struct HumotionWireSample {
    double t;               /* s */
    double position[6];     /* x, y, z (m), roll, pitch, yaw (rad) */
    double velocity[6];
    double acceleration[6];
} HumotionWireSample;

/* The arm-state message: this header, then step_count rows of row_len doubles each (the
 * payload is a slice of HumotionArmStateValue). A row is a line of `sim --out`'s arm.csv:
 * t, q[J], qd[J], tau[J], hand[6], reference[6], d[C * O] (capsule-major). */
/* The header of a pieces message (docs/wire-protocol.md, "Pieces message"). */
typedef struct HumotionPiecesHeader {
    uint32_t magic;          /* HUMOTION_PIECES_MAGIC */
    uint32_t format_version; /* HUMOTION_PIECES_VERSION */
    uint64_t publisher_id;
    uint64_t sequence;
    char planner[32];        /* UTF-8, NUL-padded */
    uint32_t dof_count;      /* 3 or 6 */
    uint32_t dof_mask;
    uint64_t piece_count;    /* = the slice length, at least 1 */
    double end_time_s;       /* where the last piece ends (s) */
    double sample_period_s;  /* the period the request asked for (s) */
    uint32_t status;         /* 0: planned */
    uint32_t reserved;
    uint64_t checksum;       /* as the trajectory's, over 14 + 25 words per piece */
    uint64_t send_time_ns;
} HumotionPiecesHeader;

/* One cubic piece: from `start` to the next piece's start (the last to end_time_s), DoF d
 * is c[0][d] + c[1][d] s + c[2][d] s^2 + c[3][d] s^3 with s = t - start. */
typedef struct HumotionWirePiece {
    double start;
    double coefficients[4][6];
} HumotionWirePiece;

typedef struct HumotionArmStateHeader {
    uint32_t magic;          /* HUMOTION_ARM_STATE_MAGIC */
    uint32_t format_version; /* HUMOTION_ARM_STATE_VERSION */
    uint64_t sequence;
    uint64_t trajectory_sequence;
    uint64_t step_count;     /* rows in the slice */
    uint32_t joint_count;    /* J <= HUMOTION_MAX_JOINTS */
    uint32_t capsule_count;  /* C */
    uint32_t obstacle_count; /* O; C * O <= HUMOTION_MAX_DISTANCES */
    uint32_t row_len;        /* 1 + 3 J + 12 + C * O */
    double period;           /* s */
    uint32_t status;         /* 0 ok, 1 refused, 2 executed but not ok */
    uint32_t collided;
    double final_position_error; /* m; NaN when refused */
    double tracking_rms;         /* m */
    double min_clearance;        /* m */
    /* J joint names then C capsule names, each NUL-terminated; the rest 0. */
    char names[HUMOTION_ARM_STATE_NAMES_LEN];
} HumotionArmStateHeader;

typedef struct HumotionArmStateValue {
    double value;
} HumotionArmStateValue;

/* Values per arm-state row. */
static inline size_t humotion_arm_state_row_len(uint32_t joints, uint32_t capsules, uint32_t obstacles) {
    return 13u + 3u * (size_t)joints + (size_t)capsules * (size_t)obstacles;
}

#ifdef __cplusplus
#define HUMOTION_ASSERT(c, m) static_assert(c, m)
#else
#define HUMOTION_ASSERT(c, m) _Static_assert(c, m)
#endif
HUMOTION_ASSERT(sizeof(HumotionTrajectoryHeader) == 112, "TrajectoryHeader is 112 bytes");
HUMOTION_ASSERT(offsetof(HumotionTrajectoryHeader, checksum) == 96, "checksum at 96");
HUMOTION_ASSERT(offsetof(HumotionTrajectoryHeader, send_time_ns) == 104, "send_time_ns at 104");
HUMOTION_ASSERT(sizeof(HumotionWireSample) == 152, "WireSample is 152 bytes");
HUMOTION_ASSERT(sizeof(HumotionArmStateHeader) == 1112, "ArmStateHeader is 1112 bytes");
HUMOTION_ASSERT(offsetof(HumotionArmStateHeader, names) == 88, "names at 88");
HUMOTION_ASSERT(sizeof(HumotionArmStateValue) == 8, "ArmStateValue is 8 bytes");
HUMOTION_ASSERT(sizeof(HumotionPiecesHeader) == 112, "PiecesHeader is 112 bytes");
HUMOTION_ASSERT(offsetof(HumotionPiecesHeader, checksum) == 96, "checksum at 96");
HUMOTION_ASSERT(sizeof(HumotionWirePiece) == 200, "WirePiece is 200 bytes");

static inline uint64_t humotion_rotl64(uint64_t x, unsigned r) {
    r &= 63u;
    return r ? (x << r) | (x >> (64u - r)) : x;
}

/* The checksum over `header_words` u64 words of a header (its checksum and send_time_ns
 * words, 12 and 13, taken as 0) then `item_words` words of the slice: word i in lane
 * i mod 4; per lane a += w, b += a (mod 2^64); XOR over the lanes of
 * rotl(a_k, 8k) ^ rotl(b_k, 8k + 32). For little-endian hosts. */
static inline uint64_t humotion_checksum_words(const void *header, size_t header_words, const void *items,
                                               size_t item_words) {
    uint64_t a[4] = {0, 0, 0, 0}, b[4] = {0, 0, 0, 0};
    size_t lane = 0;
    for (size_t i = 0; i < header_words; i++, lane = (lane + 1) & 3u) {
        uint64_t w = 0;
        if (i != 12 && i != 13) memcpy(&w, (const unsigned char *)header + 8 * i, 8);
        a[lane] += w;
        b[lane] += a[lane];
    }
    for (size_t i = 0; i < item_words; i++, lane = (lane + 1) & 3u) {
        uint64_t w;
        memcpy(&w, (const unsigned char *)items + 8 * i, 8);
        a[lane] += w;
        b[lane] += a[lane];
    }
    uint64_t sum = 0;
    for (unsigned k = 0; k < 4; k++) {
        sum ^= humotion_rotl64(a[k], 8u * k) ^ humotion_rotl64(b[k], 8u * k + 32u);
    }
    return sum;
}

/* The checksum of a trajectory message: the header with checksum and send_time_ns taken as
 * 0, then the samples, as little-endian u64 words. */
static inline uint64_t humotion_wire_checksum(const HumotionTrajectoryHeader *header,
                                              const HumotionWireSample *samples, size_t count) {
    return humotion_checksum_words(header, sizeof *header / 8, samples, count * (sizeof *samples / 8));
}

/* The checksum of a pieces message: the same over the header and 25 words per piece. */
static inline uint64_t humotion_pieces_checksum(const HumotionPiecesHeader *header,
                                                const HumotionWirePiece *pieces, size_t count) {
    return humotion_checksum_words(header, sizeof *header / 8, pieces, count * (sizeof *pieces / 8));
}

/* The piece holding t among `count` (the first for earlier times, the last for later ones),
 * by binary search over the start times. */
static inline size_t humotion_piece_at(const HumotionWirePiece *pieces, size_t count, double t) {
    size_t lo = 0, hi = count; /* the answer is the last piece with start <= t, or 0 */
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (pieces[mid].start <= t) lo = mid; else hi = mid;
    }
    return lo;
}

/* Position, velocity and acceleration of the first `dofs` DoFs at time t. */
static inline void humotion_pieces_at(const HumotionWirePiece *pieces, size_t count, unsigned dofs, double t,
                                      double *position, double *velocity, double *acceleration) {
    const HumotionWirePiece *p = &pieces[humotion_piece_at(pieces, count, t)];
    double s = t - p->start;
    for (unsigned d = 0; d < dofs && d < 6; d++) {
        const double c0 = p->coefficients[0][d], c1 = p->coefficients[1][d];
        const double c2 = p->coefficients[2][d], c3 = p->coefficients[3][d];
        position[d] = c0 + s * (c1 + s * (c2 + s * c3));
        velocity[d] = c1 + s * (2.0 * c2 + s * 3.0 * c3);
        acceleration[d] = 2.0 * c2 + s * 6.0 * c3;
    }
}

#ifdef __cplusplus
}
#endif

#endif /* HUMOTION_WIRE_H */
