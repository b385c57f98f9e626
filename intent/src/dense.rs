//! Row-major f32 matrix products for the hand-written MINT-RVAE pass (`rvae_backprop`). Its
//! products are small (at most a few hundred on a side), where packing both operands for every
//! call, as `matrixmultiply` does, took more time than the arithmetic (42 % against 33 % of an
//! epoch's profile). So on a CPU with AVX-512 (or AVX2 and FMA) a product whose right operand
//! is row-major runs [`avx512_kernel`] ([`avx2_kernel`]): 8 × 32 (6 × 16) blocks of the result
//! held in registers, the left operand read through its strides (as it is or transposed),
//! nothing packed. A thread started per product was slower (the products are too short for a
//! thread's start), so inside [`with_helper`] a large product's bottom rows go to one helper
//! thread that waits, spinning, for the next (`pair`). Each value is the same chain of fused
//! multiply-adds whichever kernel, edge or thread computes it. Any other product, or any CPU
//! without those features, goes to `matrixmultiply`'s sgemm on one thread. [`SIMD_VARIABLE`]
//! caps the features used, so one machine can time what another would run.

use crate::error::{IntentError, Result};

/// A row-major `rows × cols` matrix, element (i, j) at `data[i * cols + j]`, read as it is or
/// as its transpose.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Mat<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    transposed: bool,
}

impl<'a> Mat<'a> {
    /// The first `rows * cols` values of `data` as a `rows × cols` matrix.
    ///
    /// # Panics
    /// If `data` is shorter than that (a caller's sizing bug).
    pub(crate) fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        assert!(
            data.len() >= rows * cols,
            "a {rows} × {cols} matrix needs {} values, got {}",
            rows * cols,
            data.len()
        );
        Self {
            data: &data[..rows * cols],
            rows,
            cols,
            transposed: false,
        }
    }

    /// The same values read as the transpose.
    pub(crate) fn t(self) -> Self {
        Self {
            transposed: !self.transposed,
            ..self
        }
    }

    /// (rows, cols) as read.
    fn shape(&self) -> (usize, usize) {
        if self.transposed {
            (self.cols, self.rows)
        } else {
            (self.rows, self.cols)
        }
    }

    /// (row stride, column stride) as read.
    fn strides(&self) -> (isize, isize) {
        let cols = self.cols as isize;
        if self.transposed {
            (1, cols)
        } else {
            (cols, 1)
        }
    }
}

/// `c = a · b + beta · c` with `c` row-major `m × n` (m = a's rows, n = b's columns). With
/// `beta == 0` the old contents of `c` are not read.
///
/// # Panics
/// If the inner sizes differ or `c` is shorter than `m × n` (a caller's sizing bug).
#[allow(unsafe_code)]
pub(crate) fn gemm(a: Mat<'_>, b: Mat<'_>, c: &mut [f32], beta: f32) {
    let (m, k) = a.shape();
    let (k_b, n) = b.shape();
    assert_eq!(k, k_b, "inner sizes of a product: {m} × {k} · {k_b} × {n}");
    assert!(
        c.len() >= m * n,
        "a {m} × {n} product into {} values",
        c.len()
    );
    if m == 0 || n == 0 {
        return;
    }
    let (rsa, csa) = a.strides();
    let (rsb, csb) = b.strides();
    let c = &mut c[..m * n];
    #[cfg(target_arch = "x86_64")]
    if let (false, Some(kernel)) = (b.transposed, fast_kernel()) {
        #[cfg(feature = "burn")]
        if split_over_helper(
            kernel,
            (m, k, n),
            a.data,
            (rsa as usize, csa as usize),
            b.data,
            c,
            beta,
        ) {
            return;
        }
        kernel.run(
            m,
            k,
            n,
            a.data,
            (rsa as usize, csa as usize),
            b.data,
            c,
            beta,
        );
        return;
    }
    // SAFETY: `Mat::new` checked that `data` holds exactly rows × cols values, and the strides
    // address element (i, j) of the shape as read at i·rs + j·cs ≤ rows·cols − 1 for either
    // orientation; `c` holds m × n values addressed at i·n + j; `c` is a unique borrow, so it
    // cannot alias `a` or `b`.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.data.as_ptr(),
            rsa,
            csa,
            b.data.as_ptr(),
            rsb,
            csb,
            beta,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

/// Products smaller than this many multiply-adds (a few microseconds of work) stay on one
/// thread: handing half to the helper and waiting for it has a cost of its own.
#[cfg(feature = "burn")]
const SPLIT_FROM_WORK: usize = 1 << 17;

#[cfg(feature = "burn")]
thread_local! {
    /// The helper thread this thread's products are split with, inside [`with_helper`].
    static HELPER: std::cell::RefCell<Option<crate::pair::Helper>> =
        const { std::cell::RefCell::new(None) };
}

/// Runs `work` with every large enough product of this thread split by rows between it and a
/// helper thread (named `name`). Each value of a product is still the one chain of fused
/// multiply-adds [`gemm`] computes on one thread, so `work` gives the same bits either way.
///
/// # Errors
/// If the helper thread cannot be started.
#[cfg(feature = "burn")]
pub(crate) fn with_helper<R>(name: &str, work: impl FnOnce() -> R) -> std::io::Result<R> {
    /// Puts the previous helper (none, unless nested) back, also on unwinding.
    struct Restore(Option<crate::pair::Helper>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let previous = self.0.take();
            // Dropping the helper stops and joins its thread.
            drop(HELPER.with(|cell| cell.replace(previous)));
        }
    }
    let helper = crate::pair::Helper::start(name)?;
    let _restore = Restore(HELPER.with(|cell| cell.replace(Some(helper))));
    Ok(work())
}

