#include "e2e.h"

static unsigned crc8_continue(unsigned crc, const uint8_t *bytes, size_t len)
{
    size_t i;
    for (i = 0; i < len; i++) {
        int bit;
        crc ^= (unsigned)bytes[i] & 0xFFu;
        for (bit = 0; bit < 8; bit++) {
            /* Masked every shift: with a 16-bit uint8_t nothing else would drop bit 8. */
            crc = ((crc & 0x80u) ? ((crc << 1) ^ 0x1Du) : (crc << 1)) & 0xFFu;
        }
    }
    return crc;
}

uint8_t regen_crc8_sae_j1850(const uint8_t *bytes, size_t len)
{
    return REGEN_OCTET(crc8_continue(0xFFu, bytes, len) ^ 0xFFu);
}

uint8_t regen_e2e_crc(uint16_t data_id, const uint8_t *payload, size_t len)
{
    uint8_t id[2];
    unsigned crc;
    id[0] = REGEN_OCTET(data_id);
    id[1] = REGEN_OCTET(data_id >> 8);
    /* AUTOSAR E2E Profile 1 (data id mode both): start 0x00 and no final XOR, the net of
     * Crc_CalculateCRC8's own 0xFF in and out and E2E_P01's final XOR (message set 2.0; 1.x used
     * the stand-alone 0xFF/0xFF). */
    crc = crc8_continue(0x00u, id, 2);
    if (len > 1) {
        crc = crc8_continue(crc, payload + 1, len - 1);
    }
    return REGEN_OCTET(crc);
}

int regen_e2e_crc_ok(uint16_t data_id, const uint8_t *payload, size_t len)
{
    return len >= 1 && payload[0] == regen_e2e_crc(data_id, payload, len);
}

void regen_e2e_protect(uint16_t data_id, uint8_t *payload, size_t len, uint8_t counter)
{
    if (len < 2) {
        return;
    }
    payload[1] = (uint8_t)(((unsigned)payload[1] & 0xF0u) | ((unsigned)counter & 0x0Fu));
    payload[0] = regen_e2e_crc(data_id, payload, len);
}

uint8_t regen_e2e_next_counter(uint8_t counter)
{
    return (uint8_t)(counter >= REGEN_E2E_COUNTER_MAX ? 0u : (unsigned)counter + 1u);
}

uint8_t regen_e2e_counter(const uint8_t *payload)
{
    return (uint8_t)((unsigned)payload[1] & 0x0Fu);
}
