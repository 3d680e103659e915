/* NDI Combined API CRC: CRC-16/ARC (polynomial 0x8005 processed reflected as 0xA001, initial
 * value 0, no final XOR), over every byte of a command or reply before its CRC. */
#ifndef AXYB_NDI_CRC_H
#define AXYB_NDI_CRC_H

#include <stddef.h>
#include <stdint.h>

uint16_t ndi_crc16_update(uint16_t crc, const void *data, size_t n);
static inline uint16_t ndi_crc16(const void *data, size_t n)
{
    return ndi_crc16_update(0, data, n);
}

#endif
