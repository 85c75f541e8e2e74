/*
 * dpp_robot: the firmware of the D++ robot (Arduino Mega 1280 + L298P, two wheel
 * encoders, an ADXRS620 rate gyro, six Sharp IR rangers, a 9600-baud radio on UART0).
 *
 * The loop of Fig. 19: read the link and execute each command once (on a signed link,
 * each MAC a slice of MAC_ROUNDS_PER_PASS SHA-256 rounds a pass); sample the gyro
 * (1 kHz) and integrate it; every control period read the rangers, advance the motion
 * (FORWARD on the encoders with heading hold, quarter turns on the gyro) and run the
 * wheel-speed loop into the L298P; REPORT on every change and every REPORT_EVERY_MS;
 * stop the wheels when the link has been silent for WATCHDOG_MS.
 *
 * The start pose comes from the EEPROM (docs/firmware.md): D5, x i16, y i16, heading u8;
 * the link's signing key, if one is provisioned, from EEPROM_KEY on: 4B, n u8, n bytes.
 */
#include <Arduino.h>
#include <avr/eeprom.h>
#include <string.h>

extern "C" {
#include "config.h"
#include "ir.h"
#include "proto.h"
#include "robot.h"
}

static link_t g_link;
static robot_t g_robot;
static volatile int32_t g_enc_left, g_enc_right;
static int64_t g_gyro_acc;          /* sum of (code * 16 - null16) * dt_us */
static int32_t g_gyro_null16;       /* the gyro's null, 1/16 ADC step */
static int32_t g_gyro_prev16;       /* the previous sample, for trapezoidal integration */
static uint32_t g_gyro_us, g_control_ms, g_report_ms;
static const uint8_t KINDS[NUM_RANGERS] = RANGER_KINDS;

/* 1/16 LSB x microseconds per hundredth of a degree */
#define GYRO_DIV ((int64_t)ADC_STEPS * GYRO_UV_PER_DPS * 16 * 1000 / ((int64_t)ADC_REF_MV * 100))

/* Encoder A edges: forward when A differs from B after the edge. */
static void isr_left()
{
    uint8_t a = (PIND >> 2) & 1, b = PINA & 1;
    g_enc_left += (a != b) ? 1 : -1;
}

static void isr_right()
{
    uint8_t a = (PIND >> 3) & 1, b = (PINA >> 1) & 1;
    g_enc_right += (a != b) ? 1 : -1;
}

/* Outgoing bytes wait here and go to the UART as it has room, so that the loop never
 * blocks on the 9600-baud line (a blocked loop would miss gyro samples).  A frame that
 * does not fit is dropped whole: the protocol heals a lost ACK or REPORT. */
#define TXQ_SIZE 512
static uint8_t g_txq[TXQ_SIZE];
static uint8_t g_wire[WIRE_MAX];     /* the frame the link has just packed, on its way to g_txq */
static uint16_t g_txq_head, g_txq_len;
static uint16_t g_tx_dropped;

static void tx_queue(const uint8_t *wire, uint16_t n)
{
    if (n > TXQ_SIZE - g_txq_len) {
        g_tx_dropped++;
        return;
    }
    for (uint16_t i = 0; i < n; i++)
        g_txq[(g_txq_head + g_txq_len + i) % TXQ_SIZE] = wire[i];
    g_txq_len += n;
}

static void tx_drain()
{
    int room = Serial.availableForWrite();
    while (room-- > 0 && g_txq_len > 0) {
        Serial.write(g_txq[g_txq_head]);
        g_txq_head = (g_txq_head + 1) % TXQ_SIZE;
        g_txq_len--;
    }
}

/* The link's event answered: a new command decided (and started), the reply queued. */
static void answer(link_event_t ev)
{
    hello_t hello;
    if (ev.kind == LINK_EV_HELLO)
        robot_describe(&hello);
    else if (ev.kind == LINK_EV_CMD)
        ev.status = robot_decide(&g_robot, ev.op, ev.count, millis());
    tx_queue(g_wire, link_reply(&g_link, &ev, &hello, g_wire));
}

