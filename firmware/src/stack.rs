//! Stack high-water mark by painting: at boot every word between the end of the static data and
//! the current stack pointer is set to a pattern; the deepest word no longer holding it is as far
//! as the stack has grown.

const PAINT: u32 = 0xDEAD_BEEF;

unsafe extern "C" {
    static mut __sheap: u32;
    static _stack_start: u32;
}

fn bounds() -> (usize, usize) {
    let bottom = core::ptr::addr_of!(__sheap) as usize;
    let top = core::ptr::addr_of!(_stack_start) as usize;
    (bottom, top)
}

/// Paints the free stack below the current frame (leaving 64 bytes of margin).
#[inline(never)]
pub fn paint() {
    let (bottom, _) = bounds();
    let sp = cortex_m::register::msp::read() as usize - 64;
    let mut p = bottom;
    // bounded: one word at a time from the statics' end to the stack pointer.
    while p < sp {
        // SAFETY: [bottom, sp) is RAM between the statics and the live stack, owned by no one.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// (bytes used at most, bytes of stack there are).
pub fn high_water() -> (usize, usize) {
    let (bottom, top) = bounds();
    let mut p = bottom;
    // bounded: one word at a time up to the top of the stack.
    // SAFETY: reads within the RAM region painted at boot.
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    (top - p, top - bottom)
}
