//! The FMU-state envelope: the byte format of `fmi2SerializeFMUstate`.
//!
//! ```text
//! magic        8 bytes   b"FMI2STAT"
//! version      u32 LE    ENVELOPE_VERSION (the envelope's layout)
//! unit version u32 LE    the unit's payload format version
//! flags        u32 LE    FLAGS: bit 0, a CRC-32 trailer follows
//! GUID         u32 LE length + UTF-8 bytes: the unit's GUID
//! payload      u64 LE length + bytes: the unit's state, postcard (serde)
//! CRC-32       u32 LE    IEEE CRC-32 of every byte before it
//! ```
//!
//! A blob of another unit (GUID), of another version, with unknown flags,
//! truncated, with trailing bytes, whose checksum does not match, or with a
//! payload that does not decode is an error, never a crash. CRC-32 detects
//! every single-bit and every double-bit error and every burst of up to 32
//! bits, so a blob with any single bit flipped is refused (a test flips
//! every bit of a small blob) before its payload is decoded: a corrupted
//! state can no longer be accepted and silently change the next step.

use crate::error::{Error, Result};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// Magic of a serialised FMU state.
pub const MAGIC: &[u8; 8] = b"FMI2STAT";
/// Version of the envelope's layout (2: the CRC-32 trailer).
pub const ENVELOPE_VERSION: u32 = 2;
/// Flag bit 0: a CRC-32 trailer follows the payload.
pub const FLAG_CRC32: u32 = 1;
/// The flags this version writes and reads.
pub const FLAGS: u32 = FLAG_CRC32;

/// IEEE CRC-32 of `bytes`.
fn crc32(bytes: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(bytes);
    h.finalize()
}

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
    let crc = crc32(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(out)
}

/// Reads a blob of [`seal`] for the unit with `guid` and payload format
/// `version`.
pub fn open<T: DeserializeOwned>(guid: &str, version: u32, bytes: &[u8]) -> Result<T> {
    let n = bytes.len();
    if bytes.get(..8) != Some(&MAGIC[..]) {
        return Err(bad(n, "a blob starting with FMI2STAT"));
    }
    // The checksum first: nothing of a corrupted blob is interpreted.
    if n < 12 {
        return Err(bad(n, "a CRC-32 trailer"));
    }
    let (covered, trailer) = bytes.split_at(n - 4);
    let stored = u32::from_le_bytes(trailer.try_into().expect("4 bytes"));
    let computed = crc32(covered);
    if stored != computed {
        return Err(bad(
            n,
            format!(
                "an intact state: its CRC-32 is {stored:#010x}, its bytes give {computed:#010x} \
                 (corrupted or truncated)"
            ),
        ));
    }
    let bytes = covered;
    let mut r = Reader { bytes, pos: 8 };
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
    if r.pos != bytes.len() {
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
        flagged[16] = 0;
        assert!(
            open::<(f64, Vec<f64>, String)>("g", 3, &flagged).is_err(),
            "flags"
        );
    }

    /// Every single-bit flip of a blob is refused, naming the checksum
    /// (or, in the magic, the magic).
    #[test]
    fn every_single_bit_flip_is_refused() {
        let x = (11.0f64, vec![0.5f64, -3.25, 1e-300], 7u32);
        let b = seal("{8c4e810f-3df3-4a00-8276-176fa3c9f000}", 3, &x).unwrap();
        let mut refused = 0;
        for byte in 0..b.len() {
            for bit in 0..8 {
                let mut c = b.clone();
                c[byte] ^= 1 << bit;
                let r =
                    open::<(f64, Vec<f64>, u32)>("{8c4e810f-3df3-4a00-8276-176fa3c9f000}", 3, &c);
                let e = r.expect_err(&format!("bit {bit} of byte {byte} flipped was accepted"));
                let msg = e.to_string();
                assert!(
                    msg.contains("CRC-32") || (byte < 8 && msg.contains("FMI2STAT")),
                    "byte {byte}, bit {bit}: {msg}"
                );
                refused += 1;
            }
        }
        assert_eq!(refused, 8 * b.len());
        eprintln!(
            "{refused} single-bit flips of a {}-byte blob: all refused",
            b.len()
        );
        // and the intact blob still opens
        assert_eq!(
            open::<(f64, Vec<f64>, u32)>("{8c4e810f-3df3-4a00-8276-176fa3c9f000}", 3, &b).unwrap(),
            x
        );
    }
}
