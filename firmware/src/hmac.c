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

void hmac_sha256(const hmac_key_t *k, const uint8_t *msg, uint16_t n, uint8_t out[HMAC_DIGEST])
{
    SHA256_CTX c = k->inner;
    sha256_update(&c, msg, n);
    sha256_final(&c, out);
    c = k->outer;
    sha256_update(&c, out, HMAC_DIGEST);
    sha256_final(&c, out);
}
