/*
 * dpp_robot: pins and constants of the robot (Arduino Mega 1280, ATmega1280 at 16 MHz).
 *
 * The one place where the wiring and the tuning live: docs/firmware.md copies
 * the pin map into its wiring table, and the simavr harness reads the same
 * defines, so the simulated board is wired exactly as the real one.
 */
#ifndef DPP_CONFIG_H
#define DPP_CONFIG_H

/* ---- the link (docs/protocol.md) ------------------------------------------ */
#define LINK_BAUD            9600UL   /* the paper's 434 MHz radio modules, 8N1, on UART0 */
#define PROTOCOL_VERSION     2        /* 2: ROBOT_HELLO names each ranger's model */
#define WATCHDOG_MS          1000UL   /* stop the wheels after this long without a valid frame */
#define REPORT_EVERY_MS      250UL    /* periodic REPORT (and one on every change of state) */
#define EEPROM_KEY           8        /* the signing key: 4B, length u8, the key (docs/firmware.md) */
/* SHA-256 rounds of a MAC run in one pass of the loop (64 make a compression, two a MAC),
 * so that signing holds a control step back by a slice, not by a whole MAC. */
#define MAC_ROUNDS_PER_PASS  16
#define CELL_MM              300      /* one grid cell (the paper: 30 cm) */

/* ---- pins (Arduino numbers; AVR port in the comment) ---------------------- */
/* L298P driver as on the Arduino Motor Shield R3: channel A = left, B = right. */
#define PIN_PWM_LEFT         3        /* PE5, OC3C (Timer3) */
#define PIN_DIR_LEFT         12       /* PB6 */
#define PIN_BRAKE_LEFT       9        /* PH6, held low (coast) */
#define PIN_PWM_RIGHT        11       /* PB5, OC1A (Timer1) */
#define PIN_DIR_RIGHT        13       /* PB7 */
#define PIN_BRAKE_RIGHT      8        /* PH5, held low (coast) */
/* D7 (PH4) toggles at each control step: a scope on it (the simavr harness in its stead)
 * sees how late the loop serves the 10 ms step. */
#define PIN_PROBE            7        /* PH4 */
/* Quadrature wheel encoders: channel A on an external interrupt (both edges), B read in the ISR. */
#define PIN_ENC_LEFT_A       19       /* PD2, INT2 */
#define PIN_ENC_LEFT_B       22       /* PA0 */
#define PIN_ENC_RIGHT_A      18       /* PD3, INT3 */
#define PIN_ENC_RIGHT_B      23       /* PA1 */
/* Six Sharp IR rangers on A0..A5 (the motor shield's current-sense jumpers SNS0/SNS1
 * cut, so that A0/A1 are free; simavr feeds ADC0..7 only) and the gyro on A6. */
#define ADC_IR_FIRST         0        /* ADC channel of ranger 0; ranger k on ADC0+k */
#define PIN_GYRO             A6       /* ADXRS620 rate output (ADC6) */
#define ADC_GYRO             6

/* ---- the rangers, in REPORT slot order (the host's PAPER_BEAMS) ----------- */
#define NUM_RANGERS          6
/* kind 0 = Sharp GP2Y0A02YK0F (20-150 cm), kind 1 = Sharp GP2D120 (4-30 cm) */
#define IR_LONG              0
#define IR_SHORT             1
#define RANGER_KINDS         { IR_LONG, IR_LONG, IR_LONG, IR_SHORT, IR_SHORT, IR_SHORT }
#define RANGER_ANGLES_DEG    { 0, 45, -45, 0, 90, -90 }
#define SHORT_FRONT          3        /* the slot FORWARD is checked against */
#define RANGE_NONE           0        /* nothing within the maximum range */
#define RANGE_INVALID        0xFFFFu  /* nearer than the minimum range (fold-back): no reading */

/* ---- ADC --------------------------------------------------------------- */
#define ADC_REF_MV           5000UL   /* AVCC reference */
#define ADC_STEPS            1024UL

/* ---- gyro: ADXRS620, 6 mV per deg/s, null 2.5 V, +-300 deg/s -------------- */
#define GYRO_UV_PER_DPS      6000L    /* microvolts per degree per second */
#define GYRO_NULL_MV         2500L    /* nominal; the firmware measures it at power-up */
#define GYRO_CAL_SAMPLES     256      /* samples averaged for the null, robot standing still */
#define GYRO_PERIOD_US       1000UL   /* the gyro is sampled and integrated at 1 kHz */

/* ---- geometry ------------------------------------------------------------ */
#define WHEEL_DIAMETER_MM    65
#define TICKS_PER_REV        680      /* encoder edges counted per wheel turn (A both edges) */
#define WHEEL_BASE_MM        150      /* distance between the wheels' contact points */
/* 300 mm / (pi * 65 mm) * 680 */
#define TICKS_PER_CELL       999L
#define TURN_CDEG            9000L    /* LEFT / RIGHT: a quarter turn, hundredths of a degree */

/* ---- motion control (10 ms period) --------------------------------------- */
#define CONTROL_PERIOD_MS    10UL
#define FWD_SPEED_MAX        2000L    /* ticks/s (0.6 m/s) */
#define FWD_SPEED_MIN        150L     /* ticks/s, the creep speed near the target */
#define FWD_DECEL_PER_TICK   8L       /* speed setpoint = 8 * remaining ticks (capped) */
#define FWD_DONE_TICKS       3L       /* done when this close to the target */
#define HEADING_KP           4L       /* ticks/s of wheel difference per degree of heading error */
#define TURN_SPEED_MAX       900L     /* ticks/s per wheel (about 200 deg/s) */
#define TURN_SPEED_MIN       90L
#define TURN_DECEL_PER_CDEG  3L       /* wheel speed setpoint per 10 cdeg of remaining turn */
#define TURN_DONE_CDEG       60L      /* done within 0.6 degrees */
#define MOTION_TIMEOUT_MS    4000UL   /* a motion not done by then (a stalled wheel) is aborted */
/* A FORWARD whose encoders have not ticked for this long is against something (a wall, an
 * object the rangers missed): it backs off to its cell's centre and is reported bumped. */
#define STALL_MS             300UL
/* PD wheel-speed loop: pwm = FF * v_ref + KP * e + KD * de/dt, per mille units */
#define MOTOR_SPEED_AT_FULL  3000L    /* ticks/s of an unloaded wheel at PWM 255 (feed-forward) */
#define SPEED_KP_PERMILLE    60L      /* PWM per 1000 ticks/s of speed error */
#define SPEED_KD_PERMILLE    4L       /* PWM per 1000 ticks/s of error change per period */
#define SPEED_FILTER_SHIFT   1        /* measured speed low-pass: new = old + (raw - old) >> 1 */

#endif
