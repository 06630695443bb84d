//! A step's frames in one system call: `sendmmsg`/`recvmmsg` on a CAN_RAW socket, and `ppoll` for
//! a blocking wait that a signal interrupts (the process, not this crate, installs the handler).
//!
//! Why: in lockstep over SocketCAN the plant and the controller take turns, and what a step costs
//! is the kernel's: system calls and wake-ups, not the computation. Under emulation (the VM of
//! `tests/vcan/run`) each one costs tens of microseconds. One `sendmmsg` puts all of a step's
//! frames on the bus at once, so the peer wakes once per step and takes them with one `recvmmsg`,
//! instead of waking for each frame. The only unsafe code of the crate is here, each block with
//! what makes it sound.
#![allow(unsafe_code)] // system calls the socketcan crate does not wrap; each block says why it is sound

use std::io;
use std::os::fd::RawFd;

use crate::frame::Frame;

/// Frames per system call; a lockstep step has at most 8 each way.
pub const BATCH: usize = 32;

/// A zeroed `can_frame` (its padding fields are private, so it cannot be written as a literal).
pub fn empty() -> libc::can_frame {
    // SAFETY: can_frame is plain old data; all-zero bytes are a valid value of it.
    unsafe { std::mem::zeroed() }
}

/// The kernel's frame for `f` (SFF, or EFF with its flag).
pub fn to_raw(f: &Frame) -> libc::can_frame {
    let mut r = empty();
    r.can_id = if f.is_extended() { f.raw_id() | libc::CAN_EFF_FLAG } else { f.raw_id() };
    let data = f.data();
    r.can_dlc = data.len() as u8;
    r.data[..data.len()].copy_from_slice(data);
    r
}

fn headers(frames: &mut [libc::can_frame], iov: &mut [libc::iovec], msgs: &mut [libc::mmsghdr]) {
    for ((f, v), m) in frames.iter_mut().zip(iov.iter_mut()).zip(msgs.iter_mut()) {
        *v = libc::iovec { iov_base: (f as *mut libc::can_frame).cast(), iov_len: size_of::<libc::can_frame>() };
        // SAFETY: msghdr and mmsghdr are plain old data; zero is their "no name, no control" value.
        *m = unsafe { std::mem::zeroed() };
        m.msg_hdr.msg_iov = v;
        m.msg_hdr.msg_iovlen = 1;
    }
}

/// Sends `frames` (at most [`BATCH`]) with one `sendmmsg`; returns how many the kernel took (the
/// rest did not fit its queue, or the error is the first frame's).
pub fn send(fd: RawFd, frames: &[libc::can_frame]) -> io::Result<usize> {
    let n = frames.len().min(BATCH);
    if n == 0 {
        return Ok(0);
    }
    let mut buf = [empty(); BATCH];
    buf[..n].copy_from_slice(&frames[..n]);
    let mut iov = [libc::iovec { iov_base: std::ptr::null_mut(), iov_len: 0 }; BATCH];
    // SAFETY: as in `headers`.
    let mut msgs: [libc::mmsghdr; BATCH] = unsafe { std::mem::zeroed() };
    headers(&mut buf[..n], &mut iov[..n], &mut msgs[..n]);
    // SAFETY: msgs[..n] point at iov[..n], which point at buf[..n]; all live across the call, and
    // the kernel only reads them.
    let r = unsafe { libc::sendmmsg(fd, msgs.as_mut_ptr(), n as libc::c_uint, libc::MSG_DONTWAIT) };
    if r < 0 { Err(io::Error::last_os_error()) } else { Ok(r as usize) }
}

/// Takes whatever frames are queued (up to [`BATCH`]) with one non-blocking `recvmmsg`; `Ok(0)`
/// when there are none.
pub fn recv(fd: RawFd, buf: &mut [libc::can_frame; BATCH]) -> io::Result<usize> {
    let mut iov = [libc::iovec { iov_base: std::ptr::null_mut(), iov_len: 0 }; BATCH];
    // SAFETY: as in `headers`.
    let mut msgs: [libc::mmsghdr; BATCH] = unsafe { std::mem::zeroed() };
    headers(buf, &mut iov, &mut msgs);
    // SAFETY: msgs point at iov, which point at the caller's buf, each entry one can_frame long;
    // the kernel writes at most that into each and nothing else; all live across the call.
    let r = unsafe {
        libc::recvmmsg(fd, msgs.as_mut_ptr(), BATCH as libc::c_uint, libc::MSG_DONTWAIT, std::ptr::null_mut())
    };
    if r >= 0 {
        return Ok(r as usize);
    }
    let e = io::Error::last_os_error();
    if e.kind() == io::ErrorKind::WouldBlock { Ok(0) } else { Err(e) }
}

/// Waits until `fd` is readable or `timeout_us` passes (`Ok(false)`; negative: without limit); a
/// signal ends the wait early with `Ok(false)` too (ppoll is never restarted after a handler), so
/// the caller checks its stop flag on every return. Microseconds, not poll's milliseconds: a
/// real-time node waits for its next step, which is less than a millisecond away.
pub fn wait_readable(fd: RawFd, timeout_us: i64) -> io::Result<bool> {
    let mut p = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
    let ts = libc::timespec {
        tv_sec: (timeout_us / 1_000_000) as libc::time_t,
        tv_nsec: ((timeout_us % 1_000_000) * 1000) as _,
    };
    let tsp = if timeout_us < 0 { std::ptr::null() } else { &ts as *const libc::timespec };
    // SAFETY: one valid pollfd and a timespec (or null), alive across the call; no signal mask.
    let r = unsafe { libc::ppoll(&mut p, 1, tsp, std::ptr::null()) };
    if r < 0 {
        let e = io::Error::last_os_error();
        return if e.kind() == io::ErrorKind::Interrupted { Ok(false) } else { Err(e) };
    }
    Ok(r > 0)
}
