//! The board layer: a CAN port (receive, send), its health, a report channel, and what the main
//! loop must do every pass (`service`) and when it has nothing to do (`idle`). One of the board
//! features picks it; both offer the same calls:
//!
//! | call | |
//! |---|---|
//! | `Board::init(nvic)` | clocks, pins, the CAN port and the report UART; every wait bounded, every failure reported |
//! | `core_hz()` | the core clock init ended with |
//! | `receive()` | the next received frame, if any (never waits) |
//! | `send(&frame)` | queues a frame (never waits; see `board_logic::tx` for what happens when the bus does not take it) |
//! | `service()` | feeds the watchdog, moves queued frames into the hardware, reads the error status |
//! | `bus_health()` | the CAN controller's state and error counters, for the node |
//! | `idle()` | sleeps until something happens (QEMU), or returns (the NUCLEO runs every 1 ms) |
//! | `report(text)` | queues text for the report UART (never waits) |
//! | `write_status(line)` | the board's counters, for the status report |

#[cfg(all(feature = "qemu", feature = "nucleo-f446re"))]
compile_error!("pick one board: --features qemu or --no-default-features --features nucleo-f446re");

#[cfg(feature = "nucleo-f446re")]
mod nucleo_f446re;
#[cfg(feature = "qemu")]
mod qemu;

#[cfg(feature = "nucleo-f446re")]
pub use nucleo_f446re::Board;
#[cfg(feature = "qemu")]
pub use qemu::Board;

/// The core clock a board boots on (before [`Board::init`] sets its clock tree up).
#[cfg(feature = "nucleo-f446re")]
pub const BOOT_HZ: u32 = 16_000_000;
/// The core clock a board boots on (QEMU's model runs at 168 MHz from reset).
#[cfg(feature = "qemu")]
pub const BOOT_HZ: u32 = 168_000_000;

/// Frames the main loop takes from the board in one pass at most (then it services the board
/// and the node's clock before it takes more).
pub const RX_BATCH: usize = 32;

/// A 32-bit peripheral register by address (the QEMU board; the NUCLEO's go through the stm32f4
/// crate's typed registers).
#[cfg(feature = "qemu")]
#[derive(Clone, Copy)]
pub struct Reg(pub usize);

#[cfg(feature = "qemu")]
impl Reg {
    pub fn read(self) -> u32 {
        // SAFETY: the address is a peripheral register of this board (the reference manual's map).
        unsafe { core::ptr::read_volatile(self.0 as *const u32) }
    }

    pub fn write(self, v: u32) {
        // SAFETY: as for read.
        unsafe { core::ptr::write_volatile(self.0 as *mut u32, v) }
    }
}
