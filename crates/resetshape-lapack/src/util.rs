//! Small helpers shared by the routines: flag decoding, column-major
//! views over raw pointers, strided vectors and the panic guard that keeps
//! unwinding from crossing the `extern "C"` boundary.

use std::ffi::{c_char, c_int};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// `info` value reported when an internal error (a caught panic) occurred.
/// It is not the position of any argument, so it cannot be mistaken for
/// LAPACK's "argument -info had an illegal value".
pub const INFO_INTERNAL_ERROR: c_int = -1000;

/// Reads a Fortran `CHARACTER*1` flag and folds it to ASCII upper case,
/// like LAPACK's `LSAME`.
///
/// # Safety
/// `p` must point to a readable `c_char`.
#[inline]
pub(crate) unsafe fn flag(p: *const c_char) -> u8 {
    (unsafe { *p } as u8).to_ascii_uppercase()
}

/// Reads a Fortran `INTEGER` argument.
///
/// # Safety
/// `p` must point to a readable `c_int`.
#[inline]
pub(crate) unsafe fn int(p: *const c_int) -> c_int {
    unsafe { *p }
}

/// `max(1, x)` as used in LAPACK's leading-dimension checks.
#[inline]
pub(crate) fn max1(x: c_int) -> c_int {
    x.max(1)
}

/// Runs `f`, which returns an `info` value, and stores the result in
/// `*info`. A panic inside `f` is caught and reported as
/// [`INFO_INTERNAL_ERROR`] instead of unwinding into foreign code.
///
/// # Safety
/// `info` must point to a writable `c_int`.
pub(crate) unsafe fn lapack_guard(info: *mut c_int, f: impl FnOnce() -> c_int) {
    let result = catch_unwind(AssertUnwindSafe(f)).unwrap_or(INFO_INTERNAL_ERROR);
    unsafe { *info = result };
}

/// Runs a BLAS body; a panic (never expected) is swallowed so that it does
/// not unwind into foreign code. BLAS routines have no `info` argument.
pub(crate) fn blas_guard(f: impl FnOnce()) {
    let _ = catch_unwind(AssertUnwindSafe(f));
}

/// Read-only column-major matrix view: element `(i, j)` lives at
/// `ptr[i + j * ld]`.
#[derive(Clone, Copy)]
pub(crate) struct Mat {
    ptr: *const f64,
    ld: usize,
}

impl Mat {
    /// # Safety
    /// Every element later accessed through the view must be readable.
    pub(crate) unsafe fn new(ptr: *const f64, ld: c_int) -> Self {
        Self {
            ptr,
            ld: ld.max(0) as usize,
        }
    }

    /// # Safety
    /// `(i, j)` must lie inside the matrix the pointer describes.
    #[inline(always)]
    pub(crate) unsafe fn at(&self, i: usize, j: usize) -> f64 {
        unsafe { *self.ptr.add(i + j * self.ld) }
    }

    /// Rows `r0..r0 + len` of column `j` as a slice (of a lifetime chosen by
    /// the caller: the view is only a raw pointer).
    ///
    /// # Safety
    /// Those elements must be readable and not written through another
    /// alias while the slice lives.
    #[inline(always)]
    pub(crate) unsafe fn col<'a>(self, j: usize, r0: usize, len: usize) -> &'a [f64] {
        if len == 0 {
            return &[];
        }
        unsafe { std::slice::from_raw_parts(self.ptr.add(r0 + j * self.ld), len) }
    }
}

/// Mutable column-major matrix view.
#[derive(Clone, Copy)]
pub(crate) struct MatMut {
    ptr: *mut f64,
    ld: usize,
}

impl MatMut {
    /// # Safety
    /// Every element later accessed through the view must be writable.
    pub(crate) unsafe fn new(ptr: *mut f64, ld: c_int) -> Self {
        Self {
            ptr,
            ld: ld.max(0) as usize,
        }
    }

    #[inline(always)]
    pub(crate) fn as_const(&self) -> Mat {
        Mat {
            ptr: self.ptr,
            ld: self.ld,
        }
    }

    /// # Safety
    /// See [`Mat::at`].
    #[inline(always)]
    pub(crate) unsafe fn at(&self, i: usize, j: usize) -> f64 {
        unsafe { *self.ptr.add(i + j * self.ld) }
    }

    /// # Safety
    /// `(i, j)` must lie inside the matrix the pointer describes.
    #[inline(always)]
    pub(crate) unsafe fn set(&self, i: usize, j: usize, v: f64) {
        unsafe { *self.ptr.add(i + j * self.ld) = v }
    }

