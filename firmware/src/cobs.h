/* COBS byte stuffing with a 0x00 delimiter (docs/protocol.md, section 1). */
#ifndef DPP_COBS_H
#define DPP_COBS_H
#include <stdint.h>
#ifdef __cplusplus
extern "C" {
#endif

#define COBS_MAX_FRAME   253   /* decoded */
#define COBS_MAX_ENCODED 254   /* stuffed, between two delimiters */

/* Stuff n bytes (1..253) into out (n + 1 bytes written, no delimiters); returns that length. */
uint16_t cobs_encode(const uint8_t *in, uint16_t n, uint8_t *out);
/* Unstuff n bytes; returns the decoded length, or -1 when a code byte points past the end. */
int16_t cobs_decode(const uint8_t *in, uint16_t n, uint8_t *out);

/* A streaming decoder: feed it one byte at a time. */
typedef struct {
    uint8_t buf[COBS_MAX_ENCODED];
    uint16_t len;
    uint8_t discarding;        /* an oversize segment: drop bytes until the next 0x00 */
    uint32_t garbage_bytes;    /* bytes of segments that did not decode or grew too long */
    uint32_t frames;
} cobs_decoder_t;

void cobs_decoder_init(cobs_decoder_t *d);
/* Returns the length of the frame completed by this byte (written to out, which holds
 * COBS_MAX_FRAME bytes), or 0 when no frame is complete (or it was empty or bad). */
uint16_t cobs_feed(cobs_decoder_t *d, uint8_t byte, uint8_t *out);

#ifdef __cplusplus
}
#endif
#endif
