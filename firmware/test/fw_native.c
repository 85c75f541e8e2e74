/*
 * fw_native: the firmware's protocol, IR tables and motion logic compiled for the host,
 * driven line by line from stdin by tests/test_firmware.py.  It answers the link's events
 * as dpp_robot.cpp does (link_reply, HELLO from robot_describe), but with a status it is
 * told in place of robot_decide.  Commands:
 *
 *   crc HEX            -> the CRC-16/CCITT-FALSE of the bytes
 *   enc HEX            -> their COBS stuffing;  dec HEX -> unstuffed, or "error"
 *   ir KIND MV         -> range slot for a voltage;  adc KIND CODE;  irmv KIND MM
 *   status N           -> the ACK status every new command gets (default 0 ok)
 *   time MS            -> the clock the link sees
 *   rx HEX             -> bytes from the host; every frame the robot sends is printed
 *                         as "tx HEX" (wire bytes), every command executed as
 *                         "exec OP COUNT"
 *   report STATE FLAGS X Y HEADING EL ER YAW R0..R5  -> send a REPORT ("tx HEX"),
 *                         one R a range slot (RANGE_SLOTS)
 *   drive SEQ WALL MS  -> command SEQ (FORWARD 1) through the link and robot.c, with a wall
 *                         WALL encoder ticks ahead, for MS; its ACK and a REPORT ("tx HEX"),
 *                         then "robot X Y MEAN_TICKS"
 *   key HEX            -> sign the link with the key (docs/protocol.md 4.6)
 *   hmac HEX           -> HMAC-SHA256 of the bytes under the key: "hmac HEX" (32 bytes)
 *   slice N            -> MACs in slices of N SHA-256 rounds (link_set_slice), run by
 *                         link_step as the sketch's loop runs them, a step after each byte
 *                         while the link is busy (no byte is fed then)
 *   steps              -> "steps N": the link_steps run since the last "steps"
 *   sigstats           -> "sigstats unsigned bad_macs replays peer_stamp sent_stamp"
 *   stats              -> "stats sent received crc bad duplicates stale garbage last_seq
 *                         conflicts"
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"
#include "cobs.h"
#include "ir.h"
#include "proto.h"
#include "robot.h"

static link_t g_link;
static hello_t g_hello;
static uint8_t g_next_status = ACK_OK;
static unsigned long g_steps;

static int unhex(const char *s, uint8_t *out)
{
    int n = 0;
    while (s[0] && s[1] && s[0] != '\n') {
        unsigned v;
        if (sscanf(s, "%2x", &v) != 1)
            break;
        out[n++] = (uint8_t)v;
        s += 2;
    }
    return n;
}

/* Up to max whitespace-separated integers; returns how many there were (max + 1: more). */
static int longs(const char *s, long *v, int max)
{
    int n = 0;
    for (;;) {
        char *end;
        long x = strtol(s, &end, 10);
        if (end == s)
            return n;
        if (n == max)
            return max + 1;
        v[n++] = x;
        s = end;
    }
}

static void hex(const char *tag, const uint8_t *p, int n)
{
    printf("%s ", tag);
    for (int i = 0; i < n; i++)
        printf("%02x", p[i]);
    printf("\n");
}

/* A frame the firmware sends, as the line would carry it. */
static void tx(const uint8_t *wire, uint16_t n)
{
    if (n)
        hex("tx", wire, n);
}

/* An event answered as the sketch answers it, with the status the test set. */
static void answer(link_event_t ev, uint8_t *out)
{
    if (ev.kind == LINK_EV_CMD) {
        printf("exec %u %u\n", ev.op, ev.count);
        ev.status = g_next_status;
    }
    tx(out, link_reply(&g_link, &ev, &g_hello, out));
}

/* The MACs under way run to their end a slice at a time, each event answered. */
static void settle(uint8_t *out)
{
    while (link_busy(&g_link)) {
        uint16_t n;
        link_event_t ev = link_step(&g_link, out, &n);
        g_steps++;
        tx(out, n);
        if (ev.kind != LINK_EV_NONE)
            answer(ev, out);
    }
}

