#!/usr/bin/env python3
"""Cross-check tonemeter against Mitsuba 3 on a real scene made Lambertian.

Usage (outside CI: it installs packages and renders for minutes):

    source scripts/cpu-flags.sh && cargo build --release
    python3 scripts/crosscheck_mitsuba.py SCENE.glb --out /tmp/xcheck --depth 2 --toy
    python3 scripts/crosscheck_mitsuba.py SCENE.glb --out /tmp/xcheck --depth 8

It installs `mitsuba` (and `numpy`) with pip if they are missing, saying so, and uses
Mitsuba's `llvm_ad_rgb` variant when it loads (it needs Debian's `libllvm19`: `apt-get
install -y libllvm19` as root), else `scalar_rgb`. Exit status 1 if a quantity differs by
more than 1.5 % and 3 combined standard errors.

The scene: SCENE is rewritten by the glTF rules into a pure Lambertian scene (metallic 0,
KHR_materials_specular specularFactor 0, each base-colour texture replaced by its linear
texel average times baseColorFactor, transmission/volume/ior dropped, emission kept) as
OUT/lambert.glb, which tonemeter renders. Mitsuba gets the same world-space triangles as PLY
meshes (with the glTF normals, flat where the glTF has none), `twosided(diffuse)` of the
same linear Rec.709 reflectance, the emissive triangles as one-sided `area` emitters of
radiance = glTF luminance (cd/m² per channel), the glTF camera as a `perspective` sensor
(fov_axis y, box filter, the same resolution).

The measurement: tonemeter renders with `--max-depth DEPTH`, Mitsuba's image with `path`
max_depth DEPTH over several seeds. Each diffusor of the glTF (node extras) is measured in
Mitsuba by cosine-weighted rays from the diffusor point through the `path` integrator with
max_depth DEPTH − 1, E = π · mean(Y(L)): a tonemeter diffusor is a path vertex at depth 1,
so its light comes over DEPTH − 1 further segments, while Mitsuba counts the depth of a ray
leaving the meter as that of a camera ray. The table compares the image's mean luminance,
its four quadrants' means (they catch a mirrored or rotated camera) and each diffusor's
illuminance, with standard errors (tonemeter's image SE from its EXR `variance` channel,
Mitsuba's from the spread over its seeds, each diffusor's from its samples); a last line
compares the images pixel by pixel. `--toy` first checks both meters against closed forms:
a point under a rectangular emitter, and a point facing a white floor under an emitting
ceiling, zero at depth 2 and π ρ L at depth 3, which pins down how the depths correspond.
"""

import argparse
import importlib.util
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

# Rec.709 luminance weights, as tonemeter's color.rs (exact Rec.709/D65 values).
LUMA = (0.212639, 0.71516868, 0.07219232)


def ensure_packages():
    """Import numpy and mitsuba, pip-installing whichever is missing."""
    missing = [m for m in ("numpy", "mitsuba") if importlib.util.find_spec(m) is None]
    if missing:
        print(f"installing with pip: {' '.join(missing)}", flush=True)
        subprocess.check_call([sys.executable, "-m", "pip", "install", "--quiet", *missing])
        importlib.invalidate_caches()


def pick_variant(mi, wanted):
    for v in ([wanted] if wanted else ["llvm_ad_rgb", "scalar_rgb"]):
        try:
            mi.set_variant(v)
            mi.load_dict({"type": "scene"})  # the JIT loads libLLVM here, not at set_variant
            return v
        except Exception as e:  # noqa: BLE001 - report and fall back
            print(f"mitsuba variant {v} unavailable ({str(e).splitlines()[0]})", flush=True)
    sys.exit("no usable mitsuba variant")


# ---------------------------------------------------------------------------------------
# glTF (GLB) reading and writing


def read_glb(path):
    b = Path(path).read_bytes()
    magic, _version, _length = struct.unpack_from("<III", b, 0)
    if magic != 0x46546C67:
        sys.exit(f"{path}: not a GLB file")
    off, doc, binc = 12, None, b""
    while off < len(b):
        ln, kind = struct.unpack_from("<II", b, off)
        chunk = b[off + 8 : off + 8 + ln]
        if kind == 0x4E4F534A:
            doc = json.loads(chunk)
        elif kind == 0x004E4942:
            binc = chunk
        off += 8 + ln
    return doc, binc


