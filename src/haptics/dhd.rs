//! Force Dimension backend: the vendor's DHD library (`libdhd.so`), loaded at run time.
//!
//! The build needs no SDK: [`DhdApi`] owns the loaded `Library` and the C function pointers,
//! in the style of bindgen's dynamic-loading output. All unsafe code of the haptics module is
//! in this file. Prototypes follow Force Dimension's `dhdc.h` (C ABI; `char ID` selects the
//! device, `-1` meaning "the current one"; we always pass the ID returned by `dhdOpen`).

use super::device::{DeviceError, DeviceInfo, DeviceSample, HapticDevice, Workspace};
use libloading::Library;
use nalgebra::{Point3, Vector3};
use std::ffi::{c_char, c_int, c_uchar, c_uint, CStr};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Environment variable naming the DHD library to load (a path, or a name for the loader).
pub const DHD_LIB_ENV: &str = "HAIRHANDLE_DHD_LIB";

const BACKEND: &str = "Force Dimension";

/// Library names tried, in order, through the system loader's search path.
const LIBRARY_NAMES: [&str; 4] = ["libdhd.so", "libdhd.so.3", "libdrd.so", "libdrd.so.3"];
/// Extra directories tried when the loader's search path has none of them (SDK installs).
const LIBRARY_DIRS: [&str; 3] = [
    "/usr/local/lib",
    "/opt/forcedimension/lib",
    "/usr/lib/forcedimension",
];

// Constants from dhdc.h.
const DHD_ON: c_uchar = 1;
const DHD_OFF: c_uchar = 0;
const DHD_VELOCITY_WINDOWING: c_int = 0;
const DHD_ERROR_NO_DEVICE_FOUND: c_int = 5;
const DHD_DEVICE_OMEGA3: c_int = 33;
const DHD_DEVICE_OMEGA331_LEFT: c_int = 37;
const DHD_DEVICE_FALCON: c_int = 60;

type FnVoidInt = unsafe extern "C" fn() -> c_int;
type FnIdInt = unsafe extern "C" fn(c_char) -> c_int;
type FnGet3 = unsafe extern "C" fn(*mut f64, *mut f64, *mut f64, c_char) -> c_int;
type FnSet3 = unsafe extern "C" fn(f64, f64, f64, c_char) -> c_int;
type FnEnable = unsafe extern "C" fn(c_uchar, c_char) -> c_int;
type FnConfigVelocity = unsafe extern "C" fn(c_int, c_int, c_char) -> c_int;
type FnButtons = unsafe extern "C" fn(c_char) -> c_uint;
type FnIdStr = unsafe extern "C" fn(c_char) -> *const c_char;
type FnVoidStr = unsafe extern "C" fn() -> *const c_char;

/// The loaded library and its entry points. Required functions are plain pointers, optional
/// ones (absent from some SDK versions) are `Option`s.
struct DhdApi {
    path: PathBuf,
    get_device_count: FnVoidInt,
    open: FnVoidInt,
    close: FnIdInt,
    get_position: FnGet3,
    set_force: FnSet3,
    enable_force: FnEnable,
    config_linear_velocity: Option<FnConfigVelocity>,
    get_linear_velocity: Option<FnGet3>,
    get_button_mask: Option<FnButtons>,
    get_system_type: Option<FnIdInt>,
    get_system_name: Option<FnIdStr>,
    error_get_last: Option<FnVoidInt>,
    error_get_last_str: Option<FnVoidStr>,
    // Declared last so it is dropped last: the pointers above point into this library and are
    // only valid while it is loaded. They never leave this struct.
    _library: Library,
}

impl DhdApi {
    /// Loads the library at `target` (a path or a bare name for the system loader).
    fn load(target: &Path) -> Result<Self, LoadError> {
        // SAFETY: loading a shared library runs its initialisers. The library is the vendor's
        // DHD (or a stand-in with the same interface) that the user selected by name or path;
        // nothing else is ever loaded here.
        let library = unsafe { Library::new(target) }.map_err(LoadError::Open)?;
        Self::resolve(target.to_owned(), library)
    }

