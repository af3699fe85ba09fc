//! The FMU-state envelope: the byte format of `fmi2SerializeFMUstate`.
//!
//! ```text
//! magic        8 bytes   b"FMI2STAT"
//! version      u32 LE    ENVELOPE_VERSION (the envelope's layout)
//! unit version u32 LE    the unit's payload format version
//! flags        u32 LE    0; bit 0 is reserved for a CRC-32 trailer
//! GUID         u32 LE length + UTF-8 bytes: the unit's GUID
//! payload      u64 LE length + bytes: the unit's state, postcard (serde)
//! ```
//!
//! A blob of another unit (GUID), of another version, with unknown flags,
//! truncated, with trailing bytes or a payload that does not decode is an
//! error, never a crash.

use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// Magic of a serialised FMU state.
pub const MAGIC: &[u8; 8] = b"FMI2STAT";
/// Version of the envelope's layout.
pub const ENVELOPE_VERSION: u32 = 1;
/// The flags this version writes and reads (none: no CRC yet).
pub const FLAGS: u32 = 0;

fn bad(len: usize, what: impl Into<String>) -> Error {
    Error::invalid("serialized FMU state", format!("{len} bytes"), what)
}

/// Serialises `payload` (postcard) in the envelope of a unit with `guid`
/// and payload format `version`.
pub fn seal<T: Serialize>(guid: &str, version: u32, payload: &T) -> Result<Vec<u8>> {
    let body = postcard::to_stdvec(payload).map_err(|e| {
        Error::invalid(
            "FMU state",
            "the state",
            format!("a serialisable state ({e})"),
        )
    })?;
    let mut out = Vec::with_capacity(body.len() + guid.len() + 36);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&ENVELOPE_VERSION.to_le_bytes());
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&FLAGS.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&body);
    Ok(out)
}

/// Reads a blob of [`seal`] for the unit with `guid` and payload format
/// `version`.
pub fn open<T: DeserializeOwned>(guid: &str, version: u32, bytes: &[u8]) -> Result<T> {
    let n = bytes.len();
    let mut r = Reader { bytes, pos: 0 };
    if r.take(8) != Some(&MAGIC[..]) {
        return Err(bad(n, "a blob starting with FMI2STAT"));
    }
    let envelope = r.u32().ok_or_else(|| bad(n, "an envelope version"))?;
    if envelope != ENVELOPE_VERSION {
        return Err(bad(
            n,
            format!("envelope version {ENVELOPE_VERSION} (the blob has {envelope})"),
        ));
    }
    let v = r.u32().ok_or_else(|| bad(n, "a format version"))?;
    if v != version {
        return Err(bad(
            n,
            format!("format version {version} (the blob has {v})"),
        ));
    }
    let flags = r.u32().ok_or_else(|| bad(n, "flags"))?;
    if flags != FLAGS {
        return Err(bad(n, format!("flags {FLAGS} (the blob has {flags})")));
    }
    let len = r.u32().ok_or_else(|| bad(n, "a GUID"))? as usize;
    let g = r.take(len).ok_or_else(|| bad(n, "a GUID"))?;
    if g != guid.as_bytes() {
        return Err(bad(
            n,
            format!(
                "a state of the FMU with GUID {guid} (the blob has {})",
                String::from_utf8_lossy(g)
            ),
        ));
    }
    let len = r.u64().ok_or_else(|| bad(n, "a payload length"))?;
    let body = usize::try_from(len)
        .ok()
        .and_then(|l| r.take(l))
        .ok_or_else(|| bad(n, "a complete payload"))?;
    if r.pos != n {
        return Err(bad(n, "no trailing bytes"));
    }
    let (value, rest) =
        postcard::take_from_bytes(body).map_err(|e| bad(n, format!("a valid payload ({e})")))?;
    if !rest.is_empty() {
        return Err(bad(n, "a payload without trailing bytes"));
    }
    Ok(value)
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let s = self.bytes.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_refusals() {
        let x = (
            1.5f64,
            vec![f64::INFINITY, -0.0, f64::MIN_POSITIVE],
            "a".to_string(),
        );
        let b = seal("g", 3, &x).unwrap();
        let y: (f64, Vec<f64>, String) = open("g", 3, &b).unwrap();
        assert_eq!(y.1[0], f64::INFINITY);
        assert_eq!(y.1[1].to_bits(), (-0.0f64).to_bits());
        assert_eq!(x, y);
        assert!(open::<(f64, Vec<f64>, String)>("h", 3, &b).is_err(), "GUID");
        assert!(
            open::<(f64, Vec<f64>, String)>("g", 2, &b).is_err(),
            "version"
        );
        for k in 0..b.len() {
            assert!(
                open::<(f64, Vec<f64>, String)>("g", 3, &b[..k]).is_err(),
                "truncated at {k}"
            );
        }
        let mut longer = b.clone();
        longer.push(0);
        assert!(
            open::<(f64, Vec<f64>, String)>("g", 3, &longer).is_err(),
            "trailing"
        );
        let mut flagged = b.clone();
        flagged[16] = 1;
        assert!(
            open::<(f64, Vec<f64>, String)>("g", 3, &flagged).is_err(),
            "flags"
        );
    }
}
