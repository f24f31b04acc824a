/* simavr_bridge.c: a simulated ATmega328P at 16 MHz (libsimavr) running the
 * scentswarm firmware (deploy/avr/firmware.c), its USART0 wired to this
 * program's stdin and stdout. `agent --avr` and `scentswarm bench avr` drive it.
 *
 * Usage: scentswarm-simavr FIRMWARE.elf
 *
 * Prints "ready atmega328p 16000000" once the firmware listens. Then, for each
 * line of stdin, a request frame in hex (12 digits, such as a50140a0ff3c):
 *   - hands the bytes to the simulated USART0, which delivers them to the chip
 *     at the baud rate the firmware set;
 *   - runs the chip until it has written 8 bytes (one reply frame) to UDR0, or
 *     until 200 000 cycles (12.5 ms) have passed;
 *   - prints one line:
 *       reply HEX CALL_CYCLES UART_CYCLES
 *       timeout HEX UART_CYCLES      (HEX: the bytes that came, or -)
 *     CALL_CYCLES: from the firmware's GPIOR0 = 1 to GPIOR0 = 2 around the
 *     controller call (0 when it did not call it); UART_CYCLES: from the first
 *     request byte handed to the USART to the last reply byte the chip wrote
 *     (its 10 bits then take one byte time more on the wire).
 * The line "flip BYTE BIT" (answered "ok") makes the wire flip bit BIT of
 * byte BYTE (0-based) of every later reply, between the chip's TX and stdout:
 * a corrupted wire, for tests.
 *
 * Exit status: 0 at the end of stdin, 1 if the chip crashed or never listened,
 * 2 for bad usage or a malformed request line. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"
#include "sim_irq.h"

#define ADDR_MARK 0x3E /* GPIOR0 */
#define MARK_CALL_START 1
#define MARK_CALL_END 2
#define MARK_LISTENING 3
#define REQUEST_MAX 64
#define REPLY_LEN 8
#define CYCLES_PER_REQUEST_LIMIT 200000ull
#define CYCLES_TO_LISTEN_LIMIT 1000000ull

static avr_cycle_count_t call_start, call_cycles, last_tx_cycle;
static int listening;
static uint8_t reply[REPLY_LEN];
static int reply_len;
static unsigned long replies;
static int flip;
static unsigned flip_byte, flip_bit;

static void on_mark(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)addr, (void)param;
    if (v == MARK_CALL_START) {
        call_start = avr->cycle;
    } else if (v == MARK_CALL_END) {
        call_cycles = avr->cycle - call_start;
    } else if (v == MARK_LISTENING) {
        listening = 1;
    }
}

static void on_tx(struct avr_irq_t *irq, uint32_t value, void *param)
{
    avr_t *avr = param;
    (void)irq;
    if (reply_len < REPLY_LEN) {
        uint8_t b = (uint8_t)value;
        if (flip && (unsigned)reply_len == flip_byte) {
            b ^= (uint8_t)(1u << flip_bit);
        }
        reply[reply_len++] = b;
    }
    last_tx_cycle = avr->cycle;
}

/* The chip's sleep costs no wall-clock time: simavr's raw mode would usleep
 * to keep pace with real time, and the swarm's clock is not the chip's. */
static void no_sleep(struct avr_t *avr, avr_cycle_count_t how_long)
{
    (void)avr, (void)how_long;
}

/* simavr's messages go to stderr, so stdout carries only the protocol. */
static void log_to_stderr(struct avr_t *avr, const int level, const char *format, va_list ap)
{
    (void)avr;
    if (level <= LOG_WARNING) {
        vfprintf(stderr, format, ap);
    }
}

