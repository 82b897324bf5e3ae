//! The bottom layer of the batched path tracer: the lane width, the structure-of-arrays
//! types, and the per-lane helpers its kernels share. Each helper is glam's or the x86
//! instruction's rule written out on plain floats, so that a lane computes the bits the
//! one-path code computes.

use glam::Vec3A;

/// Paths per set of lanes (one batch of the batched executor fills one set).
pub(crate) const LANES: usize = 64;

/// A vector quantity of every lane: x, y and z each by lane.
pub(crate) type Lane3 = [[f32; LANES]; 3];

/// The x86 `maxps` rule that glam's `max_element` uses: `b` unless `a > b`.
#[inline(always)]
pub(crate) fn maxps(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// glam's `max_element` on plain floats.
#[inline(always)]
pub(crate) fn max3(v: [f32; 3]) -> f32 {
    maxps(maxps(v[0], v[1]), v[2])
}

/// glam's `Vec3A::dot` on plain floats: (x·x' + y·y') + z·z'.
#[inline(always)]
pub(crate) fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Lane `i` of `lane` takes `v`.
#[inline(always)]
pub(crate) fn put(lane: &mut Lane3, i: usize, v: Vec3A) {
    lane[0][i] = v.x;
    lane[1][i] = v.y;
    lane[2][i] = v.z;
}

/// Lane `i` of `lane`.
#[inline(always)]
pub(crate) fn get(lane: &Lane3, i: usize) -> [f32; 3] {
    [lane[0][i], lane[1][i], lane[2][i]]
}

/// A structure-of-arrays twin `$lanes` of struct `$one`: each `[f32; 3]` field of `$one`
/// named in `vec3` becomes a [`Lane3`], each scalar field a `[T; LANES]`; `set(i, &one)`
/// puts a value into lane `i` and `get(i)` takes it out. It must be invoked where the
/// fields of `$one` are visible.
macro_rules! lanes_of {
    (
        $(#[$meta:meta])*
        $lanes:ident of $one:ident {
            vec3: [$($v:ident),* $(,)?],
            scalar: [$($s:ident: $st:ty),* $(,)?] $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone)]
        pub(crate) struct $lanes {
            $($v: $crate::render::simd::Lane3,)*
            $($s: [$st; $crate::render::simd::LANES],)*
        }

        impl Default for $lanes {
            fn default() -> Self {
                $lanes {
                    $($v: [[0.0; $crate::render::simd::LANES]; 3],)*
                    $($s: [<$st>::default(); $crate::render::simd::LANES],)*
                }
            }
        }

        impl $lanes {
            /// Lane `i` takes `one`.
            #[inline(always)]
            pub(crate) fn set(&mut self, i: usize, one: &$one) {
                for c in 0..3 {
                    $(self.$v[c][i] = one.$v[c];)*
                }
                $(self.$s[i] = one.$s;)*
            }

            /// Lane `i`'s value.
            #[inline(always)]
            pub(crate) fn get(&self, i: usize) -> $one {
                $one {
                    $($v: $crate::render::simd::get(&self.$v, i),)*
                    $($s: self.$s[i],)*
                }
            }
        }
    };
}
pub(crate) use lanes_of;
