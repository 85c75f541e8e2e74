/*
 * HMAC-SHA256 (RFC 2104) on the vendored SHA-256 (sha256.c, Brad Conte's, public
 * domain).  The key's inner and outer pads are hashed once, when the key is set, so
 * that a MAC of a frame (at most 55 bytes: one block) costs two compressions.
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

/* The key (any length; one longer than a block is hashed first, as RFC 2104 says). */
void hmac_sha256_key(hmac_key_t *k, const uint8_t *key, uint16_t n);
void hmac_sha256(const hmac_key_t *k, const uint8_t *msg, uint16_t n, uint8_t out[HMAC_DIGEST]);
#endif
