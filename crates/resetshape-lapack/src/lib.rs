//! Pure-Rust stand-ins for the Fortran-interface BLAS/LAPACK routines that
//! [clarabel]'s `sdp` feature (PSD cones) calls.
//!
//! # What it is for
//!
//! clarabel's dense linear algebra for PSD cones goes through the `blas` /
//! `lapack` crates, whose `blas-sys` / `lapack-sys` layers only *declare*
//! the Fortran symbols (`dgemm_`, `dsyevr_`, ...) and leave it to a
//! `blas-src` / `lapack-src` provider (OpenBLAS, MKL, netlib, ...) to link a
//! library that defines them. Such a library needs a system package or a C
//! and Fortran tool chain, which breaks a build on a fresh machine. This
//! crate defines the needed symbols itself, in Rust (on top of `nalgebra`
//! for the decompositions and plain loops for the rest), so that
//! `blas-src` / `lapack-src` can be used with **no provider feature** and
//! nothing but Rust gets linked.
//!
//! # Routines
//!
//! All are `#[no_mangle] pub unsafe extern "C" fn` with exactly the
//! symbol names and argument lists declared by `blas-sys` 0.7 and
//! `lapack-sys` 0.14 (every argument by pointer, `c_char` flags, no hidden
//! string-length arguments). Storage is column-major; every leading
//! dimension may exceed the row count; flags are case-insensitive.
//!
//! | routine | operation | options |
//! |---|---|---|
//! | [`dgemm_`] | `C = alpha op(A) op(B) + beta C` | `transa`, `transb` = `N`/`T`/`C` (`C` = `T` for reals) |
//! | [`dgemv_`] | `y = alpha op(A) x + beta y` | `trans` = `N`/`T`/`C`; any non-zero `incx`, `incy`, negative included |
//! | [`dsymv_`] | `y = alpha A x + beta y`, `A` symmetric | `uplo` = `U`/`L` (only that triangle read); any non-zero increments |
//! | [`dsyrk_`] | `C = alpha A Aᵀ + beta C` or `alpha Aᵀ A + beta C` | `uplo` (only that triangle of `C` read/written), `trans` = `N`/`T`/`C` |
//! | [`dsyr2k_`] | `C = alpha (A Bᵀ + B Aᵀ) + beta C` or with `Aᵀ B + Bᵀ A` | as `dsyrk_` |
//! | [`dpotrf_`] | Cholesky `A = UᵀU` / `LLᵀ` | `uplo`; `info = i > 0` if the leading minor of order `i` is not positive definite |
//! | [`dpotrs_`] | solve with the Cholesky factor | `uplo`, any `nrhs` |
//! | [`dgesv_`] | solve `A X = B` by LU with partial pivoting | `ipiv` 1-based; `info = i > 0` if `U(i,i) = 0` |
//! | [`dsyevr_`] | symmetric eigenvalues / eigenvectors | `jobz` = `N`/`V`; `range` = `A`/`V`/`I`; `uplo`; ascending eigenvalues, orthonormal `Z`, `isuppz` |
//! | [`dgesdd_`] | SVD | `jobz` = `A`/`S`/`O`/`N`; descending singular values |
//! | [`dgesvd_`] | SVD | `jobu`, `jobvt` = `A`/`S`/`O`/`N` (not both `O`) |
//!
//! BLAS semantics follow the reference implementation: `beta = 0` means the
//! output is overwritten without being read (NaN garbage does not
//! propagate); quick returns for empty problems or `alpha = 0, beta = 1`.
//! LAPACK argument checks are those of the reference routines, in the same
//! order, with the same `info = -i`. Workspace queries (`lwork = -1`, and
//! `liwork = -1` for `dsyevr_`) write a size into `work[0]` (`iwork[0]`)
//! and return without computing anything: for `dsyevr_` LAPACK's exact
//! minimums `max(1, 26n)` / `max(1, 10n)` (also enforced, as in LAPACK),
//! for the SVDs LAPACK's documented minimums (any `lwork >= 1` is accepted,
//! because the workspace is not used).
//!
//! # What is not supported, and how that is reported
//!
//! * Only these eleven `f64` routines exist; no `f32` or complex variants
//!   and no other BLAS/LAPACK routine. A program that needs one fails to
//!   link (loudly), it never calls something wrong.
//! * `dsyevr_` ignores `abstol` (accuracy is that of nalgebra's
//!   implicit-shift QR: absolute error `O(eps ||A||)`); the routines leave
//!   the input `A` unchanged where LAPACK only says it is destroyed;
//!   `work` / `iwork` are never used as scratch space.
//! * NaN or infinity in the input of `dsyevr_`, `dgesdd_`, `dgesvd_` is
//!   rejected with `info = -(position of A)` (LAPACK's own `dgesdd` does
//!   this for NaN), instead of returning garbage.
//! * The BLAS routines have no `info`: on an illegal argument (where the
//!   reference BLAS would call `XERBLA`) they return without touching any
//!   output, and print nothing.
//! * Nothing ever panics across the FFI boundary: each body runs under
//!   `catch_unwind`; an (unexpected) internal panic is reported as
//!   `info =` [`INFO_INTERNAL_ERROR`] by the LAPACK routines and swallowed
//!   by the BLAS ones. (In a program built with `panic = "abort"` such a
//!   panic aborts instead; it still never unwinds into foreign code.)
//! * The algorithms are unblocked, single-threaded `O(n³)` loops meant for
//!   the small and medium dense matrices of PSD cones (up to a few hundred
//!   rows), not a tuned BLAS.
//!
//! # How the symbols get linked
//!
//! `blas-sys` / `lapack-sys` declare the routines in `extern "C"` blocks
//! without any `#[link]` attribute, and `blas-src` / `lapack-src` without a
//! provider feature are empty. The references from clarabel's object code
//! are therefore resolved by the linker from this crate's rlib, which
//! defines them with `#[no_mangle]`. rustc only passes a dependency to the
//! linker if the crate graph actually uses it, so **the final crate (the
//! binary, or a library whose binaries use clarabel) must reference this
//! crate**, e.g.
//!
//! ```
//! use resetshape_lapack as _;
//! ```
//!
//! (an `extern crate resetshape_lapack;` works too). Without such a
//! reference the dependency is silently dropped and the link fails with
//! "undefined symbol: dgemm_" and friends. The reference may sit in a
//! library crate (e.g. the `lib.rs` of a package): binaries, tests and
//! benches that use that library then link this crate as well.
//!
//! Linking a program that runs clarabel's `f64` solver with PSD cones
//! (clarabel 0.11.1, x86-64 Linux; rust-lld in debug and release builds,
//! GNU ld in a debug build) needs exactly these eight symbols:
//! `dgemm_ dgesdd_ dgesvd_ dpotrf_ dpotrs_ dsyevr_ dsyr2k_ dsyrk_`. No
//! `f32` routine is needed unless the program instantiates clarabel's
//! solver for `f32`. `dgemv_`, `dsymv_`, `dgesv_` are wrapped by clarabel
//! but unreferenced by its solver; they are provided so that the link
//! cannot fail should that change. A build with `-C link-dead-code` (for
//! example cargo-tarpaulin's default) keeps every wrapper of the `lapack`
//! crate alive and needs the whole LAPACK, which this crate does not
//! provide.
//!
//! **Do not combine this crate with a real BLAS/LAPACK provider**
//! (`blas-src`/`lapack-src` features such as `openblas`, `openblas-src`,
//! clarabel's `sdp-openblas`/`sdp-mkl`/...): the symbols would then be
//! defined twice, and which copy is used depends on the linker and the
//! library kind (a duplicate-symbol error, or silent shadowing).
//!
//! [clarabel]: https://docs.rs/clarabel

#![deny(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]

mod blas;
mod chol;
mod eig;
mod lu;
mod svd;
mod util;

pub use blas::{dgemm_, dgemv_, dsymv_, dsyr2k_, dsyrk_};
pub use chol::{dpotrf_, dpotrs_};
pub use eig::dsyevr_;
pub use lu::dgesv_;
pub use svd::{dgesdd_, dgesvd_};
pub use util::INFO_INTERNAL_ERROR;
