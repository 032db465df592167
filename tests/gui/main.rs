//! The window driven headless (egui_kittest, no display or GPU), one module per view or flow.
//! One test binary for all of them: each binary links the whole window, so eleven binaries cost
//! eleven links and several GB of target directory for nothing.
#![cfg(feature = "gui")]

mod common;
#[path = "../shared/format_folder.rs"]
mod format_folder;

mod car_flow;

mod diagnose;
mod drive;
mod export;
mod files;
mod fmu;
mod gsa;
mod import;
mod new_car;
mod sensitivity;
mod tuning;
mod views;
