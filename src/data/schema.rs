//! The canonical recording schema (MODEL.md §13): standard gravity, the metadata keys with a
//! meaning to SteerTune, the quantities and units a log may use, and the canonical column names.
//! Every other `data` module reads it; it depends on nothing.

use std::f64::consts::PI;

/// Standard gravity used for every g <-> m/s^2 conversion (MODEL.md §1: exactly 9.81).
pub const G: f64 = 9.81;

/// Metadata keys with a meaning to SteerTune.
pub const META_CAR: &str = "car";
pub const META_CONE_OFFSET_M: &str = "cone_offset_m";
pub const META_CONE_DISTANCE_M: &str = "cone_distance_m";
pub const META_TEST_SPEED_KMH: &str = "test_speed_kmh";
pub const META_SYNTHETIC: &str = "synthetic";
pub const META_WINDOW_START_S: &str = "metric_window_start_s";
pub const META_WINDOW_END_S: &str = "metric_window_end_s";
/// Where the torque channel is measured (MODEL.md §5.1, §13): `wheel` (a measurement steering
/// wheel: the driver's torque Td, the paper's) or `torsion_bar` (the EPS's own sensor, Ts; a car's
/// bus). A recording without the key is read as `wheel`, except one imported from a CAN log or an
/// MDF4 file, which the import marks `torsion_bar`.
pub const META_TORQUE_SENSOR: &str = "torque_sensor";

/// Metadata keys whose value must be a finite number.
pub const NUMERIC_META_KEYS: [&str; 5] =
    [META_CONE_OFFSET_M, META_CONE_DISTANCE_M, META_TEST_SPEED_KMH, META_WINDOW_START_S, META_WINDOW_END_S];

/// Extra channels read as a measured longitudinal acceleration (specific force, m/s^2, positive
/// forward), first found wins: the load transfer's input (MODEL.md §12.1) and the events' check.
pub const LONG_ACC_CHANNELS: [&str; 3] = ["long_acc_mps2", "accel_x_mps2", "ax_mps2"];

/// Extra channel of an assistance system's steering request or state (not zero while it steers:
/// `STEER_REQUEST`, `LKA_STATE`, `LatActive`, `HCA_Status`, ...), and of its torque command, in the
/// units its source gives (MODEL.md §15.8). Mapped like the channels, stored as extras.
pub const SYSTEM_STEERING: &str = "system_steering";
pub const SYSTEM_TORQUE: &str = "system_torque_cmd";
/// Each logged system stretch is widened by this much each side, s: the driver's hands take over
/// (or let go) around the system's switching, and the torque settles within it.
pub const SYSTEM_MARGIN_S: f64 = 0.5;

/// First metadata key of every canonical file; its value is the format version.
pub const FORMAT_KEY: &str = "steertune-recording";
pub const FORMAT_VERSION: &str = "1";

/// Canonical column names (lower-case) and what they hold.
const CANONICAL_COLUMNS: [(&str, Quantity, Unit); 10] = [
    ("time_s", Quantity::Time, Unit::Second),
    ("speed_kmh", Quantity::Speed, Unit::KilometrePerHour),
    ("speed_mps", Quantity::Speed, Unit::MetrePerSecond),
    ("steer_angle_deg", Quantity::SteerAngle, Unit::Degree),
    ("steer_angle_rad", Quantity::SteerAngle, Unit::Radian),
    ("lat_acc_g", Quantity::LatAcc, Unit::StandardGravity),
    ("lat_acc_mps2", Quantity::LatAcc, Unit::MetrePerSecondSquared),
    ("steer_torque_nm", Quantity::SteerTorque, Unit::NewtonMetre),
    ("yaw_rate_dps", Quantity::YawRate, Unit::DegreePerSecond),
    ("yaw_rate_radps", Quantity::YawRate, Unit::RadianPerSecond),
];

