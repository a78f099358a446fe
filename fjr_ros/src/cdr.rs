//! A serialized ROS 2 message: the 4-byte CDR encapsulation header, then the CDR body. What the
//! Zenoh publishers send ([`crate::rmw_zenoh`]), what `fjr record` stores (with the wire's padding)
//! and what the latched Zenoh subscriptions and `fjr replay` read.

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Serialize};

/// The CDR encapsulation header for little-endian plain CDR (`CDR_LE`, representation id 0x0001,
/// options 0), as in every serialized ROS 2 message.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `msg` as [`CDR_LE_HEADER`] and its little-endian CDR body, in one buffer.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, cdr_encoding::Error> {
    let mut buf = Vec::with_capacity(128);
    buf.extend_from_slice(&CDR_LE_HEADER);
    // Alignment in CDR is relative to the start of the body, i.e. after the header: the
    // serializer counts from its own start, which is exactly that.
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut buf, msg)?;
    Ok(buf)
}

/// Decodes one serialized message: the 4-byte encapsulation header (plain CDR, little- or
/// big-endian), then the body. Trailing bytes (the wire's padding to 4) are ignored, as every CDR
/// reader does.
pub fn decode<T: DeserializeOwned>(data: &[u8]) -> Result<T, String> {
    if data.len() < 4 {
        return Err(format!(
            "{} bytes: shorter than the 4-byte CDR header",
            data.len()
        ));
    }
    let body = &data[4..];
    let r = match [data[0], data[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        [0x00, 0x00] => cdr_encoding::from_bytes::<T, BigEndian>(body),
        [a, b] => {
            return Err(format!(
            "encapsulation {a:02x}{b:02x}: not plain CDR (00 01 little-endian, 00 00 big-endian)"
        ))
        }
    };
    r.map(|(v, _)| v).map_err(|e| e.to_string())
}
