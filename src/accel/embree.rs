//! The only `unsafe` code in tonemeter: a small safe wrapper over Embree 4's C API.
//!
//! Why not embree4-rs / embree4-sys: their bindings are generated from Embree 4.2 headers,
//! but Embree ≥ 4.3 (the 4.4 we provision) adds `instPrimID` to `RTCHit`, so Embree writes
//! 4 bytes past a 4.2-sized `RTCRayHit` (32 past `RTCRayHit8`) — embree4-rs keeps that struct
//! on the stack, so every intersection corrupts the caller's stack. embree4-rs also cannot
//! reach `rtcOccluded1`, is not `Send`, passes a non-NUL-terminated config string and polls
//! the device error after every ray. So we declare the few functions we call ourselves,
//! with `#[repr(C)]` structs laid out as Embree 4.4's `rtcore_ray.h` documents them (this
//! also removes bindgen and libclang from the build), and a test fills the memory after each
//! struct with a sentinel, traces, and fails if Embree wrote past it.
//!
//! Design after Mitsuba 3's Embree backend: one device with explicit thread count, an error
//! callback instead of per-ray polling (errors are checked after each build step), shared
//! vertex/index buffers owned by the Rust scene, `rtcIntersect1` for path rays and
//! `rtcOccluded1` for shadow rays, and a committed scene that is `Send + Sync`. Packets of
//! 4, 8 and 16 rays (`rtcIntersect4/8/16`, `rtcOccluded4/8/16`) are there for
//! `benches/packets.rs`. A geometry may carry a hit filter (a Rust closure behind Embree's
//! geometry intersection and occlusion filter callbacks), which rejects candidate hits:
//! Embree then goes on traversing as if the triangle were not there at that point.
#![allow(unsafe_code)]

use std::ffi::{c_char, c_uint, c_void, CStr, CString};
use std::sync::{Arc, Mutex};

/// `RTC_INVALID_GEOMETRY_ID`.
pub const INVALID_GEOMETRY_ID: u32 = u32::MAX;

/// Embree 4.4's `RTCRay` (48 bytes, 16-byte aligned).
#[repr(C, align(16))]
#[derive(Debug, Clone, Copy)]
pub struct RTCRay {
    /// Origin x.
    pub org_x: f32,
    /// Origin y.
    pub org_y: f32,
    /// Origin z.
    pub org_z: f32,
    /// Start of the ray segment.
    pub tnear: f32,
    /// Direction x.
    pub dir_x: f32,
    /// Direction y.
    pub dir_y: f32,
    /// Direction z.
    pub dir_z: f32,
    /// Motion blur time (unused, 0).
    pub time: f32,
    /// End of the ray segment; set to the hit distance (or −∞ by `rtcOccluded1` on a hit).
    pub tfar: f32,
    /// Ray mask.
    pub mask: c_uint,
    /// Ray id.
    pub id: c_uint,
    /// Ray flags.
    pub flags: c_uint,
}

/// Embree 4.4's `RTCHit` with `RTC_MAX_INSTANCE_LEVEL_COUNT = 1` and the `instPrimID`
/// field that 4.3 added (48 bytes, 16-byte aligned).
#[repr(C, align(16))]
#[derive(Debug, Clone, Copy)]
pub struct RTCHit {
    /// Unnormalised geometric normal x (front face = counter-clockwise winding).
    pub ng_x: f32,
    /// Geometric normal y.
    pub ng_y: f32,
    /// Geometric normal z.
    pub ng_z: f32,
    /// Barycentric u (weight of vertex 1).
    pub u: f32,
    /// Barycentric v (weight of vertex 2).
    pub v: f32,
    /// Triangle index within the geometry.
    pub prim_id: c_uint,
    /// Geometry id (`INVALID_GEOMETRY_ID` for a miss).
    pub geom_id: c_uint,
    /// Instance id stack.
    pub inst_id: [c_uint; 1],
    /// Instance primitive id stack (Embree ≥ 4.3).
    pub inst_prim_id: [c_uint; 1],
}

/// Embree's `RTCRayHit`: a ray and its hit record (96 bytes).
#[repr(C, align(16))]
#[derive(Debug, Clone, Copy)]
pub struct RTCRayHit {
    /// The ray.
    pub ray: RTCRay,
    /// The hit.
    pub hit: RTCHit,
}

impl RTCRay {
    /// A ray from `org` along `dir` over `[tnear, tfar]`.
    #[inline]
    pub fn new(org: [f32; 3], dir: [f32; 3], tnear: f32, tfar: f32) -> Self {
        // Built as three 16-byte vectors, so that it is written with three 16-byte stores:
        // Embree reads (origin, tnear) and (direction, time) with 16-byte loads, which
        // cannot be forwarded from four separate 4-byte stores and would wait for them to
        // reach the cache at the start of every query.
        use std::arch::x86_64::{_mm_castsi128_ps, _mm_set_epi32, _mm_setr_ps};
        // SAFETY: SSE2 is part of x86-64; `RTCRay` is `repr(C)`, 48 bytes, 16-byte aligned,
        // and these are its fields in order (`mask` all ones, `id` and `flags` zero).
        unsafe {
            std::mem::transmute([
                _mm_setr_ps(org[0], org[1], org[2], tnear),
                _mm_setr_ps(dir[0], dir[1], dir[2], 0.0),
                _mm_castsi128_ps(_mm_set_epi32(0, 0, -1, tfar.to_bits() as i32)),
            ])
        }
    }
}