def write_glb(path, doc, binc):
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    binc = binc + b"\0" * (-len(binc) % 4)
    total = 12 + 8 + len(js) + 8 + len(binc)
    with open(path, "wb") as f:
        f.write(struct.pack("<III", 0x46546C67, 2, total))
        f.write(struct.pack("<II", len(js), 0x4E4F534A) + js)
        f.write(struct.pack("<II", len(binc), 0x004E4942) + binc)


def accessor(np, doc, binc, i):
    a = doc["accessors"][i]
    if "sparse" in a or "bufferView" not in a:
        sys.exit(f"accessors[{i}]: sparse or view-less accessors are not handled here")
    bv = doc["bufferViews"][a["bufferView"]]
    dt = np.dtype({5126: "<f4", 5125: "<u4", 5123: "<u2", 5121: "u1"}[a["componentType"]])
    n = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[a["type"]]
    stride = bv.get("byteStride", dt.itemsize * n)
    start = bv.get("byteOffset", 0) + a.get("byteOffset", 0)
    if stride != dt.itemsize * n:  # interleaved
        return np.array([
            np.frombuffer(binc, dt, count=n, offset=start + k * stride) for k in range(a["count"])
        ])
    return np.frombuffer(binc, dt, count=n * a["count"], offset=start).reshape(-1, n)


