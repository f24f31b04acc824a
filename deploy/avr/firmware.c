/* firmware.c: harness for the exported controller on an ATmega328P under simavr.
 *
 * Protocol with deploy/avr/simavr_runner.c, through the general-purpose I/O
 * registers (no peripheral uses them):
 *   - read three input bytes from GPIOR1 (the runner supplies them on each read);
 *   - write 1 to GPIOR0 just before the call and 2 just after it (the runner
 *     reads the cycle counter at both writes);
 *   - write u1 and u2 to GPIOR2, low byte first. */
#include <avr/io.h>
#include <stdint.h>
#include "scentswarm_fuzzy.h"

int main(void)
{
    for (;;) {
        uint8_t goal = GPIOR1;
        uint8_t neighbour = GPIOR1;
        uint8_t range = GPIOR1;
        int16_t u1, u2;
        GPIOR0 = 1;
        ss_fuzzy(goal, neighbour, range, &u1, &u2);
        GPIOR0 = 2;
        GPIOR2 = (uint8_t)u1;
        GPIOR2 = (uint8_t)((uint16_t)u1 >> 8);
        GPIOR2 = (uint8_t)u2;
        GPIOR2 = (uint8_t)((uint16_t)u2 >> 8);
    }
}