/// Runs `here` and `there`: at once, on this thread and the helper of [`with_helper`], when
/// this thread has one that is free; otherwise one after the other. Either way each runs once,
/// so a caller that splits disjoint work in two gets the same result.
#[cfg(feature = "burn")]
pub(crate) fn both(here: impl FnOnce(), there: impl FnOnce() + Send) {
    HELPER.with(|cell| {
        // Not borrowable: `both` inside `both` (its halves run one after the other).
        if let Ok(mut slot) = cell.try_borrow_mut()
            && let Some(helper) = slot.as_mut()
        {
            let once = std::sync::Mutex::new(Some(there));
            helper.join(here, &|| {
                let taken = once
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .take();
                if let Some(there) = taken {
                    there();
                }
            });
            return;
        }
        here();
        there();
    });
}

/// A build of the hand-written passes' loops: the vector instructions that the work handed to
/// [`Build::run`] is compiled for. Rust neither reorders nor fuses float arithmetic, so every
/// build gives the same bits. A closure is compiled as a function of its own, without the
/// features of the `#[target_feature]` function it is written in, so work that the helper
/// runs, or that is called from more than one build, goes through one of these; each build
/// is a type of its own, so the closure has one caller and is inlined into it.
pub(crate) trait Build: Copy + Send + Sync {
    /// Runs `work` inlined into this build.
    fn run<R>(self, work: impl FnOnce() -> R) -> R;
}

/// The baseline target's build.
#[cfg(feature = "burn")]
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlainBuild;

#[cfg(feature = "burn")]
impl Build for PlainBuild {
    #[inline(always)]
    fn run<R>(self, work: impl FnOnce() -> R) -> R {
        work()
    }
}

/// The AVX2 and FMA build; only made where the CPU has both.
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx2Build(());

#[cfg(target_arch = "x86_64")]
impl Avx2Build {
    /// The build, if this CPU has AVX2 and FMA.
    pub(crate) fn new() -> Option<Self> {
        (Simd::widest() >= Simd::Avx2).then_some(Self(()))
    }
}

#[cfg(target_arch = "x86_64")]
impl Build for Avx2Build {
    #[inline(always)]
    #[allow(unsafe_code)]
    fn run<R>(self, work: impl FnOnce() -> R) -> R {
        // SAFETY: a value of this type exists only where the CPU has AVX2 and FMA (`new`).
        unsafe { run_avx2(work) }
    }
}

/// The AVX-512F build; only made where the CPU has it.
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx512Build(());

#[cfg(target_arch = "x86_64")]
impl Avx512Build {
    /// The build, if this CPU has AVX-512F.
    pub(crate) fn new() -> Option<Self> {
        (Simd::widest() >= Simd::Avx512).then_some(Self(()))
    }
}

#[cfg(target_arch = "x86_64")]
impl Build for Avx512Build {
    #[inline(always)]
    #[allow(unsafe_code)]
    fn run<R>(self, work: impl FnOnce() -> R) -> R {
        // SAFETY: a value of this type exists only where the CPU has AVX-512F (`new`).
        unsafe { run_avx512(work) }
    }
}

/// In the function that invokes it: returns `$vector`, evaluated inlined into the widest build
/// that `$level` and this CPU allow (with `$build` naming that build), or, where neither has a
/// vector build, goes on. The expression is written out once per build, so that each build's
/// closure has one caller; `#[inline(always)]` then puts it into that build (a closure is
/// otherwise compiled once, for the baseline).
macro_rules! return_from_vector_build {
    ($level:expr, |$build:ident| $vector:expr) => {
        #[cfg(target_arch = "x86_64")]
        {
            use $crate::dense::{Avx2Build, Avx512Build, Build as _, Simd};
            let level: Simd = $level;
            if level >= Simd::Avx512
                && let Some($build) = Avx512Build::new()
            {
                return $build.run(
                    #[inline(always)]
                    || $vector,
                );
            }
            if level >= Simd::Avx2
                && let Some($build) = Avx2Build::new()
            {
                return $build.run(
                    #[inline(always)]
                    || $vector,
                );
            }
        }
    };
    ($vector:expr) => {
        $crate::dense::return_from_vector_build!(
            $crate::dense::simd().unwrap_or_else(|_| $crate::dense::Simd::widest()),
            |_build| $vector
        )
    };
}
pub(crate) use return_from_vector_build;

