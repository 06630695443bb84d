/* The channel between the avr build and its simulator (avr/run_avr.c): three general-purpose I/O
 * registers of the ATmega2560, by data-space address, that simavr lets the harness watch. */
#ifndef REGEN_SEMIHOST_H
#define REGEN_SEMIHOST_H
#define REGEN_SEMI_PUTC 0x3Eu  /* GPIOR0: write a character to the simulator's stdout */
#define REGEN_SEMI_CTRL 0x4Au  /* GPIOR1: write the exit status; read 1 if there is input */
#define REGEN_SEMI_GETC 0x4Bu  /* GPIOR2: read the next input character, 0 at its end */
#endif
