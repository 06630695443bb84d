#include "avr_io.h"

#include <stdint.h>
#include <stdio.h>

#include "semihost.h"

#define REG(a) (*(volatile uint8_t *)(a))

static int put(char c, FILE *f)
{
    (void)f;
    REG(REGEN_SEMI_PUTC) = (uint8_t)c;
    return 0;
}

static int get(FILE *f)
{
    uint8_t c = REG(REGEN_SEMI_GETC);
    (void)f;
    return c == 0 ? _FDEV_EOF : (int)c;
}

static FILE channel = FDEV_SETUP_STREAM(put, get, _FDEV_SETUP_RW);

void regen_avr_io_init(void)
{
    stdout = stdin = stderr = &channel;
}

int regen_avr_has_input(void)
{
    return REG(REGEN_SEMI_CTRL) == 1;
}

void regen_avr_exit(int status)
{
    REG(REGEN_SEMI_CTRL) = (uint8_t)status;
    for (;;) {
    }
}
