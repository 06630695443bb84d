#include "e2e.h"

static uint8_t crc8_continue(uint8_t crc, const uint8_t *bytes, size_t len)
{
    size_t i;
    for (i = 0; i < len; i++) {
        int bit;
        crc ^= bytes[i];
        for (bit = 0; bit < 8; bit++) {
            crc = (uint8_t)((crc & 0x80u) ? (((unsigned)crc << 1) ^ 0x1Du) : ((unsigned)crc << 1));
        }
    }
    return crc;
}

uint8_t regen_crc8_sae_j1850(const uint8_t *bytes, size_t len)
{
    return (uint8_t)(crc8_continue(0xFFu, bytes, len) ^ 0xFFu);
}

uint8_t regen_e2e_crc(uint16_t data_id, const uint8_t *payload, size_t len)
{
    uint8_t id[2];
    uint8_t crc;
    id[0] = (uint8_t)(data_id & 0xFFu);
    id[1] = (uint8_t)(data_id >> 8);
    crc = crc8_continue(0xFFu, id, 2);
    if (len > 1) {
        crc = crc8_continue(crc, payload + 1, len - 1);
    }
    return (uint8_t)(crc ^ 0xFFu);
}

void regen_e2e_protect(uint16_t data_id, uint8_t *payload, size_t len, uint8_t counter)
{
    if (len < 2) {
        return;
    }
    payload[1] = (uint8_t)((payload[1] & 0xF0u) | (counter & 0x0Fu));
    payload[0] = regen_e2e_crc(data_id, payload, len);
}

uint8_t regen_e2e_next_counter(uint8_t counter)
{
    return (uint8_t)(counter >= REGEN_E2E_COUNTER_MAX ? 0u : counter + 1u);
}

uint8_t regen_e2e_counter(const uint8_t *payload)
{
    return (uint8_t)(payload[1] & 0x0Fu);
}