    fn resolve(path: PathBuf, library: Library) -> Result<Self, LoadError> {
        // Each symbol type below is the prototype from dhdc.h; the pointers are copied out of
        // the `Symbol`s and stay valid because `library` is stored alongside them.
        macro_rules! required {
            ($name:literal) => {
                // SAFETY: the symbol is a C function with the prototype of the target type
                // (dhdc.h, C ABI); the library outlives the copied pointer (see field order).
                *unsafe { library.get(concat!($name, "\0").as_bytes()) }
                    .map_err(|e| LoadError::Symbol($name, e))?
            };
        }
        macro_rules! optional {
            ($name:literal) => {
                // SAFETY: as for `required!`; a missing symbol just gives `None`.
                unsafe { library.get(concat!($name, "\0").as_bytes()) }
                    .ok()
                    .map(|s| *s)
            };
        }
        Ok(DhdApi {
            get_device_count: required!("dhdGetDeviceCount"),
            open: required!("dhdOpen"),
            close: required!("dhdClose"),
            get_position: required!("dhdGetPosition"),
            set_force: required!("dhdSetForce"),
            enable_force: required!("dhdEnableForce"),
            config_linear_velocity: optional!("dhdConfigLinearVelocity"),
            get_linear_velocity: optional!("dhdGetLinearVelocity"),
            get_button_mask: optional!("dhdGetButtonMask"),
            get_system_type: optional!("dhdGetSystemType"),
            get_system_name: optional!("dhdGetSystemName"),
            error_get_last: optional!("dhdErrorGetLast"),
            error_get_last_str: optional!("dhdErrorGetLastStr"),
            path,
            _library: library,
        })
    }

    /// The library's last error message ("" when it has no `dhdErrorGetLastStr`).
    fn last_error(&self) -> String {
        let Some(f) = self.error_get_last_str else {
            return String::new();
        };
        // SAFETY: `dhdErrorGetLastStr()` takes no arguments and returns NULL or a pointer to a
        // NUL-terminated string owned by the library, valid until the next DHD call; it is
        // copied before any other call.
        unsafe { c_str_to_string(f()) }
    }

    /// The library's last error code, if it has `dhdErrorGetLast`.
    fn last_error_code(&self) -> Option<c_int> {
        self.error_get_last.map(|f| {
            // SAFETY: `dhdErrorGetLast()` takes no arguments and returns an int.
            unsafe { f() }
        })
    }

    fn call_error(&self, call: &'static str, code: c_int) -> DeviceError {
        DeviceError::Call {
            backend: BACKEND,
            call,
            code,
            message: self.last_error(),
        }
    }
}

