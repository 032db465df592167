//! *Export → FMU…* in the window, headless (egui_kittest): the FMU written carries the window's
//! current parameters. The model library is a stand-in given through `STEERTUNE_FMU_LIBRARY` (the
//! exporter checks only its ELF header and exported name; the real one is tested in `fmu/tests/`).

use std::io::Read;

use crate::common::{harness, settle};
use egui_kittest::kittest::Queryable;
use steertune::app::egui;
use steertune::app::{App, AppConfig};
use steertune::model::P;

#[test]
fn export_fmu_from_the_window_carries_the_current_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("libsteertune_fmu.so");
    // The exporter checks an ELF shared-object header and the name fmi2Instantiate, nothing more.
    let mut stand_in = b"\x7fELF\x02\x01\x01".to_vec();
    stand_in.resize(16, 0);
    stand_in.extend_from_slice(&3u16.to_le_bytes()); // e_type ET_DYN
    stand_in.extend_from_slice(b"\0fmi2Instantiate\0stand-in library");
    std::fs::write(&lib, &stand_in).unwrap();
    std::env::set_var("STEERTUNE_FMU_LIBRARY", &lib);
    let mut h = harness(App::new(AppConfig::headless(None)));
    settle(&mut h);
    h.get_by_label("assist_gain").set_value_accesskit(12.5);
    settle(&mut h);

    let out = dir.path().join("from-window.fmu");
    h.get_by_label("Export").click();
    h.step();
    h.step();
    h.get_by_label("FMU…").click();
    h.step();
    h.step();
    h.get_by_label("path").focus();
    h.step();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.step();
    h.get_by_label("path").type_text(&out.display().to_string());
    h.step();
    h.get_by_label("Export to path").click();
    settle(&mut h);
    assert!(h.query_by_label_contains("FMU exported to").is_some(), "the status bar says where");

    let mut z = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
    let mut res = String::new();
    z.by_name("resources/steertune-fmu.json").unwrap().read_to_string(&mut res).unwrap();
    let (_, params) = steertune::export::fmu::read_resource(&res, "resources").unwrap();
    assert_eq!(params[P::AssistGain], 12.5);
    let mut so = Vec::new();
    z.by_name("binaries/linux64/steertune_from_window.so").unwrap().read_to_end(&mut so).unwrap();
    assert_eq!(so, stand_in, "the library is packed as it is");
}
