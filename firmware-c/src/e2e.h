/*
 * E2E protection of regen.dbc's frames (AUTOSAR E2E Profile 1 style), in portable C99.
 *
 * Byte 0 is a CRC-8 SAE J1850 (polynomial 0x1D, initial value 0xFF, final XOR 0xFF) over the data
 * id -- the CAN id, low byte then high byte -- followed by bytes 1..DLC-1. Bits 8..11 (the low
 * nibble of byte 1) are the alive counter 0..14; 15 is never sent. Bitwise, no table: 256 bytes of
 * flash matter more on a small C2000 part than the few hundred cycles per frame.
 *
 * A payload is one octet per uint8_t element. Where uint8_t is 16 bits (C28x) nothing here relies
 * on a cast truncating: the CRC register is masked to 8 bits after every shift, and each element
 * is read as its low octet, so a driver that leaves garbage in an element's high bits gets the
 * same CRC as a clean copy (while a CRC element with high bits set never matches, see
 * regen_e2e_crc_ok).
 */
#ifndef REGEN_E2E_H
#define REGEN_E2E_H

#include "regen_types.h"

#define REGEN_E2E_COUNTER_MAX 14u

/* CRC-8 SAE J1850 of `len` octets (check value: "123456789" -> 0x4B). */
uint8_t regen_crc8_sae_j1850(const uint8_t *bytes, size_t len);

/* The frame CRC: over the data id (low byte, high byte), then payload[1..len). */
uint8_t regen_e2e_crc(uint16_t data_id, const uint8_t *payload, size_t len);

/* Whether payload[0] is the frame's CRC (an element above 0xFF never is). */
int regen_e2e_crc_ok(uint16_t data_id, const uint8_t *payload, size_t len);

/* Writes the counter into the low nibble of byte 1, then the CRC into byte 0. */
void regen_e2e_protect(uint16_t data_id, uint8_t *payload, size_t len, uint8_t counter);

/* 0..14, then 0 again. */
uint8_t regen_e2e_next_counter(uint8_t counter);

/* The counter a frame carries. */
uint8_t regen_e2e_counter(const uint8_t *payload);

#endif