impl RTCRayHit {
    /// A ray with an empty hit record.
    #[inline]
    pub fn new(org: [f32; 3], dir: [f32; 3], tnear: f32, tfar: f32) -> Self {
        RTCRayHit {
            ray: RTCRay::new(org, dir, tnear, tfar),
            hit: RTCHit {
                ng_x: 0.0,
                ng_y: 0.0,
                ng_z: 0.0,
                u: 0.0,
                v: 0.0,
                prim_id: INVALID_GEOMETRY_ID,
                geom_id: INVALID_GEOMETRY_ID,
                inst_id: [INVALID_GEOMETRY_ID],
                inst_prim_id: [INVALID_GEOMETRY_ID],
            },
        }
    }
}

/// Embree 4.4's `RTCRayHit4`/`RTCRayHit8`/`RTCRayHit16` for `N` = 4/8/16: an `RTCRayN`
/// then an `RTCHitN`, each field an array over the packet's rays (structure of arrays, the
/// fields in `RTCRay`'s and `RTCHit`'s order). Aligned to 64 bytes, what `rtcIntersect16`
/// demands (4 and 8 need 16 and 32).
#[repr(C, align(64))]
#[derive(Debug, Clone, Copy)]
pub struct RTCRayHitN<const N: usize> {
    /// Origins x.
    pub org_x: [f32; N],
    /// Origins y.
    pub org_y: [f32; N],
    /// Origins z.
    pub org_z: [f32; N],
    /// Segment starts.
    pub tnear: [f32; N],
    /// Directions x.
    pub dir_x: [f32; N],
    /// Directions y.
    pub dir_y: [f32; N],
    /// Directions z.
    pub dir_z: [f32; N],
    /// Motion blur times (unused, 0).
    pub time: [f32; N],
    /// Segment ends; set to the hit distances.
    pub tfar: [f32; N],
    /// Ray masks.
    pub mask: [c_uint; N],
    /// Ray ids.
    pub id: [c_uint; N],
    /// Ray flags.
    pub flags: [c_uint; N],
    /// Geometric normals x.
    pub ng_x: [f32; N],
    /// Geometric normals y.
    pub ng_y: [f32; N],
    /// Geometric normals z.
    pub ng_z: [f32; N],
    /// Barycentric u.
    pub u: [f32; N],
    /// Barycentric v.
    pub v: [f32; N],
    /// Triangle indices.
    pub prim_id: [c_uint; N],
    /// Geometry ids (`INVALID_GEOMETRY_ID` for a miss).
    pub geom_id: [c_uint; N],
    /// Instance ids (one level).
    pub inst_id: [c_uint; N],
    /// Instance primitive ids (one level).
    pub inst_prim_id: [c_uint; N],
}

impl<const N: usize> Default for RTCRayHitN<N> {
    /// No rays yet: every segment empty, every hit record a miss.
    fn default() -> Self {
        RTCRayHitN {
            org_x: [0.0; N],
            org_y: [0.0; N],
            org_z: [0.0; N],
            tnear: [0.0; N],
            dir_x: [0.0; N],
            dir_y: [0.0; N],
            dir_z: [0.0; N],
            time: [0.0; N],
            tfar: [0.0; N],
            mask: [u32::MAX; N],
            id: [0; N],
            flags: [0; N],
            ng_x: [0.0; N],
            ng_y: [0.0; N],
            ng_z: [0.0; N],
            u: [0.0; N],
            v: [0.0; N],
            prim_id: [INVALID_GEOMETRY_ID; N],
            geom_id: [INVALID_GEOMETRY_ID; N],
            inst_id: [INVALID_GEOMETRY_ID; N],
            inst_prim_id: [INVALID_GEOMETRY_ID; N],
        }
    }
}

impl<const N: usize> RTCRayHitN<N> {
    /// Put a ray into lane `i` with an empty hit record.
    #[inline]
    pub fn set_ray(&mut self, i: usize, org: [f32; 3], dir: [f32; 3], tnear: f32, tfar: f32) {
        self.org_x[i] = org[0];
        self.org_y[i] = org[1];
        self.org_z[i] = org[2];
        self.tnear[i] = tnear;
        self.dir_x[i] = dir[0];
        self.dir_y[i] = dir[1];
        self.dir_z[i] = dir[2];
        self.tfar[i] = tfar;
        self.geom_id[i] = INVALID_GEOMETRY_ID;
        self.inst_id[i] = INVALID_GEOMETRY_ID;
    }
}

/// The lanes of a packet query that hold a ray (−1) and those that do not (0), 64-byte
/// aligned as `rtcIntersect16` demands.
#[repr(C, align(64))]
#[derive(Debug, Clone, Copy)]
pub struct ValidN<const N: usize>(pub [i32; N]);

/// Embree 4.4's `RTCIntersectArguments` (`rtcore_scene.h`, built without `RTC_MIN_WIDTH`).
#[repr(C)]
struct RTCIntersectArguments {
    flags: c_uint,
    feature_mask: c_uint,
    context: *mut c_void,
    filter: *mut c_void,
    intersect: *mut c_void,
}

