/*
 * Runs the avr build of the tests (an ATmega2560 ELF) on simavr, the library of Debian's simavr:
 * its stdout is the firmware's (semihost.h), its stdin (a bench recording, optional) is fed to
 * the firmware's, and its exit status is the firmware's. A firmware that crashes, or runs more
 * cycles than the limit, fails.
 *
 *   run_avr FIRMWARE.elf [INPUT]
 */
#include <stdio.h>
#include <stdlib.h>

#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"

#include "semihost.h"

static FILE *input;
static int exit_status = -1;

static void on_putc(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)avr;
    (void)addr;
    (void)param;
    putchar(v);
}

static void on_exit_status(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)addr;
    (void)param;
    exit_status = v;
    avr->state = cpu_Done;
}

static uint8_t on_has_input(struct avr_t *avr, avr_io_addr_t addr, void *param)
{
    (void)avr;
    (void)addr;
    (void)param;
    return input != NULL;
}

static uint8_t on_getc(struct avr_t *avr, avr_io_addr_t addr, void *param)
{
    int c = input != NULL ? fgetc(input) : EOF;
    (void)avr;
    (void)addr;
    (void)param;
    return c == EOF || c == 0 ? 0 : (uint8_t)c;
}

int main(int argc, char **argv)
{
    static elf_firmware_t fw;
    avr_t *avr;
    const avr_cycle_count_t limit = 40000000000ull; /* 40 G cycles: a hang, not a slow test */
    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: run_avr FIRMWARE.elf [INPUT]\n");
        return 2;
    }
    if (argc == 3 && (input = fopen(argv[2], "r")) == NULL) {
        perror(argv[2]);
        return 2;
    }
    if (elf_read_firmware(argv[1], &fw) != 0) {
        fprintf(stderr, "run_avr: cannot read %s\n", argv[1]);
        return 2;
    }
    avr = avr_make_mcu_by_name("atmega2560");
    if (avr == NULL) {
        fprintf(stderr, "run_avr: simavr has no atmega2560\n");
        return 2;
    }
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    avr->frequency = 16000000;
    avr_register_io_write(avr, REGEN_SEMI_PUTC, on_putc, NULL);
    avr_register_io_write(avr, REGEN_SEMI_CTRL, on_exit_status, NULL);
    avr_register_io_read(avr, REGEN_SEMI_CTRL, on_has_input, NULL);
    avr_register_io_read(avr, REGEN_SEMI_GETC, on_getc, NULL);
    for (;;) {
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) {
            break;
        }
        if (avr->cycle > limit) {
            fprintf(stderr, "run_avr: no exit after %llu cycles\n", (unsigned long long)avr->cycle);
            return 1;
        }
    }
    fflush(stdout);
    fprintf(stderr, "run_avr: %s after %llu cycles (%.2f s at 16 MHz), exit status %d\n",
            exit_status < 0 ? "crashed" : "done", (unsigned long long)avr->cycle, (double)avr->cycle / 16e6,
            exit_status);
    return exit_status < 0 ? 1 : exit_status;
}
