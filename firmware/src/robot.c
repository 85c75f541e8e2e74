#include "robot.h"
#include "config.h"
#include "ir.h"
#include "proto.h"

static int32_t clamp32(int32_t v, int32_t lo, int32_t hi) { return v < lo ? lo : v > hi ? hi : v; }
static int32_t mean_s(const robot_t *r) { return (r->enc_left + r->enc_right) / 2; }

static void wheel_reset(wheel_t *w, int32_t enc)
{
    w->vref = 0;
    w->v = 0;
    w->err_prev = 0;
    w->enc_prev = enc;
    w->pwm = 0;
}

void robot_init(robot_t *r, int16_t x, int16_t y, uint8_t heading)
{
    r->enc_left = r->enc_right = r->yaw_cdeg = 0;
    for (uint8_t k = 0; k < NUM_RANGERS; k++)
        r->ranges[k] = RANGE_NONE;
    r->x = x;
    r->y = y;
    r->heading = heading & 3;
    r->state = STATE_IDLE;
    r->motion = MOTION_NONE;
    r->repeats = 0;
    r->s_center = r->s_target = 0;
    r->yaw_target = 0;           /* the gyro's zero is the start heading */
    r->op = OP_STOP;
    r->s_turn = 0;
    r->settling = MOTION_NONE;
    r->motion_ms = 0;
    r->s_progress = 0;
    r->progress_ms = 0;
    r->amend = ACK_OK;
    wheel_reset(&r->left, 0);
    wheel_reset(&r->right, 0);
    r->changed = 1;
    r->watchdog_stops = 0;
}

void robot_describe(hello_t *h)
{
    static const uint8_t kinds[NUM_RANGERS] = RANGER_KINDS;
    static const int16_t angles[NUM_RANGERS] = RANGER_ANGLES_DEG;
    /* the wire's name of each IR_* kind, so the host can model its noise */
    static const uint8_t models[2] = {RANGER_GP2Y0A02YK0F, RANGER_GP2D120};
    h->cell_mm = CELL_MM;
    h->n = NUM_RANGERS;
    for (uint8_t k = 0; k < NUM_RANGERS; k++) {
        const ir_model_t *m = &IR_MODELS[kinds[k]];
        h->rangers[k] = (ranger_spec_t){angles[k], m->min_mm, m->max_mm, models[kinds[k]]};
    }
}

uint8_t robot_proximity(const robot_t *r)
{
    return r->ranges[SHORT_FRONT] == RANGE_INVALID;
}

/* May op start?  FORWARD only when the short-range front ranger sees the next cell clear. */
static uint8_t check(const robot_t *r, uint8_t op)
{
    if (op != OP_FORWARD)
        return ACK_OK;
    uint16_t d = r->ranges[SHORT_FRONT];
    if (d == RANGE_INVALID)
        return ACK_BUMPED;
    if (d != RANGE_NONE)
        return ACK_REFUSED;       /* within 30 cm: the next cell is taken */
    return ACK_OK;
}

static void begin(robot_t *r, uint8_t op, uint32_t now_ms)
{
    if (op == OP_FORWARD && check(r, op) != ACK_OK) {
        r->repeats = 0;           /* a later cell of a multi-cell FORWARD is taken */
        r->state = STATE_IDLE;
        r->amend = ACK_REFUSED;
        return;
    }
    r->motion = op;
    r->op = op;
    r->motion_ms = now_ms;
    if (op == OP_FORWARD) {
        r->s_target = r->s_center + TICKS_PER_CELL;
        r->s_progress = mean_s(r);
        r->progress_ms = now_ms;
        r->state = STATE_MOVING;
    } else {
        r->yaw_target += op == OP_LEFT ? TURN_CDEG : -TURN_CDEG;
        r->s_turn = mean_s(r);
        r->state = STATE_TURNING;
    }
    wheel_reset(&r->left, r->enc_left);
    wheel_reset(&r->right, r->enc_right);
}

static void step_cell(robot_t *r)
{
    static const int8_t DX[4] = {0, 1, 0, -1}, DY[4] = {-1, 0, 1, 0};
    r->x += DX[r->heading];
    r->y += DY[r->heading];
    r->s_center = r->s_target;
}

static void turn_done(robot_t *r, uint8_t op)
{
    r->heading = (uint8_t)((r->heading + (op == OP_LEFT ? 3 : 1)) & 3);
    /* a turn in place moves the wheels' mean a little: the cell's centre moves with it */
    r->s_center += mean_s(r) - r->s_turn;
}

/* An aborted motion's pose is settled once the wheels have stopped turning (they coast a
 * little after the PWM goes to zero): the estimate keeps the nearest cell and heading. */
static void settle(robot_t *r)
{
    uint8_t op = r->settling;
    r->settling = MOTION_NONE;
    if (op == MOTION_BACK) {
        /* stopped while backing off a bump: it never left its cell */
    } else if (op == OP_FORWARD) {
        if (mean_s(r) - r->s_center >= TICKS_PER_CELL / 2) {
            r->s_target = r->s_center + TICKS_PER_CELL;
            step_cell(r);         /* past the middle: it is in the next cell */
        }
    } else if (op != MOTION_NONE) {
        int32_t rem = r->yaw_target - r->yaw_cdeg;
        if (rem < 0)
            rem = -rem;
        if (rem <= TURN_CDEG / 2)
            turn_done(r, op);
        else
            r->yaw_target += op == OP_LEFT ? -TURN_CDEG : TURN_CDEG;
    }
    r->changed = 1;
}

