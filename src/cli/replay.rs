//! `steertune replay`: open-loop replay of a recording, its recorded angle and speed driving the
//! model (`sim::replay`); the simulated signals are written as CSV.

use std::path::PathBuf;

use clap::Args;

use super::args::{build_params, ModelArgs};
use super::{inputs, values};
use crate::data;
use crate::model::Model;
use crate::sim::{self, ReplayInput};

#[derive(Args, Debug)]
pub struct ReplayArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    pub recording: PathBuf,
    #[command(flatten)]
    pub input: inputs::InputArgs,
    #[arg(long)]
    pub out: PathBuf,
    /// Cut-off of the zero-phase smoothing of the recorded angle, Hz (0 = none, at most 1000).
    #[arg(long, default_value_t = sim::replay::ANGLE_SMOOTHING_HZ, value_parser = values::smoothing_hz)]
    pub smoothing_hz: f64,
}

pub fn cmd_replay(a: ReplayArgs) -> Result<(), String> {
    let (_, p) = build_params(&a.model)?;
    let rec = inputs::load_recording(&a.recording, &a.input)?;
    let model = Model::new(&p).map_err(|e| e.to_string())?;
    // Stretches of the clock apart (a logger that stopped, two recordings joined) are replayed
    // apart, each from its own straight-ahead start; nothing is simulated across a gap.
    let (stretches, dropped) = crate::analysis::segments::split_at_gaps(&rec, crate::signal::resample::GRID_GAP_S, 7);
    if stretches.len() > 1 || dropped > 0 {
        eprintln!(
            "note: {}: its clock has gaps longer than {} s: {} stretch(es) replayed apart{}",
            rec.source,
            crate::signal::resample::GRID_GAP_S,
            stretches.len(),
            if dropped > 0 { format!(", {dropped} of fewer than 7 samples left out") } else { String::new() }
        );
    }
    let mut s = String::from("time_s,lat_acc_g,steer_torque_nm,wheel_angle_deg,yaw_rate_dps\n");
    for piece in &stretches {
        let input = ReplayInput::from_recording(piece, a.smoothing_hz).map_err(|e| e.to_string())?;
        if input.resampled {
            eprintln!("note: {} is not uniformly sampled; it was resampled to a uniform grid for the replay", piece.source);
        }
        let out = sim::replay(&model, &input).map_err(|e| format!("{}: {e}", piece.source))?;
        for i in 0..out.t.len() {
            s.push_str(&format!(
                "{},{},{},{},{}\n",
                out.t[i],
                out.lat_acc[i] / crate::model::G,
                out.torque[i],
                out.wheel_angle[i].to_degrees(),
                out.yaw_rate[i].to_degrees()
            ));
        }
    }
    data::atomic::atomic_write(&a.out, s.as_bytes()).map_err(|e| format!("{}: cannot write: {e}", a.out.display()))
}