/// Default query arguments (`rtcInitIntersectArguments`), coherent or not;
/// `RTCOccludedArguments` has the same layout.
fn query_arguments(coherent: bool) -> RTCIntersectArguments {
    RTCIntersectArguments {
        flags: if coherent { RAY_QUERY_FLAG_COHERENT } else { 0 },
        feature_mask: FEATURE_FLAG_ALL,
        context: std::ptr::null_mut(),
        filter: std::ptr::null_mut(),
        intersect: std::ptr::null_mut(),
    }
}

/// `RTC_RAY_QUERY_FLAG_COHERENT`.
const RAY_QUERY_FLAG_COHERENT: c_uint = 1 << 16;
/// `RTC_FEATURE_FLAG_ALL`.
const FEATURE_FLAG_ALL: c_uint = u32::MAX;

/// `RTC_DEVICE_PROPERTY_NATIVE_RAY4/8/16_SUPPORTED` (`rtcore_device.h`): whether the
/// library has its own kernels for packets of that width on this CPU.
pub const DEVICE_PROPERTIES_PACKETS: [(&str, i32); 3] = [
    ("native ray4", 32),
    ("native ray8", 33),
    ("native ray16", 34),
];

type RawDevice = *mut c_void;
type RawScene = *mut c_void;
type RawGeometry = *mut c_void;
type ErrorFunction = unsafe extern "C" fn(user: *mut c_void, code: i32, message: *const c_char);
/// `rtcIntersect4/8/16` and `rtcOccluded4/8/16` (the packet as `void*`: the hit half is
/// only written by the former).
type PacketQuery =
    unsafe extern "C" fn(*const i32, RawScene, *mut c_void, *mut RTCIntersectArguments);
type FilterFunction = unsafe extern "C" fn(args: *const RTCFilterFunctionNArguments);

/// Embree 4.4's `RTCFilterFunctionNArguments` (`rtcore_common.h`): `N` rays and candidate
/// hits in structure-of-arrays layout (`RTCRayN`, `RTCHitN`: field `k` of ray `i` at float
/// `k·N + i`; for `N` = 1 exactly `RTCRay` and `RTCHit`), and `valid[i]` (−1 valid, 0
/// not), which the filter sets to 0 to reject a hit.
#[repr(C)]
struct RTCFilterFunctionNArguments {
    valid: *mut i32,
    geometry_user_ptr: *mut c_void,
    context: *mut c_void,
    ray: *mut f32,
    hit: *mut f32,
    n: c_uint,
}

/// A candidate hit as a hit filter sees it.
#[derive(Debug, Clone, Copy)]
pub struct Candidate {
    /// Ray origin.
    pub org: [f32; 3],
    /// Ray direction.
    pub dir: [f32; 3],
    /// Triangle index within the geometry.
    pub prim_id: u32,
    /// Barycentric u (weight of vertex 1).
    pub u: f32,
    /// Barycentric v (weight of vertex 2).
    pub v: f32,
}

/// Decides whether a candidate hit on its geometry counts (true) or the ray passes on.
pub type HitFilter = dyn Fn(&Candidate) -> bool + Send + Sync;

/// The filter callback of every filtered geometry: asks the geometry's [`HitFilter`]
/// about each valid candidate.
unsafe extern "C" fn filter_hits(args: *const RTCFilterFunctionNArguments) {
    // SAFETY: Embree passes valid arguments for the call's duration: `valid` has `n`
    // entries, `ray` and `hit` point to `n`-wide RTCRayN/RTCHitN (12 and at least 7
    // 4-byte fields per ray), and the user pointer is the `Box<HitFilter>` that
    // `Scene::build` registered, owned by the scene's buffers for the scene's lifetime.
    unsafe {
        let a = &*args;
        let filter = &*(a.geometry_user_ptr as *const Box<HitFilter>);
        let n = a.n as usize;
        for i in 0..n {
            let valid = a.valid.add(i);
            if *valid == 0 {
                continue;
            }
            let ray = |k: usize| *a.ray.add(k * n + i);
            let hit = |k: usize| *a.hit.add(k * n + i);
            let c = Candidate {
                org: [ray(0), ray(1), ray(2)],
                dir: [ray(4), ray(5), ray(6)],
                u: hit(3),
                v: hit(4),
                prim_id: hit(5).to_bits(),
            };
            // A panic must not unwind into Embree's C++ frames: it keeps the hit.
            let keep = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| filter(&c)))
                .unwrap_or(true);
            if !keep {
                *valid = 0;
            }
        }
    }
}

const GEOMETRY_TYPE_TRIANGLE: i32 = 0;
const BUFFER_TYPE_INDEX: i32 = 0;
const BUFFER_TYPE_VERTEX: i32 = 1;
const FORMAT_UINT3: i32 = 0x5003;
const FORMAT_FLOAT3: i32 = 0x9003;
const SCENE_FLAG_ROBUST: i32 = 1 << 2;
const BUILD_QUALITY_HIGH: i32 = 2;
const BUILD_QUALITY_MEDIUM: i32 = 1;
const DEVICE_PROPERTY_VERSION: i32 = 0;