static void abort_motion(robot_t *r)
{
    if (r->motion != MOTION_NONE) {
        r->settling = r->motion;
        r->quiet = 0;
    }
    r->motion = MOTION_NONE;
    r->repeats = 0;
}

void robot_halt(robot_t *r, uint8_t state)
{
    abort_motion(r);
    wheel_reset(&r->left, r->enc_left);
    wheel_reset(&r->right, r->enc_right);
    r->state = state;
    r->changed = 1;
}

uint8_t robot_decide(robot_t *r, uint8_t op, uint8_t count, uint32_t now_ms)
{
    uint8_t status = ACK_OK;
    if (op == OP_STOP) {
        robot_halt(r, STATE_STOPPED);
        return ACK_OK;
    }
    if (r->motion != MOTION_NONE)
        return ACK_BUSY;          /* not consumed: the host sends it again */
    if (r->settling != MOTION_NONE)
        settle(r);                /* a new motion starts from the nearest pose */
    if (count == 0)
        return ACK_OK;
    status = check(r, op);
    if (status == ACK_OK) {
        r->repeats = count;
        begin(r, op, now_ms);
    }
    r->changed = 1;
    return status;
}

/* PD on wheel speed, with the setpoint fed forward. */
static void wheel_loop(wheel_t *w, int32_t enc)
{
    int32_t raw = (enc - w->enc_prev) * (int32_t)(1000UL / CONTROL_PERIOD_MS);
    w->enc_prev = enc;
    w->v += (raw - w->v) >> SPEED_FILTER_SHIFT;
    int32_t err = w->vref - w->v;
    int32_t pwm = w->vref * 255 / MOTOR_SPEED_AT_FULL + err * SPEED_KP_PERMILLE / 1000
                  + (err - w->err_prev) * SPEED_KD_PERMILLE / 1000;
    w->err_prev = err;
    if (w->vref == 0)
        pwm = 0;
    w->pwm = (int16_t)clamp32(pwm, -255, 255);
}

static int32_t at_least(int32_t v, int32_t lo)
{
    if (v >= 0)
        return v < lo ? lo : v;
    return v > -lo ? -lo : v;
}

void robot_control(robot_t *r, uint32_t now_ms)
{
    if (r->settling != MOTION_NONE) {
        /* the wheels have stopped (no tick for a few periods): where did it end up? */
        int still = r->enc_left == r->left.enc_prev && r->enc_right == r->right.enc_prev;
        r->quiet = still ? (uint8_t)(r->quiet + 1) : 0;
        if (r->quiet >= 3)
            settle(r);
    }
    if (r->motion != MOTION_NONE && now_ms - r->motion_ms > MOTION_TIMEOUT_MS) {
        robot_halt(r, STATE_STOPPED);      /* stalled: give up, keep the nearest pose */
        return;
    }
    if (r->motion == OP_FORWARD) {
        int32_t s = mean_s(r);
        int32_t rem = r->s_target - s;
        if (s != r->s_progress) {
            r->s_progress = s;
            r->progress_ms = now_ms;
        }
        if (rem <= FWD_DONE_TICKS) {
            step_cell(r);
            r->motion = MOTION_NONE;
        } else if (now_ms - r->progress_ms > STALL_MS) {
            /* driven, yet the wheels do not turn: against something the rangers missed. The
             * cell was not reached: back off to this cell's centre and report bumped. */
            r->motion = MOTION_BACK;
            r->motion_ms = now_ms;
            r->repeats = 0;
            r->amend = ACK_BUMPED;
            r->left.vref = r->right.vref = 0;
            r->changed = 1;
        } else {
            int32_t v = clamp32(rem * FWD_DECEL_PER_TICK, FWD_SPEED_MIN, FWD_SPEED_MAX);
            /* heading hold: positive error (to the left of the target) speeds the left wheel */
            int32_t dv = (r->yaw_target - r->yaw_cdeg) * HEADING_KP / 100;
            r->left.vref = v - dv;
            r->right.vref = v + dv;
        }
    } else if (r->motion == MOTION_BACK) {
        int32_t rem = mean_s(r) - r->s_center;
        if (rem <= FWD_DONE_TICKS) {
            r->motion = MOTION_NONE;
        } else {
            int32_t v = clamp32(rem * FWD_DECEL_PER_TICK, FWD_SPEED_MIN, FWD_SPEED_MAX);
            int32_t dv = (r->yaw_target - r->yaw_cdeg) * HEADING_KP / 100;
            r->left.vref = -v - dv;
            r->right.vref = -v + dv;
        }
    } else if (r->motion == OP_LEFT || r->motion == OP_RIGHT) {
        int32_t rem = r->yaw_target - r->yaw_cdeg;
        if (rem < TURN_DONE_CDEG && rem > -TURN_DONE_CDEG) {
            turn_done(r, r->motion);
            r->motion = MOTION_NONE;
        } else {
            int32_t w = at_least(clamp32(rem * TURN_DECEL_PER_CDEG / 10, -TURN_SPEED_MAX,
                                         TURN_SPEED_MAX), TURN_SPEED_MIN);
            r->left.vref = -w;
            r->right.vref = w;
        }
    }
    if (r->motion == MOTION_NONE && (r->state == STATE_MOVING || r->state == STATE_TURNING)) {
        /* a motion has just finished: the next of the command, or idle */
        r->left.vref = r->right.vref = 0;
        r->changed = 1;
        r->state = STATE_IDLE;
        if (r->repeats > 0 && --r->repeats > 0)
            begin(r, r->op, now_ms);
    }
    wheel_loop(&r->left, r->enc_left);
    wheel_loop(&r->right, r->enc_right);
}
