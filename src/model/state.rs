//! The model's state as a snapshot: get and set, serialise and restore.

use super::*;
use crate::error::{Error, Result};

impl Model {
    /// The complete mutable state (time, load, displacements, blade angle,
    /// material history, outputs).
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            state: self.state.clone(),
            outputs: self.outputs,
            memory: self.solver.memory(),
        }
    }

    /// Serialises a snapshot (postcard, the serde binary format of the
    /// FMU's versioned, GUID-tagged FMU-state envelope).
    pub fn snapshot_bytes(&self) -> Vec<u8> {
        postcard::to_stdvec(&self.snapshot()).expect("serialisable")
    }

    /// Restores a snapshot from [`Model::snapshot_bytes`]; checks its sizes.
    pub fn restore_bytes(&mut self, bytes: &[u8]) -> Result<()> {
        let snap: Snapshot = postcard::from_bytes(bytes).map_err(|e| {
            Error::invalid(
                "FMU state",
                format!("{} bytes", bytes.len()),
                format!("a serialised model state ({e})"),
            )
        })?;
        if snap.state.u.len() != self.state.u.len()
            || snap.state.history.len() != self.state.history.len()
        {
            return Err(Error::invalid(
                "FMU state",
                "wrong sizes",
                "a state of a model with the same mesh and material",
            ));
        }
        self.restore(&snap)
    }

    /// Restores a snapshot taken from this model (or one built with the same
    /// patient and parameters).
    pub fn restore(&mut self, snap: &Snapshot) -> Result<()> {
        self.solver
            .set_state(snap.state.time, &snap.state.u, &snap.state.history)?;
        self.solver.set_convergence_scales(snap.state.scales);
        self.solver.set_memory(&snap.memory)?;
        self.state = snap.state.clone();
        self.outputs = snap.outputs;
        Ok(())
    }
}