static void drive(uint8_t pwm_pin, uint8_t dir_pin, int16_t pwm)
{
    digitalWrite(dir_pin, pwm >= 0 ? HIGH : LOW);
    analogWrite(pwm_pin, pwm >= 0 ? pwm : -pwm);
}

static void read_sensors()
{
    noInterrupts();
    g_robot.enc_left = g_enc_left;
    g_robot.enc_right = g_enc_right;
    interrupts();
    g_robot.yaw_cdeg = (int32_t)(g_gyro_acc / GYRO_DIV);
    for (uint8_t k = 0; k < NUM_RANGERS; k++)
        g_robot.ranges[k] = ir_mm_from_adc(KINDS[k], (uint16_t)analogRead(A0 + ADC_IR_FIRST + k));
}

static void send_report()
{
    report_t r;
    r.state = g_robot.state;
    r.flags = robot_proximity(&g_robot);
    r.x = g_robot.x;
    r.y = g_robot.y;
    r.heading = g_robot.heading;
    r.enc_left = g_robot.enc_left;
    r.enc_right = g_robot.enc_right;
    r.yaw_cdeg = g_robot.yaw_cdeg;
    for (uint8_t k = 0; k < RANGE_SLOTS; k++)
        r.ranges[k] = k < NUM_RANGERS ? g_robot.ranges[k] : RANGE_NONE;
    tx_queue(g_wire, link_send_report(&g_link, &r, g_wire));
}

static void load_start_pose()
{
    int16_t x = 0, y = 0;
    uint8_t heading = 1;                 /* unset EEPROM: cell (0, 0) facing east */
    if (eeprom_read_byte((const uint8_t *)0) == 0xD5) {
        x = (int16_t)eeprom_read_word((const uint16_t *)1);
        y = (int16_t)eeprom_read_word((const uint16_t *)3);
        heading = eeprom_read_byte((const uint8_t *)5) & 3;
    }
    robot_init(&g_robot, x, y, heading);
}

/* A key provisioned by the robot's owner signs the link (docs/protocol.md 4.6). */
static void load_key()
{
    uint8_t key[KEY_MAX];
    if (eeprom_read_byte((const uint8_t *)EEPROM_KEY) != 0x4B)
        return;
    uint8_t n = eeprom_read_byte((const uint8_t *)(EEPROM_KEY + 1));
    if (n < KEY_MIN || n > KEY_MAX)
        return;
    eeprom_read_block(key, (const void *)(EEPROM_KEY + 2), n);
    link_set_key(&g_link, key, n);
    memset(key, 0, sizeof key);
}

/* The refusal counters' low bytes in the general-purpose I/O registers, where a debugger
 * (the simavr harness) reads them without a byte on the link. */
static void mirror_refusals()
{
    GPIOR0 = (uint8_t)g_link.stats.unsigned_frames;
    GPIOR1 = (uint8_t)g_link.stats.bad_macs;
    GPIOR2 = (uint8_t)g_link.stats.replays;
}