/// Why a candidate library could not be used.
enum LoadError {
    /// The loader could not open it (usually: not there).
    Open(libloading::Error),
    /// It opened but lacks a required function.
    Symbol(&'static str, libloading::Error),
}

/// Copies a C string that may be NULL.
///
/// # Safety
/// `p` must be NULL or point to a NUL-terminated string valid for the duration of the call.
unsafe fn c_str_to_string(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: non-null and NUL-terminated per this function's contract.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// How to open a Force Dimension device.
#[derive(Debug, Clone, PartialEq)]
pub struct DhdOptions {
    /// Library to load. `None`: the `HAIRHANDLE_DHD_LIB` environment variable, else
    /// `libdhd.so` / `libdrd.so` through the system loader and in the usual SDK directories.
    pub library: Option<PathBuf>,
    /// Velocity estimator window (ms). The DHD default of 20 ms lags a velocity-based force
    /// law by ~10 ms; 5 ms keeps the lag small while averaging 5 position samples at 1 kHz.
    pub velocity_window_ms: i32,
    /// Replaces the limits looked up from the device type, as (max force (N), max damping
    /// (N s/m)).
    pub limits: Option<(f64, f64)>,
}

impl Default for DhdOptions {
    fn default() -> Self {
        DhdOptions {
            library: None,
            velocity_window_ms: 5,
            limits: None,
        }
    }
}

/// Candidate libraries for `options`, in order.
fn candidates(options: &DhdOptions) -> Vec<PathBuf> {
    if let Some(p) = &options.library {
        return vec![p.clone()];
    }
    if let Some(p) = std::env::var_os(DHD_LIB_ENV).filter(|p| !p.is_empty()) {
        return vec![PathBuf::from(p)];
    }
    let mut out: Vec<PathBuf> = LIBRARY_NAMES.iter().map(PathBuf::from).collect();
    for dir in LIBRARY_DIRS {
        out.extend(LIBRARY_NAMES.iter().map(|n| Path::new(dir).join(n)));
    }
    out
}

/// Limits by DHD system type. omega.3/.6/.7: 12 N and about 30 N s/m (the passive damping an
/// omega.3 renders at 1 kHz); Falcon: 8 N, 20 N s/m (CHAI3D's values). Other types are not
/// characterised here and get the Falcon's, the smallest known, as a conservative choice.
fn limits_for_type(system_type: Option<c_int>) -> (f64, f64, f64) {
    match system_type {
        Some(DHD_DEVICE_OMEGA3..=DHD_DEVICE_OMEGA331_LEFT) => (12.0, 30.0, 0.075),
        Some(DHD_DEVICE_FALCON) => (8.0, 20.0, 0.04),
        _ => (8.0, 20.0, 0.04),
    }
}

/// A Force Dimension device (omega.3 and relatives) driven through the DHD library.
///
/// `open` loads the library, checks that a device is attached, opens it, configures the
/// velocity estimator and leaves force output disabled. `Drop` sends zero force, disables the
/// actuators and closes the device, in that order.
pub struct DhdDevice {
    api: DhdApi,
    id: c_char,
    info: DeviceInfo,
    start: Instant,
    closed: bool,
}

impl DhdDevice {
    /// Opens the first device with default options (library from `HAIRHANDLE_DHD_LIB` or the
    /// usual places, 5 ms velocity window).
    pub fn open() -> Result<Self, DeviceError> {
        Self::open_with(&DhdOptions::default())
    }

    /// Opens the first device with `options`.
    pub fn open_with(options: &DhdOptions) -> Result<Self, DeviceError> {
        let mut tried = Vec::new();
        let mut api = None;
        for c in candidates(options) {
            match DhdApi::load(&c) {
                Ok(a) => {
                    api = Some(a);
                    break;
                }
                // A library that exists but lacks a function is a different problem: say so.
                Err(LoadError::Symbol(symbol, e)) => {
                    return Err(DeviceError::MissingSymbol {
                        path: c,
                        symbol,
                        reason: e.to_string(),
                    });
                }
                // Name the loader's reason when the file is there (wrong architecture...).
                Err(LoadError::Open(e)) if c.exists() => {
                    tried.push(format!("{} ({e})", c.display()))
                }
                Err(LoadError::Open(_)) => tried.push(c.display().to_string()),
            }
        }
        let Some(api) = api else {
            return Err(DeviceError::LibraryNotFound {
                tried: tried.join(", "),
            });
        };

        // SAFETY: `dhdGetDeviceCount()` takes no arguments and returns an int.
        let count = unsafe { (api.get_device_count)() };
        if count == 0 {
            return Err(DeviceError::NoDevice { backend: BACKEND });
        }
        if count < 0 {
            return Err(api.call_error("dhdGetDeviceCount", count));
        }
        // SAFETY: `dhdOpen()` takes no arguments; it returns the device ID or -1.
        let id = unsafe { (api.open)() };
        if id < 0 {
            if api.last_error_code() == Some(DHD_ERROR_NO_DEVICE_FOUND) {
                return Err(DeviceError::NoDevice { backend: BACKEND });
            }
            return Err(api.call_error("dhdOpen", id));
        }
        let id =
            c_char::try_from(id).map_err(|_| api.call_error("dhdOpen (ID out of range)", id))?;

        let system_type = api
            .get_system_type
            .map(|f| {
                // SAFETY: `dhdGetSystemType(char ID)` returns an int; `id` is the open device.
                unsafe { f(id) }
            })
            .filter(|t| *t >= 0);
        let name = api
            .get_system_name
            .map(|f| {
                // SAFETY: `dhdGetSystemName(char ID)` returns NULL or a library-owned
                // NUL-terminated string, copied at once.
                unsafe { c_str_to_string(f(id)) }
            })
            .unwrap_or_default();
        let name = if name.is_empty() {
            format!(
                "Force Dimension device (type {})",
                system_type.unwrap_or(-1)
            )
        } else {
            name
        };
        let (mut max_force, mut max_damping, radius) = limits_for_type(system_type);
        if let Some((f, b)) = options.limits {
            (max_force, max_damping) = (f, b);
        }
        let info = DeviceInfo {
            name,
            max_force,
            max_damping,
            workspace: Workspace::Sphere { radius },
            has_force: true,
            has_buttons: api.get_button_mask.is_some(),
            senses_velocity: api.get_linear_velocity.is_some(),
        };
        // From here on `Drop` closes the device if configuration fails.
        let mut device = DhdDevice {
            api,
            id,
            info,
            start: Instant::now(),
            closed: false,
        };
        if let Some(f) = device.api.config_linear_velocity {
            // SAFETY: `dhdConfigLinearVelocity(int ms, int mode, char ID)` returns an int.
            let r = unsafe {
                f(
                    options.velocity_window_ms,
                    DHD_VELOCITY_WINDOWING,
                    device.id,
                )
            };
            if r < 0 {
                return Err(device.api.call_error("dhdConfigLinearVelocity", r));
            }
        }
        // Start from a known state: actuators off until the caller enables them.
        device.enable_force(false)?;
        Ok(device)
    }

    /// The library that was loaded.
    pub fn library_path(&self) -> &Path {
        &self.api.path
    }

    /// Zeroes the force, disables the actuators and closes the device, reporting errors
    /// (the explicit form of `Drop`).
    pub fn close(mut self) -> Result<(), DeviceError> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> Result<(), DeviceError> {
        if self.closed {
            return Ok(());
        }
        self.closed = true;
        let zeroed = self.set_force(Vector3::zeros());
        let disabled = self.enable_force(false);
        // SAFETY: `dhdClose(char ID)` returns an int; `id` is the open device, closed once.
        let r = unsafe { (self.api.close)(self.id) };
        zeroed?;
        disabled?;
        if r < 0 {
            return Err(self.api.call_error("dhdClose", r));
        }
        Ok(())
    }
}

impl HapticDevice for DhdDevice {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }

    fn read(&mut self) -> Result<DeviceSample, DeviceError> {
        let time = self.start.elapsed().as_secs_f64();
        let (mut x, mut y, mut z) = (0.0, 0.0, 0.0);
        // SAFETY: `dhdGetPosition(double*, double*, double*, char ID)` writes three doubles
        // through valid, distinct pointers to locals.
        let r = unsafe { (self.api.get_position)(&mut x, &mut y, &mut z, self.id) };
        if r < 0 {
            return Err(DeviceError::Lost {
                device: self.info.name.clone(),
                reason: format!("dhdGetPosition returned {r}: {}", self.api.last_error()),
            });
        }
        let velocity = self.api.get_linear_velocity.and_then(|f| {
            let (mut vx, mut vy, mut vz) = (0.0, 0.0, 0.0);
            // SAFETY: as for dhdGetPosition: three valid, distinct out-pointers.
            let r = unsafe { f(&mut vx, &mut vy, &mut vz, self.id) };
            // No estimate yet (e.g. too few samples in the window): report none, not zero.
            (r >= 0).then(|| Vector3::new(vx, vy, vz))
        });
        let buttons = self.api.get_button_mask.map_or(0, |f| {
            // SAFETY: `dhdGetButtonMask(char ID)` returns an unsigned int.
            unsafe { f(self.id) }
        });
        Ok(DeviceSample {
            time,
            position: Point3::new(x, y, z),
            velocity,
            buttons,
        })
    }

    /// Sends `f` (N). A non-finite force is never passed to the motors: zero is sent instead
    /// and an error returned (limits are the guard's job; this is only the last line).
    fn set_force(&mut self, f: Vector3<f64>) -> Result<(), DeviceError> {
        let finite = f.iter().all(|c| c.is_finite());
        let g = if finite { f } else { Vector3::zeros() };
        // SAFETY: `dhdSetForce(double, double, double, char ID)` takes values only.
        let r = unsafe { (self.api.set_force)(g.x, g.y, g.z, self.id) };
        if r < 0 {
            return Err(self.api.call_error("dhdSetForce", r));
        }
        if !finite {
            return Err(DeviceError::Call {
                backend: BACKEND,
                call: "dhdSetForce",
                code: -1,
                message: format!("refused non-finite force {f:?}; sent zero"),
            });
        }
        Ok(())
    }

    fn enable_force(&mut self, on: bool) -> Result<(), DeviceError> {
        // SAFETY: `dhdEnableForce(unsigned char, char ID)` takes values only.
        let r = unsafe { (self.api.enable_force)(if on { DHD_ON } else { DHD_OFF }, self.id) };
        if r < 0 {
            return Err(self.api.call_error("dhdEnableForce", r));
        }
        Ok(())
    }
}

impl Drop for DhdDevice {
    fn drop(&mut self) {
        let _ = self.shutdown();
    }
}

impl std::fmt::Debug for DhdDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DhdDevice")
            .field("library", &self.api.path)
            .field("id", &self.id)
            .field("info", &self.info)
            .finish()
    }
}
