/*
 * The tests' assertion and output, portable to the avr build: there string literals would be
 * copied into the ATmega2560's 8 KB of RAM, so they stay in flash (PSTR, printf_P).
 */
#ifndef REGEN_CHECK_H
#define REGEN_CHECK_H
#include <stdio.h>

#ifdef __AVR__
#include <avr/pgmspace.h>
#define TPRINTF(fmt, ...) printf_P(PSTR(fmt), ##__VA_ARGS__)
#define CHECK(cond)                                                                               \
    do {                                                                                          \
        checks++;                                                                                 \
        if (!(cond)) {                                                                            \
            printf_P(PSTR("%S:%d: check failed: %S\n"), PSTR(__FILE__), __LINE__, PSTR(#cond));  \
            failures++;                                                                           \
        }                                                                                         \
    } while (0)
#else
#define TPRINTF(fmt, ...) printf(fmt, ##__VA_ARGS__)
#define CHECK(cond)                                                                               \
    do {                                                                                          \
        checks++;                                                                                 \
        if (!(cond)) {                                                                            \
            printf("%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);                       \
            failures++;                                                                           \
        }                                                                                         \
    } while (0)
#endif

extern int failures;
extern long checks;

void test_c2000(void);

#endif
