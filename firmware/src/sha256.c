/*********************************************************************
* Filename:   sha256.c
* Author:     Brad Conte (brad AT bradconte.com)
* Copyright:
* Disclaimer: This code is presented "as is" without any guarantees.
* Details:    Implementation of the SHA-256 hashing algorithm.
              SHA-256 is one of the three algorithms in the SHA2
              specification. The others, SHA-384 and SHA-512, are not
              offered in this implementation.
              Algorithm specification can be found here:
               * http://csrc.nist.gov/publications/fips/fips180-2/fips180-2withchangenotice.pdf
              This implementation uses little endian byte order.
*********************************************************************/
/* Vendored from Brad Conte's crypto-algorithms (github.com/B-Con/crypto-algorithms,
 * commit cfbde48414baacf51fc7c74f275190881f037d32), public domain.  Changed for the
 * 8-bit AVR: the round constants live in flash (PROGMEM), the message bytes are
 * widened to WORD before they are shifted (int is 16 bits there), the rotations are
 * built of byte moves (ROTRIGHT, SHR), string.h for memory.h.  Added: the sliced
 * compression (sha256_slice_begin, sha256_slice_run, its message schedule a rolling
 * window of 16 words), so that a caller's loop can run other work between a few rounds;
 * sha256_transform runs it whole. */

/*************************** HEADER FILES ***************************/
#include <stdlib.h>
#include <string.h>
#ifdef __AVR__
#include <avr/pgmspace.h>
#define K(i) pgm_read_dword(&k[i])
#else
#define PROGMEM
#define K(i) k[i]
#endif
#include "sha256.h"

/****************************** MACROS ******************************/
#ifdef __AVR__
/* avr-gcc shifts a 32-bit word by a constant bit by bit in a loop: a rotation is made
 * of whole-byte moves and at most four one-bit steps instead. */
static inline __attribute__((always_inline)) WORD rotr1(WORD x) { return (x >> 1) | ((x & 1) ? 0x80000000UL : 0); }
static inline __attribute__((always_inline)) WORD rotl1(WORD x) { return (x << 1) | ((x & 0x80000000UL) ? 1 : 0); }
static inline __attribute__((always_inline)) WORD rotr8(WORD x) { return (x >> 8) | (x << 24); }
static inline __attribute__((always_inline)) WORD rotr(WORD x, uint8_t n)
{
	while (n >= 8) { x = rotr8(x); n -= 8; }
	if (n > 4) { x = rotr8(x); while (n++ < 8) x = rotl1(x); }
	else while (n--) x = rotr1(x);
	return x;
}
static inline __attribute__((always_inline)) WORD shr(WORD x, uint8_t n)
{
	while (n >= 8) { x >>= 8; n -= 8; }
	while (n--) x >>= 1;
	return x;
}
#define ROTRIGHT(a,b) rotr((a), (b))
#define SHR(a,b) shr((a), (b))
#else
#define ROTRIGHT(a,b) (((a) >> (b)) | ((a) << (32-(b))))
#define SHR(a,b) ((a) >> (b))
#endif
#define ROTLEFT(a,b) (((a) << (b)) | ((a) >> (32-(b))))

#define CH(x,y,z) (((x) & (y)) ^ (~(x) & (z)))
#define MAJ(x,y,z) (((x) & (y)) ^ ((x) & (z)) ^ ((y) & (z)))
#define EP0(x) (ROTRIGHT(x,2) ^ ROTRIGHT(x,13) ^ ROTRIGHT(x,22))
#define EP1(x) (ROTRIGHT(x,6) ^ ROTRIGHT(x,11) ^ ROTRIGHT(x,25))
#define SIG0(x) (ROTRIGHT(x,7) ^ ROTRIGHT(x,18) ^ SHR(x,3))
#define SIG1(x) (ROTRIGHT(x,17) ^ ROTRIGHT(x,19) ^ SHR(x,10))

/**************************** VARIABLES *****************************/
static const WORD k[64] PROGMEM = {
	0x428a2f98,0x71374491,0xb5c0fbcf,0xe9b5dba5,0x3956c25b,0x59f111f1,0x923f82a4,0xab1c5ed5,
	0xd807aa98,0x12835b01,0x243185be,0x550c7dc3,0x72be5d74,0x80deb1fe,0x9bdc06a7,0xc19bf174,
	0xe49b69c1,0xefbe4786,0x0fc19dc6,0x240ca1cc,0x2de92c6f,0x4a7484aa,0x5cb0a9dc,0x76f988da,
	0x983e5152,0xa831c66d,0xb00327c8,0xbf597fc7,0xc6e00bf3,0xd5a79147,0x06ca6351,0x14292967,
	0x27b70a85,0x2e1b2138,0x4d2c6dfc,0x53380d13,0x650a7354,0x766a0abb,0x81c2c92e,0x92722c85,
	0xa2bfe8a1,0xa81a664b,0xc24b8b70,0xc76c51a3,0xd192e819,0xd6990624,0xf40e3585,0x106aa070,
	0x19a4c116,0x1e376c08,0x2748774c,0x34b0bcb5,0x391c0cb3,0x4ed8aa4a,0x5b9cca4f,0x682e6ff3,
	0x748f82ee,0x78a5636f,0x84c87814,0x8cc70208,0x90befffa,0xa4506ceb,0xbef9a3f7,0xc67178f2
};

