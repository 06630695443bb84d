/*
 * A minimal Cortex-M4F image around the node, so that arm-none-eabi-gcc links the whole template
 * (vector table, start-up, the node, cantools' code, libgcc) and arm-none-eabi-size reports what
 * a board would carry. It has no CAN driver: a board port replaces can_receive / can_send with
 * its CAN module's (bxCAN; on a C2000, c2000/regen_c2000.c) and keeps the shape of main: one
 * context feeds the node, an interrupt only keeps the clock. Not run in CI: the Rust firmware is
 * the image that runs under QEMU.
 */
#include <stdint.h>
#include <string.h>

#include "node.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);

/* The board's clock: microseconds, kept by SysTick every 1 ms (16 MHz HSI after reset). */
static volatile uint32_t clock_us;

void reset_handler(void)
{
    uint32_t *src = &_sidata, *dst = &_sdata;
    while (dst < &_edata) {
        *dst++ = *src++;
    }
    for (dst = &_sbss; dst < &_ebss; dst++) {
        *dst = 0;
    }
    /* Enable the FPU (CP10, CP11 full access) before any float instruction. */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm volatile("dsb\n isb");
    (void)main();
    for (;;) {
    }
}

static void default_handler(void)
{
    for (;;) {
    }
}

static void systick_handler(void)
{
    clock_us += 1000u;
}

__attribute__((section(".vectors"), used)) static const void *const vectors[16] = {
    &_estack,
    (const void *)reset_handler,
    (const void *)default_handler,
    (const void *)default_handler,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    (const void *)systick_handler,
};

/* The board's CAN driver goes here. */
static volatile regen_frame_t mailbox;
static volatile int mailbox_full;

static int can_receive(regen_frame_t *f)
{
    uint8_t i;
    if (!mailbox_full) {
        return 0;
    }
    f->id = mailbox.id;
    f->len = mailbox.len;
    for (i = 0; i < 8u; i++) {
        f->data[i] = mailbox.data[i];
    }
    mailbox_full = 0;
    return 1;
}

static void can_send(const regen_frame_t *f)
{
    uint8_t i;
    mailbox.id = f->id;
    mailbox.len = f->len;
    for (i = 0; i < 8u; i++) {
        mailbox.data[i] = f->data[i];
    }
}

static void send_all(const regen_frames_t *out)
{
    uint8_t i;
    for (i = 0; i < out->count; i++) {
        can_send(&out->frame[i]);
    }
}

static regen_node_t node;

int main(void)
{
    /* SysTick: 1 ms at 16 MHz, processor clock, interrupt on. */
    *(volatile uint32_t *)0xE000E014u = 16000u - 1u;
    *(volatile uint32_t *)0xE000E018u = 0u;
    *(volatile uint32_t *)0xE000E010u = 7u;
    regen_node_init(&node, &REGEN_CAL_DEFAULT);
    for (;;) {
        regen_frame_t f;
        regen_frames_t out;
        if (can_receive(&f)) {
            regen_node_receive(&node, clock_us, &f, &out);
            send_all(&out);
        }
        regen_node_poll(&node, clock_us, &out);
        send_all(&out);
    }
}