def quat_matrix(np, q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def node_matrix(np, n):
    if "matrix" in n:
        return np.array(n["matrix"], dtype=float).reshape(4, 4).T
    m = np.eye(4)
    s = np.diag(n.get("scale", [1, 1, 1]))
    m[:3, :3] = quat_matrix(np, n.get("rotation", [0, 0, 0, 1])) @ s
    m[:3, 3] = n.get("translation", [0, 0, 0])
    return m


def world_nodes(np, doc):
    """(node index, world matrix) for every node reachable from the default scene."""
    out = []
    scene = doc["scenes"][doc.get("scene", 0)]
    stack = [(i, np.eye(4)) for i in scene["nodes"]]
    while stack:
        i, parent = stack.pop()
        n = doc["nodes"][i]
        w = parent @ node_matrix(np, n)
        out.append((i, w))
        stack.extend((c, w) for c in n.get("children", []))
    return out


def srgb_to_linear(np, c8):
    c = c8.astype(np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def texture_average(np, mi, doc, binc, tex_index, tmp):
    """Linear RGB average of a base-colour texture's texels (sRGB-decoded)."""
    img = doc["images"][doc["textures"][tex_index]["source"]]
    if "bufferView" in img:
        bv = doc["bufferViews"][img["bufferView"]]
        o = bv.get("byteOffset", 0)
        ext = {"image/png": ".png", "image/jpeg": ".jpg"}[img["mimeType"]]
        p = Path(tmp) / f"tex{tex_index}{ext}"
        p.write_bytes(binc[o : o + bv["byteLength"]])
    else:
        sys.exit(f"images[{doc['textures'][tex_index]['source']}]: only embedded images handled")
    bm = mi.Bitmap(str(p))
    a = np.array(bm)
    if a.dtype != np.uint8:
        sys.exit(f"{p}: expected an 8-bit image")
    if a.ndim == 2:
        a = a[:, :, None].repeat(3, axis=2)
    return srgb_to_linear(np, a[:, :, :3]).reshape(-1, 3).mean(axis=0)


def lambertize(np, mi, doc, binc, tmp):
    """The glTF document made pure Lambertian; returns (doc, per-material RGB, notes)."""
    doc = json.loads(json.dumps(doc))
    notes = []
    albedo = []
    for i, m in enumerate(doc["materials"]):
        pbr = m.setdefault("pbrMetallicRoughness", {})
        f = list(pbr.get("baseColorFactor", [1, 1, 1, 1]))
        rgb = [float(x) for x in f[:3]]
        if "baseColorTexture" in pbr:
            info = pbr.pop("baseColorTexture")
            if info.get("texCoord", 0) != 0 or "extensions" in info:
                notes.append(f"materials[{i}]: texture transform/texCoord ignored by averaging")
            avg = texture_average(np, mi, doc, binc, info["index"], tmp)
            rgb = [float(avg[c]) * rgb[c] for c in range(3)]
            notes.append(
                f"materials[{i}] '{m.get('name')}': texture average {avg.round(4).tolist()}"
            )
        pbr["baseColorFactor"] = rgb + [1.0]
        pbr["metallicFactor"] = 0.0
        pbr.pop("metallicRoughnessTexture", None)
        ext = m.setdefault("extensions", {})
        for k in ("KHR_materials_transmission", "KHR_materials_volume", "KHR_materials_ior"):
            if ext.pop(k, None) is not None:
                notes.append(f"materials[{i}] '{m.get('name')}': {k} dropped (opaque Lambert)")
        ext["KHR_materials_specular"] = {"specularFactor": 0.0}
        for k in ("normalTexture", "occlusionTexture"):
            if m.pop(k, None) is not None:
                notes.append(f"materials[{i}]: {k} dropped")
        m.pop("extras", None)
        albedo.append(rgb)
    used = set(doc.get("extensionsUsed", [])) - {
        "KHR_materials_transmission",
        "KHR_materials_volume",
        "KHR_materials_ior",
    }
    used.add("KHR_materials_specular")
    doc["extensionsUsed"] = sorted(used)
    for k in ("textures", "images", "samplers"):
        doc.pop(k, None)
    return doc, albedo, notes


def luminance_of_material(m):
    ef = m.get("emissiveFactor", [0, 0, 0])
    s = m.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get(
        "emissiveStrength", 1.0
    )
    return [float(c) * float(s) for c in ef]


# ---------------------------------------------------------------------------------------
# Geometry export for Mitsuba


def write_ply(np, path, pos, nrm, tri):
    header = [
        "ply",
        "format binary_little_endian 1.0",
        f"element vertex {len(pos)}",
        "property float x",
        "property float y",
        "property float z",
    ]
    if nrm is not None:
        header += ["property float nx", "property float ny", "property float nz"]
    header += [f"element face {len(tri)}", "property list uchar int vertex_indices", "end_header"]
    vert = pos.astype("<f4") if nrm is None else np.hstack([pos, nrm]).astype("<f4")
    face = np.zeros(len(tri), dtype=[("n", "u1"), ("i", "<i4", 3)])
    face["n"] = 3
    face["i"] = tri
    with open(path, "wb") as f:
        f.write(("\n".join(header) + "\n").encode())
        f.write(vert.tobytes())
        f.write(face.tobytes())


def export_meshes(np, doc, binc, outdir):
    """World-space PLY per (material, has-normals); returns [(path, material, has_normals,
    triangles)] and the scene's triangle count."""
    groups = {}
    for ni, w in world_nodes(np, doc):
        n = doc["nodes"][ni]
        if "mesh" not in n:
            continue
        nm = np.linalg.inv(w[:3, :3]).T
        flip = np.linalg.det(w[:3, :3]) < 0
        for pi, p in enumerate(doc["meshes"][n["mesh"]]["primitives"]):
            if p.get("mode", 4) != 4:
                sys.exit(f"meshes[{n['mesh']}].primitives[{pi}]: only triangle lists handled")
            pos = accessor(np, doc, binc, p["attributes"]["POSITION"]).astype(np.float64)
            pos = pos @ w[:3, :3].T + w[:3, 3]
            if "indices" in p:
                tri = accessor(np, doc, binc, p["indices"]).reshape(-1, 3).astype(np.int64)
            else:
                tri = np.arange(len(pos)).reshape(-1, 3)
            if flip:
                tri = tri[:, ::-1]
            nrm = None
            if "NORMAL" in p["attributes"]:
                nrm = accessor(np, doc, binc, p["attributes"]["NORMAL"]).astype(np.float64) @ nm.T
                nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
            key = (p.get("material", -1), nrm is not None)
            groups.setdefault(key, []).append((pos, nrm, tri))
    out, total = [], 0
    for (mat, has_n), parts in sorted(groups.items()):
        pos_all, nrm_all, tri_all, base = [], [], [], 0
        for pos, nrm, tri in parts:
            pos_all.append(pos)
            tri_all.append(tri + base)
            if has_n:
                nrm_all.append(nrm)
            base += len(pos)
        tri = np.vstack(tri_all)
        path = outdir / f"mat{mat}_{'n' if has_n else 'flat'}.ply"
        write_ply(np, path, np.vstack(pos_all), np.vstack(nrm_all) if has_n else None, tri)
        out.append((path, mat, has_n, len(tri)))
        total += len(tri)
    return out, total


def camera_and_diffusors(np, doc):
    cam, diffusors = None, []
    for ni, w in world_nodes(np, doc):
        n = doc["nodes"][ni]
        if "camera" in n and cam is None:
            c = doc["cameras"][n["camera"]]
            if c["type"] != "perspective":
                sys.exit("only a perspective camera is handled")
            cam = {
                "eye": w[:3, 3],
                "forward": w[:3, :3] @ [0, 0, -1],
                "up": w[:3, :3] @ [0, 1, 0],
                "yfov": c["perspective"]["yfov"],
                "aspect": c["perspective"].get("aspectRatio"),
            }
        d = (n.get("extras") or {}).get("diffusor")
        if d is None or d is False:
            continue
        y_axis = w[:3, :3] @ [0, 1, 0]
        name, normal = n.get("name", f"diffusor{len(diffusors)}"), y_axis
        if isinstance(d, dict):
            name = d.get("name", name)
            if "normal" in d:
                normal = np.array(d["normal"], dtype=float)
        normal = normal / np.linalg.norm(normal)
        diffusors.append({"name": name, "position": w[:3, 3].copy(), "normal": normal})
    return cam, diffusors


def mitsuba_scene(mi, np, meshes, doc, albedo, cam, res, depth, spp):
    shapes = {}
    n_emitters = 0
    for path, mat, has_n, _ in meshes:
        m = doc["materials"][mat] if mat >= 0 else {}
        rgb = albedo[mat] if mat >= 0 else [1.0, 1.0, 1.0]
        shape = {
            "type": "ply",
            "filename": str(path),
            "face_normals": not has_n,
            "bsdf": {
                "type": "twosided",
                "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": rgb}},
            },
        }
        lum = luminance_of_material(m)
        if max(lum) > 0:
            if m.get("doubleSided"):
                sys.exit(f"material {mat}: two-sided emitters are not handled by this script")
            shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": lum}}
            n_emitters += 1
        shapes[path.stem] = shape
    if n_emitters == 0:
        sys.exit("the scene has no emissive material")
    eye = cam["eye"]
    sensor = {
        "type": "perspective",
        "fov": math.degrees(cam["yfov"]),
        "fov_axis": "y",
        "near_clip": 1e-4,
        "far_clip": 1e5,
        "to_world": mi.ScalarTransform4f().look_at(
            origin=eye.tolist(), target=(eye + cam["forward"]).tolist(), up=cam["up"].tolist()
        ),
        "film": {
            "type": "hdrfilm",
            "width": res[0],
            "height": res[1],
            "rfilter": {"type": "box"},
            "pixel_format": "rgb",
            "component_format": "float32",
        },
        "sampler": {"type": "independent", "sample_count": spp},
    }
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": depth, "hide_emitters": False},
        "sensor": sensor,
        **shapes,
    }