/*********************** FUNCTION DEFINITIONS ***********************/
void sha256_slice_begin(SHA256_SLICE *s, const SHA256_CTX *ctx, const BYTE data[])
{
	WORD i, j;

	for (i = 0, j = 0; i < 16; ++i, j += 4)
		s->w[i] = ((WORD)data[j] << 24) | ((WORD)data[j + 1] << 16) | ((WORD)data[j + 2] << 8) | (data[j + 3]);
	for (i = 0; i < 8; ++i)
		s->v[i] = ctx->state[i];
	s->round = 0;
}

int sha256_slice_run(SHA256_SLICE *s, SHA256_CTX *ctx, uint8_t n)
{
	WORD a, b, c, d, e, f, g, h, t1, t2, m;
	uint8_t i = s->round;
	/* in 16 bits: round + n may pass 255 */
	uint8_t end = (uint16_t)i + n < 64 ? (uint8_t)(i + n) : 64;

	a = s->v[0];
	b = s->v[1];
	c = s->v[2];
	d = s->v[3];
	e = s->v[4];
	f = s->v[5];
	g = s->v[6];
	h = s->v[7];

	for ( ; i < end; ++i) {
		/* m[i] = SIG1(m[i-2]) + m[i-7] + SIG0(m[i-15]) + m[i-16], m[i-16] in w[i & 15] */
		if (i < 16)
			m = s->w[i];
		else
			s->w[i & 15] = m = SIG1(s->w[(i - 2) & 15]) + s->w[(i - 7) & 15]
			                   + SIG0(s->w[(i - 15) & 15]) + s->w[i & 15];
		t1 = h + EP1(e) + CH(e,f,g) + K(i) + m;
		t2 = EP0(a) + MAJ(a,b,c);
		h = g;
		g = f;
		f = e;
		e = d + t1;
		d = c;
		c = b;
		b = a;
		a = t1 + t2;
	}
	s->round = i;
	if (i < 64) {
		s->v[0] = a;
		s->v[1] = b;
		s->v[2] = c;
		s->v[3] = d;
		s->v[4] = e;
		s->v[5] = f;
		s->v[6] = g;
		s->v[7] = h;
		return 0;
	}
	ctx->state[0] += a;
	ctx->state[1] += b;
	ctx->state[2] += c;
	ctx->state[3] += d;
	ctx->state[4] += e;
	ctx->state[5] += f;
	ctx->state[6] += g;
	ctx->state[7] += h;
	return 1;
}

/* The whole compression, as the slices run it (one copy of the rounds in flash). */
void sha256_transform(SHA256_CTX *ctx, const BYTE data[])
{
	SHA256_SLICE s;

	sha256_slice_begin(&s, ctx, data);
	sha256_slice_run(&s, ctx, 64);
}

void sha256_init(SHA256_CTX *ctx)
{
	ctx->datalen = 0;
	ctx->bitlen = 0;
	ctx->state[0] = 0x6a09e667;
	ctx->state[1] = 0xbb67ae85;
	ctx->state[2] = 0x3c6ef372;
	ctx->state[3] = 0xa54ff53a;
	ctx->state[4] = 0x510e527f;
	ctx->state[5] = 0x9b05688c;
	ctx->state[6] = 0x1f83d9ab;
	ctx->state[7] = 0x5be0cd19;
}

void sha256_update(SHA256_CTX *ctx, const BYTE data[], size_t len)
{
	WORD i;

	for (i = 0; i < len; ++i) {
		ctx->data[ctx->datalen] = data[i];
		ctx->datalen++;
		if (ctx->datalen == 64) {
			sha256_transform(ctx, ctx->data);
			ctx->bitlen += 512;
			ctx->datalen = 0;
		}
	}
}

void sha256_final(SHA256_CTX *ctx, BYTE hash[])
{
	WORD i;

	i = ctx->datalen;

	// Pad whatever data is left in the buffer.
	if (ctx->datalen < 56) {
		ctx->data[i++] = 0x80;
		while (i < 56)
			ctx->data[i++] = 0x00;
	}
	else {
		ctx->data[i++] = 0x80;
		while (i < 64)
			ctx->data[i++] = 0x00;
		sha256_transform(ctx, ctx->data);
		memset(ctx->data, 0, 56);
	}

	// Append to the padding the total message's length in bits and transform.
	ctx->bitlen += ctx->datalen * 8;
	ctx->data[63] = ctx->bitlen;
	ctx->data[62] = ctx->bitlen >> 8;
	ctx->data[61] = ctx->bitlen >> 16;
	ctx->data[60] = ctx->bitlen >> 24;
	ctx->data[59] = ctx->bitlen >> 32;
	ctx->data[58] = ctx->bitlen >> 40;
	ctx->data[57] = ctx->bitlen >> 48;
	ctx->data[56] = ctx->bitlen >> 56;
	sha256_transform(ctx, ctx->data);

	// Since this implementation uses little endian byte ordering and SHA uses big endian,
	// reverse all the bytes when copying the final state to the output hash.
	for (i = 0; i < 4; ++i) {
		hash[i]      = (ctx->state[0] >> (24 - i * 8)) & 0x000000ff;
		hash[i + 4]  = (ctx->state[1] >> (24 - i * 8)) & 0x000000ff;
		hash[i + 8]  = (ctx->state[2] >> (24 - i * 8)) & 0x000000ff;
		hash[i + 12] = (ctx->state[3] >> (24 - i * 8)) & 0x000000ff;
		hash[i + 16] = (ctx->state[4] >> (24 - i * 8)) & 0x000000ff;
		hash[i + 20] = (ctx->state[5] >> (24 - i * 8)) & 0x000000ff;
		hash[i + 24] = (ctx->state[6] >> (24 - i * 8)) & 0x000000ff;
		hash[i + 28] = (ctx->state[7] >> (24 - i * 8)) & 0x000000ff;
	}
}
