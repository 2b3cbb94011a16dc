//! Operating-system hooks for safety and timing: a Ctrl-C / SIGTERM flag, so a terminal
//! interrupt ends the session through the normal path (force zeroed, device disabled) instead
//! of killing the process with a force still commanded; an exit hook that lets running haptic
//! loops shut their device down when something calls `exit()` (e.g. Xlib when the X server
//! goes away); and a best-effort real-time priority for the haptic thread.
//!
//! All `unsafe` of the interaction module is here: four libc calls and an `XOpenDisplay` probe.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

static INTERRUPTED: AtomicBool = AtomicBool::new(false);
static EXITING: AtomicBool = AtomicBool::new(false);
static ACTIVE_LOOPS: AtomicUsize = AtomicUsize::new(0);
static AT_EXIT: std::sync::Once = std::sync::Once::new();

/// Whether SIGINT or SIGTERM arrived since [`install_interrupt_handler`].
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Whether a haptic loop must stop now: interrupted, or the process is exiting.
pub fn must_stop() -> bool {
    interrupted() || EXITING.load(Ordering::SeqCst)
}

/// Held by a running haptic loop (declare it first, so it is dropped after the device has
/// been shut down). While one is held, `exit()` waits up to 200 ms for the loops to stop.
#[derive(Debug)]
pub struct ActiveLoop(());

impl ActiveLoop {
    /// Registers a running loop (and, once per process, the exit hook).
    pub fn enter() -> Self {
        #[cfg(unix)]
        AT_EXIT.call_once(|| {
            // SAFETY: `at_exit` is an `extern "C" fn()` that only touches atomics and sleeps.
            // A registration failure only loses the hook; the normal paths still apply.
            let _ = unsafe { libc::atexit(at_exit) };
        });
        ACTIVE_LOOPS.fetch_add(1, Ordering::SeqCst);
        ActiveLoop(())
    }
}

impl Drop for ActiveLoop {
    fn drop(&mut self) {
        ACTIVE_LOOPS.fetch_sub(1, Ordering::SeqCst);
    }
}

#[cfg(unix)]
extern "C" fn at_exit() {
    EXITING.store(true, Ordering::SeqCst);
    let start = Instant::now();
    // The loops see `must_stop()` within a tick and zero their device on the way out.
    while ACTIVE_LOOPS.load(Ordering::SeqCst) > 0 && start.elapsed() < Duration::from_millis(200) {
        std::thread::sleep(Duration::from_millis(1));
    }
}

#[cfg(unix)]
extern "C" fn on_signal(_: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Routes SIGINT and SIGTERM to [`interrupted`]. A second signal terminates at once (the
/// handler resets itself), so a hung program can still be stopped.
pub fn install_interrupt_handler() -> Result<(), String> {
    #[cfg(unix)]
    {
        for sig in [libc::SIGINT, libc::SIGTERM] {
            // SAFETY: `sa` is fully initialised (zeroed, then the handler, flags and an empty
            // mask set); the handler only stores to an atomic; null is allowed for the old
            // action.
            let r = unsafe {
                let mut sa: libc::sigaction = std::mem::zeroed();
                sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
                sa.sa_flags = libc::SA_RESETHAND;
                libc::sigemptyset(&mut sa.sa_mask);
                libc::sigaction(sig, &sa, std::ptr::null_mut())
            };
            if r != 0 {
                return Err(format!(
                    "sigaction({sig}) failed: {}",
                    std::io::Error::last_os_error()
                ));
            }
        }
    }
    Ok(())
}

/// Asks for `SCHED_FIFO` priority 80 for the calling thread (needs CAP_SYS_NICE or root;
/// without it the thread keeps normal priority and the error says so).
pub fn request_realtime_priority() -> Result<(), String> {
    #[cfg(target_os = "linux")]
    {
        let param = libc::sched_param { sched_priority: 80 };
        // SAFETY: `pthread_self()` is the calling thread; `param` is a valid sched_param.
        let r =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if r != 0 {
            return Err(format!(
                "real-time priority refused: {}",
                std::io::Error::from_raw_os_error(r)
            ));
        }
        Ok(())
    }
    #[cfg(not(target_os = "linux"))]
    {
        Err("real-time priority is only requested on Linux".to_owned())
    }
}

/// Whether an X11 display can be opened (`XOpenDisplay(NULL)` through a run-time loaded
/// libX11): `DISPLAY` may be set with no server behind it, and a window library then panics.
pub fn x11_display_opens() -> Result<(), String> {
    use std::ffi::{c_char, c_int, c_void};
    type Open = unsafe extern "C" fn(*const c_char) -> *mut c_void;
    type Close = unsafe extern "C" fn(*mut c_void) -> c_int;
    let mut last = String::new();
    for name in ["libX11.so.6", "libX11.so"] {
        // SAFETY: loading libX11 runs its initialisers only; it is the system's Xlib.
        match unsafe { libloading::Library::new(name) } {
            Ok(lib) => {
                // SAFETY: the prototypes are Xlib's (Xlib.h); the pointers are used while `lib`
                // is loaded; XOpenDisplay(NULL) reads DISPLAY, and a non-null display is closed
                // exactly once.
                return unsafe {
                    let open = lib
                        .get::<Open>(b"XOpenDisplay\0")
                        .map_err(|e| e.to_string())?;
                    let close = lib
                        .get::<Close>(b"XCloseDisplay\0")
                        .map_err(|e| e.to_string())?;
                    let d = open(std::ptr::null());
                    if d.is_null() {
                        Err("no X server answers on DISPLAY".to_owned())
                    } else {
                        close(d);
                        Ok(())
                    }
                };
            }
            Err(e) => last = e.to_string(),
        }
    }
    Err(format!("libX11 not found ({last})"))
}
