//! Patient files (`Patient::from_json`, what `--patient FILE` and a trial's
//! `patient_file` read): any bytes give a patient or a clear error, never a
//! panic. An accepted patient survives a JSON round trip, and one with a
//! small mesh (at most 600 bricks) is built into a model (mesh, geometry,
//! attachments, contact set-up), which gives a model or an error, never a
//! panic.
#![no_main]

use laryngoscopy::model::anatomy::Patient;
use laryngoscopy::model::{Model, ModelParameters};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Patient::from_json(text) {
        Ok(p) => {
            // Valid again after a round trip through JSON.
            let again = serde_json::to_string(&p).expect("serialisable");
            Patient::from_json(&again).expect("a valid patient stays valid");
            if p.tongue.elements.iter().product::<usize>() <= 600 {
                if let Err(e) = Model::new(p, ModelParameters::default()) {
                    assert!(!e.to_string().is_empty(), "an empty error message");
                }
            }
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(!msg.is_empty(), "an empty error message");
        }
    }
});