#[link(name = "embree4")]
extern "C" {
    fn rtcNewDevice(config: *const c_char) -> RawDevice;
    fn rtcReleaseDevice(device: RawDevice);
    fn rtcGetDeviceError(device: RawDevice) -> i32;
    fn rtcGetDeviceProperty(device: RawDevice, prop: i32) -> isize;
    fn rtcSetDeviceErrorFunction(device: RawDevice, f: Option<ErrorFunction>, user: *mut c_void);
    fn rtcNewScene(device: RawDevice) -> RawScene;
    fn rtcSetSceneFlags(scene: RawScene, flags: i32);
    fn rtcSetSceneBuildQuality(scene: RawScene, quality: i32);
    fn rtcCommitScene(scene: RawScene);
    fn rtcReleaseScene(scene: RawScene);
    fn rtcNewGeometry(device: RawDevice, kind: i32) -> RawGeometry;
    fn rtcSetGeometryBuildQuality(geometry: RawGeometry, quality: i32);
    fn rtcSetSharedGeometryBuffer(
        geometry: RawGeometry,
        kind: i32,
        slot: c_uint,
        format: i32,
        ptr: *const c_void,
        byte_offset: usize,
        byte_stride: usize,
        item_count: usize,
    );
    fn rtcSetGeometryUserData(geometry: RawGeometry, ptr: *mut c_void);
    fn rtcSetGeometryIntersectFilterFunction(geometry: RawGeometry, f: Option<FilterFunction>);
    fn rtcSetGeometryOccludedFilterFunction(geometry: RawGeometry, f: Option<FilterFunction>);
    fn rtcCommitGeometry(geometry: RawGeometry);
    fn rtcAttachGeometry(scene: RawScene, geometry: RawGeometry) -> c_uint;
    fn rtcReleaseGeometry(geometry: RawGeometry);
    fn rtcIntersect1(scene: RawScene, rayhit: *mut RTCRayHit, args: *mut c_void);
    fn rtcOccluded1(scene: RawScene, ray: *mut RTCRay, args: *mut c_void);
    fn rtcOccluded4(
        valid: *const i32,
        scene: RawScene,
        ray: *mut c_void,
        args: *mut RTCIntersectArguments,
    );
    fn rtcOccluded8(
        valid: *const i32,
        scene: RawScene,
        ray: *mut c_void,
        args: *mut RTCIntersectArguments,
    );
    fn rtcOccluded16(
        valid: *const i32,
        scene: RawScene,
        ray: *mut c_void,
        args: *mut RTCIntersectArguments,
    );
    fn rtcIntersect4(
        valid: *const i32,
        scene: RawScene,
        rayhit: *mut c_void,
        args: *mut RTCIntersectArguments,
    );
    fn rtcIntersect8(
        valid: *const i32,
        scene: RawScene,
        rayhit: *mut c_void,
        args: *mut RTCIntersectArguments,
    );
    fn rtcIntersect16(
        valid: *const i32,
        scene: RawScene,
        rayhit: *mut c_void,
        args: *mut RTCIntersectArguments,
    );
}

/// The first error Embree reported through the callback.
type ErrorSlot = Mutex<Option<(i32, String)>>;

unsafe extern "C" fn record_error(user: *mut c_void, code: i32, message: *const c_char) {
    // SAFETY: `user` is the `ErrorSlot` boxed inside the `DeviceInner` that registered
    // this callback, which outlives the device; `message` is a NUL-terminated C string or null.
    let slot = unsafe { &*(user as *const ErrorSlot) };
    let text = if message.is_null() {
        String::new()
    } else {
        unsafe { CStr::from_ptr(message) }
            .to_string_lossy()
            .into_owned()
    };
    if let Ok(mut s) = slot.lock() {
        s.get_or_insert((code, text));
    }
}

struct DeviceInner {
    raw: RawDevice,
    errors: Box<ErrorSlot>,
}

// SAFETY: Embree devices are thread-safe (the API documents concurrent use of a device
// from several threads); the error slot is a Mutex.
unsafe impl Send for DeviceInner {}
unsafe impl Sync for DeviceInner {}

impl Drop for DeviceInner {
    fn drop(&mut self) {
        // SAFETY: raw came from rtcNewDevice and is released once.
        unsafe { rtcReleaseDevice(self.raw) }
    }
}

/// An Embree device.
#[derive(Clone)]
pub struct Device(Arc<DeviceInner>);

impl Device {
    /// Create a device whose build threads are limited to `threads` (0 = all cores).
    pub fn new(threads: usize) -> crate::Result<Device> {
        let config = CString::new(format!("threads={threads},verbose=0"))
            .map_err(|e| crate::Error::Config(e.to_string()))?;
        // SAFETY: config is NUL-terminated and lives across the call.
        let raw = unsafe { rtcNewDevice(config.as_ptr()) };
        if raw.is_null() {
            // SAFETY: a null device is allowed here and returns the creation error.
            let code = unsafe { rtcGetDeviceError(std::ptr::null_mut()) };
            return Err(crate::Error::Embree {
                code,
                message: "rtcNewDevice failed (unsupported CPU or library?)".into(),
            });
        }
        let errors: Box<ErrorSlot> = Box::new(Mutex::new(None));
        // SAFETY: the slot's address is stable (boxed) and outlives the device (same struct,
        // released in Drop before the box is freed).
        unsafe {
            rtcSetDeviceErrorFunction(
                raw,
                Some(record_error),
                &*errors as *const ErrorSlot as *mut c_void,
            )
        };
        Ok(Device(Arc::new(DeviceInner { raw, errors })))
    }

