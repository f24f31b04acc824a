/* simavr_runner.c: runs deploy/avr/firmware.c on a simulated ATmega328P at 16 MHz
 * (libsimavr) and reports each call's outputs and cycle count.
 *
 * Usage: simavr_runner FIRMWARE.elf < inputs > outputs
 * Input: one call per line, "goal neighbour range" as decimal bytes.
 * Output: one line per call, "u1 u2 cycles" (cycles from just before the call
 * to just after it returns, argument set-up and result stores included). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"

/* Data-space addresses of GPIOR0, GPIOR1 and GPIOR2 on the ATmega328P. */
#define ADDR_MARK 0x3E
#define ADDR_IN 0x4A
#define ADDR_OUT 0x4B
/* Far above one call's budget: a firmware that stops answering is an error. */
#define CYCLES_PER_CALL_LIMIT 100000ull

static uint8_t *inputs;
static size_t input_bytes, next_input, calls_done;
static avr_cycle_count_t call_start, call_cycles;
static uint8_t out[4];
static int out_len;

static uint8_t on_input(struct avr_t *avr, avr_io_addr_t addr, void *param)
{
    (void)avr, (void)addr, (void)param;
    return next_input < input_bytes ? inputs[next_input++] : 0;
}

static void on_mark(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)addr, (void)param;
    if (v == 1) {
        call_start = avr->cycle;
    } else if (v == 2) {
        call_cycles = avr->cycle - call_start;
    }
}

static void on_output(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)avr, (void)addr, (void)param;
    out[out_len++] = v;
    if (out_len == 4) {
        int16_t u1 = (int16_t)(uint16_t)(out[0] | (out[1] << 8));
        int16_t u2 = (int16_t)(uint16_t)(out[2] | (out[3] << 8));
        printf("%d %d %llu\n", u1, u2, (unsigned long long)call_cycles);
        out_len = 0;
        calls_done++;
    }
}

int main(int argc, char **argv)
{
    size_t cap = 3 * 4096, calls;
    unsigned g, n, r;
    elf_firmware_t firmware = {{0}};
    avr_t *avr;
    int state = cpu_Running;

    if (argc != 2) {
        fprintf(stderr, "usage: %s FIRMWARE.elf < inputs\n", argv[0]);
        return 2;
    }
    inputs = malloc(cap);
    while (inputs && scanf("%u %u %u", &g, &n, &r) == 3) {
        if (g > 255 || n > 255 || r > 255) {
            fprintf(stderr, "input %zu: every value must be a byte (0..255)\n", input_bytes / 3 + 1);
            return 2;
        }
        if (input_bytes + 3 > cap) {
            cap *= 2;
            inputs = realloc(inputs, cap);
            if (!inputs) break;
        }
        inputs[input_bytes++] = (uint8_t)g;
        inputs[input_bytes++] = (uint8_t)n;
        inputs[input_bytes++] = (uint8_t)r;
    }
    if (!inputs) {
        fprintf(stderr, "out of memory reading the inputs\n");
        return 2;
    }
    calls = input_bytes / 3;
    if (elf_read_firmware(argv[1], &firmware) != 0) {
        fprintf(stderr, "cannot read the firmware %s\n", argv[1]);
        return 2;
    }
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        fprintf(stderr, "simavr has no atmega328p\n");
        return 2;
    }
    avr_init(avr);
    avr->frequency = 16000000;
    avr_load_firmware(avr, &firmware);
    avr_register_io_read(avr, ADDR_IN, on_input, NULL);
    avr_register_io_write(avr, ADDR_MARK, on_mark, NULL);
    avr_register_io_write(avr, ADDR_OUT, on_output, NULL);

    while (calls_done < calls && state != cpu_Done && state != cpu_Crashed) {
        if (avr->cycle > (calls_done + 1) * CYCLES_PER_CALL_LIMIT + 1000000ull) {
            fprintf(stderr, "the firmware stopped answering after %zu calls\n", calls_done);
            return 1;
        }
        state = avr_run(avr);
    }
    if (calls_done < calls) {
        fprintf(stderr, "the simulated MCU stopped (state %d) after %zu of %zu calls\n",
                state, calls_done, calls);
        return 1;
    }
    return 0;
}
