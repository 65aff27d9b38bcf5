//! The C allocator a browser's module lacks: `openjp2` (DICOM's JPEG 2000, a translation of the
//! C library) calls `malloc`, `calloc`, `realloc`, `free` and `strcpy`, which wasm32-unknown-unknown
//! has no libc to give; here they are over Rust's allocator. Each block keeps its size in a
//! header before it, which `free` and `realloc` need and C does not pass.

use std::alloc::{alloc, alloc_zeroed, dealloc, realloc as grow, Layout};

/// The header's size and every block's alignment (C's `max_align_t` on wasm32 is 8; 16 is safe).
const HEADER: usize = 16;

fn layout(size: usize) -> Option<Layout> {
    Layout::from_size_align(size.checked_add(HEADER)?, HEADER).ok()
}

/// Writes the size before the block and returns the block (null stays null).
unsafe fn finish(base: *mut u8, size: usize) -> *mut u8 {
    if base.is_null() {
        return base;
    }
    (base as *mut usize).write(size);
    base.add(HEADER)
}

/// # Safety
/// C's `malloc`.
#[no_mangle]
pub unsafe extern "C" fn malloc(size: usize) -> *mut u8 {
    layout(size).map_or(std::ptr::null_mut(), |l| finish(alloc(l), size))
}

/// # Safety
/// C's `calloc`.
#[no_mangle]
pub unsafe extern "C" fn calloc(n: usize, size: usize) -> *mut u8 {
    let Some(total) = n.checked_mul(size) else {
        return std::ptr::null_mut();
    };
    layout(total).map_or(std::ptr::null_mut(), |l| finish(alloc_zeroed(l), total))
}

/// # Safety
/// C's `free`: `p` is null or came from these functions.
#[no_mangle]
pub unsafe extern "C" fn free(p: *mut u8) {
    if p.is_null() {
        return;
    }
    let base = p.sub(HEADER);
    let size = (base as *const usize).read();
    dealloc(base, layout(size).expect("a size this allocator wrote"));
}

/// # Safety
/// C's `realloc`: `p` is null or came from these functions.
#[no_mangle]
pub unsafe extern "C" fn realloc(p: *mut u8, size: usize) -> *mut u8 {
    if p.is_null() {
        return malloc(size);
    }
    let base = p.sub(HEADER);
    let old = (base as *const usize).read();
    match size.checked_add(HEADER) {
        Some(total) if layout(size).is_some() => {
            finish(grow(base, layout(old).expect("written"), total), size)
        }
        _ => std::ptr::null_mut(),
    }
}

/// # Safety
/// C's `strcpy`: `src` is nul-terminated and `dst` holds it.
#[no_mangle]
pub unsafe extern "C" fn strcpy(dst: *mut u8, src: *const u8) -> *mut u8 {
    let mut i = 0;
    loop {
        let c = *src.add(i);
        *dst.add(i) = c;
        if c == 0 {
            return dst;
        }
        i += 1;
    }
}