/// `work` inlined into an AVX-512 build.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_avx512<R>(work: impl FnOnce() -> R) -> R {
    work()
}

/// `work` inlined into an AVX2 and FMA build.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2<R>(work: impl FnOnce() -> R) -> R {
    work()
}

/// [`both`], each half run in `build`. Give the halves `#[inline(always)]`: a closure with a
/// long body (a loop over a buffer, a draw from a stream) is otherwise left as a call, compiled
/// for the baseline.
#[cfg(feature = "burn")]
pub(crate) fn both_in(build: impl Build, here: impl FnOnce(), there: impl FnOnce() + Send) {
    both(|| build.run(here), || build.run(there));
}

/// Whether this thread has a helper (inside [`with_helper`]): callers split their work only then.
#[cfg(feature = "burn")]
pub(crate) fn has_helper() -> bool {
    HELPER.with(|cell| cell.try_borrow().is_ok_and(|slot| slot.is_some()))
}

/// `c = a · b + beta · c` as [`Kernel::run`] would compute it, its top rows on this thread and
/// the rest on the helper of [`with_helper`]; false (nothing done) without one, or for a
/// product too small to be worth it.
#[cfg(all(feature = "burn", target_arch = "x86_64"))]
fn split_over_helper(
    kernel: Kernel,
    (m, k, n): (usize, usize, usize),
    a: &[f32],
    (rsa, csa): (usize, usize),
    b: &[f32],
    c: &mut [f32],
    beta: f32,
) -> bool {
    let block_rows = kernel.block_rows();
    if m < 2 * block_rows || m * k * n < SPLIT_FROM_WORK || !has_helper() {
        return false;
    }
    // Whole register blocks on top, so the top half has no edge rows.
    let top = (m / 2).div_ceil(block_rows) * block_rows;
    let (c_top, c_bottom) = c.split_at_mut(top * n);
    let a_bottom = &a[top * rsa..];
    both(
        || kernel.run(top, k, n, a, (rsa, csa), b, c_top, beta),
        || kernel.run(m - top, k, n, a_bottom, (rsa, csa), b, c_bottom, beta),
    );
    true
}

/// The blocked kernels this CPU can run.
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy)]
enum Kernel {
    Avx512,
    Avx2,
}

/// The environment variable that caps the vector instructions of the hand-written training
/// passes (MINT-RVAE's and the GRU backbone's): `avx512` (the default: the widest the CPU
/// has), `avx2` or `none`. It lets one machine time the code a CPU with fewer features runs;
/// `avx512` and `avx2` train the same bits, `none` (`matrixmultiply`'s order of sums) others.
pub const SIMD_VARIABLE: &str = "HRI_BENCH_SIMD";

/// The vector instructions the hand-written training passes run with: the widest the CPU has,
/// capped by [`SIMD_VARIABLE`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Simd {
    /// No blocked kernel: products through `matrixmultiply`, loops as the baseline target
    /// builds them.
    None,
    /// AVX2 and FMA.
    Avx2,
    /// AVX-512F.
    Avx512,
}

impl Simd {
    /// The name [`SIMD_VARIABLE`] takes for it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Avx2 => "avx2",
            Self::Avx512 => "avx512",
        }
    }

    /// The widest level this CPU has.
    pub(crate) fn widest() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Self::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Self::Avx2;
            }
        }
        Self::None
    }
}

/// The level in use: the widest this CPU has, at most what [`SIMD_VARIABLE`] names. Read once
/// per process.
///
/// # Errors
/// If the variable is set to anything but `avx512`, `avx2` or `none`.
pub fn simd() -> Result<Simd> {
    static LEVEL: std::sync::OnceLock<std::result::Result<Simd, String>> =
        std::sync::OnceLock::new();
    LEVEL
        .get_or_init(|| {
            let widest = Simd::widest();
            let Some(value) = std::env::var_os(SIMD_VARIABLE) else {
                return Ok(widest);
            };
            let cap = match value.to_str() {
                Some("avx512") => Simd::Avx512,
                Some("avx2") => Simd::Avx2,
                Some("none") => Simd::None,
                _ => {
                    return Err(format!(
                        "{SIMD_VARIABLE}={}: expected avx512, avx2 or none",
                        value.to_string_lossy()
                    ));
                }
            };
            Ok(widest.min(cap))
        })
        .clone()
        .map_err(|reason| IntentError::InvalidArgument {
            what: "environment",
            reason,
        })
}

