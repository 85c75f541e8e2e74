/*
 * HMAC-SHA256 (RFC 2104) on the vendored SHA-256 (sha256.c, Brad Conte's, public
 * domain).  The key's inner and outer pads are hashed once, when the key is set, so
 * that a MAC of a frame (at most 55 bytes: one block) costs two compressions.  A MAC is
 * also computed in steps of a few SHA-256 rounds (hmac_job_t), so that the firmware's loop
 * serves its control step between them.
 */
#ifndef DPP_HMAC_H
#define DPP_HMAC_H
#include <stdint.h>
#include "sha256.h"

#define HMAC_BLOCK 64
#define HMAC_DIGEST 32

typedef struct {
    SHA256_CTX inner, outer;    /* SHA-256 after key ^ ipad, key ^ opad */
} hmac_key_t;

/* A MAC under way: the hash, the compression in progress, how much of the message is in. */
typedef struct {
    const hmac_key_t *key;
    const uint8_t *msg;         /* the caller's: it must stay put until the MAC is done */
    uint16_t n, at;
    SHA256_CTX c;
    SHA256_SLICE s;
    uint8_t phase, compressing;
    uint8_t out[HMAC_DIGEST];   /* the MAC, once hmac_step has returned 1 */
} hmac_job_t;

/* The key (any length; one longer than a block is hashed first, as RFC 2104 says). */
void hmac_sha256_key(hmac_key_t *k, const uint8_t *key, uint16_t n);
void hmac_sha256(const hmac_key_t *k, const uint8_t *msg, uint16_t n, uint8_t out[HMAC_DIGEST]);
/* The MAC of msg (n bytes) under k, begun; no SHA-256 round runs here. */
void hmac_begin(hmac_job_t *j, const hmac_key_t *k, const uint8_t *msg, uint16_t n);
/* One step: at most `rounds` SHA-256 rounds (64 make a compression), or the padding of a
 * block.  Returns 1 once j->out holds the MAC (and on every later call), 0 before. */
uint8_t hmac_step(hmac_job_t *j, uint8_t rounds);
#endif
