/* Prints every size and offset of humotion_wire.h, and checks the checksum on a message
 * file given as argv[1]; tests/wire_protocol.rs compares the output with the Rust types. */
#include <stdio.h>
#include <stdlib.h>

#include "humotion_wire.h"

#define FIELD(type, field) printf("%s.%s %zu\n", #type, #field, offsetof(type, field))

int main(int argc, char **argv) {
    printf("TrajectoryHeader %zu\n", sizeof(HumotionTrajectoryHeader));
    FIELD(HumotionTrajectoryHeader, magic);
    FIELD(HumotionTrajectoryHeader, format_version);
    FIELD(HumotionTrajectoryHeader, publisher_id);
    FIELD(HumotionTrajectoryHeader, sequence);
    FIELD(HumotionTrajectoryHeader, planner);
    FIELD(HumotionTrajectoryHeader, dof_count);
    FIELD(HumotionTrajectoryHeader, dof_mask);
    FIELD(HumotionTrajectoryHeader, sample_count);
    FIELD(HumotionTrajectoryHeader, sample_period_s);
    FIELD(HumotionTrajectoryHeader, start_time_s);
    FIELD(HumotionTrajectoryHeader, status);
    FIELD(HumotionTrajectoryHeader, reserved);
    FIELD(HumotionTrajectoryHeader, checksum);
    FIELD(HumotionTrajectoryHeader, send_time_ns);
    printf("WireSample %zu\n", sizeof(HumotionWireSample));
    FIELD(HumotionWireSample, t);
    FIELD(HumotionWireSample, position);
    FIELD(HumotionWireSample, velocity);
    FIELD(HumotionWireSample, acceleration);
    printf("ArmStateHeader %zu\n", sizeof(HumotionArmStateHeader));
    FIELD(HumotionArmStateHeader, magic);
    FIELD(HumotionArmStateHeader, format_version);
    FIELD(HumotionArmStateHeader, sequence);
    FIELD(HumotionArmStateHeader, trajectory_sequence);
    FIELD(HumotionArmStateHeader, step_count);
    FIELD(HumotionArmStateHeader, joint_count);
    FIELD(HumotionArmStateHeader, capsule_count);
    FIELD(HumotionArmStateHeader, obstacle_count);
    FIELD(HumotionArmStateHeader, row_len);
    FIELD(HumotionArmStateHeader, period);
    FIELD(HumotionArmStateHeader, status);
    FIELD(HumotionArmStateHeader, collided);
    FIELD(HumotionArmStateHeader, final_position_error);
    FIELD(HumotionArmStateHeader, tracking_rms);
    FIELD(HumotionArmStateHeader, min_clearance);
    FIELD(HumotionArmStateHeader, names);
    printf("ArmStateValue %zu\n", sizeof(HumotionArmStateValue));
    FIELD(HumotionArmStateValue, value);
    printf("PiecesHeader %zu\n", sizeof(HumotionPiecesHeader));
    FIELD(HumotionPiecesHeader, magic);
    FIELD(HumotionPiecesHeader, format_version);
    FIELD(HumotionPiecesHeader, publisher_id);
    FIELD(HumotionPiecesHeader, sequence);
    FIELD(HumotionPiecesHeader, planner);
    FIELD(HumotionPiecesHeader, dof_count);
    FIELD(HumotionPiecesHeader, dof_mask);
    FIELD(HumotionPiecesHeader, piece_count);
    FIELD(HumotionPiecesHeader, end_time_s);
    FIELD(HumotionPiecesHeader, sample_period_s);
    FIELD(HumotionPiecesHeader, status);
    FIELD(HumotionPiecesHeader, reserved);
    FIELD(HumotionPiecesHeader, checksum);
    FIELD(HumotionPiecesHeader, send_time_ns);
    printf("WirePiece %zu\n", sizeof(HumotionWirePiece));
    FIELD(HumotionWirePiece, start);
    FIELD(HumotionWirePiece, coefficients);
    printf("pieces constants %u %u\n", HUMOTION_PIECES_MAGIC, HUMOTION_PIECES_VERSION);
    printf("constants %u %u %u %u %u %d %d %d %d %d %d\n", HUMOTION_FORMAT_VERSION, HUMOTION_TRAJECTORY_MAGIC,
           HUMOTION_ARM_STATE_MAGIC, HUMOTION_ARM_STATE_VERSION, HUMOTION_EVENT_HELLO,
           HUMOTION_SUBSCRIBER_MAX_BUFFER_SIZE, HUMOTION_MAX_PUBLISHERS, HUMOTION_MAX_SUBSCRIBERS,
           HUMOTION_MAX_JOINTS, HUMOTION_MAX_DISTANCES, HUMOTION_ARM_STATE_NAMES_LEN);
    if (argc > 1) {
        FILE *f = fopen(argv[1], "rb");
        if (!f) return 2;
        static unsigned char message[1 << 16];
        size_t n = fread(message, 1, sizeof message, f);
        fclose(f);
        HumotionTrajectoryHeader header;
        memcpy(&header, message, sizeof header);
        size_t count = (n - sizeof header) / sizeof(HumotionWireSample);
        HumotionWireSample *samples = (HumotionWireSample *)malloc(count * sizeof *samples + 1);
        memcpy(samples, message + sizeof header, count * sizeof *samples);
        printf("checksum %s %016llx\n",
               humotion_wire_checksum(&header, samples, count) == header.checksum ? "ok" : "WRONG",
               (unsigned long long)header.checksum);
        free(samples);
    }
    if (argc > 3) {
        /* A pieces message: its checksum, and the trajectory at t = argv[4]. */
        FILE *f = fopen(argv[3], "rb");
        if (!f) return 2;
        static unsigned char message[1 << 16];
        size_t n = fread(message, 1, sizeof message, f);
        fclose(f);
        HumotionPiecesHeader header;
        if (n < sizeof header) return 3;
        memcpy(&header, message, sizeof header);
        size_t count = (n - sizeof header) / sizeof(HumotionWirePiece);
        if (header.magic != HUMOTION_PIECES_MAGIC || header.piece_count != count || count == 0) return 5;
        HumotionWirePiece *pieces = (HumotionWirePiece *)malloc(count * sizeof *pieces);
        memcpy(pieces, message + sizeof header, count * sizeof *pieces);
        printf("pieces checksum %s %016llx\n",
               humotion_pieces_checksum(&header, pieces, count) == header.checksum ? "ok" : "WRONG",
               (unsigned long long)header.checksum);
        double t = argc > 4 ? atof(argv[4]) : 0.0, p[6], v[6], a[6];
        humotion_pieces_at(pieces, count, header.dof_count, t, p, v, a);
        printf("at");
        for (unsigned d = 0; d < header.dof_count; d++) printf(" %.17g %.17g %.17g", p[d], v[d], a[d]);
        printf("\n");
        free(pieces);
    }
    if (argc > 2) {
        /* An arm-state message (header, then the values): print its column names and last row. */
        FILE *f = fopen(argv[2], "rb");
        if (!f) return 2;
        static unsigned char message[1 << 16];
        size_t n = fread(message, 1, sizeof message, f);
        fclose(f);
        HumotionArmStateHeader header;
        if (n < sizeof header) return 3;
        memcpy(&header, message, sizeof header);
        size_t row_len = humotion_arm_state_row_len(header.joint_count, header.capsule_count, header.obstacle_count);
        if (header.magic != HUMOTION_ARM_STATE_MAGIC || header.format_version != HUMOTION_ARM_STATE_VERSION ||
            row_len != header.row_len || n != sizeof header + header.step_count * row_len * sizeof(double))
            return 4;
        printf("names");
        const char *name = header.names;
        for (uint32_t i = 0; i < header.joint_count + header.capsule_count; i++) {
            printf(" %s", name);
            name += strlen(name) + 1;
        }
        printf("\n");
        const double *last = (const double *)(message + sizeof header) + (header.step_count - 1) * row_len;
        printf("last row");
        for (size_t k = 0; k < row_len; k++) printf(" %.17g", last[k]);
        printf("\n");
    }
    return 0;
}
