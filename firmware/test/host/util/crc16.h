/* Host build only: avr-libc's _crc_xmodem_update as its documentation gives it in C
 * (the AVR build uses avr-libc's own <util/crc16.h>, hand-written assembly). */
#ifndef DPP_HOST_CRC16_H
#define DPP_HOST_CRC16_H
#include <stdint.h>
static inline uint16_t _crc_xmodem_update(uint16_t crc, uint8_t data)
{
    crc = crc ^ ((uint16_t)data << 8);
    for (int i = 0; i < 8; i++)
        crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x1021) : (uint16_t)(crc << 1);
    return crc;
}
#endif
