#include "hmac.h"
#include <string.h>

void hmac_sha256_key(hmac_key_t *k, const uint8_t *key, uint16_t n)
{
    uint8_t pad[HMAC_BLOCK];
    memset(pad, 0, sizeof pad);
    if (n > HMAC_BLOCK) {
        SHA256_CTX c;
        sha256_init(&c);
        sha256_update(&c, key, n);
        sha256_final(&c, pad);
    } else {
        memcpy(pad, key, n);
    }
    for (uint8_t i = 0; i < HMAC_BLOCK; i++)
        pad[i] ^= 0x36;
    sha256_init(&k->inner);
    sha256_update(&k->inner, pad, HMAC_BLOCK);
    for (uint8_t i = 0; i < HMAC_BLOCK; i++)
        pad[i] ^= 0x36 ^ 0x5c;
    sha256_init(&k->outer);
    sha256_update(&k->outer, pad, HMAC_BLOCK);
    memset(pad, 0, sizeof pad);
}

/* What block hmac_step compresses next: the message's, its last (padded) one, a block of
 * only the length when the padding spills over, the outer hash's one block; then done. */
enum { HJ_MESSAGE, HJ_LENGTH, HJ_INNER_LAST, HJ_OUTER_LAST, HJ_DONE };

void hmac_begin(hmac_job_t *j, const hmac_key_t *k, const uint8_t *msg, uint16_t n)
{
    j->key = k;
    j->msg = msg;
    j->n = n;
    j->at = 0;
    j->c = k->inner;
    j->phase = HJ_MESSAGE;
    j->compressing = 0;
}

/* SHA-256's closing 64-bit length (bits, big-endian) in bytes 56..63, as sha256_final. */
static void put_bitlen(SHA256_CTX *c)
{
    for (uint8_t i = 0; i < 8; i++)
        c->data[63 - i] = (uint8_t)(c->bitlen >> (8 * i));
}

static void digest(const SHA256_CTX *c, uint8_t out[HMAC_DIGEST])
{
    for (uint8_t i = 0; i < 8; i++)
        for (uint8_t b = 0; b < 4; b++)
            out[4 * i + b] = (uint8_t)(c->state[i] >> (24 - 8 * b));
}

uint8_t hmac_step(hmac_job_t *j, uint8_t rounds)
{
    SHA256_CTX *c = &j->c;
    if (j->compressing) {
        if (!sha256_slice_run(&j->s, c, rounds))
            return 0;
        j->compressing = 0;
    }
    /* the next block, padded as sha256_update and sha256_final pad it */
    switch (j->phase) {
    case HJ_MESSAGE:
        while (j->at < j->n && c->datalen < HMAC_BLOCK)
            c->data[c->datalen++] = j->msg[j->at++];
        if (c->datalen == HMAC_BLOCK) {
            c->bitlen += 512;
            c->datalen = 0;
            break;
        }
        c->data[c->datalen] = 0x80;
        c->bitlen += c->datalen * 8;
        if (c->datalen < 56) {
            memset(c->data + c->datalen + 1, 0, 55 - c->datalen);
            put_bitlen(c);
            j->phase = HJ_INNER_LAST;
        } else {
            memset(c->data + c->datalen + 1, 0, HMAC_BLOCK - 1 - c->datalen);
            j->phase = HJ_LENGTH;
        }
        break;
    case HJ_LENGTH:
        memset(c->data, 0, 56);
        put_bitlen(c);
        j->phase = HJ_INNER_LAST;
        break;
    case HJ_INNER_LAST:                     /* the inner hash is done: the outer's block */
        digest(c, j->out);
        *c = j->key->outer;
        memcpy(c->data, j->out, HMAC_DIGEST);
        c->data[HMAC_DIGEST] = 0x80;
        memset(c->data + HMAC_DIGEST + 1, 0, 55 - HMAC_DIGEST);
        c->bitlen += 8 * HMAC_DIGEST;
        put_bitlen(c);
        j->phase = HJ_OUTER_LAST;
        break;
    case HJ_OUTER_LAST:
        digest(c, j->out);
        j->phase = HJ_DONE;
        return 1;
    default:
        return 1;
    }
    sha256_slice_begin(&j->s, c, c->data);
    j->compressing = 1;
    return 0;
}

void hmac_sha256(const hmac_key_t *k, const uint8_t *msg, uint16_t n, uint8_t out[HMAC_DIGEST])
{
    hmac_job_t j;
    hmac_begin(&j, k, msg, n);
    while (!hmac_step(&j, 64))
        ;
    memcpy(out, j.out, HMAC_DIGEST);
}