static int hex_digit(int c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* Parses a line of hex into bytes; the count, or -1 if it is not hex. */
static int parse_hex(const char *line, uint8_t *out, int max)
{
    int n = 0;
    while (line[0] && line[0] != '\n' && line[0] != '\r') {
        int hi = hex_digit(line[0]), lo = line[1] ? hex_digit(line[1]) : -1;
        if (hi < 0 || lo < 0 || n == max) return -1;
        out[n++] = (uint8_t)(hi * 16 + lo);
        line += 2;
    }
    return n;
}

static void print_hex(const uint8_t *b, int n)
{
    int i;
    if (n == 0) {
        fputs("-", stdout);
    }
    for (i = 0; i < n; ++i) {
        printf("%02x", b[i]);
    }
}

static int run_until(avr_t *avr, avr_cycle_count_t limit, int *done)
{
    int state = cpu_Running;
    while (!*done && avr->cycle < limit) {
        state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) {
            return state;
        }
    }
    return state;
}

int main(int argc, char **argv)
{
    elf_firmware_t firmware;
    avr_t *avr;
    avr_irq_t *uart_in, *uart_out;
    uint32_t flags = 0;
    char line[256];
    int state;

    memset(&firmware, 0, sizeof firmware);
    if (argc != 2) {
        fprintf(stderr, "usage: %s FIRMWARE.elf\n", argv[0]);
        return 2;
    }
    avr_global_logger_set(log_to_stderr);
    if (elf_read_firmware(argv[1], &firmware) != 0) {
        fprintf(stderr, "cannot read the firmware %s\n", argv[1]);
        return 1;
    }
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        fprintf(stderr, "simavr has no atmega328p\n");
        return 1;
    }
    avr_init(avr);
    avr->frequency = 16000000;
    avr->sleep = no_sleep;
    avr_load_firmware(avr, &firmware);
    /* No host-side sleeping while the firmware polls, no console echo. */
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    avr_register_io_write(avr, ADDR_MARK, on_mark, NULL);
    uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    uart_out = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT);
    avr_irq_register_notify(uart_out, on_tx, avr);

    state = run_until(avr, CYCLES_TO_LISTEN_LIMIT, &listening);
    if (!listening) {
        fprintf(stderr, "the firmware did not start listening within %llu cycles (state %d)\n",
                CYCLES_TO_LISTEN_LIMIT, state);
        return 1;
    }
    printf("ready atmega328p %lu\n", (unsigned long)avr->frequency);
    fflush(stdout);
    while (fgets(line, sizeof line, stdin)) {
        uint8_t req[REQUEST_MAX];
        avr_cycle_count_t start;
        int n, i, done = 0;
        if (strncmp(line, "flip ", 5) == 0) {
            if (sscanf(line + 5, "%u %u", &flip_byte, &flip_bit) != 2 || flip_byte >= REPLY_LEN ||
                flip_bit > 7) {
                fprintf(stderr, "flip wants BYTE (< %d) and BIT (< 8): %s", REPLY_LEN, line);
                return 2;
            }
            flip = 1;
            puts("ok");
            fflush(stdout);
            continue;
        }
        n = parse_hex(line, req, REQUEST_MAX);
        if (n < 0) {
            fprintf(stderr, "not a request frame in hex: %s", line);
            return 2;
        }
        reply_len = 0;
        call_cycles = 0;
        start = avr->cycle;
        last_tx_cycle = start;
        for (i = 0; i < n; ++i) {
            avr_raise_irq(uart_in, req[i]);
        }
        while (!done && avr->cycle < start + CYCLES_PER_REQUEST_LIMIT) {
            state = avr_run(avr);
            if (state == cpu_Done || state == cpu_Crashed) {
                fprintf(stderr, "the simulated chip stopped (state %d) after %lu replies\n",
                        state, replies);
                return 1;
            }
            done = reply_len == REPLY_LEN;
        }
        if (done) {
            ++replies;
            fputs("reply ", stdout);
            print_hex(reply, reply_len);
            printf(" %llu %llu\n", (unsigned long long)call_cycles,
                   (unsigned long long)(last_tx_cycle - start));
        } else {
            fputs("timeout ", stdout);
            print_hex(reply, reply_len);
            printf(" %llu\n", (unsigned long long)(avr->cycle - start));
        }
        fflush(stdout);
    }
    return 0;
}