    /// Embree's version number, e.g. 40400 for 4.4.0.
    pub fn version(&self) -> i64 {
        // SAFETY: valid device, plain query.
        unsafe { rtcGetDeviceProperty(self.0.raw, DEVICE_PROPERTY_VERSION) as i64 }
    }

    fn take_error(&self, context: &str) -> crate::Result<()> {
        let recorded = self.0.errors.lock().ok().and_then(|mut s| s.take());
        match recorded {
            Some((code, message)) => Err(crate::Error::Embree {
                code,
                message: format!("{context}: {message}"),
            }),
            None => Ok(()),
        }
    }
}

/// One triangle mesh handed to the scene: vertices (x, y, z per vertex) and triangles.
pub struct TriangleBuffers {
    /// Flat positions, 3 floats per vertex, padded by one float (Embree reads FLOAT3 items
    /// with 16-byte loads; only its own buffers are padded automatically).
    vertices: Vec<f32>,
    indices: Vec<u32>,
    vertex_count: usize,
    /// Boxed twice: Embree's user pointer must be thin.
    filter: Option<Box<Box<HitFilter>>>,
}

impl TriangleBuffers {
    /// Copy positions and indices into Embree-ready buffers.
    pub fn new(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Self {
        let mut vertices = Vec::with_capacity(positions.len() * 3 + 1);
        for p in positions {
            vertices.extend_from_slice(p);
        }
        vertices.push(0.0);
        let mut indices = Vec::with_capacity(triangles.len() * 3);
        for t in triangles {
            indices.extend_from_slice(t);
        }
        TriangleBuffers {
            vertices,
            indices,
            vertex_count: positions.len(),
            filter: None,
        }
    }

    /// The same mesh with a filter that every candidate hit on it must pass (closest-hit
    /// and occlusion queries alike).
    pub fn with_filter(mut self, filter: Box<HitFilter>) -> Self {
        self.filter = Some(Box::new(filter));
        self
    }
}

/// A committed, immutable Embree scene. Traversal is thread-safe.
pub struct Scene {
    raw: RawScene,
    // Keeps the shared buffers alive as long as Embree may read them.
    _buffers: Vec<TriangleBuffers>,
    device: Device,
}

// SAFETY: a committed Embree scene is immutable; Embree documents rtcIntersect1/rtcOccluded1
// as safe to call concurrently from any thread on a committed scene. The buffers it reads
// are owned here and never mutated after commit.
unsafe impl Send for Scene {}
unsafe impl Sync for Scene {}

impl Drop for Scene {
    fn drop(&mut self) {
        // SAFETY: raw came from rtcNewScene and is released once, before the buffers drop.
        unsafe { rtcReleaseScene(self.raw) }
    }
}

impl Scene {
    /// Build a scene of triangle meshes; geometry ids are the indices into `meshes`.
    /// Meshes with no triangles are allowed (they get an id but no geometry is attached);
    /// `high_quality` selects `RTC_BUILD_QUALITY_HIGH` over `MEDIUM`, `robust` Embree's
    /// robust traversal (no cracks at shared edges).
    pub fn build(
        device: &Device,
        meshes: Vec<TriangleBuffers>,
        high_quality: bool,
        robust: bool,
    ) -> crate::Result<Scene> {
        // SAFETY: valid device; the scene is released in Drop (also on early return, since
        // we construct `Scene` right away).
        let raw = unsafe { rtcNewScene(device.0.raw) };
        if raw.is_null() {
            device.take_error("rtcNewScene")?;
            return Err(crate::Error::Embree {
                code: -1,
                message: "rtcNewScene returned null".into(),
            });
        }
        let mut scene = Scene {
            raw,
            _buffers: Vec::new(),
            device: device.clone(),
        };
        let quality = if high_quality {
            BUILD_QUALITY_HIGH
        } else {
            BUILD_QUALITY_MEDIUM
        };
        // SAFETY: valid scene.
        unsafe {
            rtcSetSceneFlags(raw, if robust { SCENE_FLAG_ROBUST } else { 0 });
            rtcSetSceneBuildQuality(raw, quality);
        }
        for (i, m) in meshes.iter().enumerate() {
            if m.indices.iter().any(|&v| v as usize >= m.vertex_count) {
                return Err(crate::Error::Config(format!(
                    "mesh {i}: vertex index out of range"
                )));
            }
            // SAFETY: valid device; the geometry is released after attach (the scene retains it).
            let geom = unsafe { rtcNewGeometry(device.0.raw, GEOMETRY_TYPE_TRIANGLE) };
            if geom.is_null() {
                device.take_error("rtcNewGeometry")?;
                return Err(crate::Error::Embree {
                    code: -1,
                    message: "rtcNewGeometry returned null".into(),
                });
            }
            // SAFETY: the buffers live in `scene._buffers` (moved below, heap storage does not
            // move) for the scene's lifetime; strides and counts match the data; indices were
            // checked against the vertex count above. The same holds for the filter's box,
            // which `filter_hits` reads through the user pointer.
            let id = unsafe {
                rtcSetGeometryBuildQuality(geom, quality);
                if let Some(f) = &m.filter {
                    rtcSetGeometryUserData(geom, &**f as *const Box<HitFilter> as *mut c_void);
                    rtcSetGeometryIntersectFilterFunction(geom, Some(filter_hits));
                    rtcSetGeometryOccludedFilterFunction(geom, Some(filter_hits));
                }
                rtcSetSharedGeometryBuffer(
                    geom,
                    BUFFER_TYPE_VERTEX,
                    0,
                    FORMAT_FLOAT3,
                    m.vertices.as_ptr() as *const c_void,
                    0,
                    12,
                    m.vertex_count,
                );
                rtcSetSharedGeometryBuffer(
                    geom,
                    BUFFER_TYPE_INDEX,
                    0,
                    FORMAT_UINT3,
                    m.indices.as_ptr() as *const c_void,
                    0,
                    12,
                    m.indices.len() / 3,
                );
                rtcCommitGeometry(geom);
                let id = rtcAttachGeometry(raw, geom);
                rtcReleaseGeometry(geom);
                id
            };
            device.take_error(&format!("building geometry for mesh {i}"))?;
            if id as usize != i {
                return Err(crate::Error::Embree {
                    code: -1,
                    message: format!("geometry id {id} != mesh index {i}"),
                });
            }
        }
        scene._buffers = meshes;
        // SAFETY: valid scene with committed geometries.
        unsafe { rtcCommitScene(raw) };
        device.take_error("rtcCommitScene")?;
        Ok(scene)
    }