/// The blocked kernel of the level in use, if any. A bad [`SIMD_VARIABLE`] counts as unset
/// here: the command line refuses it before anything trains ([`simd`]).
#[cfg(target_arch = "x86_64")]
fn fast_kernel() -> Option<Kernel> {
    match simd().unwrap_or_else(|_| Simd::widest()) {
        Simd::Avx512 => Some(Kernel::Avx512),
        Simd::Avx2 => Some(Kernel::Avx2),
        Simd::None => None,
    }
}

#[cfg(target_arch = "x86_64")]
impl Kernel {
    /// Rows of the kernel's widest register block.
    #[cfg(feature = "burn")]
    fn block_rows(self) -> usize {
        match self {
            Self::Avx512 => WIDE_ROWS,
            Self::Avx2 => BLOCK_ROWS,
        }
    }

    /// `c = a · b + beta · c` for `m` rows (see [`avx2_kernel`]).
    #[allow(clippy::too_many_arguments, unsafe_code)]
    fn run(
        self,
        m: usize,
        k: usize,
        n: usize,
        a: &[f32],
        strides: (usize, usize),
        b: &[f32],
        c: &mut [f32],
        beta: f32,
    ) {
        match self {
            // SAFETY: `fast_kernel` returned this variant only after finding AVX-512F, the only
            // requirement of a `target_feature` function beyond its signature.
            Self::Avx512 => unsafe { avx512_kernel(m, k, n, a, strides, b, c, beta) },
            // SAFETY: likewise for AVX2 and FMA.
            Self::Avx2 => unsafe { avx2_kernel(m, k, n, a, strides, b, c, beta) },
        }
    }
}

/// Columns of a register block of [`avx2_kernel`] (two 8-lane registers a row).
const BLOCK_COLS: usize = 16;
/// Rows of its widest register block: 6 × 2 accumulators, the two panel registers and one
/// broadcast fill fifteen of the sixteen AVX registers, and twelve independent chains keep
/// both FMA pipes busy through their four-cycle latency (eight, as a 4 × 16 block has, only
/// just cover it, with no slack for the loads).
const BLOCK_ROWS: usize = 6;

/// `c = a · b + beta · c`, `a` read at `i · rsa + p · csa`, `b` row-major `k × n`: the blocked
/// kernel of [`gemm`], compiled for AVX2 and FMA. Column blocks outside, so that a 16-column
/// panel of `b` stays in L1 while every row block of `a` passes over it; rows in blocks of 6,
/// then 4, 2 and 1 for what is left, columns short of 16 through masked loads and stores. Every
/// value is one chain of fused multiply-adds over k from zero, added to `c` at the end, whatever
/// block computed it.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments, unsafe_code)]
fn avx2_kernel(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    (rsa, csa): (usize, usize),
    b: &[f32],
    c: &mut [f32],
    beta: f32,
) {
    let shape = BlockShape::prepare((m, k, n), a, (rsa, csa), b, c, beta);
    for j0 in (0..n).step_by(BLOCK_COLS) {
        let cols = BLOCK_COLS.min(n - j0);
        let mut i0 = 0;
        // SAFETY (each call): rows i0..i0 + R ≤ m and columns j0..j0 + cols ≤ n, so every read of
        // a is at most (m − 1)·rsa + (k − 1)·csa, every read of b at most (k − 1)·n + n − 1 and
        // every write of c at most (m − 1)·n + n − 1: inside the lengths `prepare` asserted.
        while i0 + BLOCK_ROWS <= m {
            unsafe { avx2_block::<BLOCK_ROWS>(shape, a, b, c, i0, j0, cols) };
            i0 += BLOCK_ROWS;
        }
        if m - i0 >= 4 {
            unsafe { avx2_block::<4>(shape, a, b, c, i0, j0, cols) };
            i0 += 4;
        }
        if m - i0 >= 2 {
            unsafe { avx2_block::<2>(shape, a, b, c, i0, j0, cols) };
            i0 += 2;
        }
        if m - i0 >= 1 {
            unsafe { avx2_block::<1>(shape, a, b, c, i0, j0, cols) };
        }
    }
}

/// The sizes a block of [`avx2_kernel`] or [`avx512_kernel`] reads its operands with.
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy)]
struct BlockShape {
    k: usize,
    n: usize,
    rsa: usize,
    csa: usize,
    /// Store the sums into `c` rather than add them to it.
    overwrite: bool,
}