/// Name stem of each quantity's columns and the names the reader accepts,
/// so a `speed_mph` column can be diagnosed as an unknown unit.
pub(crate) const STEMS: [(Quantity, &str, &str); 6] = [
    (Quantity::Time, "time", "time_s"),
    (Quantity::Speed, "speed", "speed_kmh or speed_mps"),
    (Quantity::SteerAngle, "steer_angle", "steer_angle_deg or steer_angle_rad"),
    (Quantity::LatAcc, "lat_acc", "lat_acc_g or lat_acc_mps2"),
    (Quantity::SteerTorque, "steer_torque", "steer_torque_nm"),
    (Quantity::YawRate, "yaw_rate", "yaw_rate_dps or yaw_rate_radps"),
];

/// True for a name the canonical reader reads as a channel or a channel in an unknown unit: a
/// stem (`lat_acc`) alone or followed by `_` and anything (`lat_acc_g`, `speed_mph`,
/// `steer_torque_raw`). An extra channel must not be called so, or its file would not reload.
pub(crate) fn reads_as_channel(name: &str) -> bool {
    let lower = name.trim().to_ascii_lowercase();
    STEMS.iter().any(|(_, stem, _)| lower == *stem || lower.strip_prefix(stem).is_some_and(|rest| rest.starts_with('_')))
}

/// True for names the canonical reader interprets, which extras must avoid.
pub(crate) fn is_reserved_column(lower: &str) -> bool {
    CANONICAL_COLUMNS.iter().any(|(n, _, _)| *n == lower)
}

/// The quantity and unit of a canonical column name (case-insensitive).
pub(crate) fn canonical_column(name: &str) -> Option<(Quantity, Unit)> {
    let lower = name.to_ascii_lowercase();
    CANONICAL_COLUMNS.iter().find(|(n, _, _)| *n == lower).map(|&(_, q, u)| (q, u))
}

/// What a channel measures, independent of its unit: the one role enum of every reader and
/// mapping (a CSV column, a CAN or MDF4 signal, a canonical column). Decides which units are
/// acceptable and which recording channel a mapped signal fills.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Quantity {
    Time,
    Speed,
    SteerAngle,
    LatAcc,
    SteerTorque,
    YawRate,
    /// An assistance system's steering request or state: not zero while it steers.
    SystemSteering,
    /// An assistance system's torque command (Nm, or raw counts).
    SystemTorque,
}

impl Quantity {
    /// The recording's channels a mapping fills besides time (a CSV's time column is
    /// `time_s`; the signals of a CAN log or MDF4 file carry their own times).
    pub const CHANNELS: [Quantity; 7] =
        [Self::Speed, Self::SteerAngle, Self::SteerTorque, Self::LatAcc, Self::YawRate, Self::SystemSteering, Self::SystemTorque];

    /// A channel that may come without a unit: a torque in raw counts, a system's state or command.
    pub fn may_be_unitless(self) -> bool {
        matches!(self, Self::SteerTorque | Self::SystemTorque | Self::SystemSteering)
    }

    /// Channels a recording may have beside the model's own: who steers (MODEL.md §15.8).
    pub fn is_auxiliary(self) -> bool {
        matches!(self, Self::SystemSteering | Self::SystemTorque)
    }

