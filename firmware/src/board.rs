//! The board layer: a CAN port (receive, send) and a report channel. One of the board features
//! picks it.

#[cfg(all(feature = "qemu", feature = "nucleo-f446re"))]
compile_error!("pick one board: --features qemu or --no-default-features --features nucleo-f446re");

#[cfg(feature = "nucleo-f446re")]
mod nucleo_f446re;
#[cfg(feature = "qemu")]
mod qemu;

#[cfg(feature = "nucleo-f446re")]
pub use nucleo_f446re::{Board, CORE_HZ};
#[cfg(feature = "qemu")]
pub use qemu::{Board, CORE_HZ};

/// A 32-bit peripheral register.
#[derive(Clone, Copy)]
pub struct Reg(pub usize);

impl Reg {
    pub fn read(self) -> u32 {
        // SAFETY: the address is a peripheral register of this board (the reference manual's map).
        unsafe { core::ptr::read_volatile(self.0 as *const u32) }
    }

    pub fn write(self, v: u32) {
        // SAFETY: as for read.
        unsafe { core::ptr::write_volatile(self.0 as *mut u32, v) }
    }

    #[cfg_attr(feature = "qemu", allow(dead_code))]
    pub fn modify(self, f: impl FnOnce(u32) -> u32) {
        self.write(f(self.read()));
    }
}
