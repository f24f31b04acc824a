/* host_all.c: the exported controller on the host, for the host test suite.
 *
 * Usage: host_all > outputs.bin
 * Writes ss_fuzzy's outputs for all 2^24 inputs (goal, then neighbour bearing,
 * then range, each 0..255, range fastest) as little-endian int16 pairs (u1, u2). */
#include <stdint.h>
#include <stdio.h>

#include "scentswarm_fuzzy.h"

int main(void)
{
    static uint8_t buf[256 * 4];
    unsigned g, n, r;
    for (g = 0; g < 256; ++g) {
        for (n = 0; n < 256; ++n) {
            for (r = 0; r < 256; ++r) {
                int16_t u1, u2;
                ss_fuzzy((uint8_t)g, (uint8_t)n, (uint8_t)r, &u1, &u2);
                buf[4 * r] = (uint8_t)((uint16_t)u1 & 0xff);
                buf[4 * r + 1] = (uint8_t)((uint16_t)u1 >> 8);
                buf[4 * r + 2] = (uint8_t)((uint16_t)u2 & 0xff);
                buf[4 * r + 3] = (uint8_t)((uint16_t)u2 >> 8);
            }
            if (fwrite(buf, sizeof buf, 1, stdout) != 1) {
                perror("host_all: write");
                return 1;
            }
        }
    }
    return fflush(stdout) == 0 ? 0 : 1;
}
