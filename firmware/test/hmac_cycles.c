/*
 * hmac_cycles: what signing costs the ATmega1280, counted in CPU cycles (Timer1 at the
 * CPU clock, its overflows counted) and printed on UART0.  `make -C firmware hmac-cycles`
 * runs it in simavr; docs/firmware.md gives the figures.
 */
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <stdio.h>
#include "hmac.h"
#include "proto.h"
#include "config.h"
static volatile uint16_t ovf;
ISR(TIMER1_OVF_vect) { ovf++; }
static int put(char c, FILE *f) { (void)f; while (!(UCSR0A & (1 << UDRE0))); UDR0 = c; return 0; }
static FILE out = FDEV_SETUP_STREAM(put, NULL, _FDEV_SETUP_WRITE);
static uint32_t now(void) { uint16_t o, t; cli(); t = TCNT1; o = ovf; if ((TIFR1 & 1) && t < 0x8000) o++; sei(); return ((uint32_t)o << 16) | t; }
static link_t l;
int main(void)
{
    UCSR0B = 1 << TXEN0; UBRR0 = 103;
    stdout = &out;
    TCCR1A = 0; TCCR1B = 1; TIMSK1 = 1; sei();
    uint8_t key[32], msg[64], mac[32];
    for (uint8_t i = 0; i < 32; i++) key[i] = i;
    for (uint8_t i = 0; i < 64; i++) msg[i] = i;
    uint32_t t0 = now(); hmac_key_t k; hmac_sha256_key(&k, key, 32); uint32_t t1 = now();
    hmac_sha256(&k, msg, 55, mac); uint32_t t2 = now();
    link_init(&l); link_set_key(&l, key, 32);
    uint8_t wire[WIRE_MAX], p[REPORT_PAYLOAD] = {0};
    uint32_t t3 = now(); uint16_t n = link_send(&l, MSG_REPORT, p, REPORT_PAYLOAD, wire); uint32_t t4 = now();
    l.keyed = 0;
    uint32_t t5 = now(); link_send(&l, MSG_REPORT, p, REPORT_PAYLOAD, wire); uint32_t t6 = now();
    /* the signed REPORT again, its MAC in slices as the firmware's loop runs them */
    l.keyed = 1;
    link_set_slice(&l, MAC_ROUNDS_PER_PASS);
    uint32_t t7 = now(); link_send(&l, MSG_REPORT, p, REPORT_PAYLOAD, wire); uint32_t t8 = now();
    uint32_t slice_max = t8 - t7, total = t8 - t7;
    uint16_t steps = 0, m = 0;
    while (link_busy(&l)) {
        uint32_t a = now(); link_step(&l, wire, &m); uint32_t b = now();
        steps++;
        total += b - a;
        if (b - a > slice_max)
            slice_max = b - a;
    }
    printf("key %lu\nhmac55 %lu\nsigned_report %lu (%u wire bytes)\nunsigned_report %lu\nmac %02x%02x%02x\n",
           t1 - t0, t2 - t1, t4 - t3, n, t6 - t5, mac[0], mac[1], mac[2]);
    printf("sliced_report %lu in %u steps of %d rounds (%u wire bytes), the longest step %lu\n",
           total, steps, MAC_ROUNDS_PER_PASS, m, slice_max);
    cli(); sleep_cpu();
}