#[cfg(target_arch = "x86_64")]
impl BlockShape {
    /// Checks once the bounds every block of a kernel relies on (a's last value read, b's and
    /// c's), scales `c` by `beta` unless the blocks are to overwrite it, and returns the shape.
    ///
    /// With beta = 0 the blocks store their sums instead of adding them to a cleared `c`: the
    /// same bits, since a chain of fused multiply-adds from +0 never ends on −0 (an exact zero
    /// rounds to +0 unless both addends are −0), and 0 + x is x for every other x.
    fn prepare(
        (m, k, n): (usize, usize, usize),
        a: &[f32],
        (rsa, csa): (usize, usize),
        b: &[f32],
        c: &mut [f32],
        beta: f32,
    ) -> Self {
        assert!(
            m == 0 || k == 0 || (m - 1) * rsa + (k - 1) * csa < a.len(),
            "a {m} × {k} operand at strides ({rsa}, {csa}) in {} values",
            a.len()
        );
        assert!(
            b.len() >= k * n && c.len() >= m * n,
            "operands shorter than {m} × {k} × {n}"
        );
        let overwrite = beta == 0.0;
        if !overwrite {
            scale(c, beta);
        }
        Self {
            k,
            n,
            rsa,
            csa,
            overwrite,
        }
    }
}

/// Rows `i0..i0 + R` × columns `j0..j0 + cols` (`cols ≤ 16`) of `c += a · b`, the `2R`
/// accumulators in registers (an array of constant size, fully unrolled). A block narrower than
/// 16 loads and stores through lane masks, its missing lanes reading zero and writing nothing.
///
/// # Safety
/// The CPU has AVX2 and FMA; `i0 + R ≤ m`, `j0 + cols ≤ n`, and `a`, `b`, `c` hold the values
/// [`avx2_kernel`] asserts.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
#[allow(unsafe_code)]
unsafe fn avx2_block<const R: usize>(
    BlockShape {
        k,
        n,
        rsa,
        csa,
        overwrite,
    }: BlockShape,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
    i0: usize,
    j0: usize,
    cols: usize,
) {
    use std::arch::x86_64::{
        __m256, __m256i, _mm256_add_ps, _mm256_cmpgt_epi32, _mm256_fmadd_ps, _mm256_loadu_ps,
        _mm256_maskload_ps, _mm256_maskstore_ps, _mm256_set1_epi32, _mm256_set1_ps,
        _mm256_setr_epi32, _mm256_setzero_ps, _mm256_storeu_ps,
    };
    let mut acc: [[__m256; 2]; R] = [[_mm256_setzero_ps(); 2]; R];
    let a_ptr = a.as_ptr();
    let b_ptr = b.as_ptr();
    let c_ptr = c.as_mut_ptr();
    if cols == BLOCK_COLS {
        let (mut a_at, mut b_at) = (i0 * rsa, j0);
        for _ in 0..k {
            // SAFETY: within the bounds of the caller's contract (see `avx2_kernel`).
            unsafe {
                let low = _mm256_loadu_ps(b_ptr.add(b_at));
                let high = _mm256_loadu_ps(b_ptr.add(b_at + 8));
                for (r, row) in acc.iter_mut().enumerate() {
                    let value = _mm256_set1_ps(*a_ptr.add(a_at + r * rsa));
                    row[0] = _mm256_fmadd_ps(value, low, row[0]);
                    row[1] = _mm256_fmadd_ps(value, high, row[1]);
                }
            }
            a_at += csa;
            b_at += n;
        }
        for (r, row) in acc.iter().enumerate() {
            let at = (i0 + r) * n + j0;
            // SAFETY: as above; c's 16 values of this row are inside it.
            unsafe {
                let (mut low, mut high) = (row[0], row[1]);
                if !overwrite {
                    low = _mm256_add_ps(_mm256_loadu_ps(c_ptr.add(at)), low);
                    high = _mm256_add_ps(_mm256_loadu_ps(c_ptr.add(at + 8)), high);
                }
                _mm256_storeu_ps(c_ptr.add(at), low);
                _mm256_storeu_ps(c_ptr.add(at + 8), high);
            }
        }
        return;
    }
    // Lane l of the low (high) register is used if l (8 + l) < cols.
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let width = cols as i32;
    let low_mask: __m256i = _mm256_cmpgt_epi32(_mm256_set1_epi32(width), lanes);
    let high_mask: __m256i = _mm256_cmpgt_epi32(_mm256_set1_epi32(width - 8), lanes);
    let (mut a_at, mut b_at) = (i0 * rsa, j0);
    for _ in 0..k {
        // SAFETY: masked lanes are neither read nor written, the others are inside b; the
        // pointers are formed with `wrapping_add` since a fully masked half may start past b's end.
        unsafe {
            let low = _mm256_maskload_ps(b_ptr.wrapping_add(b_at), low_mask);
            let high = _mm256_maskload_ps(b_ptr.wrapping_add(b_at + 8), high_mask);
            for (r, row) in acc.iter_mut().enumerate() {
                let value = _mm256_set1_ps(*a_ptr.add(a_at + r * rsa));
                row[0] = _mm256_fmadd_ps(value, low, row[0]);
                row[1] = _mm256_fmadd_ps(value, high, row[1]);
            }
        }
        a_at += csa;
        b_at += n;
    }
    for (r, row) in acc.iter().enumerate() {
        let at = (i0 + r) * n + j0;
        // SAFETY: as above.
        unsafe {
            let (mut low, mut high) = (row[0], row[1]);
            if !overwrite {
                low = _mm256_add_ps(_mm256_maskload_ps(c_ptr.wrapping_add(at), low_mask), low);
                high = _mm256_add_ps(
                    _mm256_maskload_ps(c_ptr.wrapping_add(at + 8), high_mask),
                    high,
                );
            }
            _mm256_maskstore_ps(c_ptr.wrapping_add(at), low_mask, low);
            _mm256_maskstore_ps(c_ptr.wrapping_add(at + 8), high_mask, high);
        }
    }
}