def luminance(np, rgb):
    return LUMA[0] * rgb[..., 0] + LUMA[1] * rgb[..., 1] + LUMA[2] * rgb[..., 2]


def meter_mitsuba(mi, np, scene, integrator, p, n, rays, batch, seed):
    """Illuminance (Y of RGB irradiance, lux) and its SE at point p facing n, by `rays`
    cosine-weighted rays through the integrator (each ray is a camera ray)."""
    sampler = mi.load_dict({"type": "independent"})
    p = np.asarray(p, dtype=float)
    # The same offset off the surface as tonemeter's spawn_origin (integrator.rs).
    origin = p + n * 2e-5 * (1.0 + np.abs(p).max())
    s1 = s2 = 0.0
    done, k = 0, 0
    frame = mi.Frame3f(mi.Vector3f(*n.tolist()))
    while done < rays:
        m = min(batch, rays - done)
        sampler.seed(seed * 1000003 + k, m)
        d = frame.to_world(mi.warp.square_to_cosine_hemisphere(sampler.next_2d()))
        ray = mi.Ray3f(mi.Point3f(*origin.tolist()), d)
        L, _, _ = integrator.sample(scene, sampler, ray)
        y = math.pi * luminance(np, np.array(L).T.astype(np.float64))
        y = np.where(np.isfinite(y), y, 0.0)
        s1 += y.sum()
        s2 += (y * y).sum()
        done += m
        k += 1
    mean = s1 / done
    var = max(s2 / done - mean * mean, 0.0)
    return mean, math.sqrt(var / (done - 1))


