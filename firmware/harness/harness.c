/*
 * dpp_harness: the dpp_robot firmware image on simavr's atmega1280 core, wired to a
 * simulated body.
 *
 *   dpp_harness FIRMWARE.elf [--start X,Y,H] [--key HEX] [--still] [--step-us N] [--free-run]
 *
 * UART0 goes to a pseudo-terminal (simavr's uart_pty part) for the host.  The body is
 * another process on this program's stdin/stdout, in lockstep, one line each way per
 * step of simulated time:
 *
 *   out, once:  "pty /dev/pts/N"  then  "geom TICKS_PER_CELL CELL_MM WHEEL_BASE_MM
 *               MOTOR_SPEED_AT_FULL STEP_US WATCHDOG_MS"
 *   out, each step:  "S t_us pwm_left pwm_right last_rx_us unsigned bad_macs replays"
 *               (the wheel commands read back from the L298P's PWM and DIR pins at time
 *               t; last_rx_us: the last byte the UART received, -1 before the first; the
 *               signed link's refusal counters, mod 256, from GPIOR0..2)
 *   out, when it grows:  "T gap_us t_us"  (the longest gap between two control steps so
 *               far, from the firmware's probe pin, and when it ended)
 *   in, each step:   "B enc_left enc_right yaw_rate_cdeg_s r0 ... r5"
 *               (the body at t + step: encoder counts, gyro rate, the NUM_RANGERS rangers
 *               in mm with 0 = nothing in range and 65535 = nearer than the minimum)
 *
 * The harness runs the AVR through the step: it sets the ADC inputs to the rangers'
 * voltages (the firmware's own Sharp tables) and the gyro's, and toggles the encoder
 * pins (quadrature A/B) evenly across the step to reach the new counts.  Simulated time
 * never runs ahead of the wall clock (unless --free-run), so the host's timers and the
 * firmware's agree.  --key provisions the link's signing key (hex, 16 to 64 bytes) into the
 * EEPROM, where an owner writes it on a real robot.  --still runs without a body: the robot stands in open space.
 * EOF on stdin ends the run.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_irq.h>
#include <avr_adc.h>
#include <avr_eeprom.h>
#include <avr_ioport.h>
#include <avr_uart.h>
#include <parts/uart_pty.h>

#include "../src/config.h"
#include "../src/ir.h"
#include "../src/proto.h"

/* Data-space addresses of the ATmega1280 registers the L298P pins are read from. */
#define REG_PORTB  0x25
#define REG_PORTE  0x2E
#define REG_TCCR1A 0x80
#define REG_OCR1AL 0x88
#define REG_TCCR3A 0x90
#define REG_OCR3CL 0x9C
#define COM1A1_BIT 7
#define COM3C1_BIT 3
#define REG_GPIOR0 0x3E
#define REG_GPIOR1 0x4A
#define REG_GPIOR2 0x4B

typedef struct {
    avr_irq_t *a, *b;
    int32_t count;
    uint8_t a_level;
} encoder_t;

static avr_t *avr;
static uart_pty_t pty;
static int64_t last_rx_cycle = -1;
static FILE *body_out;

/* The firmware's probe pin (PIN_PROBE, PH4) changes at each control step: the longest
 * gap between two changes, in simulated time, is reported in a "T" line when it grows. */
static int64_t probe_last = -1;
static uint64_t probe_gap_max;   /* microseconds */
static long probe_changes;

static void on_probe(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq; (void)value; (void)param;
    int64_t now = (int64_t)avr->cycle;
    /* the first change is pinMode's, before the gyro's calibration: the loop's gaps follow */
    uint64_t gap_us = (uint64_t)(now - probe_last) / (F_CPU_HZ / 1000000L);
    if (++probe_changes > 2 && gap_us > probe_gap_max) {
        probe_gap_max = gap_us;
        fprintf(body_out, "T %lu %ld\n", (unsigned long)gap_us, (long)(now / (F_CPU_HZ / 1000000L)));
        fflush(body_out);
    }
    probe_last = now;
}

static void on_uart_byte(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq; (void)value; (void)param;
    last_rx_cycle = (int64_t)avr->cycle;
}

/* simavr scales an input by 1023/AREF where the ATmega's converter gives Vin*1024/VREF;
 * the voltage is scaled up by 1024/1023 so the firmware sees the real part's codes. */
static uint32_t adc_input_mv(uint32_t mv)
{
    return (mv * 1024u + 511u) / 1023u;
}