    /// The channel name the canonical writer uses for this quantity.
    pub fn canonical_channel(self) -> &'static str {
        match self {
            Self::Time => "time_s",
            Self::Speed => "speed_kmh",
            Self::SteerAngle => "steer_angle_deg",
            Self::SteerTorque => "steer_torque_nm",
            Self::LatAcc => "lat_acc_g",
            Self::YawRate => "yaw_rate_dps",
            Self::SystemSteering => SYSTEM_STEERING,
            Self::SystemTorque => SYSTEM_TORQUE,
        }
    }

    /// Short names accepted for `--invert` (`lat_acc`, `steer_angle`, …) besides channel names.
    pub fn stem(self) -> &'static str {
        STEMS.iter().find(|(q, _, _)| *q == self).map_or("", |s| s.1)
    }

    /// Human name used in messages.
    pub fn label(self) -> &'static str {
        match self {
            Self::Time => "time",
            Self::Speed => "speed",
            Self::SteerAngle => "steering angle",
            Self::LatAcc => "lateral acceleration",
            Self::SteerTorque => "steering torque",
            Self::YawRate => "yaw rate",
            Self::SystemSteering => "assistance system's steering request",
            Self::SystemTorque => "assistance system's torque command",
        }
    }

    /// Units accepted for this quantity, canonical one first.
    pub fn units(self) -> &'static [Unit] {
        use Unit::*;
        match self {
            Self::Time => &[Second, Millisecond, Microsecond],
            Self::Speed => &[KilometrePerHour, MetrePerSecond, MilePerHour, Knot],
            Self::SteerAngle => &[Degree, Radian],
            Self::LatAcc => &[StandardGravity, MetrePerSecondSquared],
            Self::SteerTorque | Self::SystemTorque => &[NewtonMetre],
            Self::YawRate => &[DegreePerSecond, RadianPerSecond],
            Self::SystemSteering => &[One],
        }
    }

    /// "km/h (kph, kmh), m/s (mps), ..." for "unknown unit" messages.
    pub fn accepted_units(self) -> String {
        self.units()
            .iter()
            .map(|u| {
                let alts = &u.spellings()[1..];
                if alts.is_empty() {
                    u.symbol().to_string()
                } else {
                    format!("{} ({})", u.symbol(), alts.join(", "))
                }
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// A unit a log may use; [`Unit::to_si`] converts to the SI unit of its quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Unit {
    Second,
    Millisecond,
    Microsecond,
    KilometrePerHour,
    MetrePerSecond,
    MilePerHour,
    Knot,
    Degree,
    Radian,
    StandardGravity,
    MetrePerSecondSquared,
    NewtonMetre,
    DegreePerSecond,
    RadianPerSecond,
    /// A state or flag (no unit).
    One,
}

impl Unit {
    /// Display symbol.
    pub fn symbol(self) -> &'static str {
        match self {
            Self::NewtonMetre => "Nm",
            other => other.spellings()[0],
        }
    }

    /// Accepted spellings, lower-case with whitespace removed (see [`Unit::parse`]).
    fn spellings(self) -> &'static [&'static str] {
        match self {
            Self::Second => &["s", "sec", "secs", "seconds"],
            Self::Millisecond => &["ms", "msec"],
            Self::Microsecond => &["us", "µs", "μs", "usec"],
            Self::KilometrePerHour => &["km/h", "kph", "kmh"],
            Self::MetrePerSecond => &["m/s", "mps"],
            Self::MilePerHour => &["mph", "mi/h"],
            Self::Knot => &["kn", "kt", "kts", "knots"],
            Self::Degree => &["deg", "°", "degrees"],
            Self::Radian => &["rad", "radians"],
            Self::StandardGravity => &["g"],
            Self::MetrePerSecondSquared => &["m/s^2", "m/s2", "m/s²", "mps2"],
            Self::NewtonMetre => &["nm", "n·m", "n.m", "n*m", "n⋅m"],
            Self::DegreePerSecond => &["deg/s", "°/s", "dps"],
            Self::RadianPerSecond => &["rad/s", "radps"],
            Self::One => &["1", "-", "bool", "flag", "state", "on/off", "enum"],
        }
    }

    /// Parses a unit of `quantity`, ignoring case and whitespace (so "N m" is Nm).
    pub fn parse(quantity: Quantity, text: &str) -> Option<Unit> {
        let norm: String = text.chars().filter(|c| !c.is_whitespace()).collect::<String>().to_lowercase();
        quantity.units().iter().copied().find(|u| u.spellings().contains(&norm.as_str()))
    }

    /// Converts a value in this unit to SI (s, m/s, rad, m/s^2, N·m, rad/s).
    pub fn to_si(self, v: f64) -> f64 {
        match self {
            Self::Second
            | Self::MetrePerSecond
            | Self::Radian
            | Self::MetrePerSecondSquared
            | Self::NewtonMetre
            | Self::RadianPerSecond
            | Self::One => v,
            // Division keeps 1 ms -> 0.001 s exact where 0.001 * v would not be.
            Self::Millisecond => v / 1000.0,
            Self::Microsecond => v / 1e6,
            Self::KilometrePerHour => v / 3.6,
            // International mile: exactly 1609.344 m.
            Self::MilePerHour => v * 0.44704,
            Self::Knot => v * (1852.0 / 3600.0),
            Self::Degree | Self::DegreePerSecond => v * (PI / 180.0),
            Self::StandardGravity => v * G,
        }
    }
}
