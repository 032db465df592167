//! `steertune gui`: the workbench window (`app::run`), the default without a subcommand when built
//! with the `gui` feature; without it, the command says how to get it.

use std::path::PathBuf;

use clap::Args;

use super::inputs;

#[derive(Args, Debug, Default)]
pub struct GuiArgs {
    /// Recordings or folders to open (instead of the last session's runs).
    pub files: Vec<PathBuf>,
    #[command(flatten)]
    pub input: inputs::InputArgs,
}

#[cfg(feature = "gui")]
pub fn cmd_gui(a: GuiArgs) -> Result<(), String> {
    crate::app::run(a.files)
}

#[cfg(not(feature = "gui"))]
pub fn cmd_gui(_: GuiArgs) -> Result<(), String> {
    Err("this steertune was built without the window (cargo feature `gui`); rebuild with default features, or use the subcommands (steertune --help)".into())
}
