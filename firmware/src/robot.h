/*
 * The robot's motion logic (Fig. 19's loop without the hardware): the decision on
 * each command, FORWARD on the encoders with heading hold, quarter turns on the
 * gyro, and the PD wheel-speed loop that turns speed setpoints into signed PWM.
 * Plain C; dpp_robot.cpp feeds it the sensors and drives the L298P with its output.
 */
#ifndef DPP_ROBOT_H
#define DPP_ROBOT_H
#include <stdint.h>
#include "config.h"
#include "proto.h"
#ifdef __cplusplus
extern "C" {
#endif

#define MOTION_NONE 0xFF
/* Backing off to the cell's centre after a FORWARD that stalled (it did not happen). */
#define MOTION_BACK 0xFE

typedef struct {
    int32_t vref, v, err_prev;   /* ticks/s */
    int32_t enc_prev;
    int16_t pwm;                 /* -255..255, sign = direction */
} wheel_t;

typedef struct {
    /* sensors, written by the caller before each robot_control */
    int32_t enc_left, enc_right, yaw_cdeg;
    uint16_t ranges[NUM_RANGERS];
    /* the robot's own estimate (dead reckoning over completed motions) */
    int16_t x, y;
    uint8_t heading;             /* 0 N, 1 E, 2 S, 3 W */
    uint8_t state;               /* STATE_* of proto.h */
    uint8_t motion;              /* the op under way, or MOTION_NONE */
    uint8_t settling;            /* an aborted op whose pose is decided when the wheels stop */
    uint8_t quiet;               /* control periods without an encoder tick while settling */
    uint8_t repeats;             /* motions of the current command still to do */
    uint8_t op;                  /* the current command's op */
    int32_t s_turn;              /* mean encoder count when the turn under way began */
    int32_t s_center;            /* mean encoder count at the current cell's centre */
    int32_t s_target;            /* FORWARD: where the next cell's centre is */
    int32_t yaw_target;          /* the yaw of the heading the robot holds or turns to */
    uint32_t motion_ms;          /* when the motion under way began */
    int32_t s_progress;          /* FORWARD: the mean encoder count at its last tick ... */
    uint32_t progress_ms;        /* ... and when that was */
    uint8_t amend;               /* ACK_* the current command turned out to have (ACK_OK:
                                    none); the application hands it to link_amend */
    wheel_t left, right;
    uint8_t changed;             /* the state changed: a REPORT is due */
    uint16_t watchdog_stops;
} robot_t;

void robot_init(robot_t *r, int16_t x, int16_t y, uint8_t heading);
/* A new command (op, count) at now_ms: its ACK status; starts the motion if it may. */
uint8_t robot_decide(robot_t *r, uint8_t op, uint8_t count, uint32_t now_ms);
/* One control period (CONTROL_PERIOD_MS): progress, completion, wheel PWM. */
void robot_control(robot_t *r, uint32_t now_ms);
/* Stop at once (STOP, the watchdog, a stall): the motion is aborted, wheels off. */
void robot_halt(robot_t *r, uint8_t state);
/* The robot's description for ROBOT_HELLO: the cell, the rangers of config.h and ir.c. */
void robot_describe(hello_t *h);
/* The proximity flag: the short-range front ranger sees something nearer than it can range. */
uint8_t robot_proximity(const robot_t *r);

#ifdef __cplusplus
}
#endif
#endif
