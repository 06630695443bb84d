/* stdio of the avr build on the simulator's channel (semihost.h). */
#ifndef REGEN_AVR_IO_H
#define REGEN_AVR_IO_H
void regen_avr_io_init(void);
int regen_avr_has_input(void);
void regen_avr_exit(int status);
#endif
