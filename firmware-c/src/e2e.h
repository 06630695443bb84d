/*
 * E2E protection of regen.dbc's frames (AUTOSAR E2E Profile 1 style), in portable C99.
 *
 * Byte 0 is a CRC-8 SAE J1850 (polynomial 0x1D, initial value 0xFF, final XOR 0xFF) over the data
 * id -- the CAN id, low byte then high byte -- followed by bytes 1..DLC-1. Bits 8..11 (the low
 * nibble of byte 1) are the alive counter 0..14; 15 is never sent. Bitwise, no table: 256 bytes of
 * flash matter more on a small C2000 part than the few hundred cycles per frame.
 */
#ifndef REGEN_E2E_H
#define REGEN_E2E_H

#include <stdint.h>
#include <stddef.h>

#define REGEN_E2E_COUNTER_MAX 14u

/* CRC-8 SAE J1850 of `len` bytes (check value: "123456789" -> 0x4B). */
uint8_t regen_crc8_sae_j1850(const uint8_t *bytes, size_t len);

/* The frame CRC: over the data id (low byte, high byte), then payload[1..len). */
uint8_t regen_e2e_crc(uint16_t data_id, const uint8_t *payload, size_t len);

/* Writes the counter into the low nibble of byte 1, then the CRC into byte 0. */
void regen_e2e_protect(uint16_t data_id, uint8_t *payload, size_t len, uint8_t counter);

/* 0..14, then 0 again. */
uint8_t regen_e2e_next_counter(uint8_t counter);

/* The counter a frame carries. */
uint8_t regen_e2e_counter(const uint8_t *payload);

#endif
