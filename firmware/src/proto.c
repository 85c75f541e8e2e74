#include "proto.h"
#include "config.h"
#include <util/crc16.h>

_Static_assert(NUM_RANGERS <= RANGE_SLOTS, "the REPORT has RANGE_SLOTS range slots");

uint16_t crc16_ccitt_false(const uint8_t *data, uint16_t n)
{
    uint16_t crc = 0xFFFF;
    for (uint16_t i = 0; i < n; i++)
        crc = _crc_xmodem_update(crc, data[i]);
    return crc;
}

static void put16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static void put32(uint8_t *p, uint32_t v) { put16(p, (uint16_t)v); put16(p + 2, (uint16_t)(v >> 16)); }

uint8_t link_parse(const uint8_t *f, uint16_t len, frame_t *out)
{
    if (len < FRAME_OVERHEAD)
        return PARSE_LENGTH;
    uint16_t body = len - 2;
    uint16_t crc = (uint16_t)(f[body] | ((uint16_t)f[body + 1] << 8));
    if (crc16_ccitt_false(f, body) != crc)
        return PARSE_CRC;
    out->type = f[0];
    out->seq = f[1];
    out->ack = f[2];
    out->payload = f + 3;
    out->n = (uint8_t)(body - 3);
    switch (out->type) {
    case MSG_HOST_HELLO:
        if (out->n >= 1 && out->payload[0] != PROTOCOL_VERSION)
            return PARSE_VERSION;
        return out->n == 1 ? PARSE_OK : PARSE_LENGTH;
    case MSG_CMD:
        if (out->n != 2)
            return PARSE_LENGTH;
        return out->payload[0] <= OP_RIGHT ? PARSE_OK : PARSE_FIELD;
    case MSG_PING:
        return out->n == 2 ? PARSE_OK : PARSE_LENGTH;
    default:
        return PARSE_TYPE;     /* unknown, or a robot-to-host type coming back */
    }
}

uint16_t link_frame(uint8_t type, uint8_t seq, uint8_t ack, const uint8_t *payload, uint8_t n,
                    uint8_t *out)
{
    out[0] = type;
    out[1] = seq;
    out[2] = ack;
    for (uint8_t i = 0; i < n; i++)
        out[3 + i] = payload[i];
    uint16_t crc = crc16_ccitt_false(out, (uint16_t)(3 + n));
    put16(out + 3 + n, crc);
    return (uint16_t)(5 + n);
}

enum { LINK_JOB_NONE = 0, LINK_JOB_SIGN, LINK_JOB_VERIFY };

