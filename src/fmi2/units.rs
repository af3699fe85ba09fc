//! The registry of the units this shared object serves: `fmi2Instantiate`
//! picks the unit whose GUID the importer passes.

use crate::fmi2::generic::UnitType;

/// Every unit of the shared object: the tongue (`Laryngoscopy`) and the
/// anaesthetist's hand (`HandForceController`).
pub const UNITS: &[UnitType] = &[
    crate::fmi2::laryngoscopy::UNIT,
    crate::fmi2::hand_force_controller::UNIT,
];

/// The unit with `guid`.
pub fn by_guid(guid: &str) -> Option<&'static UnitType> {
    UNITS.iter().find(|u| u.guid == guid)
}