def quadrant_stats(np, lum, var=None):
    """Mean of the whole image and of its quadrants; SEs from per-pixel variances if given."""
    h, w = lum.shape
    regions = {
        "image mean": (slice(0, h), slice(0, w)),
        "top-left mean": (slice(0, h // 2), slice(0, w // 2)),
        "top-right mean": (slice(0, h // 2), slice(w // 2, w)),
        "bottom-left mean": (slice(h // 2, h), slice(0, w // 2)),
        "bottom-right mean": (slice(h // 2, h), slice(w // 2, w)),
    }
    out = {}
    for k, (ys, xs) in regions.items():
        r = lum[ys, xs]
        se = None if var is None else math.sqrt(var[ys, xs].sum()) / r.size
        out[k] = (float(r.mean()), se)
    return out


def read_exr_channels(mi, np, path):
    bm = mi.Bitmap(str(path))
    a = np.array(bm, dtype=np.float64)
    if a.ndim == 2:
        a = a[:, :, None]
    return {f.name: a[:, :, i] for i, f in enumerate(bm.struct_())}


# ---------------------------------------------------------------------------------------


def toy_gltf(np, path, quads, normal):
    """A glTF of horizontal quads (half-sizes a, b, height y, emitting L cd/m² downwards or
    reflecting albedo rho; all CCW seen from below) and a diffusor at the origin facing
    `normal`."""
    import base64

    data, views, accessors, meshes, materials = b"", [], [], [], []
    for i, (a, b, y, lum, rho) in enumerate(quads):
        pos = np.array([[-a, y, -b], [a, y, -b], [a, y, b], [-a, y, b]], dtype="<f4")
        for arr, kind, ctype in ((pos, "VEC3", 5126),
                                 (np.array([0, 1, 2, 0, 2, 3], dtype="<u4"), "SCALAR", 5125)):
            views.append({"buffer": 0, "byteOffset": len(data), "byteLength": arr.nbytes})
            acc = {"bufferView": len(views) - 1, "componentType": ctype,
                   "count": len(arr), "type": kind}
            if kind == "VEC3":
                acc.update(min=pos.min(0).tolist(), max=pos.max(0).tolist())
            accessors.append(acc)
            data += arr.tobytes()
        meshes.append({"primitives": [{"attributes": {"POSITION": 2 * i}, "indices": 2 * i + 1,
                                       "material": i}]})
        m = {"pbrMetallicRoughness": {"baseColorFactor": [rho, rho, rho, 1],
                                      "metallicFactor": 0},
             "extensions": {"KHR_materials_specular": {"specularFactor": 0}}}
        if lum:
            m["emissiveFactor"] = [1, 1, 1]
            m["extensions"]["KHR_materials_emissive_strength"] = {"emissiveStrength": lum}
        materials.append(m)
    n = len(quads)
    doc = {
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"nodes": list(range(n + 1))}],
        "nodes": [{"mesh": i} for i in range(n)]
        + [{"name": "probe", "extras": {"diffusor": {"normal": list(normal)}}}],
        "meshes": meshes,
        "materials": materials,
        "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(data).decode()}],
        "bufferViews": views,
        "accessors": accessors,
    }
    Path(path).write_text(json.dumps(doc))


def toy_check(mi, np, batch, tonemeter, out):
    """Both meters against closed forms: (1) a point under a parallel rectangular emitter
    (direct light), (2) a point facing down between a huge emitting ceiling (1 m above) and
    a huge white floor (1 m below), whose light comes only over two segments, E = π ρ L:
    zero at tonemeter --max-depth 2 / Mitsuba meter max_depth 1, π ρ L at 3 / 2. This fixes
    how the two renderers' depths correspond for a meter."""
    toy = out / "toy"
    toy.mkdir(parents=True, exist_ok=True)

    def rect_corner(x, y, c):  # differential area to a corner-aligned parallel rectangle
        A, B = x / c, y / c
        sa, sb = math.sqrt(1 + A * A), math.sqrt(1 + B * B)
        return (A / sa * math.atan(B / sa) + B / sb * math.atan(A / sb)) / (2 * math.pi)

    L, rho, big = 3000.0, 0.5, 1000.0
    cases = [
        ("direct: 1 m under a 2.06 m × 2.16 m emitter", [(1.03, 1.08, 1.0, L, 0.0)],
         (0, 1, 0), 2, math.pi * L * 4 * rect_corner(1.03, 1.08, 1.0)),
        ("facing a white floor, direct only", [(big, big, 1.0, L, 0.0), (big, big, -1.0, 0, rho)],
         (0, -1, 0), 2, 0.0),
        ("facing a white floor, one bounce", [(big, big, 1.0, L, 0.0), (big, big, -1.0, 0, rho)],
         # the floor's irradiance is taken as at its centre everywhere (off by < 1e-5)
         (0, -1, 0), 3, math.pi * rho * L * 4 * rect_corner(big, big, 2.0) * 4
         * rect_corner(big, big, 1.0)),
    ]
    bad = False
    for k, (title, quads, normal, depth, exact) in enumerate(cases):
        toy_gltf(np, toy / f"toy{k}.gltf", quads, normal)
        subprocess.run(
            [str(tonemeter), "render", str(toy / f"toy{k}.gltf"), "--spp", "1", "--resolution",
             "8x8", "--max-depth", str(depth), "--diffusor-spp", "1048576", "--out", str(toy)],
            check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
        r = json.loads((toy / f"toy{k}.json").read_text())["diffusors"][0]
        shapes = {}
        for i, (a, b, y, lum, rh) in enumerate(quads):
            shape = {
                "type": "rectangle",  # z = 0 in [-1, 1]², normal +z -> rotated to −y
                "to_world": mi.ScalarTransform4f().translate([0, y, 0]).rotate([1, 0, 0], 90)
                .scale([a, b, 1]),
                "bsdf": {"type": "twosided", "bsdf": {
                    "type": "diffuse", "reflectance": {"type": "rgb", "value": [rh] * 3}}},
            }
            if lum:
                shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": [lum] * 3}}
            shapes[f"quad{i}"] = shape
        scene = mi.load_dict({"type": "scene", **shapes})
        integ = mi.load_dict({"type": "path", "max_depth": depth - 1})
        e_mi = meter_mitsuba(mi, np, scene, integ, [0, 0, 0], np.array(normal, float),
                             1 << 21, batch, 7 + k)
        print(f"toy {k}: {title} (tonemeter --max-depth {depth}, Mitsuba meter max_depth "
              f"{depth - 1}): closed form {exact:.2f} lux")
        for who, (e, se) in (("Mitsuba", e_mi),
                             ("tonemeter", (r["illuminance_lux"], r["std_error_lux"]))):
            z = (e - exact) / se if se > 0 else (0.0 if e == exact else float("inf"))
            print(f"  {who:9} meter {e:.2f} ± {se:.2f} lux (z = {z:+.2f})", flush=True)
            bad |= abs(z) > 4 and abs(e - exact) > 1e-3 * max(exact, 1.0)
    if bad:
        sys.exit("toy check failed: a meter disagrees with a closed form")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene", type=Path)
    ap.add_argument("--out", type=Path, required=True, help="work folder (created)")
    ap.add_argument("--depth", type=int, default=2, help="tonemeter --max-depth (segments)")
    ap.add_argument("--resolution", default="90x160")
    ap.add_argument("--spp", type=int, default=1024, help="tonemeter samples per pixel")
    ap.add_argument("--diffusor-spp", type=int, default=262144, help="tonemeter, per diffusor")
    ap.add_argument("--mi-spp", type=int, default=128, help="Mitsuba spp per seed")
    ap.add_argument("--mi-seeds", type=int, default=16)
    ap.add_argument("--mi-meter-rays", type=int, default=1 << 22, help="per diffusor")
    ap.add_argument("--mi-batch", type=int, default=1 << 20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--variant", default=None, help="Mitsuba variant [llvm_ad_rgb, scalar_rgb]")
    ap.add_argument("--tonemeter", type=Path, default=REPO / "target/release/tonemeter")
    ap.add_argument("--toy", action="store_true", help="run the closed-form meter check first")
    args = ap.parse_args()
    if args.depth < 2:
        sys.exit("--depth must be ≥ 2 (the diffusors get DEPTH − 1 segments)")
    res = tuple(int(x) for x in args.resolution.lower().split("x"))
    os.nice(10)
    ensure_packages()
    import numpy as np
    import mitsuba as mi

    variant = pick_variant(mi, args.variant)
    print(f"mitsuba {mi.__version__}, variant {variant}", flush=True)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    if args.toy:
        toy_check(mi, np, args.mi_batch, args.tonemeter, out)
    doc0, binc = read_glb(args.scene)
    with tempfile.TemporaryDirectory() as tmp:
        doc, albedo, notes = lambertize(np, mi, doc0, binc, tmp)
    for s in notes:
        print("  " + s)
    glb = out / "lambert.glb"
    write_glb(glb, doc, binc)
    plydir = out / "ply"
    shutil.rmtree(plydir, ignore_errors=True)
    plydir.mkdir()
    meshes, ntri = export_meshes(np, doc, binc, plydir)
    cam, diffusors = camera_and_diffusors(np, doc)
    if cam is None:
        sys.exit("the scene has no camera")
    if cam["aspect"] and abs(cam["aspect"] - res[0] / res[1]) > 1e-3:
        print(f"note: resolution aspect {res[0] / res[1]:.4f} ≠ camera aspectRatio "
              f"{cam['aspect']:.4f}; both renderers use the image's")
    print(f"wrote {glb} and {len(meshes)} PLY meshes, {ntri} triangles", flush=True)

    # tonemeter
    tdir = out / f"tonemeter_d{args.depth}"
    cmd = [
        str(args.tonemeter), "render", str(glb), "--spp", str(args.spp), "--resolution",
        f"{res[0]}x{res[1]}", "--max-depth", str(args.depth), "--seed", str(args.seed),
        "--diffusor-spp", str(args.diffusor_spp), "--out", str(tdir),
    ]
    print("$ " + " ".join(cmd), flush=True)
    t0 = time.time()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    t_tm = time.time() - t0
    report = json.loads((tdir / "lambert.json").read_text())
    ch = read_exr_channels(mi, np, tdir / "lambert.exr")
    rgb = np.stack([ch["R"], ch["G"], ch["B"]], axis=-1)
    tm_img = quadrant_stats(np, luminance(np, rgb), ch["variance"])
    rep_mean = report["image"]["luminance_cd_m2"]["mean"]
    if abs(rep_mean - tm_img["image mean"][0]) > 1e-4 * abs(rep_mean) + 1e-6:
        print(f"warning: report mean {rep_mean} ≠ EXR mean {tm_img['image mean'][0]}")
    tm_dif = {d["name"]: d for d in report["diffusors"]}
    for d in diffusors:
        r = tm_dif.get(d["name"])
        if r is None:
            sys.exit(f"tonemeter did not report diffusor '{d['name']}'")
        if np.abs(np.array(r["position"]) - d["position"]).max() > 1e-5 or np.abs(
            np.array(r["normal"]) - d["normal"]
        ).max() > 1e-5:
            print(f"warning: diffusor '{d['name']}' placed differently: tonemeter "
                  f"{r['position']} / {r['normal']}, this script {d['position']} / {d['normal']}")
    print(f"tonemeter: {t_tm:.1f} s", flush=True)

    # Mitsuba image
    t0 = time.time()
    scene = mi.load_dict(mitsuba_scene(mi, np, meshes, doc, albedo, cam, res, args.depth,
                                       args.mi_spp))
    t_load = time.time() - t0
    means = {k: [] for k in tm_img}
    t0 = time.time()
    img_sum, lum_sum, lum_sq = 0.0, 0.0, 0.0
    for s in range(args.mi_seeds):
        img = np.array(mi.render(scene, seed=1000 + s, spp=args.mi_spp), dtype=np.float64)
        img_sum = img_sum + img
        lum_sum = lum_sum + luminance(np, img)
        lum_sq = lum_sq + luminance(np, img) ** 2
        for k, (m, _) in quadrant_stats(np, luminance(np, img)).items():
            means[k].append(m)
    t_mi_img = time.time() - t0
    mi.Bitmap((img_sum / args.mi_seeds).astype(np.float32)).write(
        str(out / f"mitsuba_d{args.depth}.exr"))
    mi_img = {
        k: (float(np.mean(v)), float(np.std(v, ddof=1) / math.sqrt(len(v))))
        for k, v in means.items()
    }
    print(f"mitsuba: scene load {t_load:.1f} s, image {t_mi_img:.1f} s "
          f"({args.mi_seeds} seeds × {args.mi_spp} spp)", flush=True)
    # Pixel by pixel: z of tonemeter's pixel luminance against Mitsuba's seed mean (a shifted
    # or mirrored camera, or a local difference, shows here though the means agree).
    k = args.mi_seeds
    mi_lum = lum_sum / k
    mi_var = np.maximum(lum_sq / k - mi_lum**2, 0.0) * k / (k - 1) / k
    tm_lum = luminance(np, rgb)
    tot_var = ch["variance"] + mi_var
    ok_px = tot_var > 0
    zpx = (tm_lum - mi_lum)[ok_px] / np.sqrt(tot_var[ok_px])
    pixel_line = (
        f"pixels: mean z² = {np.mean(zpx**2):.3f} over {ok_px.sum()} pixels with variance "
        f"(1 to {(k - 1) / (k - 3):.3f} when they agree: Mitsuba's per-pixel variance is "
        f"from {k} seeds, a t distribution of {k - 1} dof), |z| > 4 in "
        f"{np.mean(np.abs(zpx) > 4) * 100:.2f} % of them"
    )

    # Mitsuba diffusors: a meter ray is a camera ray, so DEPTH − 1 segments from the meter.
    t0 = time.time()
    meter_integrator = mi.load_dict({"type": "path", "max_depth": args.depth - 1})
    mi_dif = {}
    for i, d in enumerate(diffusors):
        mi_dif[d["name"]] = meter_mitsuba(mi, np, scene, meter_integrator, d["position"],
                                          d["normal"], args.mi_meter_rays, args.mi_batch,
                                          args.seed * 100 + i)
    t_mi_dif = time.time() - t0
    print(f"mitsuba: diffusors {t_mi_dif:.1f} s ({args.mi_meter_rays} rays each)")

    # Table
    rows = [(f"{k}, cd/m²", tm_img[k], mi_img[k]) for k in tm_img]
    rows += [
        (f"E '{d['name']}', lux", (tm_dif[d["name"]]["illuminance_lux"],
                                  tm_dif[d["name"]]["std_error_lux"]), mi_dif[d["name"]])
        for d in diffusors
    ]
    print()
    print(f"depth {args.depth} (tonemeter --max-depth {args.depth}; Mitsuba path max_depth "
          f"{args.depth} for the image, {args.depth - 1} from the meters), "
          f"{res[0]}×{res[1]}")
    print(f"{'quantity':34} {'tonemeter ± SE':>22} {'Mitsuba ± SE':>22} {'ratio':>7} {'z':>6}")
    worst = 0.0
    for name, (a, sa), (b, sb) in rows:
        se = math.hypot(sa, sb)
        z = (a - b) / se if se > 0 else (0.0 if a == b else float("inf"))
        ratio = a / b if b else (1.0 if a == b else float("inf"))
        worst = max(worst, abs(z) if abs(ratio - 1) > 0.015 else 0.0)
        print(f"{name:34} {a:12.4g} ± {sa:<8.3g} {b:12.4g} ± {sb:<8.3g} {ratio:7.4f} {z:+6.2f}")
    print(pixel_line)
    ok = worst <= 3.0
    print(f"\n{'agree' if ok else 'DISAGREE'}: every quantity within 1.5 % or 3 combined SE"
          if ok else "\nDISAGREE: some quantity differs by more than 1.5 % and 3 combined SE")
    (out / f"table_d{args.depth}.json").write_text(json.dumps(
        {"rows": [{"quantity": n, "tonemeter": a, "mitsuba": b} for n, a, b in rows],
         "seconds": {"tonemeter": t_tm, "mitsuba_image": t_mi_img,
                     "mitsuba_diffusors": t_mi_dif}}, indent=1))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
