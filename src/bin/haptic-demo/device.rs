//! The window's device, chosen with `--device`: what each name opens, and the error that names
//! a device that is unknown or cannot be opened. Every device goes to the session as it is;
//! the haptic loop wraps it in the safety guard (`SafeDevice`), limits capped at its own.

use hairhandle::haptics::{
    Clock, DeviceError, DhdDevice, DhdOptions, HapticDevice, PositionOnly, VirtualDevice,
};
use hairhandle::interaction::{
    comb_session, pointer_device, BoxedDevice, PointerSample, Publisher, SessionClock,
    StrokeSpeeds, ToolMapping,
};
use hairhandle::model::HairType;

/// The devices the window can be driven by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DeviceChoice {
    /// The Omega if its DHD library and a device are found, else the mouse (the default).
    Auto,
    /// The mouse drives a virtual omega.3 (same limits and guard; the force is shown, not felt).
    Mouse,
    /// Scripted comb strokes in real time (the headless session's strokes, hands-free).
    Virtual,
    /// A Force Dimension Omega through its DHD library.
    Omega,
    /// A 3Dconnexion 3D mouse through hidapi (input only: rate control, no force).
    Hid,
    /// The Omega as position input only: its actuators stay off and every force sent is 0 N.
    Position,
}

impl DeviceChoice {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            DeviceChoice::Auto => "auto",
            DeviceChoice::Mouse => "mouse",
            DeviceChoice::Virtual => "virtual",
            DeviceChoice::Omega => "omega",
            DeviceChoice::Hid => "hid",
            DeviceChoice::Position => "position",
        }
    }
}

/// An opened device and how the window feeds or reads it.
pub struct Opened {
    /// The device for the session.
    pub device: BoxedDevice,
    /// For the mouse: where the window publishes the pointer.
    pub pointer: Option<Publisher<Option<PointerSample>>>,
    /// The clock pointer samples are stamped with.
    pub clock: SessionClock,
    /// What the panel shows, e.g. `omega: omega.3 via /usr/lib/libdhd.so`.
    pub label: String,
}

/// Where the backends look (the library path for tests).
#[derive(Debug, Clone, Default)]
pub struct Sources {
    /// DHD library options.
    pub dhd: DhdOptions,
}

fn failed(choice: DeviceChoice, e: DeviceError) -> String {
    format!("--device {}: {e}", choice.name())
}

fn mouse() -> Opened {
    let (tx, dev) = pointer_device();
    let clock = dev.clock();
    Opened {
        label: format!("mouse: {}", dev.info().name),
        device: Box::new(dev),
        pointer: Some(tx),
        clock,
    }
}

fn plain(choice: DeviceChoice, device: BoxedDevice, detail: String) -> Opened {
    Opened {
        label: format!("{}: {}{detail}", choice.name(), device.info().name),
        device,
        pointer: None,
        clock: SessionClock::start(),
    }
}

/// Opens `choice`. `hair` and `mapping` set the virtual device's strokes (repeated so they
/// outlast any demo session: 50 blocks of about 4 s), played `period` (s) further at every
/// read: the haptic loop reads once a tick, so the strokes keep the session's time from its
/// first tick, however long the wisp took to build.
pub fn open(
    choice: DeviceChoice,
    sources: &Sources,
    hair: HairType,
    mapping: &ToolMapping,
    period: f64,
) -> Result<Opened, String> {
    match choice {
        DeviceChoice::Auto => {
            match DhdDevice::open_with(&sources.dhd) {
                Ok(d) => {
                    let via = format!(" via {}", d.library_path().display());
                    Ok(plain(DeviceChoice::Omega, Box::new(d), via))
                }
                Err(e) => {
                    println!("device: no Force Dimension device ({e}); the mouse drives a virtual device");
                    Ok(mouse())
                }
            }
        }
        DeviceChoice::Mouse => Ok(mouse()),
        DeviceChoice::Virtual => {
            let session =
                comb_session(mapping, &[hair; 50], StrokeSpeeds::default()).ok_or_else(|| {
                    "--device virtual: the comb strokes could not be built".to_owned()
                })?;
            let dev = VirtualDevice::scripted(session.script, Clock::Stepped { dt: period });
            Ok(plain(choice, Box::new(dev), String::new()))
        }
        DeviceChoice::Omega => {
            let d = DhdDevice::open_with(&sources.dhd).map_err(|e| failed(choice, e))?;
            let via = format!(" via {}", d.library_path().display());
            Ok(plain(choice, Box::new(d), via))
        }
        DeviceChoice::Position => {
            let d = DhdDevice::open_with(&sources.dhd).map_err(|e| failed(choice, e))?;
            let via = format!(" via {}", d.library_path().display());
            Ok(plain(choice, Box::new(PositionOnly::new(d)), via))
        }
        DeviceChoice::Hid => open_hid().map(|d| plain(choice, d, String::new())),
    }
}

