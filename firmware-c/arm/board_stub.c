/*
 * A minimal Cortex-M4F image around the node, so that arm-none-eabi-gcc links the whole template
 * (vector table, start-up, the node, cantools' code, libgcc) and arm-none-eabi-size reports what
 * a board would carry. It has no CAN driver: a board port replaces can_receive / can_send with
 * its CAN module's (bxCAN, C2000 DCAN/MCAN) and the loop with its timer or receive interrupt.
 * Not run in CI: the Rust firmware is the image that runs under QEMU.
 */
#include <stdint.h>
#include <string.h>

#include "node.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);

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

__attribute__((section(".vectors"), used)) static const void *const vectors[16] = {
    &_estack, (const void *)reset_handler, (const void *)default_handler, (const void *)default_handler,
};

/* The board's CAN driver goes here. */
static volatile regen_frame_t mailbox;
static volatile int mailbox_full;

static int can_receive(regen_frame_t *f)
{
    if (!mailbox_full) {
        return 0;
    }
    f->id = mailbox.id;
    f->len = mailbox.len;
    memcpy(f->data, (const void *)mailbox.data, 8);
    mailbox_full = 0;
    return 1;
}

static void can_send(const regen_frame_t *f)
{
    mailbox.id = f->id;
    mailbox.len = f->len;
}

static regen_node_t node;

int main(void)
{
    regen_node_init(&node, &REGEN_CAL_DEFAULT, 1000u);
    for (;;) {
        regen_frame_t f;
        regen_frames_t out;
        uint32_t k;
        uint8_t i;
        if (can_receive(&f) && regen_node_on_frame(&node, regen_node_lockstep_clock_us(&node), &f, &k)) {
            regen_node_lockstep_step(&node, k, &out);
            for (i = 0; i < out.count; i++) {
                can_send(&out.frame[i]);
            }
        }
    }
}