static double wall(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* One encoder count: B takes its level first, then A's edge (A != B after it = forward). */
static void encoder_step(encoder_t *e, int dir)
{
    uint8_t a = (uint8_t)!e->a_level;
    uint8_t b = dir > 0 ? (uint8_t)!a : a;
    avr_raise_irq(e->b, b);
    avr_raise_irq(e->a, a);
    e->a_level = a;
    e->count += dir;
}

static int pwm_of(uint8_t tccr, uint8_t com_bit, uint16_t ocr, uint8_t port, uint8_t pin,
                  uint8_t dir_port, uint8_t dir_pin)
{
    int duty;
    if (avr->data[tccr] & (1u << com_bit))
        duty = avr->data[ocr];
    else          /* analogWrite(0) and (255) set the pin instead of the timer */
        duty = (avr->data[port] >> pin) & 1 ? 255 : 0;
    return (avr->data[dir_port] >> dir_pin) & 1 ? duty : -duty;
}

static void run_until(avr_cycle_count_t end)
{
    while (avr->cycle < end) {
        int st = avr_run(avr);
        if (st == cpu_Done || st == cpu_Crashed) {
            fprintf(stderr, "dpp_harness: the firmware stopped (state %d)\n", st);
            exit(3);
        }
    }
}

static void usage(void)
{
    fprintf(stderr, "usage: dpp_harness FIRMWARE.elf [--start X,Y,H] [--key HEX] [--still] [--step-us N] "
                    "[--free-run]\n");
    exit(2);
}

int main(int argc, char **argv)
{
    const char *elf = NULL;
    int start_x = 0, start_y = 0, start_h = 1, still = 0, free_run = 0;
    long step_us = 2000;
    uint8_t key[KEY_MAX];
    int key_n = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--start") && i + 1 < argc) {
            if (sscanf(argv[++i], "%d,%d,%d", &start_x, &start_y, &start_h) != 3 || start_h < 0
                || start_h > 3)
                usage();
        } else if (!strcmp(argv[i], "--key") && i + 1 < argc) {
            const char *s = argv[++i];
            unsigned v;
            while (s[0] && key_n < KEY_MAX && sscanf(s, "%2x", &v) == 1 && s[1]) {
                key[key_n++] = (uint8_t)v;
                s += 2;
            }
            if (s[0] || key_n < KEY_MIN)
                usage();
        } else if (!strcmp(argv[i], "--still")) {
            still = 1;
        } else if (!strcmp(argv[i], "--free-run")) {
            free_run = 1;
        } else if (!strcmp(argv[i], "--step-us") && i + 1 < argc) {
            step_us = atol(argv[++i]);
            if (step_us < 100 || step_us > 100000)
                usage();
        } else if (argv[i][0] != '-' && !elf) {
            elf = argv[i];
        } else {
            usage();
        }
    }
    if (!elf)
        usage();

    /* The body's line protocol keeps stdout; simavr's own messages go to stderr. */
    body_out = fdopen(dup(1), "w");
    dup2(2, 1);

    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(elf, &fw) != 0) {
        fprintf(stderr, "dpp_harness: cannot read %s\n", elf);
        return 2;
    }
    avr = avr_make_mcu_by_name("atmega1280");
    if (!avr) {
        fprintf(stderr, "dpp_harness: simavr has no atmega1280 core\n");
        return 2;
    }
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    avr->frequency = F_CPU_HZ;
    avr->vcc = avr->avcc = avr->aref = ADC_REF_MV;

    uint8_t ee[EEPROM_KEY + 2 + KEY_MAX] = {0xD5, (uint8_t)start_x, (uint8_t)(start_x >> 8),
                                            (uint8_t)start_y, (uint8_t)(start_y >> 8),
                                            (uint8_t)start_h};
    memset(ee + 6, 0xFF, sizeof ee - 6);   /* erased EEPROM: no key */
    if (key_n) {
        ee[EEPROM_KEY] = 0x4B;
        ee[EEPROM_KEY + 1] = (uint8_t)key_n;
        memcpy(ee + EEPROM_KEY + 2, key, (size_t)key_n);
    }
    avr_eeprom_desc_t desc = {.ee = ee, .offset = 0, .size = sizeof ee};
    avr_ioctl(avr, AVR_IOCTL_EEPROM_SET, &desc);

    uart_pty_init(avr, &pty);
    uart_pty_connect(&pty, '0');
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT),
                            on_uart_byte, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('H'), 4), on_probe, NULL);

    encoder_t enc[2] = {
        {avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 2),
         avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('A'), 0), 0, 0},
        {avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 3),
         avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('A'), 1), 0, 0},
    };
    for (int w = 0; w < 2; w++) {
        avr_raise_irq(enc[w].a, 0);
        avr_raise_irq(enc[w].b, 0);
    }
    static const uint8_t kinds[NUM_RANGERS] = RANGER_KINDS;
    avr_irq_t *adc_ir[NUM_RANGERS], *adc_gyro;
    for (int k = 0; k < NUM_RANGERS; k++)
        adc_ir[k] = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + ADC_IR_FIRST + k);
    adc_gyro = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + ADC_GYRO);

    fprintf(body_out, "pty %s\n", pty.pty.slavename);
    fprintf(body_out, "geom %ld %d %d %ld %ld %lu\n", (long)TICKS_PER_CELL, CELL_MM,
            WHEEL_BASE_MM, (long)MOTOR_SPEED_AT_FULL, step_us, (unsigned long)WATCHDOG_MS);
    fflush(body_out);

    const avr_cycle_count_t step = (avr_cycle_count_t)(F_CPU_HZ / 1000000L * step_us);
    int32_t target[2] = {0, 0};
    long rate = 0;
    unsigned long ranges[NUM_RANGERS];
    for (int k = 0; k < NUM_RANGERS; k++)
        ranges[k] = RANGE_NONE;
    double t0 = wall();
    char line[256];
    for (;;) {
        long t_us = (long)(avr->cycle / (F_CPU_HZ / 1000000L));
        if (!still) {
            int pl = pwm_of(REG_TCCR3A, COM3C1_BIT, REG_OCR3CL, REG_PORTE, 5, REG_PORTB, 6);
            int pr = pwm_of(REG_TCCR1A, COM1A1_BIT, REG_OCR1AL, REG_PORTB, 5, REG_PORTB, 7);
            long rx = last_rx_cycle < 0 ? -1 : (long)(last_rx_cycle / (F_CPU_HZ / 1000000L));
            fprintf(body_out, "S %ld %d %d %ld %u %u %u\n", t_us, pl, pr, rx, avr->data[REG_GPIOR0],
                    avr->data[REG_GPIOR1], avr->data[REG_GPIOR2]);
            fflush(body_out);
            if (!fgets(line, sizeof line, stdin))
                break;
            long el, er;
            int off = 0, ok = sscanf(line, "B %ld %ld %ld%n", &el, &er, &rate, &off) == 3;
            for (int k = 0; ok && k < NUM_RANGERS; k++) {
                char *end;
                ranges[k] = strtoul(line + off, &end, 10);
                ok = end != line + off;
                off = (int)(end - line);
            }
            if (!ok) {
                fprintf(stderr, "dpp_harness: bad body line: %s", line);
                return 2;
            }
            target[0] = (int32_t)el;
            target[1] = (int32_t)er;
        }
        for (int k = 0; k < NUM_RANGERS; k++)
            avr_raise_irq(adc_ir[k], adc_input_mv(ir_mv_from_mm(kinds[k], (uint16_t)ranges[k])));
        /* rate in cdeg/s -> mV: GYRO_UV_PER_DPS uV per deg/s, rounded to the nearest mV */
        long gyro_uv = GYRO_NULL_MV * 1000L + rate * GYRO_UV_PER_DPS / 100;
        avr_raise_irq(adc_gyro, adc_input_mv((uint32_t)((gyro_uv + 500) / 1000)));

        /* spread each wheel's counts evenly over the step */
        avr_cycle_count_t begin = avr->cycle, end = begin + step;
        int32_t n[2], done[2] = {0, 0};
        for (int w = 0; w < 2; w++)
            n[w] = target[w] - enc[w].count;
        for (;;) {
            avr_cycle_count_t next = end;
            int which = -1;
            for (int w = 0; w < 2; w++) {
                int32_t m = n[w] < 0 ? -n[w] : n[w];
                if (done[w] < m) {
                    avr_cycle_count_t at = begin + step * (avr_cycle_count_t)(done[w] + 1)
                                                      / (avr_cycle_count_t)(m + 1);
                    if (at < next) {
                        next = at;
                        which = w;
                    }
                }
            }
            run_until(next);
            if (which < 0)
                break;
            encoder_step(&enc[which], n[which] > 0 ? 1 : -1);
            done[which]++;
        }
        if (!free_run) {
            double ahead = (double)avr->cycle / F_CPU_HZ - (wall() - t0);
            if (ahead > 0.0005)
                usleep((useconds_t)(ahead * 1e6));
        }
    }
    uart_pty_stop(&pty);
    return 0;
}
