#include "cobs.h"

uint16_t cobs_encode(const uint8_t *in, uint16_t n, uint8_t *out)
{
    uint16_t code_at = 0, o = 1;
    uint8_t code = 1;
    for (uint16_t i = 0; i < n; i++) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = o++;
            code = 1;
        } else {
            out[o++] = in[i];
            if (++code == 0xFF) {
                /* a full block of 254 data bytes: its code says "no zero follows" */
                out[code_at] = code;
                if (i + 1 == n)
                    return o;
                code_at = o++;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    return o;
}

int16_t cobs_decode(const uint8_t *in, uint16_t n, uint8_t *out)
{
    uint16_t i = 0, o = 0;
    while (i < n) {
        uint8_t code = in[i++];
        if (code == 0 || i + code - 1 > n)
            return -1;
        for (uint8_t k = 1; k < code; k++) {
            if (in[i] == 0)
                return -1;
            out[o++] = in[i++];
        }
        if (code != 0xFF && i < n)
            out[o++] = 0;
    }
    return (int16_t)o;
}

void cobs_decoder_init(cobs_decoder_t *d)
{
    d->len = 0;
    d->discarding = 0;
    d->garbage_bytes = 0;
    d->frames = 0;
}

uint16_t cobs_feed(cobs_decoder_t *d, uint8_t byte, uint8_t *out)
{
    if (byte != 0) {
        if (d->discarding) {
            d->garbage_bytes++;
        } else if (d->len >= COBS_MAX_ENCODED) {
            d->garbage_bytes += d->len + 1;
            d->len = 0;
            d->discarding = 1;
        } else {
            d->buf[d->len++] = byte;
        }
        return 0;
    }
    if (d->discarding) {
        d->discarding = 0;
        return 0;
    }
    uint16_t len = d->len;
    d->len = 0;
    if (len == 0)
        return 0;                      /* an empty segment: two delimiters in a row */
    int16_t m = cobs_decode(d->buf, len, out);
    if (m < 0) {
        d->garbage_bytes += len;
        return 0;
    }
    if (m == 0)
        return 0;
    d->frames++;
    return (uint16_t)m;
}
