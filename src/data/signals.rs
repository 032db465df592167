//! A source's raw signals before they become a [`Recording`](super::Recording): the columns of a
//! CSV, the decoded signals of a CAN log, the channels of an MDF4 file. Each signal keeps its own
//! time base and the unit its source wrote (empty when the source gives none), so the mapping
//! step (`data::signal_map`) can propose which signal is which channel and how to bring them onto one
//! time base without inventing data.

/// One named signal with its own sample times (seconds, strictly increasing after
/// [`SignalSet::validate`]) and values in the source's unit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Signal {
    /// The name a mapping uses: `SIGNAL` (or `MESSAGE.SIGNAL` when qualified) for a DBC signal,
    /// the channel name for MDF4, the header for a CSV column.
    pub name: String,
    /// The container: the CAN message, the MDF channel group (its acquisition name or
    /// `group N`), empty for a CSV.
    pub group: String,
    /// Unit text as the source writes it ("deg", "m/s^2", "km/h", "" when none).
    pub unit: String,
    /// Free text the source attaches (DBC comment, MDF comment), possibly empty.
    pub comment: String,
    pub time_s: Vec<f64>,
    pub values: Vec<f64>,
    /// Smallest step the source can represent (DBC factor, MDF conversion slope of an integer
    /// channel), when known. Plausibility uses it for the quantisation check.
    pub resolution: Option<f64>,
}

impl Signal {
    /// `MESSAGE.SIGNAL` (or just the name when there is no group).
    pub fn qualified_name(&self) -> String {
        if self.group.is_empty() {
            self.name.clone()
        } else {
            format!("{}.{}", self.group, self.name)
        }
    }

    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
}

/// Everything one input file yielded, plus what the reader had to skip.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SignalSet {
    /// Path or label, used in messages.
    pub source: String,
    pub signals: Vec<Signal>,
    /// `key: value` pairs the file carries (MDF header, AiM block), kept as recording metadata.
    pub metadata: Vec<(String, String)>,
    /// One sentence each (skipped lines, ignored frames, unsupported channels).
    pub warnings: Vec<String>,
    /// Signals the reader had to leave out, with why (a CSV column holding text: its line and
    /// column), so mapping one names the cause instead of "not found".
    pub unusable: Vec<(String, String)>,
}

impl SignalSet {
    pub fn new(source: impl Into<String>) -> Self {
        Self { source: source.into(), ..Self::default() }
    }

    /// Checks what every consumer relies on: equal lengths per signal, finite times strictly
    /// increasing. Returns the first problem as one sentence naming the signal.
    pub fn validate(&self) -> Result<(), String> {
        for s in &self.signals {
            let name = s.qualified_name();
            if s.time_s.len() != s.values.len() {
                return Err(format!("signal {name} has {} times but {} values", s.time_s.len(), s.values.len()));
            }
            if let Some(i) = s.time_s.iter().chain(&s.values).position(|v| !v.is_finite()) {
                return Err(format!("signal {name} has a non-finite value at sample {}", i % s.len().max(1) + 1));
            }
            if let Some(i) = s.time_s.windows(2).position(|w| w[1] <= w[0]) {
                return Err(format!(
                    "signal {name}: time {} s at sample {} is not after {} s; time must strictly increase",
                    s.time_s[i + 1],
                    i + 2,
                    s.time_s[i]
                ));
            }
        }
        Ok(())
    }
}