    /// The device this scene was built on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Closest hit along the ray; fills `rayhit.hit` and `rayhit.ray.tfar`.
    #[inline]
    pub fn intersect(&self, rayhit: &mut RTCRayHit) {
        // SAFETY: committed scene; rayhit is a valid, aligned, exclusively borrowed Embree 4.4
        // RTCRayHit (layout tested); null args = default intersect arguments.
        unsafe { rtcIntersect1(self.raw, rayhit, std::ptr::null_mut()) }
    }

    /// Closest hits of the valid lanes of a packet of `N` = 4, 8 or 16 rays
    /// (`rtcIntersect4/8/16`); `coherent` sets `RTC_RAY_QUERY_FLAG_COHERENT`.
    #[inline]
    pub fn intersect_packet<const N: usize>(
        &self,
        valid: &ValidN<N>,
        rayhit: &mut RTCRayHitN<N>,
        coherent: bool,
    ) {
        self.packet_query(
            [rtcIntersect4, rtcIntersect8, rtcIntersect16],
            valid,
            rayhit,
            coherent,
        )
    }

    /// Occlusion of the valid lanes of a packet of `N` = 4, 8 or 16 rays
    /// (`rtcOccluded4/8/16`, which read only the packet's rays): Embree sets a lane's
    /// `tfar` to −∞ when something blocks it.
    #[inline]
    pub fn occluded_packet<const N: usize>(
        &self,
        valid: &ValidN<N>,
        rays: &mut RTCRayHitN<N>,
        coherent: bool,
    ) {
        self.packet_query(
            [rtcOccluded4, rtcOccluded8, rtcOccluded16],
            valid,
            rays,
            coherent,
        )
    }

    /// One packet query through the 4-, 8- or 16-ray entry point of `entry`.
    #[inline]
    fn packet_query<const N: usize>(
        &self,
        entry: [PacketQuery; 3],
        valid: &ValidN<N>,
        rays: &mut RTCRayHitN<N>,
        coherent: bool,
    ) {
        let f = match N {
            4 => entry[0],
            8 => entry[1],
            16 => entry[2],
            _ => panic!("Embree has packets of 4, 8 and 16 rays, not {N}"),
        };
        let mut args = query_arguments(coherent);
        let ptr = rays as *mut RTCRayHitN<N> as *mut c_void;
        // SAFETY: committed scene; `valid` and `rays` are 64-byte aligned and laid out as
        // Embree 4.4's mask and `RTCRayHitN` (which starts with an `RTCRayN`) for this `N`
        // (layout tested), exclusively borrowed; `f` is the entry point of this width;
        // `args` lives across the call, with a null context (the default).
        unsafe { f(valid.0.as_ptr(), self.raw, ptr, &mut args) }
    }

    /// Embree's answer to a device property query (`rtcGetDeviceProperty`).
    pub fn device_property(&self, property: i32) -> isize {
        // SAFETY: valid device, plain query (unknown properties set an error, return 0).
        unsafe { rtcGetDeviceProperty(self.device.0.raw, property) }
    }

    /// Whether anything blocks the ray segment (any hit; Embree sets tfar to −∞ on a hit).
    #[inline]
    pub fn occluded(&self, ray: &mut RTCRay) -> bool {
        // SAFETY: as for intersect, with an RTCRay.
        unsafe { rtcOccluded1(self.raw, ray, std::ptr::null_mut()) };
        ray.tfar == f32::NEG_INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, size_of};