#[cfg(feature = "hid")]
fn open_hid() -> Result<BoxedDevice, String> {
    hairhandle::haptics::SpaceMouse::open_first()
        .map(|d| Box::new(d) as BoxedDevice)
        .map_err(|e| failed(DeviceChoice::Hid, e))
}

#[cfg(not(feature = "hid"))]
fn open_hid() -> Result<BoxedDevice, String> {
    Err("--device hid: this build has no HID support (feature `hid`)".to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use hairhandle::interaction::InteractionConfig;

    fn open_with_library(choice: DeviceChoice, lib: &str) -> Result<Opened, String> {
        let sources = Sources {
            dhd: DhdOptions {
                library: Some(lib.into()),
                ..DhdOptions::default()
            },
        };
        let mapping = InteractionConfig::default().haptic.mapping;
        open(choice, &sources, HairType::GA1, &mapping, 1e-3)
    }

    #[test]
    fn every_name_parses_and_an_unknown_one_is_refused_with_the_list() {
        for (name, want) in [
            ("auto", DeviceChoice::Auto),
            ("mouse", DeviceChoice::Mouse),
            ("virtual", DeviceChoice::Virtual),
            ("omega", DeviceChoice::Omega),
            ("hid", DeviceChoice::Hid),
            ("position", DeviceChoice::Position),
        ] {
            let cli = crate::Cli::try_parse_from(["haptic-demo", "--device", name]).unwrap();
            assert_eq!(cli.device, want);
            assert_eq!(want.name(), name);
        }
        let cli = crate::Cli::try_parse_from(["haptic-demo"]).unwrap();
        assert_eq!(cli.device, DeviceChoice::Auto);
        let e = crate::Cli::try_parse_from(["haptic-demo", "--device", "falcon"])
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("invalid value 'falcon' for '--device"), "{e}");
        assert!(
            e.contains("auto, mouse, virtual, omega, hid, position"),
            "{e}"
        );
    }

    #[test]
    fn omega_and_position_without_the_dhd_library_name_it() {
        for choice in [DeviceChoice::Omega, DeviceChoice::Position] {
            let e = open_with_library(choice, "/nonexistent/libdhd.so")
                .err()
                .unwrap();
            assert!(
                e.starts_with(&format!("--device {}: Force Dimension DHD library not found (tried /nonexistent/libdhd.so", choice.name())),
                "{e}"
            );
            assert!(e.contains("set HAIRHANDLE_DHD_LIB to its path"), "{e}");
        }
        // Auto falls back to the mouse.
        let o = open_with_library(DeviceChoice::Auto, "/nonexistent/libdhd.so").unwrap();
        assert!(o.pointer.is_some());
        assert_eq!(o.label, "mouse: mouse (virtual device)");
    }

    #[test]
    fn the_virtual_device_plays_the_comb_strokes() {
        let o = open_with_library(DeviceChoice::Virtual, "/nonexistent").unwrap();
        assert!(o.pointer.is_none());
        assert_eq!(o.label, "virtual: virtual (comb session)");
        assert!(o.device.info().has_force);
    }

    #[cfg(feature = "hid")]
    #[test]
    fn hid_opens_a_listed_3d_mouse_or_says_there_is_none() {
        // Hardware-dependent by nature: the outcome must agree with hidapi's own listing.
        let listed = hairhandle::haptics::list_hid_devices()
            .map(|l| l.iter().any(|d| d.is_space_mouse))
            .unwrap_or(false);
        match open_with_library(DeviceChoice::Hid, "/nonexistent") {
            Ok(o) => assert!(listed && !o.device.info().has_force),
            Err(e) => {
                if !listed {
                    assert_eq!(e, "--device hid: no HID 3D mouse device found");
                }
            }
        }
    }
}