/// Columns of a register block of [`avx512_kernel`] (two 16-lane registers a row).
const WIDE_COLS: usize = 32;
/// Rows of its widest register block: 8 × 2 accumulators, sixteen independent chains for two
/// FMA pipes of four cycles' latency, in half of the 32 registers; 8 rows also divide the
/// batch of 64 and each half of it that the helper's split hands out.
const WIDE_ROWS: usize = 8;

/// [`avx2_kernel`] for AVX-512: 8 × 32 register blocks, then 4, 2 and 1 rows, columns short of
/// 32 through lane masks (which AVX-512 loads and stores take at full speed). Each value of the
/// result is the same chain of fused multiply-adds over k in the same order as in the AVX2
/// kernel, so the two give the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments, unsafe_code)]
fn avx512_kernel(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    (rsa, csa): (usize, usize),
    b: &[f32],
    c: &mut [f32],
    beta: f32,
) {
    let shape = BlockShape::prepare((m, k, n), a, (rsa, csa), b, c, beta);
    for j0 in (0..n).step_by(WIDE_COLS) {
        let cols = WIDE_COLS.min(n - j0);
        let mut i0 = 0;
        // SAFETY (each call): as in `avx2_kernel`, for 32 columns.
        while i0 + WIDE_ROWS <= m {
            unsafe { avx512_block::<WIDE_ROWS>(shape, a, b, c, i0, j0, cols) };
            i0 += WIDE_ROWS;
        }
        if m - i0 >= 4 {
            unsafe { avx512_block::<4>(shape, a, b, c, i0, j0, cols) };
            i0 += 4;
        }
        if m - i0 >= 2 {
            unsafe { avx512_block::<2>(shape, a, b, c, i0, j0, cols) };
            i0 += 2;
        }
        if m - i0 >= 1 {
            unsafe { avx512_block::<1>(shape, a, b, c, i0, j0, cols) };
        }
    }
}

/// Rows `i0..i0 + R` × columns `j0..j0 + cols` (`cols ≤ 32`) of `c += a · b` (or `c = a · b`
/// when overwriting), the `2R` accumulators in registers. Loads and stores go through lane
/// masks, all lanes set for a full block: masked lanes read zero, write nothing and never fault.
///
/// # Safety
/// The CPU has AVX-512F; `i0 + R ≤ m`, `j0 + cols ≤ n`, and `a`, `b`, `c` hold the values
/// [`avx512_kernel`] asserts.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
#[allow(unsafe_code)]
unsafe fn avx512_block<const R: usize>(
    BlockShape {
        k,
        n,
        rsa,
        csa,
        overwrite,
    }: BlockShape,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
    i0: usize,
    j0: usize,
    cols: usize,
) {
    use std::arch::x86_64::{
        __m512, __mmask16, _mm512_add_ps, _mm512_fmadd_ps, _mm512_mask_storeu_ps,
        _mm512_maskz_loadu_ps, _mm512_set1_ps, _mm512_setzero_ps,
    };
    // Lane l of the low (high) register is used if l (16 + l) < cols.
    let lanes = |used: usize| -> __mmask16 { ((1u32 << used.min(16)) - 1) as __mmask16 };
    let low_mask = lanes(cols);
    let high_mask = lanes(cols.saturating_sub(16));
    let mut acc: [[__m512; 2]; R] = [[_mm512_setzero_ps(); 2]; R];
    let a_ptr = a.as_ptr();
    let b_ptr = b.as_ptr();
    let c_ptr = c.as_mut_ptr();
    let (mut a_at, mut b_at) = (i0 * rsa, j0);
    for _ in 0..k {
        // SAFETY: within the caller's contract; the pointers are formed with `wrapping_add`
        // since a fully masked half may start past b's end.
        unsafe {
            let low = _mm512_maskz_loadu_ps(low_mask, b_ptr.wrapping_add(b_at));
            let high = _mm512_maskz_loadu_ps(high_mask, b_ptr.wrapping_add(b_at + 16));
            for (r, row) in acc.iter_mut().enumerate() {
                let value = _mm512_set1_ps(*a_ptr.add(a_at + r * rsa));
                row[0] = _mm512_fmadd_ps(value, low, row[0]);
                row[1] = _mm512_fmadd_ps(value, high, row[1]);
            }
        }
        a_at += csa;
        b_at += n;
    }
    for (r, row) in acc.iter().enumerate() {
        let at = (i0 + r) * n + j0;
        // SAFETY: as above.
        unsafe {
            let (mut low, mut high) = (row[0], row[1]);
            if !overwrite {
                low = _mm512_add_ps(_mm512_maskz_loadu_ps(low_mask, c_ptr.wrapping_add(at)), low);
                high = _mm512_add_ps(
                    _mm512_maskz_loadu_ps(high_mask, c_ptr.wrapping_add(at + 16)),
                    high,
                );
            }
            _mm512_mask_storeu_ps(c_ptr.wrapping_add(at), low_mask, low);
            _mm512_mask_storeu_ps(c_ptr.wrapping_add(at + 16), high_mask, high);
        }
    }
}

