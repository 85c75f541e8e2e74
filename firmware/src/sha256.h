/*********************************************************************
* Filename:   sha256.h
* Author:     Brad Conte (brad AT bradconte.com)
* Copyright:
* Disclaimer: This code is presented "as is" without any guarantees.
* Details:    Defines the API for the corresponding SHA1 implementation.
*********************************************************************/
/* Vendored from Brad Conte's crypto-algorithms (github.com/B-Con/crypto-algorithms,
 * commit cfbde48414baacf51fc7c74f275190881f037d32), public domain.  Changed for the
 * 8-bit AVR: WORD is uint32_t (int is 16 bits there).  Added: SHA256_SLICE, a
 * compression run a few rounds at a time (sha256_slice_begin, sha256_slice_run). */

#ifndef SHA256_H
#define SHA256_H

/*************************** HEADER FILES ***************************/
#include <stddef.h>
#include <stdint.h>

/****************************** MACROS ******************************/
#define SHA256_BLOCK_SIZE 32            // SHA256 outputs a 32 byte digest

/**************************** DATA TYPES ****************************/
typedef unsigned char BYTE;             // 8-bit byte
typedef uint32_t      WORD;             // 32-bit word

typedef struct {
	BYTE data[64];
	WORD datalen;
	unsigned long long bitlen;
	WORD state[8];
} SHA256_CTX;

/* One compression under way: the working variables a..h, the message schedule as a
 * rolling window of 16 words, the next round (64: done). */
typedef struct {
	WORD v[8];
	WORD w[16];
	uint8_t round;
} SHA256_SLICE;

/*********************** FUNCTION DECLARATIONS **********************/
void sha256_transform(SHA256_CTX *ctx, const BYTE data[]);
void sha256_init(SHA256_CTX *ctx);
void sha256_update(SHA256_CTX *ctx, const BYTE data[], size_t len);
void sha256_final(SHA256_CTX *ctx, BYTE hash[]);
/* The compression of the 64-byte block data into ctx, begun (data may change after it). */
void sha256_slice_begin(SHA256_SLICE *s, const SHA256_CTX *ctx, const BYTE data[]);
/* At most n of its rounds run; returns 1 once the 64th has run and the block is added into
 * ctx's state (as sha256_transform would have), 0 while rounds are left. */
int sha256_slice_run(SHA256_SLICE *s, SHA256_CTX *ctx, uint8_t n);

#endif   // SHA256_H