int main(void)
{
    char line[2048];
    uint8_t buf[1024], out[1024];
    uint32_t now = 0;
    robot_describe(&g_hello);
    link_init(&g_link);
    while (fgets(line, sizeof line, stdin)) {
        char cmd[16] = "";
        int off = 0;
        if (sscanf(line, "%15s %n", cmd, &off) < 1)
            continue;
        const char *arg = line + off;
        if (!strcmp(cmd, "crc")) {
            int n = unhex(arg, buf);
            printf("crc %04x\n", crc16_ccitt_false(buf, (uint16_t)n));
        } else if (!strcmp(cmd, "enc")) {
            int n = unhex(arg, buf);
            hex("enc", out, cobs_encode(buf, (uint16_t)n, out));
        } else if (!strcmp(cmd, "dec")) {
            int n = unhex(arg, buf);
            int16_t m = cobs_decode(buf, (uint16_t)n, out);
            if (m < 0)
                printf("dec error\n");
            else
                hex("dec", out, m);
        } else if (!strcmp(cmd, "ir") || !strcmp(cmd, "adc") || !strcmp(cmd, "irmv")) {
            unsigned kind, v;
            if (sscanf(arg, "%u %u", &kind, &v) != 2 || kind > 1)
                return 2;
            unsigned r = !strcmp(cmd, "ir") ? ir_mm_from_mv((uint8_t)kind, (uint16_t)v)
                       : !strcmp(cmd, "adc") ? ir_mm_from_adc((uint8_t)kind, (uint16_t)v)
                       : ir_mv_from_mm((uint8_t)kind, (uint16_t)v);
            printf("%s %u\n", cmd, r);
        } else if (!strcmp(cmd, "status")) {
            g_next_status = (uint8_t)atoi(arg);
        } else if (!strcmp(cmd, "time")) {
            now = (uint32_t)strtoul(arg, NULL, 10);
        } else if (!strcmp(cmd, "rx")) {
            int n = unhex(arg, buf);
            for (int i = 0; i < n; i++) {
                answer(link_rx_byte(&g_link, buf[i], now), out);
                settle(out);
            }
        } else if (!strcmp(cmd, "report")) {
            long v[8 + RANGE_SLOTS];
            if (longs(arg, v, 8 + RANGE_SLOTS) != 8 + RANGE_SLOTS)
                return 2;
            report_t r = {(uint8_t)v[0], (uint8_t)v[1], (int16_t)v[2], (int16_t)v[3],
                          (uint8_t)v[4], (int32_t)v[5], (int32_t)v[6], (int32_t)v[7], {0}};
            for (int k = 0; k < RANGE_SLOTS; k++)
                r.ranges[k] = (uint16_t)v[8 + k];
            tx(out, link_send_report(&g_link, &r, out));
            settle(out);
        } else if (!strcmp(cmd, "drive")) {
            /* drive SEQ WALL MS: command SEQ, one FORWARD, through the link and robot.c as the
             * sketch answers it, on a plant whose wheels turn at their PWM's unloaded speed
             * until the robot's mean encoder count reaches WALL (a wall: the wheels stall),
             * for MS of control periods; then a REPORT ("tx HEX") and "robot X Y MEAN" */
            long v[3];
            if (longs(arg, v, 3) != 3)
                return 2;
            robot_t r;
            robot_init(&r, 0, 0, 1);
            uint8_t p[2] = {OP_FORWARD, 1};
            uint16_t m = link_frame(MSG_CMD, (uint8_t)v[0], 0, p, 2, buf);
            link_event_t ev = link_handle_frame(&g_link, buf, m, now);
            if (ev.kind == LINK_EV_CMD)
                ev.status = robot_decide(&r, ev.op, ev.count, now);
            tx(out, link_reply(&g_link, &ev, &g_hello, out));
            int32_t milli[2] = {0, 0};  /* thousandths of a tick */
            for (long t = 0; t < v[2]; t += CONTROL_PERIOD_MS) {
                now += CONTROL_PERIOD_MS;
                robot_control(&r, now);
                if (r.amend != ACK_OK) {
                    link_amend(&g_link, r.amend);
                    r.amend = ACK_OK;
                }
                milli[0] += (int32_t)r.left.pwm * MOTOR_SPEED_AT_FULL * (int32_t)CONTROL_PERIOD_MS / 255;
                milli[1] += (int32_t)r.right.pwm * MOTOR_SPEED_AT_FULL * (int32_t)CONTROL_PERIOD_MS / 255;
                if ((milli[0] + milli[1]) / 2 >= v[1] * 1000)
                    milli[0] = milli[1] = (int32_t)v[1] * 1000;
                r.enc_left = milli[0] / 1000;
                r.enc_right = milli[1] / 1000;
            }
            report_t rep = {r.state, 0, r.x, r.y, r.heading, r.enc_left, r.enc_right, 0, {0}};
            tx(out, link_send_report(&g_link, &rep, out));
            printf("robot %d %d %ld\n", r.x, r.y, (long)(r.enc_left + r.enc_right) / 2);
        } else if (!strcmp(cmd, "key")) {
            link_set_key(&g_link, buf, (uint16_t)unhex(arg, buf));
        } else if (!strcmp(cmd, "hmac")) {
            uint8_t mac[HMAC_DIGEST];
            hmac_sha256(&g_link.key, buf, (uint16_t)unhex(arg, buf), mac);
            hex("hmac", mac, HMAC_DIGEST);
        } else if (!strcmp(cmd, "slice")) {
            link_set_slice(&g_link, (uint8_t)atoi(arg));
        } else if (!strcmp(cmd, "steps")) {
            printf("steps %lu\n", g_steps);
            g_steps = 0;
        } else if (!strcmp(cmd, "sigstats")) {
            link_stats_t *s = &g_link.stats;
            printf("sigstats %u %u %u %llu %llu\n", s->unsigned_frames, s->bad_macs, s->replays,
                   (unsigned long long)g_link.peer_stamp, (unsigned long long)g_link.sent_stamp);
        } else if (!strcmp(cmd, "stats")) {
            link_stats_t *s = &g_link.stats;
            printf("stats %u %u %u %u %u %u %u %u %u\n", s->frames_sent, s->frames_received,
                   s->crc_errors, s->bad_frames, s->duplicates, s->stale,
                   g_link.dec.garbage_bytes, g_link.last_seq, s->conflicts);
        } else {
            fprintf(stderr, "fw_native: unknown command %s\n", cmd);
            return 2;
        }
        fflush(stdout);
    }
    return 0;
}
