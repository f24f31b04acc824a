/* firmware.c: the scentswarm fuzzy controller as a complete ATmega328P program.
 *
 * USART0 at 38400 baud, 8N1 (16 MHz; util/setbaud.h gives UBRR 25 without
 * U2X: 38462 baud, +0.16%). Receives with the RX-complete interrupt into a ring
 * buffer and sleeps (idle mode) while there is nothing to read; transmits by
 * polling UDRE0. The main loop reads one request frame and answers one reply
 * frame (the format is in common/src/serial.rs and the README):
 *
 *   request  A5 seq goal_bearing neighbour_bearing neighbour_range crc
 *   reply    5A seq status u1_lo u1_hi u2_lo u2_hi crc
 *
 * crc is CRC-8 (polynomial 0x07, initial 0: avr-libc's _crc8_ccitt_update) of
 * the bytes before it. A request whose CRC is wrong gets status 1 and wheel
 * speeds 0; bytes before a start byte are skipped, so the chip finds the next
 * frame by itself.
 *
 * GPIOR0 marks the controller call for the simulator's cycle counter: 1 just
 * before ss_fuzzy, 2 just after it, and 3 once the USART listens. No
 * peripheral uses GPIOR0, so the marks cost 1 cycle each on real hardware. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdint.h>
#include <util/crc16.h>

#include "scentswarm_fuzzy.h"

#ifndef F_CPU
#define F_CPU 16000000UL
#endif
#define BAUD 38400
#include <util/setbaud.h>

#define REQUEST_START 0xA5u
#define REPLY_START 0x5Au
#define REQUEST_LEN 6u
#define REPLY_LEN 8u
#define STATUS_OK 0u
#define STATUS_BAD_CHECKSUM 1u

#define MARK_CALL_START 1u
#define MARK_CALL_END 2u
#define MARK_LISTENING 3u

/* Received bytes; a power of two so the indices wrap with a mask. */
#define RX_SIZE 16u
static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint8_t rx_head, rx_tail;

ISR(USART_RX_vect)
{
    uint8_t b = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1u) & (RX_SIZE - 1u));
    if (next != rx_tail) { /* full: the byte is lost, and the frame's CRC says so */
        rx_buf[rx_head] = b;
        rx_head = next;
    }
}

/* The next received byte; sleeps until there is one. */
static uint8_t uart_read(void)
{
    uint8_t b;
    cli();
    while (rx_head == rx_tail) {
        sleep_enable();
        sei(); /* the instruction after sei runs before any interrupt: no lost wake-up */
        sleep_cpu();
        sleep_disable();
        cli();
    }
    b = rx_buf[rx_tail];
    rx_tail = (uint8_t)((rx_tail + 1u) & (RX_SIZE - 1u));
    sei();
    return b;
}

static void uart_write(uint8_t b)
{
    while (!(UCSR0A & _BV(UDRE0))) {
    }
    UDR0 = b;
}

static void uart_init(void)
{
    UBRR0H = UBRRH_VALUE;
    UBRR0L = UBRRL_VALUE;
#if USE_2X
    UCSR0A |= _BV(U2X0);
#else
    UCSR0A &= (uint8_t)~_BV(U2X0);
#endif
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00); /* 8 data bits, no parity, 1 stop bit */
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

int main(void)
{
    uart_init();
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();
    GPIOR0 = MARK_LISTENING;
    for (;;) {
        uint8_t req[REQUEST_LEN], rep[REPLY_LEN];
        uint8_t i, crc = 0, status = STATUS_BAD_CHECKSUM;
        int16_t u1 = 0, u2 = 0;

        req[0] = uart_read();
        if (req[0] != REQUEST_START) {
            continue; /* not the start of a frame: hunt for the next one */
        }
        for (i = 1; i < REQUEST_LEN; ++i) {
            req[i] = uart_read();
        }
        for (i = 0; i < REQUEST_LEN - 1u; ++i) {
            crc = _crc8_ccitt_update(crc, req[i]);
        }
        if (crc == req[REQUEST_LEN - 1u]) {
            GPIOR0 = MARK_CALL_START;
            ss_fuzzy(req[2], req[3], req[4], &u1, &u2);
            GPIOR0 = MARK_CALL_END;
            status = STATUS_OK;
        }
        rep[0] = REPLY_START;
        rep[1] = req[1];
        rep[2] = status;
        rep[3] = (uint8_t)((uint16_t)u1 & 0xffu);
        rep[4] = (uint8_t)((uint16_t)u1 >> 8);
        rep[5] = (uint8_t)((uint16_t)u2 & 0xffu);
        rep[6] = (uint8_t)((uint16_t)u2 >> 8);
        crc = 0;
        for (i = 0; i < REPLY_LEN - 1u; ++i) {
            crc = _crc8_ccitt_update(crc, rep[i]);
        }
        rep[REPLY_LEN - 1u] = crc;
        for (i = 0; i < REPLY_LEN; ++i) {
            uart_write(rep[i]);
        }
    }
}