/// `c = beta · c`, the kernels adding the product on top; `beta == 0` clears whatever `c`
/// held, NaN included.
fn scale(c: &mut [f32], beta: f32) {
    if beta == 0.0 {
        c.fill(0.0);
    } else if beta != 1.0 {
        for v in c.iter_mut() {
            *v *= beta;
        }
    }
}

/// Adds each row of `m` (`rows × cols`) into `sums` (`cols`): the bias gradient of a layer.
#[inline(always)]
pub(crate) fn add_column_sums(m: &[f32], cols: usize, sums: &mut [f32]) {
    for row in m.chunks_exact(cols) {
        for (s, v) in sums.iter_mut().zip(row) {
            *s += v;
        }
    }
}

/// Adds `bias` (`cols`) to every row of `m`.
#[inline(always)]
pub(crate) fn add_bias(m: &mut [f32], bias: &[f32]) {
    for row in m.chunks_exact_mut(bias.len()) {
        for (v, b) in row.iter_mut().zip(bias) {
            *v += b;
        }
    }
}

/// [`add_column_sums`] over columns `columns` of `m` only, into their `sums`.
#[cfg(feature = "burn")]
#[inline(always)]
fn add_column_range_sums(
    m: &[f32],
    cols: usize,
    columns: std::ops::Range<usize>,
    sums: &mut [f32],
) {
    for row in m.chunks_exact(cols) {
        for (s, v) in sums.iter_mut().zip(&row[columns.clone()]) {
            *s += v;
        }
    }
}

/// Values from which the loops below hand half to the helper of [`with_helper`]: some
/// microseconds of work, against about one for a section.
#[cfg(feature = "burn")]
const SPLIT_LOOPS_FROM: usize = 1 << 15;

/// Where a split of `cols` columns puts its second half: whole 16-lane registers before it.
#[cfg(feature = "burn")]
pub(crate) fn split_columns(cols: usize) -> usize {
    ((cols / 2).div_ceil(16) * 16).min(cols)
}

/// [`add_bias`] in `build`, its rows split over the helper when there are enough: each value
/// gets the same one addition either way.
#[cfg(feature = "burn")]
pub(crate) fn add_bias_in(build: impl Build, m: &mut [f32], bias: &[f32]) {
    let cols = bias.len().max(1);
    if m.len() < SPLIT_LOOPS_FROM {
        build.run(
            #[inline(always)]
            || add_bias(m, bias),
        );
        return;
    }
    let (top, bottom) = m.split_at_mut(m.len() / cols / 2 * cols);
    both_in(
        build,
        #[inline(always)]
        || add_bias(top, bias),
        #[inline(always)]
        || add_bias(bottom, bias),
    );
}

