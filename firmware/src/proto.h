/*
 * The robot's side of the wire protocol of docs/protocol.md: frames, messages and
 * the exactly-once rule for commands.  Plain C without hardware access or I/O, so
 * that the same source runs on the ATmega1280 and in the native unit tests.
 */
#ifndef DPP_PROTO_H
#define DPP_PROTO_H
#include <stdint.h>
#include "cobs.h"
#include "hmac.h"
#ifdef __cplusplus
extern "C" {
#endif

enum { MSG_HOST_HELLO = 0x01, MSG_CMD = 0x02, MSG_PING = 0x03,
       MSG_ROBOT_HELLO = 0x81, MSG_ACK = 0x82, MSG_REPORT = 0x83, MSG_PONG = 0x84 };
enum { OP_STOP = 0, OP_FORWARD = 1, OP_LEFT = 2, OP_RIGHT = 3 };
enum { ACK_OK = 0, ACK_BUSY = 1, ACK_REFUSED = 2, ACK_BUMPED = 3, ACK_ESTOP = 4,
       ACK_CONFLICT = 5 /* the seq was consumed by another command: this one not run */ };
enum { STATE_IDLE = 0, STATE_MOVING = 1, STATE_TURNING = 2, STATE_STOPPED = 3 };
/* What link_parse says of a frame. */
enum { PARSE_OK = 0, PARSE_LENGTH, PARSE_CRC, PARSE_TYPE, PARSE_FIELD, PARSE_VERSION };

#define FRAME_OVERHEAD   5      /* type, seq, ack, crc16 */
/* The REPORT's range slots, a fixed part of the wire format (NUM_RANGES on the Python
 * side); the robot's own rangers (NUM_RANGERS of config.h) fill the first of them. */
#define RANGE_SLOTS      6
#define REPORT_PAYLOAD   (21 + 2 * RANGE_SLOTS)
#define HELLO_RANGER_BYTES 7    /* angle_deg, min_mm, max_mm, model */
/* A ranger's model in ROBOT_HELLO (RangerModel on the Python side). */
enum { RANGER_EXACT = 0, RANGER_GP2Y0A02YK0F = 1, RANGER_GP2D120 = 2 };
#define HELLO_PAYLOAD_MAX (4 + HELLO_RANGER_BYTES * RANGE_SLOTS)
/* Signing (docs/protocol.md 4.6): bit 6 of the type, a u48 timestamp and a 6-byte MAC. */
#define SIGNED_BIT       0x40
#define STAMP_BYTES      6
#define MAC_BYTES        6
#define SIGNATURE_BYTES  (STAMP_BYTES + MAC_BYTES)
#define KEY_MIN          16
#define KEY_MAX          64     /* what the EEPROM holds (docs/firmware.md) */
#define WIRE_MAX         (COBS_MAX_ENCODED + 2)

/* CRC-16/CCITT-FALSE: avr-libc's _crc_xmodem_update (poly 0x1021) seeded with 0xFFFF. */
uint16_t crc16_ccitt_false(const uint8_t *data, uint16_t n);

typedef struct {
    uint8_t type, seq, ack;
    const uint8_t *payload;
    uint8_t n;                  /* payload length */
} frame_t;

/* Check one unstuffed frame as a robot receives it (host-to-robot types only). */
uint8_t link_parse(const uint8_t *frame, uint16_t len, frame_t *out);
/* Header + payload + CRC into out; returns the frame's length. */
uint16_t link_frame(uint8_t type, uint8_t seq, uint8_t ack, const uint8_t *payload, uint8_t n,
                    uint8_t *out);

typedef struct {
    uint8_t state, flags;
    int16_t x, y;
    uint8_t heading;
    int32_t enc_left, enc_right, yaw_cdeg;
    uint16_t ranges[RANGE_SLOTS];
} report_t;

/* One ranger as ROBOT_HELLO describes it. */
typedef struct {
    int16_t angle_deg;          /* 0 = straight ahead, positive = to the left */
    uint16_t min_mm, max_mm;    /* the usable window */
    uint8_t model;              /* RANGER_* */
} ranger_spec_t;

/* The robot's parameters ROBOT_HELLO carries (the protocol version is the link's own). */
typedef struct {
    uint16_t cell_mm;
    uint8_t n;                  /* rangers, at most RANGE_SLOTS */
    ranger_spec_t rangers[RANGE_SLOTS];
} hello_t;

typedef struct {
    uint32_t frames_sent, frames_received, crc_errors, bad_frames, duplicates, stale, conflicts;
    uint32_t unsigned_frames, bad_macs, replays;   /* refused on a signed link */
} link_stats_t;

typedef struct {
    cobs_decoder_t dec;
    uint8_t last_seq;           /* the last command consumed (0: none since power-up) */
    uint8_t last_status;
    uint8_t last_op, last_count; /* what last_seq carried: a duplicate carries the same */
    uint8_t tx_seq;             /* the robot's frame counter */
    uint32_t last_rx_ms;        /* when the last valid frame arrived */
    uint8_t heard;              /* any valid frame since power-up */
    link_stats_t stats;
    uint8_t keyed;              /* a signed link: every frame signed, unsigned ones refused */
    hmac_key_t key;
    uint64_t sent_stamp;        /* the last timestamp sent */
    uint64_t peer_stamp;        /* the newest timestamp accepted from the host */
    /* A MAC computed in slices (link_set_slice): the frame it is of, held until it is done. */
    uint8_t slice_rounds;       /* SHA-256 rounds a link_step runs; 0: a MAC in one go */
    uint8_t job;                /* LINK_JOB_*: the MAC under way, if any */
    hmac_job_t mac;
    uint8_t buf[COBS_MAX_FRAME];
    uint16_t buf_n;             /* the frame's length (a frame to send: before its MAC) */
    uint32_t buf_ms;            /* a received frame: when it arrived */
} link_t;

/*
 * The link does no I/O, like its Python twin (dplusplus.link.arq.RobotLink): the
 * application feeds it the line's bytes and gets back events; it answers each with
 * link_reply, which writes the frame's wire bytes into a buffer of the caller's, and
 * puts those bytes on the line itself (REPORTs likewise, with link_send_report).
 */
enum {
    LINK_EV_NONE = 0,           /* nothing to answer: no frame yet, or a bad or stale one */
    LINK_EV_HELLO,              /* a HOST_HELLO (of any version): answer ROBOT_HELLO */
    LINK_EV_PING,               /* answer PONG with the token */
    LINK_EV_CMD,                /* a new command (seq = last + 1): decide, answer its status */
    LINK_EV_DUPLICATE,          /* the last command again: re-acked with its status, not run */
    LINK_EV_CONFLICT            /* the last seq with other content: ACK_CONFLICT, not run */
};

typedef struct {
    uint8_t kind;               /* LINK_EV_* */
    uint8_t seq;                /* CMD, DUPLICATE: the command's seq */
    uint8_t op, count;          /* CMD */
    uint8_t status;             /* DUPLICATE: the stored status; CMD: the caller's decision */
    uint16_t token;             /* PING */
} link_event_t;

void link_init(link_t *l);
/* Sign the link with key (KEY_MIN bytes or more): from now on every frame sent is signed
 * and a received frame unsigned, with a wrong MAC or not newer than the last is refused. */
void link_set_key(link_t *l, const uint8_t *key, uint16_t n);
/* MACs in slices of `rounds` SHA-256 rounds (1 to 64; 0, the default: each in one go).
 * Then a received signed frame is held, its event returned by a later link_step, and a
 * frame to send is held and its wire bytes written by a later link_step; while link_busy,
 * the application feeds no byte and sends nothing (link_reply, link_send). */
void link_set_slice(link_t *l, uint8_t rounds);
/* A MAC under way: the application calls link_step, not link_rx_byte or link_send. */
uint8_t link_busy(const link_t *l);
/* One slice of the MAC under way.  When it completes a received frame's check, returns
 * the frame's event (as link_rx_byte would have); when it completes a frame to send, writes
 * its wire bytes into wire (WIRE_MAX bytes) and their count into *wire_n (else 0). */
link_event_t link_step(link_t *l, uint8_t *wire, uint16_t *wire_n);
/* One byte from the line at now_ms: the event of the frame it completes, if any. */
link_event_t link_rx_byte(link_t *l, uint8_t byte, uint32_t now_ms);
/* One unstuffed frame: its event (the seq rule and the counters are applied here). */
link_event_t link_handle_frame(link_t *l, const uint8_t *frame, uint16_t len, uint32_t now_ms);
/* The answer to ev into wire (WIRE_MAX bytes, both delimiters included); returns its
 * length, 0 for LINK_EV_NONE.  HELLO: ROBOT_HELLO from hello (read only for HELLO).
 * CMD: the ACK with ev->status, the application's decision (ACK_* of robot_decide); the
 * command is consumed here unless it is ACK_BUSY, so every CMD event must be answered.
 * DUPLICATE: the ACK with the stored status.  CONFLICT: the ACK with ACK_CONFLICT. */
uint16_t link_reply(link_t *l, const link_event_t *ev, const hello_t *hello, uint8_t *wire);
/* The last command consumed, accepted ok, turned out otherwise (a FORWARD that stalled:
 * ACK_BUMPED): REPORTs and the re-ACK of a duplicate carry status from now on. */
void link_amend(link_t *l, uint8_t status);
/* One robot-to-host message (seq = next frame counter, ack = last_seq) into wire
 * (WIRE_MAX bytes, both delimiters included); returns its length (0 on a sliced signed
 * link: link_step writes it, once its MAC is done). */
uint16_t link_send(link_t *l, uint8_t type, const uint8_t *payload, uint8_t n, uint8_t *wire);
/* The ROBOT_HELLO payload (version, cell size, rangers; HELLO_PAYLOAD_MAX bytes at most);
 * returns its length. */
uint8_t hello_pack(const hello_t *h, uint8_t *out);
/* The REPORT payload (REPORT_PAYLOAD bytes); last_cmd_seq and last_status come from the link. */
uint8_t report_pack(const link_t *l, const report_t *r, uint8_t *out);
/* A REPORT into wire, as link_send. */
uint16_t link_send_report(link_t *l, const report_t *r, uint8_t *wire);

#ifdef __cplusplus
}
#endif
#endif