void link_init(link_t *l)
{
    cobs_decoder_init(&l->dec);
    l->last_seq = 0;
    l->last_status = ACK_OK;
    l->last_op = l->last_count = 0;
    l->tx_seq = 0;
    l->last_rx_ms = 0;
    l->heard = 0;
    l->stats = (link_stats_t){0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    l->keyed = 0;
    l->sent_stamp = l->peer_stamp = 0;
    l->slice_rounds = 0;
    l->job = LINK_JOB_NONE;
    l->buf_n = 0;
    l->buf_ms = 0;
}

void link_set_key(link_t *l, const uint8_t *key, uint16_t n)
{
    hmac_sha256_key(&l->key, key, n);
    l->keyed = 1;
}

/* The robot has no clock: each timestamp is newer than its last and than the host's. */
static uint64_t next_stamp(link_t *l)
{
    uint64_t s = l->sent_stamp > l->peer_stamp ? l->sent_stamp : l->peer_stamp;
    l->sent_stamp = s + 1;
    return l->sent_stamp;
}

void link_set_slice(link_t *l, uint8_t rounds)
{
    l->slice_rounds = rounds > 64 ? 64 : rounds;
}

uint8_t link_busy(const link_t *l)
{
    return l->job != LINK_JOB_NONE;
}

/* The MAC under way, run to its end: an unsliced link's MAC, in one go. */
static void mac_finish(link_t *l)
{
    while (!hmac_step(&l->mac, 64))
        ;
}

/* l->buf, an unsigned frame of buf_n bytes (its CRC included), stamped and its MAC begun. */
static void sign_begin(link_t *l)
{
    uint16_t body = (uint16_t)(l->buf_n - 2);
    uint64_t s = next_stamp(l);
    l->buf[0] |= SIGNED_BIT;
    for (uint8_t i = 0; i < STAMP_BYTES; i++)
        l->buf[body + i] = (uint8_t)(s >> (8 * i));
    body += STAMP_BYTES;
    hmac_begin(&l->mac, &l->key, l->buf, body);
    l->job = LINK_JOB_SIGN;
}

/* The frame in l->buf (signed if the link is) stuffed into wire; returns the wire's length. */
static uint16_t wire_out(link_t *l, uint8_t *wire)
{
    uint16_t m = l->buf_n;
    if (l->job == LINK_JOB_SIGN) {
        uint16_t body = (uint16_t)(m - 2 + STAMP_BYTES);
        for (uint8_t i = 0; i < MAC_BYTES; i++)
            l->buf[body + i] = l->mac.out[i];
        body += MAC_BYTES;
        put16(l->buf + body, crc16_ccitt_false(l->buf, body));
        m = (uint16_t)(body + 2);
        l->job = LINK_JOB_NONE;
    }
    wire[0] = 0;
    uint16_t k = cobs_encode(l->buf, m, wire + 1);
    wire[k + 1] = 0;
    return (uint16_t)(k + 2);
}

enum { VERIFY_OK = 0, VERIFY_CRC, VERIFY_UNSIGNED, VERIFY_MAC, VERIFY_REPLAY, VERIFY_PENDING };

/* A received frame in l->buf: the checks that need no MAC (the CRC, signed at all), in the
 * order of the host's Signer.verify; then the MAC of its signed bytes begun. */
static uint8_t verify_begin(link_t *l)
{
    uint16_t n = l->buf_n;
    const uint8_t *f = l->buf;
    if (n < 2)
        return VERIFY_CRC;
    uint16_t body = (uint16_t)(n - 2);
    if (crc16_ccitt_false(f, body) != (uint16_t)(f[body] | ((uint16_t)f[body + 1] << 8)))
        return VERIFY_CRC;
    if (n < 3 + SIGNATURE_BYTES + 2 || !(f[0] & SIGNED_BIT))
        return VERIFY_UNSIGNED;
    hmac_begin(&l->mac, &l->key, l->buf, (uint16_t)(body - MAC_BYTES));
    l->job = LINK_JOB_VERIFY;
    return VERIFY_PENDING;
}

/* The MAC done: the frame's MAC and timestamp checked and, if good, l->buf rewritten in
 * place as the unsigned frame it signs (buf_n shortened). */
static uint8_t verify_end(link_t *l)
{
    uint8_t *f = l->buf, diff = 0;
    uint16_t signed_n = (uint16_t)(l->buf_n - 2 - MAC_BYTES);
    l->job = LINK_JOB_NONE;
    for (uint8_t i = 0; i < MAC_BYTES; i++)    /* every byte, so the time tells nothing */
        diff |= (uint8_t)(l->mac.out[i] ^ f[signed_n + i]);
    if (diff)
        return VERIFY_MAC;
    uint16_t at = (uint16_t)(signed_n - STAMP_BYTES);
    uint64_t s = 0;
    for (uint8_t i = STAMP_BYTES; i-- > 0;)
        s = (s << 8) | f[at + i];
    if (s <= l->peer_stamp)
        return VERIFY_REPLAY;
    l->peer_stamp = s;
    f[0] &= (uint8_t)~SIGNED_BIT;
    put16(f + at, crc16_ccitt_false(f, at));
    l->buf_n = (uint16_t)(at + 2);
    return VERIFY_OK;
}

uint16_t link_send(link_t *l, uint8_t type, const uint8_t *payload, uint8_t n, uint8_t *wire)
{
    l->tx_seq++;
    l->buf_n = link_frame(type, l->tx_seq, l->last_seq, payload, n, l->buf);
    l->stats.frames_sent++;
    if (l->keyed) {
        sign_begin(l);
        if (l->slice_rounds)
            return 0;                      /* link_step writes it */
        mac_finish(l);
    }
    return wire_out(l, wire);
}

/* An unsigned frame (a verified one unsigned in place): its event, the seq rule applied. */
static link_event_t frame_event(link_t *l, const uint8_t *f, uint16_t len, uint32_t now_ms)
{
    link_event_t ev = {LINK_EV_NONE, 0, 0, 0, 0, 0};
    frame_t fr;
    uint8_t why = link_parse(f, len, &fr);
    if (why == PARSE_CRC) {
        l->stats.crc_errors++;
        return ev;
    }
    if (why == PARSE_VERSION) {           /* answer, so the host can say which version it met */
        l->last_rx_ms = now_ms;
        l->heard = 1;
        ev.kind = LINK_EV_HELLO;
        return ev;
    }
    if (why != PARSE_OK) {
        l->stats.bad_frames++;
        return ev;
    }
    l->stats.frames_received++;
    l->last_rx_ms = now_ms;
    l->heard = 1;
    if (fr.type == MSG_HOST_HELLO) {
        ev.kind = LINK_EV_HELLO;
    } else if (fr.type == MSG_PING) {
        ev.kind = LINK_EV_PING;
        ev.token = (uint16_t)(fr.payload[0] | ((uint16_t)fr.payload[1] << 8));
    } else {                               /* CMD */
        uint8_t seq = fr.seq;
        uint8_t next = (uint8_t)(l->last_seq == 255 ? 1 : l->last_seq + 1);
        if (seq == l->last_seq && seq != 0) {
            ev.seq = seq;
            if (fr.payload[0] == l->last_op && fr.payload[1] == l->last_count) {
                l->stats.duplicates++;     /* re-acked with the stored status, not re-run */
                ev.kind = LINK_EV_DUPLICATE;
                ev.status = l->last_status;
            } else {
                l->stats.conflicts++;      /* a forged or corrupted CMD took this seq first */
                ev.kind = LINK_EV_CONFLICT;
                ev.status = ACK_CONFLICT;
            }
        } else if (seq != next) {
            l->stats.stale++;              /* an old copy overtaken by newer commands */
        } else {
            ev.kind = LINK_EV_CMD;
            ev.seq = seq;
            ev.op = fr.payload[0];
            ev.count = fr.payload[1];
        }
    }
    return ev;
}

/* The frame in l->buf checked (VERIFY_* of verify_end) and, if good, its event. */
static link_event_t verified_event(link_t *l, uint8_t why)
{
    link_event_t none = {LINK_EV_NONE, 0, 0, 0, 0, 0};
    switch (why) {                         /* refused: counted, not heard, never acted on */
    case VERIFY_CRC: l->stats.crc_errors++; return none;
    case VERIFY_UNSIGNED: l->stats.unsigned_frames++; return none;
    case VERIFY_MAC: l->stats.bad_macs++; return none;
    case VERIFY_REPLAY: l->stats.replays++; return none;
    default: return frame_event(l, l->buf, l->buf_n, l->buf_ms);
    }
}

link_event_t link_handle_frame(link_t *l, const uint8_t *in, uint16_t len, uint32_t now_ms)
{
    if (!l->keyed)
        return frame_event(l, in, len, now_ms);
    link_event_t none = {LINK_EV_NONE, 0, 0, 0, 0, 0};
    if (l->job != LINK_JOB_NONE)
        return none;                       /* the caller feeds no byte while busy */
    if (len > sizeof l->buf)
        len = sizeof l->buf;
    for (uint16_t i = 0; i < len; i++)
        l->buf[i] = in[i];
    l->buf_n = len;
    l->buf_ms = now_ms;
    uint8_t why = verify_begin(l);
    if (why != VERIFY_PENDING)
        return verified_event(l, why);
    if (l->slice_rounds)
        return none;                       /* link_step returns its event */
    mac_finish(l);
    return verified_event(l, verify_end(l));
}

link_event_t link_step(link_t *l, uint8_t *wire, uint16_t *wire_n)
{
    link_event_t none = {LINK_EV_NONE, 0, 0, 0, 0, 0};
    *wire_n = 0;
    if (l->job == LINK_JOB_NONE || !hmac_step(&l->mac, l->slice_rounds ? l->slice_rounds : 64))
        return none;
    if (l->job == LINK_JOB_SIGN) {
        *wire_n = wire_out(l, wire);
        return none;
    }
    return verified_event(l, verify_end(l));
}

link_event_t link_rx_byte(link_t *l, uint8_t byte, uint32_t now_ms)
{
    uint8_t frame[COBS_MAX_FRAME];
    uint16_t n = cobs_feed(&l->dec, byte, frame);
    if (n)
        return link_handle_frame(l, frame, n, now_ms);
    return (link_event_t){LINK_EV_NONE, 0, 0, 0, 0, 0};
}

uint16_t link_reply(link_t *l, const link_event_t *ev, const hello_t *hello, uint8_t *wire)
{
    uint8_t p[HELLO_PAYLOAD_MAX];
    switch (ev->kind) {
    case LINK_EV_HELLO:
        return link_send(l, MSG_ROBOT_HELLO, p, hello_pack(hello, p), wire);
    case LINK_EV_PING:
        put16(p, ev->token);
        return link_send(l, MSG_PONG, p, 2, wire);
    case LINK_EV_CMD:
        if (ev->status != ACK_BUSY) {      /* consumed: exactly once from here on */
            l->last_seq = ev->seq;
            l->last_status = ev->status;
            l->last_op = ev->op;
            l->last_count = ev->count;
        }
        /* fall through */
    case LINK_EV_DUPLICATE:
    case LINK_EV_CONFLICT:
        p[0] = ev->seq;
        p[1] = ev->status;
        return link_send(l, MSG_ACK, p, 2, wire);
    default:
        return 0;
    }
}

void link_amend(link_t *l, uint8_t status)
{
    if (l->last_seq != 0)
        l->last_status = status;
}

uint8_t hello_pack(const hello_t *h, uint8_t *p)
{
    uint8_t n = h->n <= RANGE_SLOTS ? h->n : RANGE_SLOTS;
    p[0] = PROTOCOL_VERSION;
    put16(p + 1, h->cell_mm);
    p[3] = n;
    for (uint8_t k = 0; k < n; k++) {
        uint8_t *q = p + 4 + HELLO_RANGER_BYTES * k;
        put16(q, (uint16_t)h->rangers[k].angle_deg);
        put16(q + 2, h->rangers[k].min_mm);
        put16(q + 4, h->rangers[k].max_mm);
        q[6] = h->rangers[k].model;
    }
    return (uint8_t)(4 + HELLO_RANGER_BYTES * n);
}

uint8_t report_pack(const link_t *l, const report_t *r, uint8_t *p)
{
    p[0] = r->state;
    p[1] = r->flags;
    p[2] = l->last_seq;
    p[3] = l->last_status;
    put16(p + 4, (uint16_t)r->x);
    put16(p + 6, (uint16_t)r->y);
    p[8] = r->heading;
    put32(p + 9, (uint32_t)r->enc_left);
    put32(p + 13, (uint32_t)r->enc_right);
    put32(p + 17, (uint32_t)r->yaw_cdeg);
    for (uint8_t k = 0; k < RANGE_SLOTS; k++)
        put16(p + 21 + 2 * k, r->ranges[k]);
    return REPORT_PAYLOAD;
}

uint16_t link_send_report(link_t *l, const report_t *r, uint8_t *wire)
{
    uint8_t p[REPORT_PAYLOAD];
    return link_send(l, MSG_REPORT, p, report_pack(l, r, p), wire);
}
