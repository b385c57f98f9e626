//! Process-wide knobs and readings: the allocator's behaviour and the CPU time used.

/// Keeps freed large blocks in the heap instead of returning them to the kernel. The renderer
/// and perception allocate and free megabyte buffers every frame; with glibc's defaults each
/// comes back as fresh zeroed pages, and those page faults cost about a quarter of a rendered
/// frame on lavapipe (bench render: 45 → 35 ms with 3 people on one core).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)]
pub fn keep_large_allocations() {
    const THRESHOLD: libc::c_int = 256 << 20;
    // SAFETY: mallopt only sets allocator tuning values; it is called once, first thing in
    // main, before any other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, THRESHOLD);
        libc::mallopt(libc::M_TRIM_THRESHOLD, THRESHOLD);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
pub fn keep_large_allocations() {}

/// Hands the heap's free pages back to the kernel, in every malloc arena. Called between the
/// cases of a suite: with the thresholds above, and one arena per worker thread, freed frame
/// buffers otherwise stay resident and a long full-perception suite's RSS creeps up although
/// its live heap does not (heaptrack: flat at 220–234 MiB over 10 cases).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)]
pub fn release_free_memory() {
    // SAFETY: malloc_trim only returns unused pages; it is thread-safe and takes no pointers.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// Hands the heap's free pages back to the kernel (a no-op off glibc).
#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
pub fn release_free_memory() {}

/// Bytes the program holds on the heap now (glibc's `mallinfo2`: in use in every arena plus
/// directly mapped blocks), as opposed to the pages the allocator keeps resident. `None` off
/// glibc.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)]
#[must_use]
pub fn heap_in_use_bytes() -> Option<u64> {
    // SAFETY: mallinfo2 takes no arguments and returns a plain struct; it locks each arena
    // while it reads it, so any thread may call it.
    let info = unsafe { libc::mallinfo2() };
    Some((info.uordblks + info.hblkhd) as u64)
}

/// Bytes the program holds on the heap now (not measured off glibc: `None`).
#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
#[must_use]
pub fn heap_in_use_bytes() -> Option<u64> {
    None
}

/// CPU time this process has used so far, on all its threads (user + system), in seconds.
/// Unlike wall time it does not count time the machine gave to others, so a benchmark on a
/// shared machine can report both.
#[cfg(unix)]
#[allow(unsafe_code)]
pub fn cpu_time_s() -> f64 {
    let mut now = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `now` is a valid, writable timespec; the clock id is a constant libc defines.
    let status = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &raw mut now) };
    if status != 0 {
        return f64::NAN;
    }
    now.tv_sec as f64 + now.tv_nsec as f64 * 1e-9
}

/// CPU time this process has used so far (not measured on this platform: NaN).
#[cfg(not(unix))]
pub fn cpu_time_s() -> f64 {
    f64::NAN
}