/// [`add_column_sums`] in `build`, its columns split over the helper when there are enough
/// values: each column is still summed over the rows in order.
#[cfg(feature = "burn")]
pub(crate) fn add_column_sums_in(build: impl Build, m: &[f32], cols: usize, sums: &mut [f32]) {
    if m.len() < SPLIT_LOOPS_FROM {
        build.run(
            #[inline(always)]
            || add_column_range_sums(m, cols, 0..cols, sums),
        );
        return;
    }
    let first = split_columns(cols);
    let (left, right) = sums.split_at_mut(first);
    both_in(
        build,
        #[inline(always)]
        || add_column_range_sums(m, cols, 0..first, left),
        #[inline(always)]
        || add_column_range_sums(m, cols, first..cols, right),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], m: usize, k: usize, b: &[f32], n: usize) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum();
            }
        }
        c
    }

    fn transpose(a: &[f32], rows: usize, cols: usize) -> Vec<f32> {
        let mut t = vec![0.0; a.len()];
        for i in 0..rows {
            for j in 0..cols {
                t[j * rows + i] = a[i * cols + j];
            }
        }
        t
    }

    /// Sizes with full register blocks of either kernel and edges in both directions.
    #[test]
    fn products_match_the_definition_in_every_orientation() {
        let (m, k, n) = (19, 9, 70);
        let a: Vec<f32> = (0..m * k).map(|i| ((i * 7 % 13) as f32) - 6.0).collect();
        let b: Vec<f32> = (0..k * n).map(|i| ((i * 5 % 11) as f32) / 3.0).collect();
        let expected = naive(&a, m, k, &b, n);
        let a_t = transpose(&a, m, k);
        let b_t = transpose(&b, k, n);
        for (a_mat, b_mat) in [
            (Mat::new(&a, m, k), Mat::new(&b, k, n)),
            (Mat::new(&a_t, k, m).t(), Mat::new(&b, k, n)),
            (Mat::new(&a, m, k), Mat::new(&b_t, n, k).t()),
            (Mat::new(&a_t, k, m).t(), Mat::new(&b_t, n, k).t()),
        ] {
            let mut c = vec![f32::NAN; m * n];
            gemm(a_mat, b_mat, &mut c, 0.0);
            for (x, y) in c.iter().zip(&expected) {
                assert!((x - y).abs() < 1e-3, "{x} vs {y}");
            }
        }
        // beta = 1 accumulates.
        let mut c = expected.clone();
        gemm(Mat::new(&a, m, k), Mat::new(&b, k, n), &mut c, 1.0);
        for (x, y) in c.iter().zip(&expected) {
            assert!((x - 2.0 * y).abs() < 1e-3);
        }
    }

    /// Every value is one chain of fused multiply-adds over k in order, whichever kernel or
    /// edge computed it: the same bits as that chain written out, in both orientations of a.
    #[test]
    fn every_value_is_the_same_fused_chain() {
        if !(std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma"))
        {
            return; // matrixmultiply's order is its own.
        }
        // Rows: blocks of 8 (6), 4, 2 and 1; columns: full, one and a half registers, under one.
        for (m, k, n) in [
            (21, 37, 75),
            (75, 150, 100),
            (10, 20, 37),
            (5, 3, 8),
            (15, 9, 16),
        ] {
            let a: Vec<f32> = (0..m * k)
                .map(|i| ((i * 7919 % 1000) as f32) / 997.0 - 0.5)
                .collect();
            let b: Vec<f32> = (0..k * n)
                .map(|i| ((i * 104_729 % 1000) as f32) / 991.0 - 0.5)
                .collect();
            let a_t = transpose(&a, m, k);
            for kernel in kernels() {
                for (a_data, strides) in [(&a, (k, 1)), (&a_t, (1, m))] {
                    let mut c = vec![f32::NAN; m * n];
                    kernel.run(m, k, n, a_data, strides, &b, &mut c, 0.0);
                    for i in 0..m {
                        for j in 0..n {
                            let chain = (0..k)
                                .fold(0.0f32, |sum, p| a[i * k + p].mul_add(b[p * n + j], sum));
                            assert_eq!(
                                c[i * n + j].to_bits(),
                                chain.to_bits(),
                                "{kernel:?} at ({i}, {j}) of {m} × {k} × {n}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// The kernels this CPU can run (the AVX-512 one only where it has AVX-512F).
    fn kernels() -> Vec<Kernel> {
        let mut kernels = vec![Kernel::Avx2];
        if std::arch::is_x86_feature_detected!("avx512f") {
            kernels.push(Kernel::Avx512);
        }
        kernels
    }

    /// With beta ≠ 0 both kernels add the chain to beta · c, in every block shape.
    #[test]
    fn both_kernels_accumulate_into_c() {
        if !(std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma"))
        {
            return;
        }
        let (m, k, n) = (23, 11, 53);
        let a: Vec<f32> = (0..m * k).map(|i| ((i * 31 % 17) as f32) - 8.0).collect();
        let b: Vec<f32> = (0..k * n).map(|i| ((i * 13 % 7) as f32) / 4.0).collect();
        let start: Vec<f32> = (0..m * n).map(|i| (i % 5) as f32).collect();
        for kernel in kernels() {
            let mut c = start.clone();
            kernel.run(m, k, n, &a, (k, 1), &b, &mut c, 0.5);
            for i in 0..m {
                for j in 0..n {
                    let chain =
                        (0..k).fold(0.0f32, |sum, p| a[i * k + p].mul_add(b[p * n + j], sum));
                    let expected = 0.5 * start[i * n + j] + chain;
                    assert_eq!(
                        c[i * n + j].to_bits(),
                        expected.to_bits(),
                        "{kernel:?} ({i}, {j})"
                    );
                }
            }
        }
    }

    #[test]
    #[should_panic(expected = "inner sizes")]
    fn mismatched_sizes_are_refused() {
        let a = [0.0; 6];
        let mut c = [0.0; 4];
        gemm(Mat::new(&a, 2, 3), Mat::new(&a, 2, 3), &mut c, 0.0);
    }
}