    /// Rows `r0..r0 + len` of column `j` as a mutable slice.
    ///
    /// # Safety
    /// As for [`Mat::col`], and no other live reference may overlap.
    #[inline(always)]
    pub(crate) unsafe fn col_mut<'a>(self, j: usize, r0: usize, len: usize) -> &'a mut [f64] {
        if len == 0 {
            return &mut [];
        }
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r0 + j * self.ld), len) }
    }

    /// Swaps elements `(i1, j)` and `(i2, j)` for every column `j` in
    /// `cols`.
    ///
    /// # Safety
    /// All touched elements must be inside the matrix.
    pub(crate) unsafe fn swap_rows(&self, i1: usize, i2: usize, cols: std::ops::Range<usize>) {
        if i1 == i2 {
            return;
        }
        for j in cols {
            unsafe {
                let p1 = self.ptr.add(i1 + j * self.ld);
                let p2 = self.ptr.add(i2 + j * self.ld);
                std::ptr::swap(p1, p2);
            }
        }
    }
}

/// A BLAS vector: `len` logical elements `x(0..len)` stored with increment
/// `inc` (non-zero). For a negative increment the logical element 0 is the
/// one at the highest address, exactly as in the reference BLAS.
#[derive(Clone, Copy)]
pub(crate) struct Strided {
    ptr: *mut f64,
    len: usize,
    inc: isize,
}

impl Strided {
    /// # Safety
    /// `ptr` must cover `1 + (len - 1) * |inc|` elements when `len > 0`.
    pub(crate) unsafe fn new(ptr: *const f64, len: usize, inc: c_int) -> Self {
        Self {
            ptr: ptr as *mut f64,
            len,
            inc: inc as isize,
        }
    }

    #[inline(always)]
    fn offset(&self, i: usize) -> usize {
        if self.inc > 0 {
            i * self.inc as usize
        } else {
            (self.len - 1 - i) * self.inc.unsigned_abs()
        }
    }

    /// # Safety
    /// `i < len`.
    #[inline(always)]
    pub(crate) unsafe fn get(&self, i: usize) -> f64 {
        unsafe { *self.ptr.add(self.offset(i)) }
    }

    /// # Safety
    /// `i < len` and the storage must be writable.
    #[inline(always)]
    pub(crate) unsafe fn set(&self, i: usize, v: f64) {
        unsafe { *self.ptr.add(self.offset(i)) = v }
    }

    /// The vector as a contiguous slice when `inc == 1`.
    ///
    /// # Safety
    /// As for [`Strided::new`]; no overlapping live references.
    #[inline(always)]
    pub(crate) unsafe fn unit_slice(&self) -> Option<&[f64]> {
        if self.inc == 1 && self.len > 0 {
            Some(unsafe { std::slice::from_raw_parts(self.ptr, self.len) })
        } else {
            None
        }
    }

    /// Mutable counterpart of [`Strided::unit_slice`].
    ///
    /// # Safety
    /// As for [`Strided::new`]; storage writable; no overlapping references.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn unit_slice_mut(&self) -> Option<&mut [f64]> {
        if self.inc == 1 && self.len > 0 {
            Some(unsafe { std::slice::from_raw_parts_mut(self.ptr, self.len) })
        } else {
            None
        }
    }
}

/// Dot product with four independent accumulators (lets the compiler keep
/// several multiply-adds in flight; rounding differs from a strictly
/// sequential sum only at the level of the usual BLAS freedom).
#[inline]
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [0.0f64; 4];
    let xc = x.chunks_exact(4);
    let yc = y.chunks_exact(4);
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (a, b) in xc.zip(yc) {
        acc[0] += a[0] * b[0];
        acc[1] += a[1] * b[1];
        acc[2] += a[2] * b[2];
        acc[3] += a[3] * b[3];
    }
    let mut tail = 0.0;
    for (a, b) in xr.iter().zip(yr) {
        tail += a * b;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// `y += t * x`.
#[inline]
pub(crate) fn axpy(t: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += t * xi;
    }
}

/// `y = beta * y` with the BLAS convention that `beta == 0` overwrites
/// `y` with zeros without reading it (so NaN garbage does not propagate).
#[inline]
pub(crate) fn scale_by_beta(beta: f64, y: &mut [f64]) {
    if beta == 0.0 {
        y.fill(0.0);
    } else if beta != 1.0 {
        for v in y {
            *v *= beta;
        }
    }
}