void setup()
{
    pinMode(PIN_DIR_LEFT, OUTPUT);
    pinMode(PIN_DIR_RIGHT, OUTPUT);
    pinMode(PIN_BRAKE_LEFT, OUTPUT);
    pinMode(PIN_BRAKE_RIGHT, OUTPUT);
    pinMode(PIN_PROBE, OUTPUT);
    digitalWrite(PIN_BRAKE_LEFT, LOW);
    digitalWrite(PIN_BRAKE_RIGHT, LOW);
    analogWrite(PIN_PWM_LEFT, 0);
    analogWrite(PIN_PWM_RIGHT, 0);
    pinMode(PIN_ENC_LEFT_A, INPUT_PULLUP);
    pinMode(PIN_ENC_LEFT_B, INPUT_PULLUP);
    pinMode(PIN_ENC_RIGHT_A, INPUT_PULLUP);
    pinMode(PIN_ENC_RIGHT_B, INPUT_PULLUP);
    attachInterrupt(digitalPinToInterrupt(PIN_ENC_LEFT_A), isr_left, CHANGE);
    attachInterrupt(digitalPinToInterrupt(PIN_ENC_RIGHT_A), isr_right, CHANGE);
    Serial.begin(LINK_BAUD);
    link_init(&g_link);
    load_start_pose();
    load_key();
    link_set_slice(&g_link, MAC_ROUNDS_PER_PASS);
    /* the gyro's null, measured standing still */
    int32_t sum = 0;
    for (uint16_t i = 0; i < GYRO_CAL_SAMPLES; i++)
        sum += analogRead(PIN_GYRO);
    g_gyro_null16 = (int32_t)((sum * 16 + GYRO_CAL_SAMPLES / 2) / GYRO_CAL_SAMPLES);
    g_gyro_prev16 = g_gyro_null16;
    g_gyro_us = micros();
    g_control_ms = g_report_ms = millis();
}

void loop()
{
    if (link_busy(&g_link)) {
        /* a slice of the MAC under way; the frame it is of waits, and so do the UART's bytes */
        uint16_t n;
        link_event_t ev = link_step(&g_link, g_wire, &n);
        tx_queue(g_wire, n);
        if (ev.kind != LINK_EV_NONE)
            answer(ev);
    } else {
        while (Serial.available() > 0) {
            uint8_t b = (uint8_t)Serial.read();
            link_event_t ev = link_rx_byte(&g_link, b, millis());
            if (ev.kind != LINK_EV_NONE)
                answer(ev);
            if (b == 0 || link_busy(&g_link))
                break;                       /* one frame a pass, none while a MAC is under way */
        }
    }
    mirror_refusals();
    tx_drain();

    uint32_t us = micros();
    if (us - g_gyro_us >= GYRO_PERIOD_US) {
        int32_t code16 = (int32_t)analogRead(PIN_GYRO) * 16;
        /* trapezoid: a late sample (a busy loop) does not stretch one reading over the gap */
        g_gyro_acc += (int64_t)((code16 + g_gyro_prev16) / 2 - g_gyro_null16)
                      * (int32_t)(us - g_gyro_us);
        g_gyro_prev16 = code16;
        g_gyro_us = us;
    }

    uint32_t now = millis();
    if (now - g_control_ms >= CONTROL_PERIOD_MS) {
        PORTH ^= _BV(PH4);                  /* PIN_PROBE: one edge per control step */
        g_control_ms += CONTROL_PERIOD_MS;
        if (now - g_control_ms > 10 * CONTROL_PERIOD_MS)
            g_control_ms = now;              /* fell far behind: do not race to catch up */
        read_sensors();
        /* silence is counted from power-up until the first frame, as from the last one after */
        if (now - g_link.last_rx_ms > WATCHDOG_MS && g_robot.state != STATE_STOPPED) {
            robot_halt(&g_robot, STATE_STOPPED);
            g_robot.watchdog_stops++;
        }
        robot_control(&g_robot, now);
        if (g_robot.amend != ACK_OK) {       /* the robot's account of its command: the truth */
            link_amend(&g_link, g_robot.amend);
            g_robot.amend = ACK_OK;
        }
        drive(PIN_PWM_LEFT, PIN_DIR_LEFT, g_robot.left.pwm);
        drive(PIN_PWM_RIGHT, PIN_DIR_RIGHT, g_robot.right.pwm);
    }
    /* quiet until a host has spoken, so nothing piles up on an unread line */
    if (g_link.heard && !link_busy(&g_link) && (g_robot.changed || now - g_report_ms >= REPORT_EVERY_MS)) {
        send_report();
        g_robot.changed = 0;
        g_report_ms = now;
    }
}
