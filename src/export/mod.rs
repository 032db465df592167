//! Taking the tuned model out of SteerTune: an FMI 2.0 co-simulation FMU (`fmu.rs`, with its
//! variable table, model description and the co-simulation slave its model library runs) and a
//! MATLAB / Simulink parameter script (`simulink.rs`). The JSON preset and the flat table live in
//! `preset.rs`.

pub mod fmu;
pub mod interface;
pub mod model_description;
pub mod simulink;
pub mod slave;
