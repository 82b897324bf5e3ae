//! The binary side of a glTF document being written: one buffer of little-endian data, its
//! buffer views and accessors, and the buffer as a base64 data URI.

use serde_json::{json, Value};

/// `componentType` of `f32` data.
const FLOAT: u32 = 5126;
/// `componentType` of `u32` indices.
const UNSIGNED_INT: u32 = 5125;
/// `componentType` of `u16` indices.
const UNSIGNED_SHORT: u32 = 5123;
/// `componentType` of `u8` indices.
const UNSIGNED_BYTE: u32 = 5121;

/// Buffer 0 of a document, with its `bufferViews` and `accessors` (JSON values, so that a
/// test can also write ones the specification forbids).
#[derive(Debug, Clone, Default)]
pub struct Buffer {
    /// The bytes; every view starts at a multiple of 4.
    pub bin: Vec<u8>,
    /// `bufferViews`, all into buffer 0.
    pub views: Vec<Value>,
    /// `accessors`.
    pub accessors: Vec<Value>,
}

impl Buffer {
    /// Append `bytes` as a buffer view; returns its index.
    pub fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    /// Append `bytes` as a view read by `accessor` (whose `bufferView` is set here); returns
    /// the accessor's index.
    pub fn accessor(&mut self, bytes: &[u8], accessor: Value) -> usize {
        let view = self.view(bytes);
        let mut a = accessor;
        a["bufferView"] = json!(view);
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// An accessor of `f32` vectors of type `ty` (`"VEC2"`, `"VEC3"`, `"VEC4"`). A `VEC3`
    /// gets the `min` and `max` that glTF requires on `POSITION` (NaN becomes JSON null).
    pub fn floats<const N: usize>(&mut self, values: &[[f32; N]], ty: &str) -> usize {
        let bytes: Vec<u8> = values
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        let mut a = json!({"componentType": FLOAT, "count": values.len(), "type": ty});
        if ty == "VEC3" {
            let bound = |start: f32, pick: fn(f32, f32) -> f32| -> Vec<f32> {
                (0..N)
                    .map(|k| values.iter().map(|v| v[k]).fold(start, pick))
                    .collect()
            };
            a["min"] = json!(bound(f32::INFINITY, f32::min));
            a["max"] = json!(bound(f32::NEG_INFINITY, f32::max));
        }
        self.accessor(&bytes, a)
    }

    /// A `SCALAR` accessor of `u32` indices.
    pub fn indices_u32(&mut self, indices: &[u32]) -> usize {
        let bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        self.scalars(&bytes, UNSIGNED_INT, indices.len())
    }

    /// A `SCALAR` accessor of `u16` indices.
    pub fn indices_u16(&mut self, indices: &[u16]) -> usize {
        let bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        self.scalars(&bytes, UNSIGNED_SHORT, indices.len())
    }

    /// A `SCALAR` accessor of `u8` indices.
    pub fn indices_u8(&mut self, indices: &[u8]) -> usize {
        self.scalars(indices, UNSIGNED_BYTE, indices.len())
    }

    fn scalars(&mut self, bytes: &[u8], component_type: u32, count: usize) -> usize {
        self.accessor(
            bytes,
            json!({"componentType": component_type, "count": count, "type": "SCALAR"}),
        )
    }

    /// `buffers[0]` with the bytes as a base64 data URI.
    pub fn data_uri_json(&self) -> Value {
        json!({"byteLength": self.bin.len(), "uri": data_uri("application/octet-stream", &self.bin)})
    }
}

/// `data:MIME;base64,...` of `bytes`.
pub fn data_uri(mime: &str, bytes: &[u8]) -> String {
    format!("data:{mime};base64,{}", base64(bytes))
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(data: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for group in data.chunks(3) {
        let mut word = [0u8; 3];
        word[..group.len()].copy_from_slice(group);
        let bits = u32::from_be_bytes([0, word[0], word[1], word[2]]);
        let sextets = [18, 12, 6, 0].map(|shift| ALPHABET[(bits >> shift) as usize & 63] as char);
        for (k, c) in sextets.into_iter().enumerate() {
            out.push(if k <= group.len() { c } else { '=' });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_4648_test_vectors() {
        // RFC 4648 section 10.
        for (plain, encoded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), encoded, "{plain:?}");
        }
    }
}