    #[test]
    fn layouts_match_embree_4_4() {
        assert_eq!(size_of::<RTCRay>(), 48);
        assert_eq!(size_of::<RTCHit>(), 48);
        assert_eq!(size_of::<RTCRayHit>(), 96);
        assert_eq!(align_of::<RTCRayHit>(), 16);
        assert_eq!(std::mem::offset_of!(RTCRayHit, hit), 48);
        assert_eq!(std::mem::offset_of!(RTCHit, geom_id), 24);
        assert_eq!(std::mem::offset_of!(RTCHit, inst_prim_id), 32);
    }

    /// `RTCRayHitN` is `rtcore_ray.h`'s `RTCRayHit4/8/16`: `RTCRayN` (12 fields) then
    /// `RTCHitN` (9 fields, one level of instancing), each field `N` 4-byte lanes.
    #[test]
    fn packet_layouts_match_embree_4_4() {
        fn check<const N: usize>() {
            assert_eq!(align_of::<RTCRayHitN<N>>(), 64);
            assert!(size_of::<RTCRayHitN<N>>() >= 21 * 4 * N);
            assert_eq!(std::mem::offset_of!(RTCRayHitN<N>, tfar), 8 * 4 * N);
            assert_eq!(std::mem::offset_of!(RTCRayHitN<N>, ng_x), 12 * 4 * N);
            assert_eq!(std::mem::offset_of!(RTCRayHitN<N>, geom_id), 18 * 4 * N);
            assert_eq!(
                std::mem::offset_of!(RTCRayHitN<N>, inst_prim_id),
                20 * 4 * N
            );
            assert_eq!(align_of::<ValidN<N>>(), 64);
        }
        check::<4>();
        check::<8>();
        check::<16>();
    }

    /// Packets of every width, coherent or not, find what single rays find (the same
    /// bits), leave invalid lanes alone and write nothing past the packet; the occlusion
    /// packets block exactly the rays that hit.
    #[test]
    fn packets_agree_with_single_rays() {
        fn check<const N: usize>(scene: &Scene, coherent: bool) {
            #[repr(C, align(64))]
            struct Guarded<T> {
                value: T,
                sentinel: [u32; 16],
            }
            let ray = |i: usize| {
                // Lanes alternate between the quad (|x| < 1) and past it; each third
                // lane stops short of it.
                let x = -1.5 + 3.0 * i as f32 / N as f32;
                let tfar = if i % 3 == 2 { 4.0 } else { f32::INFINITY };
                ([x, 0.3, 5.0], [0.01 * i as f32, 0.0, -1.0], tfar)
            };
            let mut g = Guarded {
                value: RTCRayHitN::<N>::default(),
                sentinel: [0xDEADBEEF; 16],
            };
            let mut valid = ValidN([0; N]);
            for i in 0..N - 1 {
                let (o, d, tfar) = ray(i);
                g.value.set_ray(i, o, d, 0.0, tfar);
                valid.0[i] = -1;
            }
            g.value.tfar[N - 1] = 123.0;
            scene.intersect_packet(&valid, &mut g.value, coherent);
            let mut hits = 0;
            for i in 0..N - 1 {
                let (o, d, tfar) = ray(i);
                let mut one = RTCRayHit::new(o, d, 0.0, tfar);
                scene.intersect(&mut one);
                let p = &g.value;
                assert_eq!(p.geom_id[i], one.hit.geom_id, "N {N} lane {i}");
                if one.hit.geom_id != INVALID_GEOMETRY_ID {
                    hits += 1;
                    let got = [p.tfar[i], p.u[i], p.v[i], p.ng_x[i], p.ng_y[i], p.ng_z[i]];
                    let want = [
                        one.ray.tfar,
                        one.hit.u,
                        one.hit.v,
                        one.hit.ng_x,
                        one.hit.ng_y,
                        one.hit.ng_z,
                    ];
                    assert_eq!(
                        got.map(f32::to_bits),
                        want.map(f32::to_bits),
                        "N {N} lane {i}"
                    );
                    assert_eq!(p.prim_id[i], one.hit.prim_id);
                }
            }
            assert!(hits > 0 && hits < N - 1, "N {N}: {hits} hits");
            assert_eq!(g.value.tfar[N - 1], 123.0, "an invalid lane was traced");
            assert_eq!(g.value.geom_id[N - 1], INVALID_GEOMETRY_ID);
            assert!(
                g.sentinel.iter().all(|&s| s == 0xDEADBEEF),
                "Embree wrote past RTCRayHit{N}"
            );

            let mut rays = RTCRayHitN::<N>::default();
            for i in 0..N - 1 {
                let (o, d, tfar) = ray(i);
                rays.set_ray(i, o, d, 0.0, tfar);
            }
            scene.occluded_packet(&valid, &mut rays, coherent);
            for i in 0..N - 1 {
                let (o, d, tfar) = ray(i);
                let blocked = scene.occluded(&mut RTCRay::new(o, d, 0.0, tfar));
                assert_eq!(rays.tfar[i] == f32::NEG_INFINITY, blocked, "N {N} lane {i}");
            }
        }
        let scene = quad_scene();
        for coherent in [false, true] {
            check::<4>(&scene, coherent);
            check::<8>(&scene, coherent);
            check::<16>(&scene, coherent);
        }
    }

    /// A unit quad in the z = 0 plane, front face +z (CCW seen from +z).
    const QUAD_POSITIONS: [[f32; 3]; 4] = [
        [-1.0, -1.0, 0.0],
        [1.0, -1.0, 0.0],
        [1.0, 1.0, 0.0],
        [-1.0, 1.0, 0.0],
    ];
    const QUAD_TRIANGLES: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];

