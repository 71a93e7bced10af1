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
    FIELD(HumotionArmStateHeader, joint_count);
    FIELD(HumotionArmStateHeader, sequence);
    FIELD(HumotionArmStateHeader, trajectory_sequence);
    FIELD(HumotionArmStateHeader, sample_count);
    FIELD(HumotionArmStateHeader, period);
    FIELD(HumotionArmStateHeader, status);
    FIELD(HumotionArmStateHeader, collided);
    FIELD(HumotionArmStateHeader, final_position_error);
    FIELD(HumotionArmStateHeader, tracking_rms);
    FIELD(HumotionArmStateHeader, min_clearance);
    printf("ArmStateSample %zu\n", sizeof(HumotionArmStateSample));
    FIELD(HumotionArmStateSample, t);
    FIELD(HumotionArmStateSample, position);
    FIELD(HumotionArmStateSample, velocity);
    FIELD(HumotionArmStateSample, torque);
    FIELD(HumotionArmStateSample, hand);
    FIELD(HumotionArmStateSample, reference);
    printf("constants %u %u %u %u %d %d %d %d\n", HUMOTION_FORMAT_VERSION, HUMOTION_TRAJECTORY_MAGIC,
           HUMOTION_ARM_STATE_MAGIC, HUMOTION_EVENT_HELLO, HUMOTION_SUBSCRIBER_MAX_BUFFER_SIZE,
           HUMOTION_MAX_PUBLISHERS, HUMOTION_MAX_SUBSCRIBERS, HUMOTION_MAX_JOINTS);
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
    return 0;
}
