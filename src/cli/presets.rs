//! `steertune presets`: the bundled presets (`preset::BUNDLED`), one line each with its description.

use crate::preset::{Preset, BUNDLED};

pub fn cmd_presets() -> Result<(), String> {
    for (name, text) in BUNDLED {
        let (p, _) = Preset::parse(text, name).map_err(|e| e.to_string())?;
        println!("{name:18} {}", p.description);
    }
    Ok(())
}