    fn quad_scene() -> Scene {
        let device = Device::new(1).unwrap();
        let quad = TriangleBuffers::new(&QUAD_POSITIONS, &QUAD_TRIANGLES);
        Scene::build(&device, vec![quad], true, true).unwrap()
    }

    #[test]
    fn version_is_4_3_or_newer() {
        let d = Device::new(1).unwrap();
        assert!(
            d.version() >= 40300,
            "this wrapper's RTCHit layout needs Embree >= 4.3, got {}",
            d.version()
        );
    }

    /// Embree must not write past the structs we hand it: a 4.2-sized RTCRayHit would be
    /// overrun by 4 bytes. Sentinels after each struct catch any overrun.
    #[test]
    fn embree_writes_nothing_past_our_structs() {
        #[repr(C, align(16))]
        struct Guarded<T> {
            value: T,
            sentinel: [u32; 16],
        }
        let scene = quad_scene();
        let mut g = Guarded {
            value: RTCRayHit::new([0.2, 0.3, 5.0], [0.0, 0.0, -1.0], 0.0, f32::INFINITY),
            sentinel: [0xDEADBEEF; 16],
        };
        scene.intersect(&mut g.value);
        assert_eq!(g.value.hit.geom_id, 0);
        assert!((g.value.ray.tfar - 5.0).abs() < 1e-5);
        assert!(g.value.hit.ng_z > 0.0, "front face normal should be +z");
        assert!(
            g.sentinel.iter().all(|&s| s == 0xDEADBEEF),
            "Embree wrote past RTCRayHit"
        );

        let mut r = Guarded {
            value: RTCRay::new([0.2, 0.3, 5.0], [0.0, 0.0, -1.0], 0.0, f32::INFINITY),
            sentinel: [0xDEADBEEF; 16],
        };
        assert!(scene.occluded(&mut r.value));
        assert!(
            r.sentinel.iter().all(|&s| s == 0xDEADBEEF),
            "Embree wrote past RTCRay"
        );

        let mut miss = RTCRayHit::new([3.0, 3.0, 5.0], [0.0, 0.0, -1.0], 0.0, f32::INFINITY);
        scene.intersect(&mut miss);
        assert_eq!(miss.hit.geom_id, INVALID_GEOMETRY_ID);
        let mut short = RTCRay::new([0.2, 0.3, 5.0], [0.0, 0.0, -1.0], 0.0, 4.0);
        assert!(!scene.occluded(&mut short));
    }

    /// The vector-built ray has every field where Embree reads it.
    #[test]
    fn ray_fields_land_in_place() {
        let r = RTCRay::new([1.5, -2.0, 3.25], [0.0, 0.6, -0.8], 1e-4, 7.5);
        assert_eq!(
            (r.org_x, r.org_y, r.org_z, r.tnear),
            (1.5, -2.0, 3.25, 1e-4)
        );
        assert_eq!((r.dir_x, r.dir_y, r.dir_z, r.time), (0.0, 0.6, -0.8, 0.0));
        assert_eq!((r.tfar, r.mask, r.id, r.flags), (7.5, u32::MAX, 0, 0));
        let inf = RTCRay::new([0.0; 3], [1.0, 0.0, 0.0], 0.0, f32::INFINITY);
        assert_eq!(inf.tfar, f32::INFINITY);
    }

    /// A filter that rejects the left half of the quad: rays there pass through (closest
    /// hit and occlusion), rays through the right half stop.
    #[test]
    fn hit_filter_rejects_candidates() {
        use std::sync::atomic::{AtomicU32, Ordering};
        let calls = std::sync::Arc::new(AtomicU32::new(0));
        let counted = calls.clone();
        let device = Device::new(1).unwrap();
        let quad = TriangleBuffers::new(&QUAD_POSITIONS, &QUAD_TRIANGLES).with_filter(Box::new(
            move |c| {
                counted.fetch_add(1, Ordering::Relaxed);
                // The hit point's x from the ray (the quad is at z = 0).
                let t = -c.org[2] / c.dir[2];
                c.org[0] + t * c.dir[0] >= 0.0
            },
        ));
        let scene = Scene::build(&device, vec![quad], true, true).unwrap();
        let down = [0.0, 0.0, -1.0];
        let mut left = RTCRayHit::new([-0.5, 0.3, 5.0], down, 0.0, f32::INFINITY);
        scene.intersect(&mut left);
        assert_eq!(left.hit.geom_id, INVALID_GEOMETRY_ID);
        let mut right = RTCRayHit::new([0.5, 0.3, 5.0], down, 0.0, f32::INFINITY);
        scene.intersect(&mut right);
        assert_eq!(right.hit.geom_id, 0);
        assert!(!scene.occluded(&mut RTCRay::new([-0.5, 0.3, 5.0], down, 0.0, f32::INFINITY)));
        assert!(scene.occluded(&mut RTCRay::new([0.5, 0.3, 5.0], down, 0.0, f32::INFINITY)));
        assert!(calls.load(Ordering::Relaxed) >= 4);
    }

    #[test]
    fn scene_is_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<Scene>();
        check::<Device>();
    }
}
