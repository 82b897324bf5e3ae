//! Accessors read with bounds checks: every element of an accessor must lie inside its
//! buffer view and the view inside its buffer (the gltf crate's reader slices without
//! checking, and panics on a short view), and only the component types glTF allows for
//! each attribute are read.
use super::Ctx;

/// One element type of an accessor as far as we read it.
#[derive(Clone, Copy)]
struct Layout {
    comp_size: usize,
    ncomp: usize,
}

impl<'a> Ctx<'a> {
    /// The bytes of an accessor plus its stride, after checking that every element lies
    /// inside its buffer view and the view inside its buffer (the gltf crate does not).
    fn accessor_bytes(
        &self,
        acc: &gltf::Accessor,
        lay: Layout,
        loc: &str,
    ) -> crate::Result<(&'a [u8], usize)> {
        let ai = acc.index();
        let loc = format!("{loc} (accessors[{ai}])");
        if acc.sparse().is_some() {
            return Err(self.err(loc, "sparse accessors are not supported"));
        }
        let view = acc
            .view()
            .ok_or_else(|| self.err(&loc, "accessor has no bufferView"))?;
        let data: &'a [u8] = self
            .buffers
            .get(view.buffer().index())
            .map(|d| &d.0[..])
            .ok_or_else(|| self.err(&loc, "buffer index out of range"))?;
        let elem = lay.comp_size * lay.ncomp;
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(self.err(
                &loc,
                format!("byteStride {stride} is smaller than the element size {elem}"),
            ));
        }
        let view_bytes = view
            .offset()
            .checked_add(view.length())
            .and_then(|end| data.get(view.offset()..end))
            .ok_or_else(|| {
                self.err(
                    &loc,
                    format!("bufferViews[{}] (offset {}, length {}) runs past the end of its buffer ({} bytes)", view.index(), view.offset(), view.length(), data.len()),
                )
            })?;
        let count = acc.count();
        let need = if count == 0 {
            Some(acc.offset())
        } else {
            (count - 1)
                .checked_mul(stride)
                .and_then(|n| n.checked_add(elem))
                .and_then(|n| n.checked_add(acc.offset()))
        };
        match need {
            Some(n) if n <= view_bytes.len() => Ok((&view_bytes[acc.offset().min(view_bytes.len())..], stride)),
            _ => Err(self.err(
                loc,
                format!("accessor needs {count} elements × stride {stride} from offset {} but bufferViews[{}] has only {} bytes", acc.offset(), view.index(), view_bytes.len()),
            )),
        }
    }

    /// Read a float accessor (or a normalized integer one if `allow_norm`) with `n` components.
    pub(super) fn read_floats<const N: usize>(
        &self,
        acc: &gltf::Accessor,
        allow_norm: bool,
        loc: &str,
    ) -> crate::Result<Vec<[f32; N]>> {
        use gltf::accessor::{DataType, Dimensions};
        let dims_ok = matches!(
            (acc.dimensions(), N),
            (Dimensions::Vec2, 2)
                | (Dimensions::Vec3, 3)
                | (Dimensions::Vec4, 4)
                | (Dimensions::Scalar, 1)
        );
        if !dims_ok {
            return Err(self.err(
                format!("{loc} (accessors[{}])", acc.index()),
                format!(
                    "expected a {N}-component accessor, found {:?}",
                    acc.dimensions()
                ),
            ));
        }
        let dt = acc.data_type();
        let comp_size = match dt {
            DataType::F32 => 4,
            DataType::U8 | DataType::I8 if allow_norm && acc.normalized() => 1,
            DataType::U16 | DataType::I16 if allow_norm && acc.normalized() => 2,
            _ => {
                return Err(self.err(
                    format!("{loc} (accessors[{}])", acc.index()),
                    format!("component type {dt:?}{} is not supported here (KHR_mesh_quantization is not supported)", if acc.normalized() { " normalized" } else { "" }),
                ))
            }
        };
        let (bytes, stride) = self.accessor_bytes(
            acc,
            Layout {
                comp_size,
                ncomp: N,
            },
            loc,
        )?;
        let mut out = Vec::with_capacity(acc.count());
        for i in 0..acc.count() {
            let mut v = [0f32; N];
            for (c, slot) in v.iter_mut().enumerate() {
                let o = i * stride + c * comp_size;
                let b = bytes
                    .get(o..o + comp_size)
                    .unwrap_or(&[0, 0, 0, 0][..comp_size]);
                *slot = match dt {
                    DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                    DataType::U8 => f32::from(b[0]) / 255.0,
                    DataType::I8 => (f32::from(b[0] as i8) / 127.0).max(-1.0),
                    DataType::U16 => f32::from(u16::from_le_bytes([b[0], b[1]])) / 65535.0,
                    _ => (f32::from(i16::from_le_bytes([b[0], b[1]])) / 32767.0).max(-1.0),
                };
            }
            out.push(v);
        }
        Ok(out)
    }

    pub(super) fn read_indices(&self, acc: &gltf::Accessor, loc: &str) -> crate::Result<Vec<u32>> {
        use gltf::accessor::{DataType, Dimensions};
        let comp_size = match (acc.dimensions(), acc.data_type()) {
            (Dimensions::Scalar, DataType::U8) => 1,
            (Dimensions::Scalar, DataType::U16) => 2,
            (Dimensions::Scalar, DataType::U32) => 4,
            (d, t) => {
                return Err(self.err(
                    format!("{loc} (accessors[{}])", acc.index()),
                    format!("indices must be scalar u8/u16/u32, found {d:?} {t:?}"),
                ))
            }
        };
        let (bytes, stride) = self.accessor_bytes(
            acc,
            Layout {
                comp_size,
                ncomp: 1,
            },
            loc,
        )?;
        let mut out = Vec::with_capacity(acc.count());
        for i in 0..acc.count() {
            let o = i * stride;
            let v = match bytes.get(o..o + comp_size) {
                Some([a]) => u32::from(*a),
                Some([a, b]) => u32::from(u16::from_le_bytes([*a, *b])),
                Some([a, b, c, d]) => u32::from_le_bytes([*a, *b, *c, *d]),
                _ => return Err(self.err(loc, "index data cut off")),
            };
            out.push(v);
        }
        Ok(out)
    }
}
