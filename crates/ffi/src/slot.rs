//! Caller-provided storage: the only `unsafe` of the project's Rust side of the C boundary.
//!
//! A C storage struct (`PmsmSmc`, …) is an array of `u64` words, so C aligns it to 8 bytes
//! on every target. The library places a [`Slot`] in it: a magic word, written last by a
//! successful `*_init` and cleared by a failed one, followed by the Rust value. Every entry
//! point checks the pointer (non-NULL, aligned) and the magic before it forms a reference,
//! so a NULL, misaligned or never-initialised storage gives an error status, never
//! undefined behaviour. The layout (size and alignment of `Slot<T>` against the storage
//! struct) is checked at compile time for the target being built.

use core::mem::{align_of, size_of};
use core::ptr;

use crate::status::{PmsmField, PmsmInitResult, PmsmStatus};

/// The value in caller storage: magic word first (`repr(C)`), then the block.
#[repr(C)]
pub struct Slot<T> {
    magic: u32,
    value: T,
}

/// A Rust value stored in a C storage struct.
pub trait Stored: Sized {
    /// The C storage struct (an array of `u64`).
    type Storage;
    /// Identifies an initialised slot of this type (distinct per type).
    const MAGIC: u32;
    /// Compile-time layout check, forced by every access: the slot fits the storage, with at
    /// most 7 bytes to spare (the storage is the slot rounded up to whole words), and the
    /// storage's alignment suffices.
    const LAYOUT: () = assert!(
        size_of::<Slot<Self>>() <= size_of::<Self::Storage>()
            && size_of::<Self::Storage>() - size_of::<Slot<Self>>() < 8
            && align_of::<Slot<Self>>() <= align_of::<Self::Storage>(),
        "C storage struct does not match the Rust type: update its *_WORDS constant"
    );
}

/// Why a pointer cannot be used, as a status and the argument it names.
pub type PtrError = (PmsmStatus, PmsmField);

/// Checks that `p` is non-NULL and aligned for `U`.
pub fn check_ptr<U>(p: *const U, field: PmsmField) -> Result<(), PtrError> {
    if p.is_null() {
        Err((PmsmStatus::NullPointer, field))
    } else if !p.is_aligned() {
        Err((PmsmStatus::Misaligned, field))
    } else {
        Ok(())
    }
}

/// Reads a C input struct.
///
/// # Safety
/// `p`, when non-NULL and aligned, must point to a readable, initialised `U`.
pub unsafe fn read_in<U: Copy>(p: *const U, field: PmsmField) -> Result<U, PtrError> {
    check_ptr(p, field)?;
    // SAFETY: non-NULL and aligned (checked); readable and initialised by the caller's
    // contract. `U` is a `repr(C)` struct of floats and integers: every bit pattern is valid.
    Ok(unsafe { p.read() })
}

/// Writes a C output struct.
///
/// # Safety
/// `p`, when non-NULL and aligned, must point to writable memory for a `U`.
pub unsafe fn write_out<U>(p: *mut U, v: U) -> Result<(), PtrError> {
    check_ptr(p, PmsmField::Out)?;
    // SAFETY: non-NULL and aligned (checked), writable by the caller's contract; `U` has no
    // drop glue that could read the old contents (plain `repr(C)` data).
    unsafe { p.write(v) };
    Ok(())
}

/// Places `value` in `storage` and marks it initialised.
///
/// # Safety
/// `storage`, when non-NULL and aligned, must point to writable memory of the storage
/// struct's size that no other thread accesses during the call.
pub unsafe fn store<T: Stored>(storage: *mut T::Storage, value: T) -> Result<(), PtrError> {
    let () = T::LAYOUT;
    check_ptr(storage, PmsmField::Storage)?;
    let slot = storage.cast::<Slot<T>>();
    // SAFETY: `slot` is non-NULL; the storage is aligned for itself (checked) and its
    // alignment is at least the slot's (LAYOUT), and it is at least the slot's size
    // (LAYOUT), writable by the caller's contract. `ptr::write` does not read or drop the
    // previous contents, which may be garbage.
    unsafe { ptr::write(slot, Slot { magic: T::MAGIC, value }) };
    Ok(())
}

/// Marks `storage` as not initialised (after a failed init), if the pointer is usable.
///
/// # Safety
/// As for [`store`].
pub unsafe fn invalidate<T: Stored>(storage: *mut T::Storage) {
    let () = T::LAYOUT;
    if check_ptr(storage, PmsmField::Storage).is_ok() {
        // SAFETY: as in `store`; the magic is the slot's first `u32` (`repr(C)`), and a
        // volatile write of a plain integer needs no initialised previous value.
        unsafe { ptr::write_volatile(storage.cast::<u32>(), 0) };
    }
}

/// The value in `storage`, if it was initialised by a successful `store::<T>`.
///
/// # Safety
/// `storage`, when non-NULL and aligned, must point to readable and writable memory of the
/// storage struct's size, not accessed by anyone else while the returned reference lives.
pub unsafe fn get<'a, T: Stored>(storage: *mut T::Storage) -> Result<&'a mut T, PtrError> {
    let () = T::LAYOUT;
    check_ptr(storage, PmsmField::Storage)?;
    // SAFETY: non-NULL, aligned for u32 (the storage's alignment is 8), readable by the
    // caller's contract. Volatile, because C may hand over memory that Rust never wrote; any
    // bit pattern is a valid u32.
    let magic = unsafe { ptr::read_volatile(storage.cast::<u32>()) };
    if magic != T::MAGIC {
        return Err((PmsmStatus::NotInitialized, PmsmField::Storage));
    }
    // SAFETY: the magic is written only by `store::<T>` together with a valid `T` (and
    // cleared by `invalidate`), so the slot holds a valid `T`; alignment and size as in
    // `store`; exclusivity is the caller's contract.
    Ok(unsafe { &mut (*storage.cast::<Slot<T>>()).value })
}

/// The init result of a pointer error.
pub fn init_error((status, field): PtrError) -> PmsmInitResult {
    PmsmInitResult::error(status, field)
}
